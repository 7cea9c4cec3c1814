//! Runtime guards: provoked on purpose, each must stop the run with a diagnosis that
//! names the guard, step, time, particle, quantity and a likely cause, and still write
//! the manifest and the snapshots computed so far.

mod common;
use common::{load, run_scene};
use grainflow_solver::output::manifest::RunStatus;

#[test]
fn a_time_step_far_too_large_is_stopped_with_a_diagnosis() {
    let scene = load("column_collapse.toml", &["numerics.dt_s=0.002", "time.end_s=0.5"]);
    let (m, dir) = run_scene(&scene, "guard-dt", 2);
    assert_eq!(m.status, RunStatus::Failed, "{}", m.message);
    let d = m.diagnosis.expect("diagnosis");
    assert!(d.particle.is_some() && d.step > 0 && d.time_s > 0.0, "{d}");
    assert!(d.likely_cause.contains("Δt") || d.likely_cause.contains("time step"), "{d}");
    let text = d.to_string();
    assert!(
        text.contains(&format!("step {}", d.step)) && text.contains("particle") && text.contains("Likely cause"),
        "{text}"
    );
    assert!(dir.join("manifest.json").exists());
    assert!(m.snapshots.iter().all(|s| dir.join(s).exists()) && !m.snapshots.is_empty());
    assert!(m.accuracy.max_speed_m_s.is_finite(), "no NaN reaches the manifest");
}

#[test]
fn a_sound_speed_far_too_low_trips_the_compression_guard_naming_c0() {
    let scene = load("column_collapse.toml", &["numerics.sound_speed_m_s=0.3", "time.end_s=0.3"]);
    let (m, _) = run_scene(&scene, "guard-c0", 2);
    assert_eq!(m.status, RunStatus::Failed, "{}", m.message);
    let d = m.diagnosis.expect("diagnosis");
    assert!(["compression", "speed", "crossed_wall"].contains(&d.guard.as_str()), "{d}");
    assert!(d.likely_cause.contains("c0") || d.likely_cause.contains("sound_speed"), "{d}");
}

#[test]
fn a_domain_too_small_trips_the_left_domain_guard() {
    let scene =
        load("column_collapse.toml", &["domain.min_m=[-0.1, -0.02]", "domain.max_m=[0.1, 0.15]", "time.end_s=0.3"]);
    let (m, _) = run_scene(&scene, "guard-domain", 2);
    assert_eq!(m.status, RunStatus::Failed, "{}", m.message);
    assert_eq!(m.diagnosis.unwrap().guard, "left_domain");
}
