//! Moving walls: a rotating drum keeps its material and sets a flowing layer at an angle between the friction angles that rises with the rate, a lifted gate moves with its prescribed speed, and a motion that never starts changes no bit.

mod common;
use common::{load, run_scene};
use grainflow_solver::geometry::ParticleKind;
use grainflow_solver::output::manifest::RunStatus;
use grainflow_solver::pipeline::Simulation;

const MU_S: f64 = 0.38186;
const MU_2: f64 = 0.64322;
const R: f64 = 0.05;

/// Angle (rad) of the free surface of the drum's material: a least-squares line through
/// the top material particle of each column of width l over |x| < 0.6 R (the flowing
/// layer, away from the wall's corners), counting only particles in contact with the bulk
/// (two others within 1.5 l), not a grain in flight above the layer.
fn surface_angle(sim: &Simulation) -> f64 {
    let l = sim.lattice.spacing_m;
    let material = &sim.state.position[..sim.state.material_count];
    let in_contact = |p: &[f64; 2]| material.iter().filter(|q| (p[0] - q[0]).hypot(p[1] - q[1]) < 1.5 * l).count() > 2;
    let mut top: std::collections::BTreeMap<i64, f64> = Default::default();
    for p in material {
        if p[0].abs() < 0.6 * R && in_contact(p) {
            let y = top.entry((p[0] / l).floor() as i64).or_insert(f64::MIN);
            *y = y.max(p[1]);
        }
    }
    let pts: Vec<(f64, f64)> = top.iter().map(|(k, y)| ((*k as f64 + 0.5) * l, *y)).collect();
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    (sxy / sxx).atan()
}

/// Runs the drum at `rate` rad/s for `revolutions` at l = 5 mm on two threads; checks
/// every step that no material is lost and none is outside the drum (R + l/2); returns
/// the mean surface angle (degrees) sampled every 0.05 s over the last half revolution.
fn drum_angle(rate: f64, revolutions: f64) -> f64 {
    let rate_set = format!("walls.0.motion.rotate_rad_s={rate}");
    let scene = load("rotating_drum.toml", &["numerics.particle_spacing_m=0.005", &rate_set]);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    pool.install(|| {
        let mut sim = Simulation::new(&scene);
        let (material, l) = (sim.state.material_count, sim.lattice.spacing_m);
        let period = 2.0 * std::f64::consts::PI / rate;
        let end = revolutions * period;
        let (mut next_sample, mut angles) = (end - 0.5 * period, Vec::new());
        while sim.state.time_s < end - 1e-9 {
            if let Err(trip) = sim.step(Some(end - sim.state.time_s)) {
                panic!("drum at {rate} rad/s tripped a guard: {trip:?}");
            }
            if sim.state.time_s >= next_sample {
                angles.push(surface_angle(&sim).to_degrees());
                next_sample += 0.05;
            }
        }
        assert_eq!(sim.state.material_count, material, "{rate} rad/s: material lost");
        assert_eq!(sim.removals.total(), 0);
        let farthest = sim.state.position[..material].iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max);
        assert!(farthest < R + 0.5 * l, "{rate} rad/s: a particle at {farthest} m from the drum's centre");
        // The drum's solids sit where the rotation put them: its first wall particle is
        // on its circle of the reference geometry, turned by rate × t.
        let w = material;
        assert_eq!(sim.state.kind[w], ParticleKind::Wall);
        let p = sim.state.position[w];
        let u = sim.state.velocity[w];
        assert!((u[0] + rate * p[1]).abs() < 1e-12 && (u[1] - rate * p[0]).abs() < 1e-12, "{u:?} at {p:?}");
        let mean = angles.iter().sum::<f64>() / angles.len() as f64;
        let spread = angles.iter().map(|a| (a - mean).abs()).fold(0.0, f64::max);
        println!(
            "drum {rate} rad/s, {revolutions} revolutions, l = {l} m: surface angle {mean:.2}° (± {spread:.1}° over {} samples)",
            angles.len()
        );
        mean
    })
}

/// Rotating drum half filled with glass beads in the rolling regime (Froude ω² R / g =
/// 0.005 and 0.02), 1.5 revolutions each (the issue asks for 5; the case runs 5 in
/// `cases/rotating_drum.toml`, this coarse test affords 1.5, see docs/accuracy.md): the
/// mean angle of the flowing layer over the last half revolution lies between the
/// friction angles atan μ_s = 20.9° and atan μ_2 = 32.8° of the μ(I) law (GDR MiDi 2004:
/// the flowing layer of a drum in the rolling regime), and is higher at the faster rate
/// (the steeper layer of a faster flow, μ(I) rising with I).
#[test]
fn drum_surface_angle_lies_between_the_friction_angles_and_rises_with_rate() {
    let slow = drum_angle(1.0, 1.5);
    let fast = drum_angle(2.0, 1.5);
    let (lo, hi) = (MU_S.atan().to_degrees(), MU_2.atan().to_degrees());
    for a in [slow, fast] {
        assert!(a > lo && a < hi, "angle {a:.2}° outside [{lo:.2}°, {hi:.2}°]");
    }
    assert!(fast > slow, "angle at 2 rad/s {fast:.2}° not above the one at 1 rad/s {slow:.2}°");
}

/// A gate lifted at 1 m/s from t = 0 (the column collapse's right side held by a wall
/// 0.02 m thick that translates upwards): its solids are displaced by exactly v t, the
/// material stays (no particle lost) and the run is stable.
#[test]
fn a_gate_lifted_at_finite_speed_moves_with_it() {
    let mut scene = load("column_collapse.toml", &["time.end_s=0.04", "output.snapshot_interval_s=0.02"]);
    scene.walls.push(grainflow_solver::scene::Wall {
        name: "gate".into(),
        rect: Some(grainflow_solver::scene::Rect { min_m: [0.04, 0.0], max_m: [0.06, 0.06] }),
        polyline: None,
        solid_side: Default::default(),
        remove_at_s: None,
        motion: Some(grainflow_solver::scene::WallMotion {
            translate_m_s: Some([0.0, 1.0]),
            rotate_rad_s: None,
            centre_m: None,
            start_s: 0.0,
        }),
    });
    let before = Simulation::new(&scene);
    let gate_wall = 1;
    let lowest = |s: &Simulation| {
        (s.state.material_count..s.state.len())
            .filter(|&i| s.state.wall_of[i] == gate_wall)
            .map(|i| s.state.position[i][1])
            .fold(f64::MAX, f64::min)
    };
    let mut sim = Simulation::new(&scene);
    let material = sim.state.material_count;
    while sim.state.time_s < 0.04 - 1e-9 {
        sim.step(Some(0.04 - sim.state.time_s)).unwrap_or_else(|t| panic!("{t:?}"));
    }
    // The solids are placed at the pose of each step's start: the last step put them at
    // the time it began, t_end − Δt, so they rose v (t_end − Δt) with Δt ≤ 0.25 l / c0 =
    // 6.25e-5 s (1e-4 m of tolerance is a step and a half at 1 m/s).
    let rise = lowest(&sim) - lowest(&before);
    assert!((rise - 0.04).abs() < 1e-4, "gate rose {rise} m by t = {} s", sim.state.time_s);
    assert_eq!(sim.state.material_count, material);
    // Material flowed out under the gate: the front passed the gate's face (x = 0.04 m).
    let front = sim.state.position[..material].iter().map(|p| p[0]).fold(f64::MIN, f64::max);
    println!("gate at 1 m/s: front at {front:.4} m at t = 0.04 s");
    assert!(front > 0.04 + sim.lattice.spacing_m, "front at {front} m");
    let (m, _) = run_scene(&scene, "gate-lifted", 2);
    assert_eq!(m.status, RunStatus::Succeeded, "{}", m.message);
    assert!(m.stages.contains(&"move_walls".to_string()));
}

/// A scene whose wall motion starts after the run's end runs the same bits as the scene
/// without it (snapshots and probes byte for byte): the moving-walls stage changes
/// nothing until its wall moves. The stage list names it only where a wall has a motion.
#[test]
fn a_motion_that_never_starts_changes_no_bit() {
    let base = ["time.end_s=0.02", "output.snapshot_interval_s=0.01"];
    let plain = load("column_collapse.toml", &base);
    let mut with = plain.clone();
    with.walls[0].motion = Some(grainflow_solver::scene::WallMotion {
        translate_m_s: Some([0.0, 1.0]),
        rotate_rad_s: None,
        centre_m: None,
        start_s: 1.0,
    });
    let (m0, d0) = run_scene(&plain, "motion-none", 2);
    let (m1, d1) = run_scene(&with, "motion-later", 2);
    assert!(!m0.stages.contains(&"move_walls".to_string()) && m1.stages.contains(&"move_walls".to_string()));
    for f in m0.snapshots.iter().chain(&m0.probes) {
        assert_eq!(std::fs::read(d0.join(f)).unwrap(), std::fs::read(d1.join(f)).unwrap(), "{f} differs");
    }
}
