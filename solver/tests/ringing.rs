//! The pressure-ringing indicator (`ringing.rs`, `accuracy.pressure_ringing` of the
//! manifest) against what it stands for: a layer at rest does not ring; the thin incline
//! layer with the free-surface scheme rings in its quarter-wave acoustic mode on the steep
//! slope and hardly on the moderate one, as the bed pressure sampled every 1 ms shows
//! independently (docs/accuracy.md, "The steep slopes ring"), and less than half as much
//! with Wendland's C2 kernel; a guard's diagnosis names it.

mod common;
use common::{FREE_SURFACE_SCHEME, column, load, read_csv, run_scene};
use grainflow_solver::guards::GuardTrip;
use grainflow_solver::pipeline::Simulation;
use grainflow_solver::scene::Scene;

/// The thin incline layer (H = 0.029 m, H/l = 10) with the free-surface scheme at `theta`
/// to 3 s, with the bed pressure sampled every 1 ms over its last 0.1 s: the final ringing,
/// the bed's half peak-to-peak over its mean, and the scene.
fn incline(theta: f64, label: &str, extra: &[&str]) -> (f64, f64, Scene) {
    let times: Vec<String> = (0..=100).map(|k| format!("{:.3}", 2.9 + 0.001 * k as f64)).collect();
    let probes =
        format!("probes=[{{ name = \"bed\", kind = \"wall_pressure\", y_m = 0.0, times_s = [{}] }}]", times.join(","));
    let slope = format!("physics.gravity.incline_deg={theta}");
    let mut overrides = vec![
        slope.as_str(),
        "numerics.particle_spacing_m=0.0029",
        "time.end_s=3.0",
        "output.snapshot_interval_s=0",
        probes.as_str(),
    ];
    overrides.extend_from_slice(&FREE_SURFACE_SCHEME);
    overrides.extend_from_slice(extra);
    let scene = load("incline_periodic.toml", &overrides);
    let (manifest, dir) = run_scene(&scene, label, 2);
    // The bed's mean pressure at each sample time, and its half peak-to-peak over its mean.
    let (h, rows) = read_csv(&dir.join("probes/bed.csv"));
    let (ct, cp) = (column(&h, "time_s"), column(&h, "pressure_pa"));
    let mut series: Vec<(f64, f64, usize)> = Vec::new();
    for r in &rows {
        match series.last_mut() {
            Some(last) if last.0 == r[ct] => {
                last.1 += r[cp];
                last.2 += 1;
            }
            _ => series.push((r[ct], r[cp], 1)),
        }
    }
    let bed: Vec<f64> = series.iter().map(|(_, p, n)| p / *n as f64).collect();
    let mean = bed.iter().sum::<f64>() / bed.len() as f64;
    let swing = (bed.iter().copied().fold(f64::MIN, f64::max) - bed.iter().copied().fold(f64::MAX, f64::min)) / 2.0;
    (manifest.accuracy.final_pressure_ringing, swing / mean, scene)
}

/// A layer at rest starts with its pressure building from the lattice's and rings for
/// about 0.1 s (its quarter-wave mode, damped by η_t); from 5 τ on the indicator reads the
/// tail of that, 1.1e-3 here, and the bound leaves it a factor of 4.5 while staying under
/// the 1.2 % of the moderate slope below.
#[test]
fn a_layer_at_rest_does_not_ring() {
    let mut overrides = vec!["physics.gravity.incline_deg=0", "numerics.particle_spacing_m=0.0029", "time.end_s=0.5"];
    overrides.extend_from_slice(&FREE_SURFACE_SCHEME);
    let (m, _) = run_scene(&load("incline_periodic.toml", &overrides), "ringing-rest", 2);
    println!(
        "at rest: ringing {:.2e} (largest {:.2e})",
        m.accuracy.final_pressure_ringing, m.accuracy.pressure_ringing
    );
    assert!(m.accuracy.pressure_ringing < 5e-3, "{:?}", m.accuracy);
}

#[test]
fn the_steep_thin_layer_rings_and_the_moderate_one_hardly() {
    let (moderate, moderate_bed, _) = incline(24.5, "ringing-24", &[]);
    let (steep, steep_bed, scene) = incline(30.0, "ringing-30", &[]);
    println!("24.5°: ringing {moderate:.4}, bed ±{moderate_bed:.3}; 30°: ringing {steep:.4}, bed ±{steep_bed:.3}");
    let (c2, c2_bed, _) = incline(30.0, "ringing-30-c2", &["numerics.kernel=\"wendland_c2\""]);
    println!("30° with Wendland's C2: ringing {c2:.4}, bed ±{c2_bed:.3}");
    // Wendland's C2 rings less than half as much on the steep slope, by both readings
    // (measured: 0.205 against 0.485, bed ±0.247 against ±0.628).
    assert!(c2 < 0.5 * steep && c2_bed < 0.5 * steep_bed, "C2: {c2:.4}, bed ±{c2_bed:.3}");
    // The bed trace, an independent reading of the same oscillation.
    assert!(steep_bed > 0.25 && moderate_bed < 0.05, "bed ±{steep_bed:.3} / ±{moderate_bed:.3}");
    assert!(steep > 0.15, "30°: {steep}");
    assert!(moderate < 0.03, "24.5°: {moderate}");
    // A guard's diagnosis names the ringing where there is some: none in a fresh run, and
    // the steep layer's figure once it rings.
    let trip = GuardTrip {
        guard: "left_domain".into(),
        step: 0,
        time_s: 0.0,
        particle: None,
        quantity: String::new(),
        value: 0.0,
        limit: 0.0,
        likely_cause: "cause".into(),
    };
    let mut sim = Simulation::new(&scene);
    assert_eq!(sim.with_ringing(trip.clone()).likely_cause, "cause");
    sim.ringing.rms = steep;
    let named = sim.with_ringing(trip).likely_cause;
    assert!(named.starts_with("cause; ") && named.contains(&format!("{:.0} % rms", 100.0 * steep)), "{named}");
}
