//! Pressure from the Tait equation of state p = ρc0²/γ ((n*/n0)^γ − 1), clipped at 0
//! (docs/method.md §6, erratum of Eq. 12); free-surface detection n* < β n0 → p = 0 (Eq. 14); and
//! the optional pressure-smoothing noise control.

use super::StageContext;
use crate::neighbours::{CHUNK, ELEMENTWISE_MIN_CHUNKS};
use rayon::prelude::*;

/// Exponent γ of the Tait equation.
pub const TAIT_GAMMA: f64 = 7.0;

/// Equation of state for particles `0..pressure.len()`.
pub fn equation_of_state(number_density: &[f64], n0: f64, density: f64, sound_speed: f64, pressure: &mut [f64]) {
    let b = density * sound_speed * sound_speed / TAIT_GAMMA;
    pressure.par_chunks_mut(CHUNK).with_min_len(ELEMENTWISE_MIN_CHUNKS).enumerate().for_each(|(c, chunk)| {
        for (k, p) in chunk.iter_mut().enumerate() {
            let ratio = number_density[c * CHUNK + k] / n0;
            *p = (b * (ratio.powi(7) - 1.0)).max(0.0);
        }
    });
}

/// Marks material particles `0..flags.len()` with n* < β n0 and sets their pressure to 0.
pub fn free_surface(number_density: &[f64], n0: f64, beta: f64, flags: &mut [bool], pressure: &mut [f64]) {
    flags
        .par_chunks_mut(CHUNK)
        .zip(pressure.par_chunks_mut(CHUNK))
        .with_min_len(ELEMENTWISE_MIN_CHUNKS)
        .enumerate()
        .for_each(|(c, (f, p))| {
            for k in 0..f.len() {
                f[k] = number_density[c * CHUNK + k] < beta * n0;
                if f[k] {
                    p[k] = 0.0;
                }
            }
        });
}

/// Marks material particles whose kernel sum is under β n0 (pressure left as it is).
pub fn detect_free_surface(kernel_sum: &[f64], n0: f64, beta: f64, flags: &mut [bool]) {
    for (f, n) in flags.iter_mut().zip(kernel_sum) {
        *f = *n < beta * n0;
    }
}

/// p ← (1 − α) p + α Σ_j p_j w_ij / Σ_j w_ij over material particles not on the free
/// surface (Shepard mean including the particle itself with w(0) = 1; with
/// `hydrostatic` = ρ g the neighbours' pressures are first carried to the particle's
/// height, p_j − ρ g·r_ij, which the consistent gradient's scenes use). `source` is
/// scratch for the pressures being read (kept by the caller, so no step allocates).
#[allow(clippy::too_many_arguments)]
pub fn smooth(
    ctx: &StageContext,
    position: &[[f64; 2]],
    free: &[bool],
    blend: f64,
    hydrostatic: Option<[f64; 2]>,
    material: usize,
    source: &mut Vec<f64>,
    pressure: &mut [f64],
) {
    let kernel = ctx.kernel();
    source.clear();
    source.extend_from_slice(pressure);
    let source = &*source;
    pressure[..material].par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        for (k, p) in chunk.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            if free.get(i).copied().unwrap_or(false) {
                continue;
            }
            let (mut sum, mut wsum) = (source[i], 1.0);
            for &j in ctx.neighbours.neighbours(i) {
                let d = ctx.space.delta(position[i], position[j as usize]);
                let w = kernel.weight((d[0] * d[0] + d[1] * d[1]).sqrt());
                // With `hydrostatic` (ρ g), each neighbour's pressure is carried to the
                // particle's height first, so a hydrostatic field is left as it is.
                let carried = match hydrostatic {
                    Some(rg) => source[j as usize] - (rg[0] * d[0] + rg[1] * d[1]),
                    None => source[j as usize],
                };
                sum += w * carried;
                wsum += w;
            }
            *p = (1.0 - blend) * source[i] + blend * sum / wsum;
        }
    });
}

/// Wall-particle pressure extrapolated from the material around it (Adami, Hu & Adams
/// 2012): p_w = Σ_f (p_f + ρ g·(x_w − x_f)) w_wf / Σ_f w_wf, clipped at 0. Unlike the
/// equation of state, it loads a wall under a thin layer with that layer's weight, so a
/// wall always pushes back on and gives friction to the material resting on it.
pub fn extrapolate_to_walls(
    ctx: &StageContext,
    position: &[[f64; 2]],
    gravity: [f64; 2],
    density: f64,
    material: usize,
    owners: usize,
    pressure: &mut [f64],
) {
    extrapolate(ctx, position, |_| gravity, density, material, owners, pressure);
}

/// As `extrapolate_to_walls` with each wall particle's own g − a_w (`gravity[i −
/// material]`, `wall_motion::effective_gravity`), so that a moving wall's acceleration
/// (the centripetal one of a drum) enters the pressure it carries (Adami et al. 2012).
pub fn extrapolate_to_moving_walls(
    ctx: &StageContext,
    position: &[[f64; 2]],
    gravity: &[[f64; 2]],
    density: f64,
    material: usize,
    owners: usize,
    pressure: &mut [f64],
) {
    extrapolate(ctx, position, |i| gravity[i - material], density, material, owners, pressure);
}

fn extrapolate(
    ctx: &StageContext,
    position: &[[f64; 2]],
    gravity: impl Fn(usize) -> [f64; 2] + Sync,
    density: f64,
    material: usize,
    owners: usize,
    pressure: &mut [f64],
) {
    let kernel = ctx.kernel();
    let (fluid, walls) = pressure.split_at_mut(material);
    let fluid: &[f64] = fluid;
    walls[..owners - material].par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        for (k, p) in chunk.iter_mut().enumerate() {
            let i = material + c * CHUNK + k;
            let g = gravity(i);
            let (mut sum, mut wsum) = (0.0, 0.0);
            for &j in ctx.neighbours.neighbours(i) {
                let j = j as usize;
                if j >= material {
                    continue;
                }
                let d = ctx.space.delta(position[j], position[i]);
                let w = kernel.weight((d[0] * d[0] + d[1] * d[1]).sqrt());
                sum += w * (fluid[j] + density * (g[0] * d[0] + g[1] * d[1]));
                wsum += w;
            }
            *p = if wsum > 0.0 { (sum / wsum).max(0.0) } else { 0.0 };
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::LatticeConstants;
    use crate::neighbours::{NeighbourList, Space};
    use crate::stages::copy_to_ghosts_accelerated;

    /// A floor under a block of material at a uniform 100 Pa, two wall particles under it,
    /// the first accelerating upwards at 2 m/s² (into the material, an elevator's floor),
    /// the second at rest. With g alone the moving variant gives the plain extrapolation's
    /// bits; with g − a the first carries its hydrostatic part scaled by |g − a| / |g| =
    /// 11.81 / 9.81 (whatever the kernel weights, the offset term is linear in g), the
    /// second is unchanged; a ghost below reads the accelerated frame's difference.
    #[test]
    fn a_wall_accelerating_into_the_material_carries_its_acceleration_in_the_pressure() {
        let (l, density) = (0.01, 1000.0);
        let re = 3.1 * l;
        let mut position: Vec<[f64; 2]> = Vec::new();
        for j in 0..4 {
            for i in -4..=4 {
                position.push([i as f64 * l, (j as f64 + 0.5) * l]);
            }
        }
        let material = position.len();
        position.extend([[0.0, -0.5 * l], [l, -0.5 * l], [0.0, -1.5 * l]]);
        let owners = material + 2;
        let space = Space { period_x_m: None, min_m: [-1.0, -1.0] };
        let mut list = NeighbourList::default();
        list.build(&position, material, owners, re, space);
        let lattice = LatticeConstants::new(l, re);
        let ctx = StageContext { lattice: &lattice, space, neighbours: &list };
        let g = [0.0, -9.81];
        let fresh = || {
            let mut p = vec![100.0; material];
            p.extend([0.0; 3]);
            p
        };
        let mut plain = fresh();
        extrapolate_to_walls(&ctx, &position, g, density, material, owners, &mut plain);
        let mut still = fresh();
        extrapolate_to_moving_walls(&ctx, &position, &[g, g, g], density, material, owners, &mut still);
        assert_eq!(plain[material..owners], still[material..owners], "g alone must give the same bits");
        assert!(plain[material] > 100.0, "the floor carries the layer's weight: {}", plain[material]);

        let felt = [[0.0, -9.81 - 2.0], g, [0.0, -9.81 - 2.0]];
        let mut lifted = fresh();
        extrapolate_to_moving_walls(&ctx, &position, &felt, density, material, owners, &mut lifted);
        let ratio = (lifted[material] - 100.0) / (plain[material] - 100.0);
        assert!((ratio - 11.81 / 9.81).abs() < 1e-12, "hydrostatic part scaled by {ratio}");
        assert_eq!(lifted[material + 1], plain[material + 1], "the wall at rest reads g");

        // Only the ghost's (the last) mirror is read: its wall particle, the accelerated one.
        let mut mirror = vec![0u32; material];
        mirror.extend([material as u32, (material + 1) as u32, material as u32]);
        assert_eq!(mirror.len(), position.len());
        copy_to_ghosts_accelerated(&mut lifted, &mirror, (material, owners), &position, &felt, density);
        let expected = lifted[material] + density * 11.81 * l;
        assert!((lifted[owners] - expected).abs() < 1e-9, "ghost {} against {expected}", lifted[owners]);
    }
}
