//! Profile probes averaged over a window (`probes.N.average_s`): the row at each time is
//! the step-weighted mean of the instantaneous profiles of its window, and a scene that
//! asks for an overlapping or misplaced window is rejected with the field named.

mod common;
use common::{case, load};
use grainflow_solver::pipeline::Simulation;
use grainflow_solver::probes::ProbeRecorder;
use grainflow_solver::scene::load_scene_file;

/// The incline at l = 2.9 mm to 0.03 s, its `profile_late` probe at 0.01 and 0.03 s.
const SHORT_INCLINE: [&str; 3] =
    ["numerics.particle_spacing_m=0.0029", "time.end_s=0.03", "probes.1.times_s=[0.01, 0.03]"];

/// Mean pressure (Pa) of the particles of the probe's bin `bin` (bins of l along y, the
/// probe's window spanning the periodic strip) at this step, if the bin holds any.
fn bin_pressure(sim: &Simulation, bin: i64) -> Option<f64> {
    let st = &sim.state;
    let l = st.spacing_m;
    let members: Vec<usize> =
        (0..st.material_count).filter(|&i| (st.position[i][1] / l).floor() as i64 == bin).collect();
    (!members.is_empty()).then(|| members.iter().map(|&i| st.pressure[i]).sum::<f64>() / members.len() as f64)
}

/// Reference: the definition, computed beside the recorder from the same steps: over
/// each window [t − a, t] the pressure of a bin weighted by each step's share of it, to
/// rounding (1e-9 relative). The window's mean must also differ from the instant at t
/// (the layer at 0.01–0.03 s is still settling), or the test would not see an average
/// that was never taken.
#[test]
fn an_averaged_profile_is_the_step_weighted_mean_of_its_window() {
    let mut overrides = SHORT_INCLINE.to_vec();
    overrides.push("probes.1.average_s=0.01");
    let scene = load("incline_periodic.toml", &overrides);
    let probe = scene.probes.iter().find(|p| p.name == "profile_late").unwrap().clone();
    let mut sim = Simulation::new(&scene);
    let mut recorder = ProbeRecorder::new(&probe, &sim);
    recorder.observe(&sim);
    let bin = 3;
    let (mut expected, mut instants) = (Vec::new(), Vec::new());
    let (mut sum, mut weight) = (0.0, 0.0);
    for until in [0.01, 0.03] {
        let start = until - 0.01;
        while sim.state.time_s < until - 1e-12 {
            let before = sim.state.time_s;
            sim.step(Some(until - before)).expect("the short incline steps");
            recorder.observe(&sim);
            let share = sim.state.time_s.min(until) - before.max(start);
            if share > 0.0
                && let Some(p) = bin_pressure(&sim, bin)
            {
                sum += share * p;
                weight += share;
            }
        }
        expected.push(sum / weight);
        instants.push(bin_pressure(&sim, bin).unwrap());
        (sum, weight) = (0.0, 0.0);
    }
    let dir = common::out_dir("averaged-profile");
    let path = recorder.write(&dir).unwrap();
    let (h, rows) = common::read_csv(&path);
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let l = sim.state.spacing_m;
    for (k, until) in [0.01, 0.03].into_iter().enumerate() {
        let row = rows
            .iter()
            .find(|r| {
                (r[col("time_s")] - until).abs() < 1e-12 && (r[col("y_m")] - (bin as f64 + 0.5) * l).abs() < 1e-12
            })
            .expect("the bin's row at the window's end");
        let p = row[col("pressure_pa")];
        assert!((p - expected[k]).abs() <= 1e-9 * expected[k].abs(), "t = {until}: {p} Pa against {} Pa", expected[k]);
        assert!((p - instants[k]).abs() > 1e-6 * instants[k].abs(), "t = {until}: the window's mean is the instant");
    }
}

/// A window longer than the gap between two times, one reaching before t = 0, and one on
/// a probe that is not a profile are each rejected, naming `probes.1.average_s`.
#[test]
fn an_averaging_window_that_overlaps_or_does_not_fit_is_rejected() {
    let cases = [
        ("[0.02, 0.03]", "0.015", "overlap"),
        ("[0.01, 0.05]", "0.02", "before t = 0"),
        ("[0.01, 0.03]", "-0.01", "positive"),
    ];
    for (times, average, reason) in cases {
        let mut overrides: Vec<String> = SHORT_INCLINE.iter().map(|s| s.to_string()).collect();
        overrides[2] = format!("probes.1.times_s={times}");
        overrides.push(format!("probes.1.average_s={average}"));
        let err = load_scene_file(&case("incline_periodic.toml"), &overrides).expect_err("rejected").to_string();
        assert!(err.contains("probes.1.average_s") && err.contains(reason), "{average}: {err}");
    }
    let overrides = vec!["probes.2.average_s=0.01".to_string()];
    let err = load_scene_file(&case("incline_periodic.toml"), &overrides).expect_err("rejected").to_string();
    assert!(err.contains("probes.2.average_s") && err.contains("only a profile probe"), "{err}");
}
