//! The MPS weight functions (the paper's w = (1 − r/re)³ and Wendland's C2) and their
//! lattice constants n0 and λ.

use serde::{Deserialize, Serialize};

/// The shape of the weight function, named by `numerics.kernel`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KernelShape {
    /// w = (1 − r/re)³, the paper's (Eq. 7).
    #[default]
    Cubic,
    /// w = (1 − r/re)⁴ (1 + 4 r/re), Wendland's C2 function (Wendland 1995, Adv. Comput.
    /// Math. 4): positive definite in 2D and 3D, with a zero slope at r = 0 and a
    /// smoother sum over a disordered neighbourhood (docs/method.md §2).
    WendlandC2,
}

/// A weight function with its support radius: what every pair loop reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kernel {
    pub shape: KernelShape,
    /// Support radius re, m.
    pub support_radius_m: f64,
}

impl Kernel {
    /// Weight of a pair at distance `r`, m.
    #[inline(always)]
    pub fn weight(self, r: f64) -> f64 {
        match self.shape {
            KernelShape::Cubic => weight(r, self.support_radius_m),
            KernelShape::WendlandC2 => wendland_c2(r, self.support_radius_m),
        }
    }

    /// −(dw/dr)/r, 1/m²: ∂w(|r_j − r_i|)/∂r_i = this × (r_j − r_i). Zero at and beyond re.
    #[inline(always)]
    pub fn slope_over_r(self, r: f64) -> f64 {
        let re = self.support_radius_m;
        let q = (1.0 - r / re).max(0.0);
        match self.shape {
            // dw/dr = −3 (1 − r/re)² / re.
            KernelShape::Cubic => {
                if r > 0.0 {
                    3.0 * q * q / (re * r)
                } else {
                    0.0
                }
            }
            // dw/dr = −20 (r/re) (1 − r/re)³ / re.
            KernelShape::WendlandC2 => 20.0 * q * q * q / (re * re),
        }
    }
}

/// Weight of a pair at distance `r` for support radius `re` with the paper's cubic (Eq. 7).
/// Written with the reciprocal of `re` (hoisted out of loops over pairs) and without a
/// branch, so a pair costs no division and no mispredicted jump for the list entries
/// beyond re.
#[inline(always)]
pub fn weight(r: f64, re: f64) -> f64 {
    let q = (1.0 - r * (1.0 / re)).max(0.0);
    q * q * q
}

/// Wendland's C2 weight (1 − r/re)⁴ (1 + 4 r/re) at distance `r` for support radius `re`,
/// written as q⁴ (5 − 4 q) with q = max(0, 1 − r/re), branch-free as `weight`.
#[inline(always)]
pub fn wendland_c2(r: f64, re: f64) -> f64 {
    let q = (1.0 - r * (1.0 / re)).max(0.0);
    q * q * (q * q) * (5.0 - 4.0 * q)
}

/// Constants of the discrete operators, computed on the initial square lattice around a
/// fully surrounded particle (MPS practice; docs/method.md §2, Eq. 11).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LatticeConstants {
    /// The weight function the constants are of.
    pub kernel_shape: KernelShape,
    /// Spacing l, m.
    pub spacing_m: f64,
    /// Support radius re, m.
    pub support_radius_m: f64,
    /// Reference number density n0 (Eq. 10).
    pub n0: f64,
    /// λ of the Laplacian model (Eq. 11), m².
    pub lambda_m2: f64,
    /// Neighbours with non-zero weight of a lattice particle.
    pub neighbour_count: usize,
    /// Largest eigenvalue of the Laplacian model on the lattice (checkerboard mode), 1/m².
    pub laplacian_max_eigenvalue: f64,
}

impl LatticeConstants {
    /// The constants of the paper's cubic weight.
    pub fn new(spacing_m: f64, support_radius_m: f64) -> Self {
        Self::with_shape(spacing_m, support_radius_m, KernelShape::Cubic)
    }

    /// The constants of the weight of `kernel_shape`.
    pub fn with_shape(spacing_m: f64, support_radius_m: f64, kernel_shape: KernelShape) -> Self {
        let kernel = Kernel { shape: kernel_shape, support_radius_m };
        let reach = (support_radius_m / spacing_m).ceil() as i64 + 1;
        let (mut n0, mut r2w, mut count, mut odd) = (0.0, 0.0, 0usize, 0.0);
        for dj in -reach..=reach {
            for di in -reach..=reach {
                if di == 0 && dj == 0 {
                    continue;
                }
                let r = spacing_m * ((di * di + dj * dj) as f64).sqrt();
                let w = kernel.weight(r);
                if w > 0.0 {
                    n0 += w;
                    r2w += r * r * w;
                    count += 1;
                    if (di + dj).rem_euclid(2) == 1 {
                        odd += w;
                    }
                }
            }
        }
        let lambda_m2 = r2w / n0;
        let dim = 2.0;
        Self {
            kernel_shape,
            spacing_m,
            support_radius_m,
            n0,
            lambda_m2,
            neighbour_count: count,
            laplacian_max_eigenvalue: 2.0 * dim / (lambda_m2 * n0) * 2.0 * odd,
        }
    }

    /// Largest eigenvalue of the `full_stress` viscous operator on the lattice, 1/m²: the
    /// largest over wave vectors k of the 2×2 symbol (2D/(λ n0)) Σ_j (d + 2) w_j
    /// (1 − cos k·r_j) e_j e_jᵀ, scanned on a grid over [0, π/l]² (the symbol is even and
    /// 2π/l-periodic). It is 2.52 times the Laplacian's at re = 4 l, 2.60 at 3.5 l.
    pub fn full_stress_max_eigenvalue(&self) -> f64 {
        const SAMPLES: usize = 48;
        let l = self.spacing_m;
        let reach = (self.support_radius_m / l).ceil() as i64 + 1;
        let mut pairs = Vec::new();
        for dj in -reach..=reach {
            for di in -reach..=reach {
                let r = l * ((di * di + dj * dj) as f64).sqrt();
                let w = if r > 0.0 { self.kernel().weight(r) } else { 0.0 };
                if w > 0.0 {
                    pairs.push((di as f64, dj as f64, w, [di as f64 * l / r, dj as f64 * l / r]));
                }
            }
        }
        let mut largest: f64 = 0.0;
        for a in 0..=SAMPLES {
            for b in 0..=a {
                let k = [
                    std::f64::consts::PI * a as f64 / SAMPLES as f64,
                    std::f64::consts::PI * b as f64 / SAMPLES as f64,
                ];
                let mut m = [0.0; 3];
                for &(di, dj, w, e) in &pairs {
                    let f = 4.0 * w * (1.0 - (k[0] * di + k[1] * dj).cos());
                    m[0] += f * e[0] * e[0];
                    m[1] += f * e[0] * e[1];
                    m[2] += f * e[1] * e[1];
                }
                let mean = 0.5 * (m[0] + m[2]);
                largest = largest.max(mean + (0.25 * (m[0] - m[2]).powi(2) + m[1] * m[1]).sqrt());
            }
        }
        self.laplacian_coefficient() * largest
    }

    /// The weight function with its support radius.
    pub fn kernel(&self) -> Kernel {
        Kernel { shape: self.kernel_shape, support_radius_m: self.support_radius_m }
    }

    /// Coefficient 2D/(λ n0) of the Laplacian model (Eq. 9), 1/m².
    pub fn laplacian_coefficient(&self) -> f64 {
        4.0 / (self.lambda_m2 * self.n0)
    }

    /// Coefficient D/n0 of the gradient model (Eq. 8).
    pub fn gradient_coefficient(&self) -> f64 {
        2.0 / self.n0
    }
}
