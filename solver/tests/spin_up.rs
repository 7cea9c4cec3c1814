//! A layer started from rest against the continuum spin-up of the same rheology
//! (`incline_reference::InclineLayer::spin_up`, docs/method.md, "The spin-up of a uniform
//! layer"): the thicker layer of the slope study at 30°, H/l = 15, at 2, 2.5 and 3 s,
//! while it moves at 37–46 % of its steady speed, with the paper's scheme as the case
//! ships it and with the free-surface scheme. Bound: velocity L2 under 3 % below 0.9 H at
//! each time (criterion 2's bound at H/l = 25, asked here at H/l = 15 of a flow that is
//! far from steady: the steady profile is 108 % off the continuum at 3 s, asserted over
//! 50 %). Measured: 1.4 / 1.7 / 2.2 % with the paper's scheme, 0.7 / 0.8 / 1.1 % with the
//! free-surface one; 38 s for both on 2 cores.

mod common;

use common::{FREE_SURFACE_SCHEME, column, load, read_csv, run_scene};
use grainflow_solver::incline_reference::InclineLayer;
use grainflow_solver::output::manifest::RunStatus;

const TIMES_S: [f64; 3] = [2.0, 2.5, 3.0];

/// The velocity L2 error below 0.9 H at each of `TIMES_S` against the continuum, and the
/// steady profile's own distance from the continuum at the last of them.
fn errors_against_the_spin_up(label: &str, scheme: &[&str]) -> (Vec<f64>, f64) {
    let mut overrides = vec![
        "time.end_s=3.0",
        "probes.1.times_s=[2.0, 2.5, 3.0]",
        "probes.0.times_s=[1.0]",
        "probes.3.times_s=[3.0]",
        "output.snapshot_interval_s=0",
        "physics.gravity.incline_deg=30",
        "blocks.0.rect.max_m=[0.0464, 0.0435]",
        "numerics.particle_spacing_m=0.0029",
        "domain.max_m=[0.0464, 0.1]",
        "walls.0.box.max_m=[0.0464, 0.0]",
    ];
    overrides.extend_from_slice(scheme);
    let scene = load("incline_periodic.toml", &overrides);
    let (m, dir) = run_scene(&scene, label, 2);
    assert_eq!(m.status, RunStatus::Succeeded, "{label}: {}", m.message);
    let layer = InclineLayer::of_scene(&scene).unwrap();
    let spin_up = layer.spin_up(100, 2.5e-4, &TIMES_S);
    let (h, rows) = read_csv(&dir.join("probes/profile_late.csv"));
    let (ct, cy, cu) = (column(&h, "time_s"), column(&h, "y_m"), column(&h, "u_m_s"));
    let mut errors = Vec::new();
    let mut steady_distance = 0.0;
    for (k, t) in TIMES_S.iter().enumerate() {
        let (mut err2, mut ref2, mut steady2) = (0.0, 0.0, 0.0);
        for r in rows.iter().filter(|r| (r[ct] - t).abs() < 1e-9 && r[cy] <= 0.9 * layer.depth_m) {
            let reference = spin_up.velocity(k, r[cy]);
            err2 += (r[cu] - reference).powi(2);
            ref2 += reference * reference;
            steady2 += (layer.steady_velocity(r[cy]).unwrap() - reference).powi(2);
        }
        assert!(ref2 > 0.0, "{label}: no profile rows at t = {t} s");
        errors.push((err2 / ref2).sqrt());
        steady_distance = (steady2 / ref2).sqrt();
    }
    println!(
        "{label}: L2 against the spin-up at 2 / 2.5 / 3 s: {errors:.4?}; steady profile off by {steady_distance:.3}"
    );
    (errors, steady_distance)
}

#[test]
fn the_papers_scheme_follows_the_continuum_spin_up() {
    let (errors, steady) = errors_against_the_spin_up("spin-up-paper", &[]);
    assert!(steady > 0.5, "the layer should be far from steady at 3 s: the steady profile is only {steady:.3} off");
    for (t, e) in TIMES_S.iter().zip(&errors) {
        assert!(*e < 0.03, "t = {t} s: velocity L2 {e:.4} against the continuum spin-up");
    }
}

#[test]
fn the_free_surface_scheme_follows_the_continuum_spin_up() {
    let (errors, _) = errors_against_the_spin_up("spin-up-free-surface", &FREE_SURFACE_SCHEME);
    for (t, e) in TIMES_S.iter().zip(&errors) {
        assert!(*e < 0.03, "t = {t} s: velocity L2 {e:.4} against the continuum spin-up");
    }
}
