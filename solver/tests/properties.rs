//! Property-based tests: random small valid scenes run stably for a short time; random
//! invalid scenes and random text are always rejected with an error naming a key, and
//! nothing panics.

mod common;
use grainflow_solver::output::manifest::RunStatus;
use grainflow_solver::run::{CancelFlag, RunOptions, Silent, run};
use grainflow_solver::scene::{SceneFormat, load_scene_str};
use proptest::prelude::*;

/// With `outlet`, the scene also has an `[[outlets]]` region beside the column (which the
/// flow does not reach in 0.01 s, or may: either way nothing may break) with a discharge
/// probe, and a wall_force probe on the floor. With `floor_speed` the floor translates
/// along x at that speed (a moving wall), with `feed_speed` an `[[inlets]]` segment 2 l
/// thick feeds material along the floor from x = −0.25 m. `law` is the μ(I) curve
/// (`mu_i.law`) where the rheology is μ(I); with `shifting` the scene names the particle
/// shifting stage (`numerics.particle_shifting = "fickian"`).
#[allow(clippy::too_many_arguments)]
fn scene_text(
    l: f64,
    width: f64,
    height: f64,
    c0_factor: f64,
    courant: f64,
    rheology: &str,
    incline: f64,
    outlet: Option<f64>,
    floor_speed: Option<f64>,
    feed_speed: Option<f64>,
    law: &str,
    shifting: bool,
) -> String {
    let c0 = c0_factor * (2.0 * 9.81 * height).sqrt();
    let rheology_table = match rheology {
        "mu_i" => format!(
            "[mu_i]\nmu_s = 0.38186\nmu_2 = 0.64322\ni0 = 0.279\ngrain_diameter_m = 0.002\nvolume_fraction = 0.6\nlaw = \"{law}\"\n"
        ),
        "newtonian" => "[newtonian]\nviscosity_pa_s = 0.01\n".to_string(),
        _ => String::new(),
    };
    format!(
        r#"
name = "random"
[domain]
min_m = [-0.3, -0.02]
max_m = [0.3, 0.3]
[physics]
gravity = {{ magnitude_m_s2 = 9.81, incline_deg = {incline} }}
rheology = "{rheology}"
[material]
density_kg_m3 = 2000.0
{rheology_table}
[numerics]
particle_spacing_m = {l}
sound_speed_m_s = {c0}
courant = {courant}
particle_shifting = "{shifting}"
[time]
end_s = 0.01
[[walls]]
name = "floor"
box = {{ min_m = [-0.3, -0.02], max_m = [0.3, 0.0] }}
{floor_motion}
[[blocks]]
rect = {{ min_m = [{x0}, 0.0], max_m = [{x1}, {height}] }}
[output]
snapshot_interval_s = 0
{outlet_tables}
{inlet_table}"#,
        shifting = if shifting { "fickian" } else { "none" },
        x0 = -width / 2.0,
        x1 = width / 2.0,
        outlet_tables = match outlet {
            Some(x) => format!(
                "[[outlets]]\nname = \"side\"\nbox = {{ min_m = [{x}, 0.0], max_m = [0.35, 0.3] }}\n\
                 [[probes]]\nname = \"discharge\"\nkind = \"discharge\"\noutlet = \"side\"\n\
                 [[probes]]\nname = \"floor_force\"\nkind = \"wall_force\"\nwall = \"floor\"\n"
            ),
            None => String::new(),
        },
        floor_motion = floor_speed.map_or(String::new(), |v| format!("motion = {{ translate_m_s = [{v}, 0.0] }}")),
        inlet_table = feed_speed.map_or(String::new(), |u| format!(
            "[[inlets]]\nname = \"feed\"\norigin_m = [-0.25, 0.0]\nvelocity_m_s = [{u}, 0.0]\nthickness_m = {}\n",
            2.0 * l
        )),
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    #[test]
    fn random_valid_scenes_run_stably(
        l in 0.003f64..0.006,
        width in 0.03f64..0.1,
        height in 0.02f64..0.08,
        c0_factor in 10.0f64..20.0,
        courant in 0.05f64..0.3,
        rheology in prop::sample::select(vec!["mu_i", "newtonian", "none"]),
        incline in -10.0f64..20.0,
        outlet in prop::option::of(0.06f64..0.25),
        floor_speed in prop::option::of(-0.5f64..0.5),
        feed_speed in prop::option::of(0.1f64..1.0),
        law in prop::sample::select(vec!["paper", "partially_regularised"]),
        shifting in any::<bool>(),
    ) {
        let text = scene_text(l, width, height, c0_factor, courant, rheology, incline, outlet, floor_speed, feed_speed, law, shifting);
        match load_scene_str(&text, SceneFormat::Toml, "random.toml", &[]) {
            Err(errors) => {
                // Rejected: then every error names a key and says why.
                prop_assert!(errors.0.iter().all(|e| !e.path.is_empty() && !e.message.is_empty()), "{errors}");
            }
            Ok(loaded) => {
                let dir = common::out_dir("prop");
                let m = run(&loaded.scene, &dir, &RunOptions { threads: Some(1), ..Default::default() }, &CancelFlag::default(), &mut Silent).unwrap();
                prop_assert_eq!(m.status, RunStatus::Succeeded, "{}", m.message);
                prop_assert_eq!(m.stages.contains(&"outlets".to_string()), outlet.is_some());
                prop_assert_eq!(m.stages.contains(&"move_walls".to_string()), floor_speed.is_some());
                prop_assert_eq!(m.stages.contains(&"inlets".to_string()), feed_speed.is_some());
                let regularised = rheology == "mu_i" && law == "partially_regularised";
                prop_assert_eq!(m.stages.contains(&"mu_i_rheology_partially_regularised".to_string()), regularised);
                prop_assert_eq!(m.stages.contains(&"particle_shifting".to_string()), shifting);
                if let Some(r) = &m.removed {
                    prop_assert!(r.particles <= m.particles.material as u64 && r.unplanned_fraction <= 1e-3, "{r:?}");
                }
                prop_assert!(m.accuracy.max_speed_m_s.is_finite());
                prop_assert!(m.accuracy.max_density_deviation < 0.05, "max |n/n0 - 1| = {}", m.accuracy.max_density_deviation);
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn random_invalid_values_are_rejected_naming_the_key(
        key in prop::sample::select(vec![
            "numerics.particle_spacing_m", "numerics.courant", "numerics.sound_speed_m_s", "numerics.support_ratio",
            "time.end_s", "material.density_kg_m3", "mu_i.mu_s", "mu_i.i0", "mu_i.volume_fraction",
            "numerics.free_surface_beta", "guards.max_mach", "guards.max_unplanned_loss_fraction",
            "outlets.0.box.min_m.0", "walls.0.motion.start_s", "walls.0.motion.translate_m_s.0",
            "inlets.0.thickness_m", "inlets.0.velocity_m_s.0", "mu_i.regularisation_alpha",
            "numerics.shifting_coefficient", "numerics.artificial_viscosity",
        ]),
        value in prop_oneof![Just(-1.0f64), Just(0.0), Just(1e9), Just(-1e-3), Just(f64::NAN)],
    ) {
        let text = scene_text(0.004, 0.05, 0.04, 15.0, 0.25, "mu_i", 0.0, Some(0.1), Some(0.1), Some(0.5), "paper", false);
        let set = if value.is_nan() { format!("{key}=nan") } else { format!("{key}={value}") };
        let result = load_scene_str(&text, SceneFormat::Toml, "random.toml", std::slice::from_ref(&set));
        // mu_s = 0 is a valid (frictionless-static) value and courant = 1e9 is invalid, etc.:
        // the property is that an out-of-range value never passes silently.
        if let Ok(loaded) = result {
            let s = loaded.scene;
            // A loss fraction of 0, a motion from t = 0 and a floor moving along x slower
            // than sound (here −1, 0 or −0.001 m/s) are valid.
            let zero_ok = [
                "mu_i.mu_s",
                "guards.max_unplanned_loss_fraction",
                "walls.0.motion.start_s",
                "numerics.artificial_viscosity",
            ];
            let slow_wall = key == "walls.0.motion.translate_m_s.0" && value.abs() <= 1.0;
            prop_assert!(slow_wall || (zero_ok.contains(&key) && value == 0.0), "{set} was accepted: {:?}", s.numerics);
        } else if let Err(errors) = result {
            prop_assert!(errors.0.iter().any(|e| e.path.starts_with(key.split('.').next().unwrap())), "{set}: {errors}");
        }
    }

    #[test]
    fn random_text_never_panics(text in ".{0,200}") {
        let _ = load_scene_str(&text, SceneFormat::Toml, "x.toml", &[]);
        let _ = load_scene_str(&text, SceneFormat::Json, "x.json", &[]);
    }
}
