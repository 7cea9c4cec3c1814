//! Kernel and lattice constants against the values of docs/method.md §7 (computed there for the
//! square lattice at re = 4 l): 44 neighbours, n0 = 4.198, λ = 2.735 l², largest
//! Laplacian eigenvalue 1.70 / l². Tolerance: one unit of the last digit printed there.

use grainflow_solver::kernel::{LatticeConstants, weight};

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
