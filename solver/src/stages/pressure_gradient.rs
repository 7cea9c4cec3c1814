//! Pressure gradient of the corrector (Eqs. 5, 8): the Koshizuka–Oka form with
//! p̂_i = min over the neighbourhood (always repulsive, so particles do not cluster),
//! or the symmetric (p_i + p_j) form.

use super::StageContext;
use crate::kernel::weight;
use crate::neighbours::CHUNK;
use crate::scene::PressureGradient;
use rayon::prelude::*;

/// u ← u − Δt ∇p / ρ for material particles `0..velocity.len()`.
pub fn correct_velocity(
    ctx: &StageContext,
    form: PressureGradient,
    position: &[[f64; 2]],
    pressure: &[f64],
    dt_over_density: f64,
    velocity: &mut [[f64; 2]],
) {
    let re = ctx.support_radius();
    let coef = ctx.lattice.gradient_coefficient() * dt_over_density;
    velocity.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        for (k, u) in chunk.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            let pi = position[i];
            let list = ctx.neighbours.neighbours(i);
            let base = match form {
                PressureGradient::MinPressure => {
                    let mut m = pressure[i];
                    for &j in list {
                        let d = ctx.space.delta(pi, position[j as usize]);
                        if d[0] * d[0] + d[1] * d[1] < re * re {
                            m = m.min(pressure[j as usize]);
                        }
                    }
                    -m
                }
                PressureGradient::Symmetric => pressure[i],
            };
            let mut g = [0.0; 2];
            for &j in list {
                let d = ctx.space.delta(pi, position[j as usize]);
                let r2 = d[0] * d[0] + d[1] * d[1];
                let w = weight(r2.sqrt(), re);
                if w == 0.0 {
                    continue;
                }
                let s = (pressure[j as usize] + base) * w / r2;
                g[0] += s * d[0];
                g[1] += s * d[1];
            }
            u[0] -= coef * g[0];
            u[1] -= coef * g[1];
        }
    });
}
