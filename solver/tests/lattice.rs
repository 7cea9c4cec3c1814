//! Kernel and lattice constants against the values of docs/method.md §7 (computed there for the
//! square lattice at re = 4 l): 44 neighbours, n0 = 4.198, λ = 2.735 l², largest
//! Laplacian eigenvalue 1.70 / l² for the paper's cubic; n0 = 6.189, λ = 2.577 l², 1.79 / l²
//! for Wendland's C2. Tolerance: one unit of the last digit printed there.

use grainflow_solver::kernel::{Kernel, KernelShape, LatticeConstants, weight, wendland_c2};

#[test]
fn kernel_is_one_minus_q_cubed_and_vanishes_at_re() {
    assert_eq!(weight(0.0, 1.0), 1.0);
    assert!((weight(0.5, 1.0) - 0.125).abs() < 1e-15);
    assert_eq!(weight(1.0, 1.0), 0.0);
    assert_eq!(weight(1.5, 1.0), 0.0);
}

#[test]
fn lattice_constants_match_the_notes_at_re_4l() {
    for l in [0.001, 0.002, 0.0025] {
        let c = LatticeConstants::new(l, 4.0 * l);
        assert_eq!(c.neighbour_count, 44);
        assert!((c.n0 - 4.198).abs() < 1e-3, "n0 = {}", c.n0);
        assert!((c.lambda_m2 / (l * l) - 2.735).abs() < 1e-3, "λ/l² = {}", c.lambda_m2 / (l * l));
        assert!(
            (c.laplacian_max_eigenvalue * l * l - 1.70).abs() < 1e-2,
            "eig l² = {}",
            c.laplacian_max_eigenvalue * l * l
        );
    }
}

#[test]
fn wendland_c2_is_one_minus_q_to_the_fourth_times_one_plus_four_q() {
    assert_eq!(wendland_c2(0.0, 1.0), 1.0);
    // (1 − 0.5)⁴ (1 + 2) = 3/16.
    assert!((wendland_c2(0.5, 1.0) - 0.1875).abs() < 1e-15);
    assert!((wendland_c2(0.25, 2.0) - 0.875f64.powi(4) * 1.5).abs() < 1e-15);
    assert_eq!(wendland_c2(1.0, 1.0), 0.0);
    assert_eq!(wendland_c2(2.0, 1.0), 0.0);
}

#[test]
fn lattice_constants_of_wendland_c2_match_the_method_at_re_4l() {
    for l in [0.001, 0.002] {
        let c = LatticeConstants::with_shape(l, 4.0 * l, KernelShape::WendlandC2);
        assert_eq!(c.kernel_shape, KernelShape::WendlandC2);
        assert_eq!(c.neighbour_count, 44);
        assert!((c.n0 - 6.189).abs() < 1e-3, "n0 = {}", c.n0);
        assert!((c.lambda_m2 / (l * l) - 2.577).abs() < 1e-3, "λ/l² = {}", c.lambda_m2 / (l * l));
        assert!(
            (c.laplacian_max_eigenvalue * l * l - 1.79).abs() < 1e-2,
            "eig l² = {}",
            c.laplacian_max_eigenvalue * l * l
        );
    }
}

/// −w'(r)/r of each shape against a central difference of its weight (relative 1e-6: the
/// difference's truncation at h = 1e-6 re is 1e-12 relative, its rounding about 1e-10).
#[test]
fn the_slope_of_each_kernel_is_the_derivative_of_its_weight() {
    for shape in [KernelShape::Cubic, KernelShape::WendlandC2] {
        let kernel = Kernel { shape, support_radius_m: 0.004 };
        for r in [0.0003, 0.001, 0.002, 0.0035, 0.00399] {
            let h = 1e-6 * kernel.support_radius_m;
            let numeric = -(kernel.weight(r + h) - kernel.weight(r - h)) / (2.0 * h) / r;
            let analytic = kernel.slope_over_r(r);
            assert!(
                (analytic - numeric).abs() <= 1e-6 * analytic.abs(),
                "{shape:?} at r = {r}: {analytic} against {numeric}"
            );
        }
        assert_eq!(kernel.slope_over_r(0.004), 0.0);
        assert_eq!(kernel.slope_over_r(0.005), 0.0);
    }
}
