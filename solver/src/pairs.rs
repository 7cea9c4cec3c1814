//! The inner pair loop shared by the stages: distances and kernel weights of a row's
//! neighbours computed a block at a time, so the square roots run as SIMD instructions.

use crate::kernel::{Kernel, KernelShape};
use crate::neighbours::Space;

/// Pairs whose weights are computed together.
const BLOCK: usize = 4;

/// One pair as the stages see it.
#[derive(Clone, Copy)]
pub struct Pair {
    /// Offset of the entry within the row's list.
    pub entry: usize,
    /// Neighbour index.
    pub j: usize,
    /// Vector from particle i to j, m.
    pub d: [f64; 2],
    /// |d|², m².
    pub r2: f64,
    /// Kernel weight w(|d|) (the same bits as `Kernel::weight`).
    pub w: f64,
    /// w / |d|², the weight of the gradient model, 1/m² (only where asked for, else 0).
    pub w_over_r2: f64,
}

/// Calls `f` for every neighbour of the particle at `pi` listed in `list`, in list order.
#[inline(always)]
pub fn for_each_pair(
    space: Space,
    position: &[[f64; 2]],
    pi: [f64; 2],
    list: &[u32],
    kernel: Kernel,
    f: impl FnMut(Pair),
) {
    pairs::<false>(space, position, pi, list, kernel, f)
}

/// As `for_each_pair`, with `w_over_r2` filled in (the gradient model's weight).
#[inline(always)]
pub fn for_each_gradient_pair(
    space: Space,
    position: &[[f64; 2]],
    pi: [f64; 2],
    list: &[u32],
    kernel: Kernel,
    f: impl FnMut(Pair),
) {
    pairs::<true>(space, position, pi, list, kernel, f)
}

#[inline(always)]
fn pairs<const GRADIENT: bool>(
    space: Space,
    position: &[[f64; 2]],
    pi: [f64; 2],
    list: &[u32],
    kernel: Kernel,
    f: impl FnMut(Pair),
) {
    // The periodic test and the kernel's shape are taken once per row, not once per pair.
    let re = kernel.support_radius_m;
    match (space.period_x_m, kernel.shape) {
        (None, KernelShape::Cubic) => pairs_in::<GRADIENT, false, false>(space, position, pi, list, re, f),
        (Some(_), KernelShape::Cubic) => pairs_in::<GRADIENT, true, false>(space, position, pi, list, re, f),
        (None, KernelShape::WendlandC2) => pairs_in::<GRADIENT, false, true>(space, position, pi, list, re, f),
        (Some(_), KernelShape::WendlandC2) => pairs_in::<GRADIENT, true, true>(space, position, pi, list, re, f),
    }
}

/// Vector from `a` to `b` as `Space::delta` computes it, the periodic test resolved at
/// compile time.
#[inline(always)]
fn delta<const PERIODIC: bool>(space: Space, a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    if PERIODIC { space.delta(a, b) } else { [b[0] - a[0], b[1] - a[1]] }
}

#[inline(always)]
fn pairs_in<const GRADIENT: bool, const PERIODIC: bool, const C2: bool>(
    space: Space,
    position: &[[f64; 2]],
    pi: [f64; 2],
    list: &[u32],
    re: f64,
    mut f: impl FnMut(Pair),
) {
    let inv_re = 1.0 / re;
    let blocks = list.chunks_exact(BLOCK);
    let tail = blocks.remainder();
    let mut entry = 0;
    for block in blocks {
        let (mut dx, mut dy, mut r2, mut w, mut g) =
            ([0.0; BLOCK], [0.0; BLOCK], [0.0; BLOCK], [0.0; BLOCK], [0.0; BLOCK]);
        for k in 0..BLOCK {
            let d = delta::<PERIODIC>(space, pi, position[block[k] as usize]);
            dx[k] = d[0];
            dy[k] = d[1];
        }
        for k in 0..BLOCK {
            r2[k] = dx[k] * dx[k] + dy[k] * dy[k];
        }
        #[cfg(not(feature = "f32-pair-weights"))]
        {
            for k in 0..BLOCK {
                let q = 1.0 - r2[k].sqrt() * inv_re;
                let q = if q > 0.0 { q } else { 0.0 };
                w[k] = if C2 { q * q * (q * q) * (5.0 - 4.0 * q) } else { q * q * q };
            }
            if GRADIENT {
                for k in 0..BLOCK {
                    g[k] = w[k] / r2[k];
                }
            }
        }
        #[cfg(feature = "f32-pair-weights")]
        weights_f32::<GRADIENT, C2>(&r2, inv_re, &mut w, &mut g);
        for k in 0..BLOCK {
            f(Pair { entry: entry + k, j: block[k] as usize, d: [dx[k], dy[k]], r2: r2[k], w: w[k], w_over_r2: g[k] });
        }
        entry += BLOCK;
    }
    for (k, &j) in tail.iter().enumerate() {
        let d = delta::<PERIODIC>(space, pi, position[j as usize]);
        let r2 = d[0] * d[0] + d[1] * d[1];
        #[cfg(not(feature = "f32-pair-weights"))]
        let (w, g) = {
            let w = if C2 { crate::kernel::wendland_c2(r2.sqrt(), re) } else { crate::kernel::weight(r2.sqrt(), re) };
            (w, if GRADIENT { w / r2 } else { 0.0 })
        };
        #[cfg(feature = "f32-pair-weights")]
        let (w, g) = {
            let (mut w, mut g) = ([0.0; 1], [0.0; 1]);
            weights_f32::<GRADIENT, C2>(&[r2], inv_re, &mut w, &mut g);
            (w[0], g[0])
        };
        f(Pair { entry: entry + k, j: j as usize, d, r2, w, w_over_r2: g });
    }
}

/// w (the cubic's, or Wendland's C2 with `C2`) and w/r² computed in f32 from the f64 r²
/// (feature `f32-pair-weights`).
#[cfg(feature = "f32-pair-weights")]
#[inline(always)]
fn weights_f32<const GRADIENT: bool, const C2: bool>(r2: &[f64], inv_re: f64, w: &mut [f64], g: &mut [f64]) {
    let inv_re = inv_re as f32;
    for k in 0..r2.len() {
        let r2f = r2[k] as f32;
        let q = 1.0 - r2f.sqrt() * inv_re;
        let q = if q > 0.0 { q } else { 0.0 };
        let wf = if C2 { q * q * (q * q) * (5.0 - 4.0 * q) } else { q * q * q };
        w[k] = wf as f64;
        if GRADIENT {
            g[k] = (wf / r2f) as f64;
        }
    }
}

#[cfg(all(test, not(feature = "f32-pair-weights")))]
mod tests {
    use super::*;

    /// The block loop and the tail give each pair the bits of `Kernel::weight` (and w/r²),
    /// for each shape, periodic or not: the stages that sum weights outside the pair loop
    /// read the same numbers.
    #[test]
    fn pair_weights_are_the_kernels_bits_in_blocks_and_tail() {
        let l = 0.002;
        let position: Vec<[f64; 2]> =
            (0..11).map(|k| [0.37 * l * k as f64 + 0.01 * l, 0.21 * l * (k % 3) as f64]).collect();
        let list: Vec<u32> = (1..11).collect();
        for shape in [KernelShape::Cubic, KernelShape::WendlandC2] {
            let kernel = Kernel { shape, support_radius_m: 4.0 * l };
            for period in [None, Some(1.0)] {
                let space = Space { period_x_m: period, min_m: [0.0, 0.0] };
                let mut seen = 0;
                for_each_gradient_pair(space, &position, position[0], &list, kernel, |p| {
                    let want = kernel.weight(p.r2.sqrt());
                    assert_eq!(p.w.to_bits(), want.to_bits(), "{shape:?} pair {}", p.entry);
                    assert_eq!(p.w_over_r2.to_bits(), (want / p.r2).to_bits());
                    assert_eq!(p.j, list[p.entry] as usize);
                    seen += 1;
                });
                assert_eq!(seen, list.len());
            }
        }
    }
}
