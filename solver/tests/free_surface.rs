//! Free surfaces that carry their weight: a granular layer at rest on a flat bed with the
//! free-surface treatments (continuity number density with density diffusion, consistent
//! pressure gradient, tangential no-slip wall; docs/method.md, "Free-surface treatments"),
//! against hydrostatics, and the paper's own scheme beside it.

mod common;
use common::load;
use grainflow_solver::geometry::ParticleKind;
use grainflow_solver::pipeline::Simulation;

const RHO: f64 = 2450.0;
const G: f64 = 9.81;

/// The incline case flattened (θ = 0), at spacing `l`, with extra overrides.
fn layer_at_rest(l: f64, extra: &[&str]) -> Simulation {
    let spacing = format!("numerics.particle_spacing_m={l}");
    let mut overrides = vec!["physics.gravity.incline_deg=0", spacing.as_str(), "time.end_s=0.5"];
    overrides.extend_from_slice(extra);
    Simulation::new(&load("incline_periodic.toml", &overrides))
}

const TREATMENTS: [&str; 3] = [
    "numerics.number_density=\"continuity\"",
    "numerics.pressure_gradient=\"consistent\"",
    "numerics.wall_no_slip=\"tangential\"",
];

/// Runs to 0.5 s and returns (worst relative pressure error over the material, worst over
/// the bed's wall particles, top particle's rise in spacings). The reference pressure is
/// ρ g (y_s − y) with y_s = the initial top particle + l/2 (the surface of the lattice
/// layer; the layer is H/l particles deep).
fn hydrostatic_errors(mut sim: Simulation) -> (f64, f64, f64) {
    let l = sim.lattice.spacing_m;
    let m = sim.state.material_count;
    let top = |s: &Simulation| (0..m).map(|i| s.state.position[i][1]).fold(f64::MIN, f64::max);
    let surface = top(&sim) + 0.5 * l;
    let top_before = top(&sim);
    while sim.state.time_s < 0.5 - 1e-9 {
        if let Err(trip) = sim.step(None) {
            panic!("layer at rest tripped a guard: {trip:?}");
        }
    }
    let st = &sim.state;
    let error = |i: usize| {
        let expected = RHO * G * (surface - st.position[i][1]);
        (st.pressure[i] - expected).abs() / expected
    };
    let material = (0..m).map(error).fold(0.0, f64::max);
    let walls: Vec<usize> =
        (m..st.len()).filter(|&i| st.kind[i] == ParticleKind::Wall && st.position[i][1] > -l).collect();
    assert!(!walls.is_empty());
    let bed = walls.iter().map(|&i| error(i)).fold(0.0, f64::max);
    (material, bed, (top(&sim) - top_before) / l)
}

/// Reference: hydrostatics, p = ρ g (H − y) at every depth. Tolerances from the issue:
/// 2 % at every depth (the top three layers included), 1 % on the bed, the top particle
/// within 0.25 l of where it started. H/l = 10 with the incline case's settings
/// (pressure smoothing included) and H/l = 20 without noise control.
#[test]
fn layer_at_rest_is_hydrostatic_to_the_surface_with_the_free_surface_treatments() {
    for (l, smoothing) in
        [(0.0029, "physics.noise_control=\"pressure_smoothing\""), (0.00145, "physics.noise_control=\"none\"")]
    {
        let mut extra = TREATMENTS.to_vec();
        extra.push(smoothing);
        let (material, bed, rise) = hydrostatic_errors(layer_at_rest(l, &extra));
        println!("l = {l}: pressure error {material:.4}, bed {bed:.4}, top rise {rise:.3} l");
        assert!(material < 0.02, "l = {l}: worst pressure error {:.2} % (limit 2 %)", material * 100.0);
        assert!(bed < 0.01, "l = {l}: worst bed pressure error {:.2} % (limit 1 %)", bed * 100.0);
        assert!(rise.abs() < 0.25, "l = {l}: top particle moved {rise:.3} l (limit 0.25 l)");
    }
}

/// The surface points (p = 0 half a spacing above the outer layer) leave the layer at rest
/// exact too: its linear pressure is 0 at the surface. Same reference and tolerances.
#[test]
fn surface_points_keep_the_layer_at_rest_hydrostatic() {
    let mut extra = TREATMENTS.to_vec();
    extra.extend(["numerics.surface_points=true", "physics.noise_control=\"none\""]);
    let (material, bed, rise) = hydrostatic_errors(layer_at_rest(0.0029, &extra));
    println!("surface points: pressure error {material:.4}, bed {bed:.4}, top rise {rise:.3} l");
    assert!(material < 0.02 && bed < 0.01 && rise.abs() < 0.25, "{material:.4} {bed:.4} {rise:.3}");
}

/// The paper's scheme (kernel-sum density, p = 0 on the free surface) at the same layer:
/// its surface layers carry no pressure, so the same check fails by far. This pins what
/// the treatments change (docs/accuracy.md shows the two side by side).
#[test]
fn papers_scheme_leaves_the_surface_layers_without_pressure() {
    let (material, _, _) = hydrostatic_errors(layer_at_rest(
        0.0029,
        &["physics.noise_control=\"none\"", "numerics.pressure_gradient=\"min_pressure\""],
    ));
    println!("paper's scheme: worst pressure error {material:.3}");
    assert!(material > 0.5, "the paper's scheme was expected to zero the surface pressure, worst error {material:.3}");
}

/// The a = 0.5 column (`cases/column_collapse.toml` widened to L0 = 0.1 m, H0 = 0.05 m):
/// only two side wedges fail and the top plateau between them does not move (Lube et al.
/// 2005, Phys. Rev. E 72, 041301: H∞ = H0 for a ≲ 1.15). Bound, the issue's: the plateau
/// (the top particle over |x| < L0/2, inside the wedges, which reach the top at
/// |x| ≈ 0.065 m) within 0.5 l of where it started, at 0.6 s, after the wedges have run
/// out. It holds only with both causes of its sinking removed: the surface layers
/// settling into each other (the continuity density and its companions) and the viscous
/// creep below yield (η_t = 5000 Pa·s instead of the paper's 500; docs/method.md, "Why a
/// deposit creeps"). Measured 0.2 l; the paper's scheme sinks 2.4 l, the treatments at
/// η_t = 500 Pa·s 1.0 l, the paper's scheme at 5000 Pa·s 1.6 l
/// (`studies/column_regularisation.toml`).
#[test]
fn a_low_columns_plateau_stays_put_with_the_treatments_and_a_stiffer_cap() {
    let scene = load(
        "column_collapse.toml",
        &[
            "output.snapshot_interval_s=0",
            "blocks.0.rect.min_m=[-0.1, 0.0]",
            "blocks.0.rect.max_m=[0.1, 0.05]",
            TREATMENTS[0],
            "numerics.pressure_gradient=\"corrected\"",
            TREATMENTS[2],
            "mu_i.eta_max_pa_s=5000.0",
        ],
    );
    let mut sim = Simulation::new(&scene);
    let (l, m) = (sim.lattice.spacing_m, sim.state.material_count);
    let plateau = |s: &Simulation| {
        (0..m).filter(|&i| s.state.position[i][0].abs() < 0.05).map(|i| s.state.position[i][1]).fold(f64::MIN, f64::max)
    };
    let start = plateau(&sim);
    while sim.state.time_s < 0.6 - 1e-9 {
        if let Err(trip) = sim.step(None) {
            panic!("the a = 0.5 column tripped a guard: {trip:?}");
        }
    }
    let sink = (start - plateau(&sim)) / l;
    println!("a = 0.5 plateau sank {sink:.3} l by 0.6 s");
    assert!(sink.abs() <= 0.5, "the plateau moved {sink:.3} l (bound 0.5 l)");
}
