//! The fourth-moment correction of the `full_stress` viscous operator: per particle, the
//! map 𝒫_i = Q_iso Q_i⁻¹ on symmetric tensors that makes its pair sum exact for a linear
//! velocity gradient in a linear η on any arrangement, as M_i⁻¹ does for the gradient.
//!
//! In Mandel's basis of symmetric 2×2 tensors, S ↦ [S_xx, S_yy, √2 S_xy], a pair's
//! direction e gives m = [e_x², e_y², √2 e_x e_y] and
//! Q_i = (8 / (λ n0)) Σ_j w_ij r_ij² m mᵀ. A full isotropic neighbourhood has
//! Q_iso = [[3, 1, 0], [1, 3, 0], [0, 0, 2]] (the moments of docs/method.md §2); the
//! square lattice at re = 4 l has [[3.04, 0.96, 0], [0.96, 3.04, 0], [0, 0, 1.92]], which
//! left simple shear along the lattice 4 % weak. The pair tensor e eᵀ of the operator is
//! replaced by ½ (𝒫_i + 𝒫_j) m (symmetric in i and j, so the implicit matrix stays
//! symmetric). That tensor can be slightly indefinite (−2 % on the lattice's diagonal
//! pairs); its negative part is bounded (`MAX_NEGATIVE_FRACTION`).

use super::StageContext;
use crate::pairs::for_each_pair;
use rayon::prelude::*;

/// Below this smallest eigenvalue of Q_i (half of Q_iso's smallest, 2) the neighbourhood
/// is too one-sided (free surfaces, thin layers): 𝒫_i is the identity there.
pub const MIN_EIGENVALUE: f64 = 1.0;

/// 𝒫_i as a 3×3 matrix in Mandel's basis, rows first.
pub type Correction = [f64; 9];

pub const IDENTITY: Correction = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];

/// m of a pair direction given by the vector `d` with |d|² = `r2`.
#[inline(always)]
fn mandel(d: [f64; 2], r2: f64) -> [f64; 3] {
    // One division for the three components (it is on every list entry, twice a step).
    let inv = 1.0 / r2;
    [d[0] * d[0] * inv, d[1] * d[1] * inv, std::f64::consts::SQRT_2 * d[0] * d[1] * inv]
}

/// Writes 𝒫_i of the first `material` particles, from all their neighbours at `position`.
pub fn corrections(ctx: &StageContext, position: &[[f64; 2]], material: usize, out: &mut Vec<Correction>) {
    let (kernel, nl) = (ctx.kernel(), ctx.neighbours);
    let scale = 8.0 / (ctx.lattice.lambda_m2 * ctx.lattice.n0);
    out.resize(material, IDENTITY);
    out.par_iter_mut().enumerate().for_each(|(i, p)| {
        let mut q = [0.0; 6]; // [00, 01, 02, 11, 12, 22]
        for_each_pair(ctx.space, position, position[i], nl.neighbours(i), kernel, |pair| {
            if pair.w > 0.0 {
                let m = mandel(pair.d, pair.r2);
                let f = scale * pair.w * pair.r2;
                q[0] += f * m[0] * m[0];
                q[1] += f * m[0] * m[1];
                q[2] += f * m[0] * m[2];
                q[3] += f * m[1] * m[1];
                q[4] += f * m[1] * m[2];
                q[5] += f * m[2] * m[2];
            }
        });
        *p = correction(q);
    });
}

/// Q_iso Q⁻¹ for Q = [00, 01, 02, 11, 12, 22] (symmetric), or the identity where Q's
/// smallest eigenvalue is under `MIN_EIGENVALUE`.
fn correction(q: [f64; 6]) -> Correction {
    let m = [[q[0], q[1], q[2]], [q[1], q[3], q[4]], [q[2], q[4], q[5]]];
    if !eigenvalues_exceed(&m, MIN_EIGENVALUE) {
        return IDENTITY;
    }
    let cof = |r0: usize, r1: usize, c0: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
    let det = m[0][0] * cof(1, 2, 1, 2) - m[0][1] * cof(1, 2, 0, 2) + m[0][2] * cof(1, 2, 0, 1);
    let inv = [
        [cof(1, 2, 1, 2) / det, -cof(0, 2, 1, 2) / det, cof(0, 1, 1, 2) / det],
        [-cof(1, 2, 0, 2) / det, cof(0, 2, 0, 2) / det, -cof(0, 1, 0, 2) / det],
        [cof(1, 2, 0, 1) / det, -cof(0, 2, 0, 1) / det, cof(0, 1, 0, 1) / det],
    ];
    let iso = [[3.0, 1.0, 0.0], [1.0, 3.0, 0.0], [0.0, 0.0, 2.0]];
    let mut p = [0.0; 9];
    for r in 0..3 {
        for c in 0..3 {
            p[3 * r + c] = (0..3).map(|k| iso[r][k] * inv[k][c]).sum();
        }
    }
    p
}

/// Whether every eigenvalue of the symmetric 3×3 `m` exceeds `floor`: m − floor I is
/// positive definite, so its leading principal minors are all positive (Sylvester).
fn eigenvalues_exceed(m: &[[f64; 3]; 3], floor: f64) -> bool {
    let (a, d, f) = (m[0][0] - floor, m[1][1] - floor, m[2][2] - floor);
    let (b, c, e) = (m[0][1], m[0][2], m[1][2]);
    let minor2 = a * d - b * b;
    let det = a * (d * f - e * e) - b * (b * f - e * c) + c * (b * e - d * c);
    a > 0.0 && minor2 > 0.0 && det > 0.0
}

/// Most negative eigenvalue a pair tensor keeps, as a fraction of its positive one. On the
/// square lattice the corrected diagonal pairs reach −0.021 of it, and the assembled
/// operator stays positive definite (the smallest over wave vectors of its symbol's
/// eigenvalue ratio is 0.33); beyond this bound an arrangement is far from any the
/// correction was made for, and the pair is held to it.
pub const MAX_NEGATIVE_FRACTION: f64 = 0.05;

/// The pair tensor ½ (𝒫_i + 𝒫_j) m of the pair vector `d` (|d|² = `r2`) as [xx, xy, yy],
/// its negative eigenvalue (if any) held to −`MAX_NEGATIVE_FRACTION` of its positive one.
#[inline(always)]
pub fn pair_tensor(pi: &Correction, pj: &Correction, d: [f64; 2], r2: f64) -> [f64; 3] {
    let m = mandel(d, r2);
    let mut v = [0.0; 3];
    for (r, v) in v.iter_mut().enumerate() {
        *v = 0.5 * (0..3).map(|c| (pi[3 * r + c] + pj[3 * r + c]) * m[c]).sum::<f64>();
    }
    let t = [v[0], v[2] * std::f64::consts::FRAC_1_SQRT_2, v[1]];
    let mean = 0.5 * (t[0] + t[2]);
    let radius2 = 0.25 * (t[0] - t[2]) * (t[0] - t[2]) + t[1] * t[1];
    // Within the bound, bottom ≥ −f top with top, bottom = mean ± radius, that is
    // (1 + f) mean ≥ (1 − f) radius: tested on squares, without the root, for the pairs
    // (nearly all) that keep their tensor.
    let (above, below) = (1.0 + MAX_NEGATIVE_FRACTION, 1.0 - MAX_NEGATIVE_FRACTION);
    if mean >= 0.0 && above * above * mean * mean >= below * below * radius2 {
        return t;
    }
    let radius = radius2.sqrt();
    let (top, bottom) = (mean + radius, mean - radius);
    let floor = -MAX_NEGATIVE_FRACTION * top.max(0.0);
    if bottom >= floor {
        return t;
    }
    // t = top u uᵀ + bottom u⊥ u⊥ᵀ, with bottom raised to the floor.
    let u = if t[1] != 0.0 {
        let (a, b) = (top - t[2], t[1]);
        let n = (a * a + b * b).sqrt();
        [a / n, b / n]
    } else if t[0] >= t[2] {
        [1.0, 0.0]
    } else {
        [0.0, 1.0]
    };
    let (top, low) = (top.max(0.0), floor);
    let w = [-u[1], u[0]];
    [
        top * u[0] * u[0] + low * w[0] * w[0],
        top * u[0] * u[1] + low * w[0] * w[1],
        top * u[1] * u[1] + low * w[1] * w[1],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::LatticeConstants;

    /// Reference for `eigenvalues_exceed`: the trigonometric solution of the cubic.
    fn smallest_eigenvalue(m: &[[f64; 3]; 3]) -> f64 {
        let off = m[0][1] * m[0][1] + m[0][2] * m[0][2] + m[1][2] * m[1][2];
        let mean = (m[0][0] + m[1][1] + m[2][2]) / 3.0;
        if off == 0.0 {
            return m[0][0].min(m[1][1]).min(m[2][2]);
        }
        let spread = ((m[0][0] - mean).powi(2) + (m[1][1] - mean).powi(2) + (m[2][2] - mean).powi(2) + 2.0 * off) / 6.0;
        let s = spread.sqrt();
        let b = |r: usize, c: usize| (m[r][c] - if r == c { mean } else { 0.0 }) / s;
        let det_b = b(0, 0) * (b(1, 1) * b(2, 2) - b(1, 2) * b(2, 1))
            - b(0, 1) * (b(1, 0) * b(2, 2) - b(1, 2) * b(2, 0))
            + b(0, 2) * (b(1, 0) * b(2, 1) - b(1, 1) * b(2, 0));
        let phi = (0.5 * det_b).clamp(-1.0, 1.0).acos() / 3.0;
        mean + 2.0 * s * (phi + 2.0 * std::f64::consts::PI / 3.0).cos()
    }

    /// Sylvester's test agrees with the smallest eigenvalue on random symmetric matrices
    /// around the threshold (Q's of half-empty to full neighbourhoods, 2000 of them).
    #[test]
    fn sylvester_test_agrees_with_the_smallest_eigenvalue() {
        let mut seed: u64 = 0x2545_f491_4f6c_dd1d;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut above, mut below) = (0, 0);
        for _ in 0..2000 {
            let s = 0.3 + next();
            let (xx, yy, ss) = (3.0 * s + next() - 0.5, 3.0 * s + next() - 0.5, 2.0 * s + next() - 0.5);
            let (xy, xs, ys) = (s * (next() - 0.5), 0.5 * (next() - 0.5), 0.5 * (next() - 0.5));
            let m = [[xx, xy, xs], [xy, yy, ys], [xs, ys, ss]];
            let lowest = smallest_eigenvalue(&m);
            if (lowest - MIN_EIGENVALUE).abs() < 1e-9 {
                continue;
            }
            assert_eq!(eigenvalues_exceed(&m, MIN_EIGENVALUE), lowest > MIN_EIGENVALUE, "{m:?}: {lowest}");
            if lowest > MIN_EIGENVALUE { above += 1 } else { below += 1 }
        }
        assert!(above > 200 && below > 200, "{above} above, {below} below");
    }

    /// On the square lattice 𝒫 turns the lattice's Q into Q_iso: the moments of the
    /// lattice at re = 4 l, Σ w r² e_x⁴ = 0.380 and Σ w r² e_x² e_y² = 0.120 of Σ w r²,
    /// against the isotropic 3/8 and 1/8.
    #[test]
    fn correction_maps_the_lattice_moments_to_the_isotropic_ones() {
        let (l, re) = (1.0, 4.0);
        let lattice = LatticeConstants::new(l, re);
        let kernel = lattice.kernel();
        let scale = 8.0 / (lattice.lambda_m2 * lattice.n0);
        let mut q = [0.0; 6];
        for dj in -5i32..=5 {
            for di in -5i32..=5 {
                let d = [di as f64, dj as f64];
                let r2 = d[0] * d[0] + d[1] * d[1];
                let w = if r2 > 0.0 { kernel.weight(r2.sqrt()) } else { 0.0 };
                if w > 0.0 {
                    let m = mandel(d, r2);
                    let f = scale * w * r2;
                    let idx = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];
                    for (k, (a, b)) in idx.iter().enumerate() {
                        q[k] += f * m[*a] * m[*b];
                    }
                }
            }
        }
        assert!((q[0] - 3.04).abs() < 0.01 && (q[5] - 1.92).abs() < 0.01, "{q:?}");
        let p = correction(q);
        let qm = [[q[0], q[1], q[2]], [q[1], q[3], q[4]], [q[2], q[4], q[5]]];
        let iso = [[3.0, 1.0, 0.0], [1.0, 3.0, 0.0], [0.0, 0.0, 2.0]];
        for r in 0..3 {
            for c in 0..3 {
                let pq: f64 = (0..3).map(|k| p[3 * r + k] * qm[k][c]).sum();
                assert!((pq - iso[r][c]).abs() < 1e-12, "({r}, {c}): {pq}");
            }
        }
    }

    /// A pair tensor within the bound is kept as it is; one beyond it has its negative
    /// eigenvalue raised to the bound, its positive one and its axes unchanged.
    #[test]
    fn pair_tensor_holds_its_negative_part_to_the_bound() {
        let e = [1.0, 0.0];
        assert_eq!(pair_tensor(&IDENTITY, &IDENTITY, e, 1.0), [1.0, 0.0, 0.0]);
        // A correction that maps xx onto a yy part of −0.02 (kept) and of −0.5 (held).
        let mut p = IDENTITY;
        p[3] = -0.02;
        assert_eq!(pair_tensor(&p, &p, e, 1.0), [1.0, 0.0, -0.02]);
        p[3] = -0.5;
        let t = pair_tensor(&p, &p, e, 1.0);
        assert!((t[0] - 1.0).abs() < 1e-12 && t[1].abs() < 1e-12, "{t:?}");
        assert!((t[2] + MAX_NEGATIVE_FRACTION).abs() < 1e-12, "{t:?}");
    }
}
