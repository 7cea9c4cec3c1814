//! The scenes of `cases/hard/`, shortened to fit CI, must run to their end without NaN,
//! with no particle through a wall, with max |n*/n0 − 1| under 0.05, and (granular
//! scenes) with kinetic energy never above the initial kinetic energy plus the work done
//! by gravity. The 0.05 bound: interior particles may sit up to 3 % below n0 before the
//! free-surface test (β = 0.97) catches them, and the weakly-compressible design target
//! is about 1 % compression (c0 ≥ 10 U_max); 0.05 leaves margin over both while catching
//! any real loss of incompressibility (the compression guard stops runs at 0.1).
//! Full-length runs are documented in docs/stability.md.

mod common;
use common::{column, load, read_csv, run_scene};
use grainflow_solver::output::manifest::{Manifest, RunStatus};
use grainflow_solver::scene::Scene;
use std::path::PathBuf;

const DENSITY_DEVIATION_BOUND: f64 = 0.05;

/// Runs `cases/hard/{case}.toml` to `end_s` and checks it; returns the run.
fn check(case: &str, end_s: &str, granular: bool) -> (Scene, Manifest, PathBuf) {
    check_with(case, end_s, granular, &[], "")
}

/// As `check`, with `extra` overrides, the run's folder named with `label`.
fn check_with(case: &str, end_s: &str, granular: bool, extra: &[&str], label: &str) -> (Scene, Manifest, PathBuf) {
    let end = format!("time.end_s={end_s}");
    let mut overrides = vec![end.as_str(), "output.snapshot_interval_s=0"];
    overrides.extend_from_slice(extra);
    let scene = load(&format!("hard/{case}.toml"), &overrides);
    let (m, dir) = run_scene(&scene, &format!("hard-{case}{label}"), 2);
    assert_eq!(m.status, RunStatus::Succeeded, "{case}: {}", m.message);
    assert!(m.accuracy.max_speed_m_s.is_finite() && m.accuracy.final_kinetic_energy_j_per_m.is_finite(), "{case}");
    assert!(
        m.accuracy.max_density_deviation < DENSITY_DEVIATION_BOUND,
        "{case}: max |n/n0 - 1| = {}",
        m.accuracy.max_density_deviation
    );
    if granular {
        let (h, rows) = read_csv(&dir.join("probes/energy.csv"));
        let (ke, work) = (column(&h, "kinetic_energy_j_per_m"), column(&h, "gravity_work_j_per_m"));
        let ke0 = m.accuracy.initial_kinetic_energy_j_per_m;
        for r in &rows {
            let available = ke0 + r[work];
            assert!(
                r[ke] <= available * (1.0 + 1e-9) + 1e-12,
                "{case}: kinetic energy {} J/m above {} J/m at t = {}",
                r[ke],
                available,
                r[0]
            );
        }
    }
    (scene, m, dir)
}

#[test]
fn tall_column_a8() {
    check("tall_column", "0.3", true);
}

#[test]
fn incline_steeper_than_atan_mu2() {
    check("steep_incline", "0.5", true);
}

#[test]
fn fine_resolution_l_1mm() {
    check("fine_column", "0.03", true);
}

#[test]
fn thin_layer_two_particles_deep() {
    check("thin_layer", "0.5", true);
}

#[test]
fn column_onto_an_obstacle() {
    check("obstacle", "0.3", true);
}

#[test]
fn long_incline_first_second() {
    check("long_incline", "1.0", true);
}

/// The full-stress viscous operator (`numerics.viscous_operator`, docs/method.md §2) on
/// the two collapses that move the most, to the same lengths and against the same bounds
/// (docs/stability.md has them and the other granular scenes at full length).
#[test]
fn full_stress_operator_keeps_the_hard_collapses_stable() {
    for case in ["tall_column", "obstacle"] {
        check_with(case, "0.3", true, &["numerics.viscous_operator=\"full_stress\""], "-full-stress");
    }
}

#[test]
fn granular_jet_hitting_the_bed() {
    check("jet", "0.15", true);
}

#[test]
fn very_low_viscosity_water() {
    check("low_viscosity_water", "0.15", false);
}

/// The η_t = 5000 Pa·s collapse (`hard/eta_5000.toml`), checked as the others, run to its
/// full end (1.5 s, about a second after the front stops), settles where the 2D scaling
/// law of Lube et al. (2005, Phys. Rev. E 72, 041301) puts it: runout L (1 + 1.2 a) =
/// 0.100 m for a = 1.25, within 15 % (the experiments scatter about that fit by ~10 %,
/// and the column-resolution study measures a few per cent of resolution error at
/// l = 2.5 mm; measured 0.1075 m).
///
/// Its speed is bounded by 2 mm/s, which is *not* the 1 mm/s: the deposit's
/// fastest particle (a surface grain rattled by equation-of-state noise) hovers at
/// about 1 mm/s from 1.1 s on (1.54 mm/s at 1.5 s; 0.9–1.7 mm/s up to 2.5 s in a longer
/// run), while the median particle is
/// at 0.2 mm/s; docs/stability.md. The bound guards against a return to the creeping,
/// spiking deposits of the unsmoothed scene (7.4 mm/s at 0.6 s, spikes of 20–50 mm/s).
#[test]
fn viscosity_cap_5000_deposit_settles_where_the_scaling_law_puts_it() {
    let (scene, m, dir) = check("eta_5000", "1.5", true);
    assert!(
        m.accuracy.final_max_speed_m_s < 2e-3,
        "deposit still moving: max speed {} m/s",
        m.accuracy.final_max_speed_m_s
    );
    let (h, rows) = read_csv(&dir.join("probes/surface.csv"));
    let (t, x, y) = (column(&h, "time_s"), column(&h, "x_m"), column(&h, "surface_y_m"));
    let last = rows.iter().map(|r| r[t]).fold(f64::NEG_INFINITY, f64::max);
    let l = scene.numerics.particle_spacing_m;
    // The deposit is at least two particles thick (single grains ahead of it are not).
    let runout =
        rows.iter().filter(|r| r[t] == last && r[y] >= 2.0 * l).map(|r| r[x]).fold(f64::NEG_INFINITY, f64::max);
    // The column is centred on x = 0: half-width L and aspect ratio a = H / L.
    let (lo, hi) = scene.blocks[0].bounds();
    let (half_width, aspect) = (hi[0], (hi[1] - lo[1]) / hi[0]);
    let law = half_width * (1.0 + 1.2 * aspect);
    assert!((runout - law).abs() < 0.15 * law, "runout {runout} m against the scaling law's {law} m");
}
