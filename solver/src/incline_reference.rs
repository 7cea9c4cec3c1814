//! Reference solutions of a uniform layer on an incline: the steady profile of its μ(I)
//! curve (docs/method.md §8, Eqs. 21–23) and the continuum spin-up from rest, the same
//! rheology solved in depth alone by implicit finite differences (docs/method.md, "The
//! spin-up of a uniform layer"), for runs compared before the steady state is reached.

use crate::scene::{MuIParams, Scene};
use crate::stages::mu_i::{FrictionCurve, evaluate};

/// A uniform layer of depth H on a bed at θ under the rheology a scene runs.
#[derive(Debug, Clone)]
pub struct InclineLayer {
    /// Slope θ, radians.
    pub slope_rad: f64,
    /// Depth H normal to the bed, m.
    pub depth_m: f64,
    /// |g|, m/s².
    pub gravity_m_s2: f64,
    /// Bulk density ρ, kg/m³ (ρ_s = ρ/φ inside I).
    pub bulk_density_kg_m3: f64,
    /// The μ(I) curve and its cap η_t.
    pub curve: FrictionCurve,
}

/// The velocity profiles of the spin-up at the times asked, on nodes y_k = (k + 1) H / N.
#[derive(Debug, Clone)]
pub struct SpinUp {
    /// Node spacing, m (the bed, y = 0, is u = 0).
    pub node_spacing_m: f64,
    /// (t, u at every node), in the order of the times asked.
    pub profiles: Vec<(f64, Vec<f64>)>,
}

impl SpinUp {
    /// u at height y (m) in profile `index`, linear between nodes; 0 at and under the bed.
    pub fn velocity(&self, index: usize, y_m: f64) -> f64 {
        let u = &self.profiles[index].1;
        let s = (y_m / self.node_spacing_m).clamp(0.0, u.len() as f64);
        let k = s.floor() as usize;
        let below = if k == 0 { 0.0 } else { u[k - 1] };
        if k >= u.len() {
            return u[u.len() - 1];
        }
        below + (s - k as f64) * (u[k] - below)
    }

    /// Depth-averaged velocity of profile `index`, m/s (trapezoids from the bed).
    pub fn mean_velocity(&self, index: usize) -> f64 {
        let u = &self.profiles[index].1;
        let mut sum = 0.5 * u[0];
        for k in 1..u.len() {
            sum += 0.5 * (u[k - 1] + u[k]);
        }
        sum / u.len() as f64
    }
}

impl InclineLayer {
    /// The layer of an incline scene: its first block's depth, its gravity's slope and its
    /// `[mu_i]` curve; None for a scene without μ(I) or without a block.
    pub fn of_scene(scene: &Scene) -> Option<Self> {
        let params: &MuIParams = scene.mu_i.as_ref()?;
        let block = scene.blocks.first()?;
        let (lo, hi) = block.bounds();
        let gravity = scene.physics.gravity.as_ref();
        Some(Self {
            slope_rad: gravity.map_or(0.0, |g| g.incline_deg).to_radians(),
            depth_m: hi[1] - lo[1],
            gravity_m_s2: gravity.map_or(9.81, |g| g.magnitude_m_s2),
            bulk_density_kg_m3: scene.material.density_kg_m3,
            curve: FrictionCurve::new(params),
        })
    }

    /// I_θ, where the curve reads μ(I) = tan θ (Eq. 23 for the paper's curve; found by
    /// bisection so that any monotone curve has its own); None outside the steady range.
    pub fn steady_inertial_number(&self) -> Option<f64> {
        let target = self.slope_rad.tan();
        let (mut lo, mut hi) = (1e-12, 1e3);
        if self.curve.friction(lo) >= target || self.curve.friction(hi) <= target {
            return None;
        }
        for _ in 0..200 {
            let mid = (lo * hi).sqrt();
            if self.curve.friction(mid) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some((lo * hi).sqrt())
    }

    /// The steady velocity at height y (m) above the bed (Eq. 22: du/dy = (I_θ/d)
    /// √(φ g cos θ (H − y)) integrated from the no-slip bed); None outside the steady range.
    pub fn steady_velocity(&self, y_m: f64) -> Option<f64> {
        let m = &self.curve.params;
        let (h, d, g) = (self.depth_m, m.grain_diameter_m, self.gravity_m_s2);
        let y = y_m.clamp(0.0, h);
        Some(
            (2.0 / 3.0)
                * self.steady_inertial_number()?
                * (m.volume_fraction * self.slope_rad.cos()).sqrt()
                * (h / d).powf(1.5)
                * (1.0 - (1.0 - y / h).powf(1.5))
                * (g * d).sqrt(),
        )
    }

    /// The layer started from rest: ρ ∂u/∂t = ρ g sin θ + ∂τ/∂y with τ = η ∂u/∂y, η the
    /// rheology's own (`stages::mu_i::evaluate`, the cap included) at the hydrostatic
    /// p = ρ g cos θ (H − y), u = 0 on the bed and τ = 0 at the surface. `cells` nodes over
    /// the depth (the top one holds half a cell), backward Euler in steps of `step_s` with
    /// η taken from the step before; profiles at `times_s` (ascending).
    pub fn spin_up(&self, cells: usize, step_s: f64, times_s: &[f64]) -> SpinUp {
        let n = cells.max(2);
        let dy = self.depth_m / n as f64;
        let rho = self.bulk_density_kg_m3;
        let grain_density = rho / self.curve.params.volume_fraction;
        let weight_normal = rho * self.gravity_m_s2 * self.slope_rad.cos();
        let drive = rho * self.gravity_m_s2 * self.slope_rad.sin();
        // Face k lies between node k − 1 (the bed for k = 0) and node k, at (k + ½) dy.
        let face_pressure: Vec<f64> = (0..n).map(|k| weight_normal * (self.depth_m - (k as f64 + 0.5) * dy)).collect();
        let mut u = vec![0.0; n];
        let mut conductance = vec![0.0; n];
        let (mut lower, mut diag, mut upper, mut rhs) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut profiles = Vec::with_capacity(times_s.len());
        let mut t = 0.0;
        for &until in times_s {
            while t < until - 1e-12 {
                let dt = step_s.min(until - t);
                for k in 0..n {
                    let below = if k == 0 { 0.0 } else { u[k - 1] };
                    let shear = ((u[k] - below) / dy).abs();
                    let (_, _, eta) = evaluate(&self.curve, grain_density, face_pressure[k], shear);
                    conductance[k] = eta / (dy * dy);
                }
                for k in 0..n {
                    // The top node's control volume is half a cell: its fluxes count twice.
                    let share = if k == n - 1 { 2.0 } else { 1.0 };
                    let above = if k + 1 < n { conductance[k + 1] } else { 0.0 };
                    lower[k] = if k > 0 { -share * conductance[k] } else { 0.0 };
                    upper[k] = -above;
                    diag[k] = rho / dt + share * conductance[k] + above;
                    rhs[k] = rho / dt * u[k] + drive;
                }
                solve_tridiagonal(&lower, &mut diag, &upper, &mut rhs);
                u.copy_from_slice(&rhs);
                t += dt;
            }
            profiles.push((until, u.clone()));
        }
        SpinUp { node_spacing_m: dy, profiles }
    }
}

/// Solves the tridiagonal system (sub-diagonal `lower[k]` couples k to k − 1, `upper[k]`
/// k to k + 1) in place by the Thomas algorithm: `rhs` becomes the solution. The systems
/// here are diagonally dominant (ρ/Δt plus non-negative conductances), so no pivoting.
fn solve_tridiagonal(lower: &[f64], diag: &mut [f64], upper: &[f64], rhs: &mut [f64]) {
    let n = diag.len();
    for k in 1..n {
        let factor = lower[k] / diag[k - 1];
        diag[k] -= factor * upper[k - 1];
        rhs[k] -= factor * rhs[k - 1];
    }
    rhs[n - 1] /= diag[n - 1];
    for k in (0..n - 1).rev() {
        rhs[k] = (rhs[k] - upper[k] * rhs[k + 1]) / diag[k];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::FrictionLaw;

    /// The paper's glass beads (docs/method.md §8) on a layer of depth `depth_m` at θ.
    fn layer(theta_deg: f64, depth_m: f64) -> InclineLayer {
        let params = MuIParams {
            mu_s: 0.38186,
            mu_2: 0.64322,
            i0: 0.279,
            grain_diameter_m: 0.002,
            volume_fraction: 0.6,
            eta_max_pa_s: 500.0,
            law: FrictionLaw::Paper,
            regularisation_alpha: 1.9,
        };
        InclineLayer {
            slope_rad: theta_deg.to_radians(),
            depth_m,
            gravity_m_s2: 9.81,
            bulk_density_kg_m3: 2450.0,
            curve: FrictionCurve::new(&params),
        }
    }

    #[test]
    fn steady_inertial_number_inverts_the_papers_curve() {
        // Eq. 23 in closed form; docs/method.md §8 gives I_θ = 0.1099 at 24.5° with μ_2 = 0.64322.
        for theta in [22.0, 24.5, 28.0, 30.0_f64] {
            let l = layer(theta, 0.029);
            let t = theta.to_radians().tan();
            let closed = 0.279 * (t - 0.38186) / (0.64322 - t);
            let found = l.steady_inertial_number().unwrap();
            assert!((found / closed - 1.0).abs() < 1e-9, "θ = {theta}: {found} against {closed}");
        }
        assert!(layer(20.0, 0.029).steady_inertial_number().is_none(), "under μ_s no flow is steady");
        assert!(layer(33.0, 0.029).steady_inertial_number().is_none(), "over μ_2 none either");
        let surface = layer(24.5, 0.029).steady_velocity(0.029).unwrap();
        assert!((surface - 0.418).abs() < 0.001, "the worked example's 0.418 m/s, got {surface}");
    }

    /// Reference: the analytic steady profile (Eq. 22). A layer run long enough must reach
    /// it; the tolerance, 0.2 %, is the second-order error of 60 cells in depth measured
    /// against 240 (both converge to it).
    #[test]
    fn spin_up_reaches_the_analytic_steady_profile() {
        let l = layer(24.5, 0.029);
        let s = l.spin_up(60, 1e-3, &[20.0]);
        for y in [0.005, 0.0145, 0.025, 0.029] {
            let (u, exact) = (s.velocity(0, y), l.steady_velocity(y).unwrap());
            assert!((u / exact - 1.0).abs() < 2e-3, "y = {y}: {u:.5} against {exact:.5} m/s");
        }
    }

    /// The spin-up is converged in space and time at the cells and step the studies use:
    /// the thick layer at 28° (still accelerating at 10 s, docs/accuracy.md) at 100 cells
    /// and 0.25 ms against 400 cells and 62.5 µs, to 0.1 % of its surface speed, early in
    /// the spin-up (2 s) and late (10 s).
    #[test]
    fn spin_up_is_converged_at_the_studies_resolution() {
        let l = layer(28.0, 0.0435);
        let coarse = l.spin_up(100, 2.5e-4, &[2.0, 10.0]);
        let fine = l.spin_up(400, 6.25e-5, &[2.0, 10.0]);
        for i in 0..2 {
            let (a, b) = (coarse.velocity(i, 0.0435), fine.velocity(i, 0.0435));
            assert!((a / b - 1.0).abs() < 1e-3, "t = {}: {a:.5} against {b:.5} m/s", coarse.profiles[i].0);
        }
        // And it is the slow approach the studies see: under the steady speed at 10 s and
        // still gaining over 8–10 s by more than the 1 % a steady flow would show.
        let s = l.spin_up(60, 1e-3, &[8.0, 10.0]);
        let (u8, u10, steady) = (s.velocity(0, 0.0435), s.velocity(1, 0.0435), l.steady_velocity(0.0435).unwrap());
        assert!(u10 < 0.98 * steady && u10 / u8 - 1.0 > 0.01, "u(8 s) {u8:.4}, u(10 s) {u10:.4}, steady {steady:.4}");
    }

    #[test]
    fn a_layer_under_the_yield_stays_at_rest_but_for_the_caps_creep() {
        // Under μ_s the cap makes the layer a Newtonian fluid of viscosity η_t: it slides as
        // a viscous film, u(H) = ρ g sin θ H² / (2 η_t) (the same lubrication balance as a
        // deposit's creep, docs/method.md).
        let l = layer(20.0, 0.029);
        let s = l.spin_up(60, 1e-3, &[2.0]);
        let film = 2450.0 * 9.81 * 20.0_f64.to_radians().sin() * 0.029_f64.powi(2) / (2.0 * 500.0);
        let u = s.velocity(0, 0.029);
        assert!((u / film - 1.0).abs() < 0.01, "surface {u:.6} m/s against the film's {film:.6}");
    }
}
