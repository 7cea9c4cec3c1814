//! The paper's column against the time step: whether a scheme's collapse is a solution of
//! its own equations in space or is started by the time integration's error
//! (docs/accuracy.md, "The deposit against the time step"; `studies/column_time_step.toml`).

mod common;
use common::{column, read_csv, run_case};

/// The column's right-hand face particles start at x = 0.03875 m (l = 2.5 mm). The collapse
/// has started once the front probe's furthest particle passes 0.045 m, 2.5 l further out.
const STARTED_M: f64 = 0.045;

/// The surface fill's ghost pressures with the full-stress operator (the paper's density
/// and η_t otherwise).
const GHOSTS_FULL_STRESS: [&str; 3] = [
    "numerics.surface_fill=true",
    "numerics.pressure_gradient=\"symmetric_ghost\"",
    "numerics.viscous_operator=\"full_stress\"",
];

/// The free-surface treatments with η_t = 5000 Pa·s and the full-stress operator
/// (`studies/column_aspect_full_stress.toml`).
const TREATMENTS_FULL_STRESS: [&str; 5] = [
    "numerics.number_density=\"continuity\"",
    "numerics.pressure_gradient=\"corrected\"",
    "numerics.wall_no_slip=\"tangential\"",
    "mu_i.eta_max_pa_s=5000.0",
    "numerics.viscous_operator=\"full_stress\"",
];

/// The paper's column (a = 1.25, l = 2.5 mm) with `scheme` at the Courant number
/// `courant`, to 0.25 s: (the time the front passes `STARTED_M`, the front at 0.2 s), s
/// and m.
fn collapse(scheme: &[&str], courant: f64, label: &str) -> (f64, f64) {
    let courant = format!("numerics.courant={courant}");
    let mut overrides = vec!["output.snapshot_interval_s=0", "time.end_s=0.25", courant.as_str()];
    overrides.extend_from_slice(scheme);
    let dir = run_case("column_collapse.toml", &overrides, label, 1);
    let (h, rows) = read_csv(&dir.join("probes/front.csv"));
    let (ct, cx) = (column(&h, "time_s"), column(&h, "front_x_m"));
    let started = rows.iter().find(|r| r[cx] >= STARTED_M).map_or(f64::INFINITY, |r| r[ct]);
    let at = |t: f64| rows.iter().min_by(|a, b| (a[ct] - t).abs().total_cmp(&(b[ct] - t).abs())).unwrap()[cx];
    (started, at(0.2))
}

/// Runs `scheme` at the case's Courant number 0.25 and at half of it, side by side.
fn at_two_steps(scheme: &[&str], label: &str) -> ((f64, f64), (f64, f64)) {
    std::thread::scope(|s| {
        let coarse = s.spawn(|| collapse(scheme, 0.25, &format!("{label}_c025")));
        let fine = s.spawn(|| collapse(scheme, 0.125, &format!("{label}_c0125")));
        (coarse.join().unwrap(), fine.join().unwrap())
    })
}

/// With the ghost pressures a released face sees p = 0 half a spacing out, and the
/// column's collapse does not depend on the step. Reference: the scheme's own limit
/// Δt → 0 (`studies/column_time_step.toml` also runs Courant 0.0625: start 0.110 s, front
/// at 0.2 s 0.0601 m). Bounds: the start within three of the front probe's 5 ms intervals
/// and the front at 0.2 s within 6 % (about a spacing). Measured at Courant 0.25 / 0.125:
/// start 0.110 / 0.105 s, front at 0.2 s 0.0584 / 0.0605 m.
#[test]
fn ghost_pressures_with_the_full_stress_collapse_the_column_whatever_the_step() {
    let ((start, front), (start_fine, front_fine)) = at_two_steps(&GHOSTS_FULL_STRESS, "ghosts_full_stress");
    println!("start {start:.3} / {start_fine:.3} s, front at 0.2 s {front:.4} / {front_fine:.4} m");
    assert!((start - start_fine).abs() <= 0.015, "start {start:.3} s at Courant 0.25, {start_fine:.3} s at 0.125");
    assert!((front / front_fine - 1.0).abs() <= 0.06, "front at 0.2 s {front:.4} / {front_fine:.4} m");
}

/// A known defect, asserted so that docs/accuracy.md cannot outlive it: with the
/// continuity density and the corrected gradient nothing tells a released face that its
/// outer neighbours are gone (the gradient is consistent, so a face whose pressure is
/// hydrostatic in y feels no lateral push), and the full stress carries the whole normal
/// stress of the spreading, so the face stands at yield until the time integration's
/// error tips it. The collapse starts later as the step falls. Measured at Courant 0.25 /
/// 0.125 / 0.0625: 0.140 / 0.215 / 0.340 s (the paper's scheme: 0.040 s at all three).
/// Bound: halving the step delays the start by at least 30 % (measured 54 %). If this
/// fails, the scheme's collapse no longer hangs on the step: rerun
/// `studies/column_time_step.toml` and rewrite that section.
#[test]
fn the_treatments_with_the_full_stress_start_the_collapse_when_the_step_lets_them() {
    let ((start, front), (start_fine, front_fine)) = at_two_steps(&TREATMENTS_FULL_STRESS, "treatments_full_stress");
    println!("start {start:.3} / {start_fine:.3} s, front at 0.2 s {front:.4} / {front_fine:.4} m");
    assert!(start.is_finite(), "the column did not start to collapse by 0.25 s at Courant 0.25");
    assert!(start_fine >= 1.3 * start, "start {start:.3} s at Courant 0.25, {start_fine:.3} s at 0.125");
}
