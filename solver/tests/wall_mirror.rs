//! The no-slip wall's solids against a linear shear u = γ̇ y over a flat bed: the
//! strain rate the one-sided gradient reads in the rows next to the wall, with the
//! solids continuing the profile linearly (`numerics.wall_mirror = "linear"`) and with
//! each taking the Shepard mean's mirror (the default). Reference: the exact γ̇ of the
//! imposed field. The Shepard mean's over-read on the square lattice at re = 4 l, 3.6 % in
//! the first row and 1.5 % in the second, is what the corrected gradient gives for that
//! mirror (docs/method.md §4), asserted to a tenth of a percent.

use grainflow_solver::pipeline::Simulation;
use grainflow_solver::scene::load_scene_file;
use std::path::Path;

/// The mean |ε| / γ̇ of each of the first four material rows after the first step of the
/// periodic incline (flat, corrected strain-rate gradient) set moving at u = γ̇ y.
fn strain_rate_by_row(mirror: &str, tangential: bool) -> Vec<f64> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/incline_periodic.toml");
    let mut overrides = vec![
        "physics.gravity.incline_deg=0".to_string(),
        format!("numerics.wall_mirror=\"{mirror}\""),
        "numerics.particle_spacing_m=0.0029".to_string(),
    ];
    if tangential {
        overrides.push("numerics.wall_no_slip=\"tangential\"".into());
    }
    let scene = load_scene_file(&path, &overrides).unwrap().scene;
    let l = scene.numerics.particle_spacing_m;
    let shear = 10.0;
    let mut sim = Simulation::new(&scene);
    let material = sim.state.material_count;
    for i in 0..material {
        sim.state.velocity[i] = [shear * sim.state.position[i][1], 0.0];
    }
    sim.step(Some(1e-6)).unwrap();
    let mut rows = [(0.0, 0usize); 4];
    for i in 0..material {
        let row = (sim.state.position[i][1] / l).floor() as usize;
        if row < rows.len() {
            rows[row].0 += sim.state.strain_rate[i] / shear;
            rows[row].1 += 1;
        }
    }
    rows.iter().map(|(sum, n)| sum / *n as f64).collect()
}

#[test]
fn linear_mirror_reads_a_linear_shear_exactly_next_to_the_wall() {
    for tangential in [false, true] {
        let rows = strain_rate_by_row("linear", tangential);
        for (k, r) in rows.iter().enumerate() {
            assert!((r - 1.0).abs() < 1e-6, "tangential = {tangential}: row {k} reads {r:.6} γ̇");
        }
    }
}

#[test]
fn shepard_mean_mirror_over_reads_the_first_rows() {
    let rows = strain_rate_by_row("shepard_mean", false);
    for (k, want) in [(0, 1.0359), (1, 1.0149), (2, 1.0015)] {
        assert!((rows[k] - want).abs() < 1e-3, "row {k} reads {:.4} γ̇, the lattice gives {want}", rows[k]);
    }
    assert!((rows[3] - 1.0).abs() < 1e-3, "row 3 reads {:.4} γ̇", rows[3]);
}
