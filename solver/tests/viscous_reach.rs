//! `numerics.viscous_support_ratio`: the viscous side of the step (wall mirror, strain rate
//! with the confining pressure, viscous operator) at its own reach, the pressure side at
//! `numerics.support_ratio` (docs/method.md, "The viscous side's reach"). Its validation
//! errors are tested with the others in `validation.rs`.

mod common;
use common::load;
use grainflow_solver::pipeline::Simulation;

/// H/l = 15 on the case's strip of 24 spacings (a periodic strip must be 3 (re + l) wide).
const COARSE: &str = "numerics.particle_spacing_m=0.00193333333333333";

fn incline(extra: &[&str]) -> Simulation {
    let mut overrides = vec![COARSE, "physics.gravity.incline_deg=28"];
    overrides.extend_from_slice(extra);
    Simulation::new(&load("incline_periodic.toml", &overrides))
}

/// Naming the viscous reach equal to the support ratio is the scheme without it, bit for
/// bit, over 200 steps of the steep incline.
#[test]
fn a_viscous_reach_equal_to_the_support_ratio_is_the_same_scheme() {
    let mut plain = incline(&[]);
    let mut named = incline(&["numerics.viscous_support_ratio=4"]);
    for _ in 0..200 {
        plain.step(None).expect("the plain scheme trips no guard");
        named.step(None).expect("the named scheme trips no guard");
    }
    assert_eq!(plain.state.position, named.state.position);
    assert_eq!(plain.state.velocity, named.state.velocity);
    assert_eq!(plain.state.pressure, named.state.pressure);
}

/// The strain rate of the first step from a linear shear u = γ y, with the plain MPS
/// gradient (whose one-sided sums at the surface and the bed depend on re), over the
/// material particles.
fn first_strain_rate(mut sim: Simulation) -> Vec<f64> {
    let shear_rate_1_s = 10.0;
    let material = sim.state.material_count;
    for i in 0..material {
        sim.state.velocity[i] = [shear_rate_1_s * sim.state.position[i][1], 0.0];
    }
    sim.step(None).expect("one step trips no guard");
    sim.state.strain_rate[..material].to_vec()
}

/// With re = 5 l and the viscous reach at 4 l the strain rate is the 4 l scheme's (to
/// round-off: the list built at 5 l orders the neighbours differently), not the 5 l
/// scheme's, which differs by more than 1 % at the layer's surface and bed. Lattice
/// constants: the pressure side's at 5 l, the viscous side's at 4 l.
#[test]
fn the_viscous_side_runs_at_its_own_reach() {
    let plain = ["numerics.strain_rate_gradient=\"plain\""];
    let split = incline(&[plain[0], "numerics.support_ratio=5", "numerics.viscous_support_ratio=4"]);
    let l = split.lattice.spacing_m;
    assert!((split.lattice.support_radius_m - 5.0 * l).abs() < 1e-15);
    assert!((split.lattice_viscous.support_radius_m - 4.0 * l).abs() < 1e-15);
    let narrow = first_strain_rate(incline(&plain));
    let wide = first_strain_rate(incline(&[plain[0], "numerics.support_ratio=5"]));
    let split = first_strain_rate(split);
    let by_position =
        |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).abs() / y.abs().max(1e-9)).fold(0.0, f64::max);
    // The three runs list their particles in the same order (the lattice's, reordered by
    // cell on the same grid), so the strain rates compare index by index.
    let split_against_narrow = by_position(&split, &narrow);
    let wide_against_narrow = by_position(&wide, &narrow);
    assert!(
        split_against_narrow < 1e-9,
        "the split scheme's strain rate is off the 4 l scheme's by {split_against_narrow}"
    );
    assert!(wide_against_narrow > 1e-2, "re = 5 l should read the one-sided shear differently: {wide_against_narrow}");
}
