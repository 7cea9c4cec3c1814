//! Scene validation: every kind of bad input is rejected with an error that names its key
//! (and, for TOML, line and column), all errors of a file at once, never a panic.

use grainflow_solver::scene::{SceneErrors, SceneFormat, load_scene_str};

fn base() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../cases/column_collapse.toml")).unwrap()
}

fn errors_with(overrides: &[&str]) -> SceneErrors {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    load_scene_str(&base(), SceneFormat::Toml, "column_collapse.toml", &o).expect_err("scene should be rejected")
}

fn assert_names(errors: &SceneErrors, path: &str, needle: &str) {
    assert!(
        errors.0.iter().any(|e| e.path == path && e.message.contains(needle)),
        "no error at {path} containing '{needle}' in:\n{errors}"
    );
}

#[test]
fn the_case_file_itself_is_valid() {
    load_scene_str(&base(), SceneFormat::Toml, "column_collapse.toml", &[]).unwrap();
}

#[test]
fn ten_kinds_of_bad_input_each_name_their_key() {
    let cases: &[(&str, &str, &str)] = &[
        ("numerics.particle_spacing_m=-0.001", "numerics.particle_spacing_m", "> 0"),
        ("numerics.courant=1.5", "numerics.courant", "(0, 1)"),
        ("numerics.support_ratio=12", "numerics.support_ratio", "[2, 6]"),
        ("mu_i.mu_2=0.2", "mu_i.mu_2", "greater than mu_i.mu_s"),
        ("mu_i.volume_fraction=1.5", "mu_i.volume_fraction", "(0, 1]"),
        ("material.density_kg_m3=0", "material.density_kg_m3", "(0, 100000]"),
        ("time.end_s=0", "time.end_s", "(0, 100000]"),
        ("numerics.sound_speed_m_s=-3", "numerics.sound_speed_m_s", "(0, 100000]"),
        ("blocks.0.rect.min_m=[-0.04, -0.01]", "blocks.0", "overlaps walls.0"),
        ("blocks.0.rect.max_m=[0.7, 0.05]", "blocks.0", "not inside the domain"),
        ("numerics.particle_spacing_m=0.00001", "numerics.particle_spacing_m", "numerics.max_particles"),
        ("physics.rheology=\"newtonian\"", "newtonian", "table is missing"),
        ("numerics.free_surface_beta=1.2", "numerics.free_surface_beta", "[0.5, 1)"),
        ("probes.0.interval_s=-1", "probes.0.interval_s", "> 0"),
        ("probes.3.name=\"profile_x_m0p04\"", "probes.3.name", "used twice"),
        ("numerics.viscous_solver=\"magic\"", "numerics.viscous_solver", "unknown variant"),
        ("guards.max_compression=2", "guards.max_compression", "(0, 1)"),
    ];
    for (set, path, needle) in cases {
        let errors = errors_with(&[set]);
        assert_names(&errors, path, needle);
    }
}

#[test]
fn unknown_keys_are_all_reported_with_line_and_column() {
    let text = base()
        .replace("courant = 0.25", "courant = 0.25\ncourrant = 0.3")
        .replace("density_kg_m3 = 2500.0", "density_kg_m3 = 2500.0\ncolour = \"red\"");
    let errors = load_scene_str(&text, SceneFormat::Toml, "x.toml", &[]).unwrap_err();
    assert_names(&errors, "numerics.courrant", "unknown key");
    assert_names(&errors, "material.colour", "unknown key");
    let e = errors.0.iter().find(|e| e.path == "numerics.courrant").unwrap();
    let line = text.lines().position(|l| l.starts_with("courrant")).unwrap() as u32 + 1;
    assert_eq!((e.line, e.column), (Some(line), Some(1)), "{e}");
    assert!(e.to_string().starts_with(&format!("x.toml:{line}:1: error: numerics.courrant")), "{e}");
}

#[test]
fn several_range_errors_are_reported_together() {
    let errors = errors_with(&["numerics.courant=2", "mu_i.i0=-1", "time.end_s=-5"]);
    assert!(errors.0.len() >= 3, "{errors}");
    assert_names(&errors, "numerics.courant", "(0, 1)");
    assert_names(&errors, "mu_i.i0", "(0, 10]");
    assert_names(&errors, "time.end_s", "(0, 100000]");
}

#[test]
fn range_errors_in_the_file_carry_their_line() {
    let text = base().replace("courant = 0.25", "courant = 7.0");
    let errors = load_scene_str(&text, SceneFormat::Toml, "x.toml", &[]).unwrap_err();
    let e = errors.0.iter().find(|e| e.path == "numerics.courant").unwrap();
    let line = text.lines().position(|l| l.starts_with("courant = 7.0")).unwrap() as u32 + 1;
    assert_eq!(e.line, Some(line));
}

#[test]
fn json_scenes_use_the_same_schema() {
    let scene = load_scene_str(&base(), SceneFormat::Toml, "c.toml", &[]).unwrap().scene;
    let json = serde_json::to_string(&scene).unwrap();
    let back = load_scene_str(&json, SceneFormat::Json, "c.json", &[]).unwrap().scene;
    assert_eq!(back, scene);
    let bad = json.replace("\"courant\":0.25", "\"courant\":0.25,\"extra\":1");
    let errors = load_scene_str(&bad, SceneFormat::Json, "c.json", &[]).unwrap_err();
    assert_names(&errors, "numerics.extra", "unknown key");
}

#[test]
fn malformed_text_and_overrides_are_errors_not_panics() {
    assert!(load_scene_str("[domain\nmin_m = ", SceneFormat::Toml, "x", &[]).is_err());
    assert!(load_scene_str("{\"domain\": ", SceneFormat::Json, "x", &[]).is_err());
    assert!(load_scene_str(&base(), SceneFormat::Toml, "x", &["no_equals_sign".to_string()]).is_err());
    assert!(load_scene_str(&base(), SceneFormat::Toml, "x", &["probes.99.x_m=1".to_string()]).is_err());
    let e = load_scene_str(&base(), SceneFormat::Toml, "x", &["numerics.courant=\"fast\"".to_string()]).unwrap_err();
    assert_names(&e, "numerics.courant", "invalid type");
}

#[test]
fn particle_collision_parameters_are_range_checked_and_need_the_stage() {
    let errors = errors_with(&["physics.particle_collision=true", "particle_collision.restitution=1.5"]);
    assert_names(&errors, "particle_collision.restitution", "[0, 1]");
    let errors = errors_with(&["physics.particle_collision=true", "particle_collision.distance_spacings=0"]);
    assert_names(&errors, "particle_collision.distance_spacings", "(0, 1]");
    let errors = errors_with(&["particle_collision.restitution=0.5"]);
    assert_names(&errors, "particle_collision", "physics.particle_collision is not true");
}

/// The open-boundary tables and probes are validated like the rest: every unknown key and
/// range error of `[[outlets]]`, `discharge` and `wall_force` at once, with line and column.
#[test]
fn outlets_and_their_probes_report_every_problem_at_once_with_line_and_column() {
    let silo = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../cases/silo.toml")).unwrap();
    load_scene_str(&silo, SceneFormat::Toml, "silo.toml", &[]).unwrap();
    let text = silo
        .replace(
            "box = { min_m = [-0.13, -0.2], max_m = [0.13, -0.1] }",
            "box = { min_m = [-0.13, -0.1], max_m = [0.13, -0.2] }\nhole = 3",
        )
        .replace("outlet = \"below\"", "outlet = \"above\"")
        .replace("kind = \"front\"", "kind = \"wall_force\"\nwall = \"roof\"")
        + "\n[[outlets]]\nname = \"below\"\nbox = { min_m = [-0.05, 0.1], max_m = [0.05, 0.2] }\n";
    let text = text.replace("[guards]", "") + "\n[guards]\nmax_unplanned_loss_fraction = 2.0\n";
    let errors = load_scene_str(&text, SceneFormat::Toml, "silo.toml", &[]).unwrap_err();
    println!("{errors}");
    assert_names(&errors, "outlets.0.hole", "unknown key");
    let e = errors.0.iter().find(|e| e.path == "outlets.0.hole").unwrap();
    let line = text.lines().position(|l| l.starts_with("hole = 3")).unwrap() as u32 + 1;
    assert_eq!((e.line, e.column), (Some(line), Some(1)), "{e}");
    assert_names(&errors, "outlets.0.box.max_m.1", "must be greater than min_m.1");
    assert_names(&errors, "outlets.1.name", "used twice");
    assert_names(&errors, "outlets.1.box", "overlaps blocks.0");
    assert_names(&errors, "probes.0.outlet", "no outlet is named 'above'");
    assert_names(&errors, "probes.1.wall", "no wall is named 'roof'");
    assert_names(&errors, "guards.max_unplanned_loss_fraction", "[0, 1]");
    let e = errors.0.iter().find(|e| e.path == "probes.0.outlet").unwrap();
    assert!(e.line.is_some(), "{e}");
    let errors = errors_with(&["probes.0.kind=\"discharge\""]);
    assert_names(&errors, "probes.0.kind", "needs at least one [[outlets]]");
    let errors = errors_with(&["probes.0.kind=\"wall_force\""]);
    assert_names(&errors, "probes.0.wall", "needs wall");
}

/// Moving walls and inlets are checked like every table: each problem named at its key.
#[test]
fn moving_walls_and_inlets_name_their_bad_keys() {
    let cases: &[(&str, &str, &str)] = &[
        ("walls.0.motion={ rotate_rad_s = 1.0 }", "walls.0.motion.centre_m", "needs its centre"),
        ("walls.0.motion={ start_s = 1.0 }", "walls.0.motion", "needs 'translate_m_s' or 'rotate_rad_s'"),
        (
            "walls.0.motion={ translate_m_s = [0, 1], rotate_rad_s = 1.0, centre_m = [0, 0] }",
            "walls.0.motion",
            "not both",
        ),
        ("walls.0.motion={ translate_m_s = [0, 20] }", "walls.0.motion.translate_m_s", "slower than sound"),
        ("walls.0.motion={ translate_m_s = [0, 1], start_s = -1 }", "walls.0.motion.start_s", "[0, 100000]"),
        (
            "inlets=[{ origin_m = [-0.5, 0.0], velocity_m_s = [0.5, 0], thickness_m = 0.006 }]",
            "inlets.0.thickness_m",
            "whole number of spacings",
        ),
        (
            "inlets=[{ origin_m = [-0.5, 0.0], velocity_m_s = [0, 0], thickness_m = 0.005 }]",
            "inlets.0.velocity_m_s",
            "speed must be in",
        ),
        (
            "inlets=[{ origin_m = [-0.5, -0.01], velocity_m_s = [0.5, 0], thickness_m = 0.005 }]",
            "inlets.0",
            "crosses walls.0",
        ),
    ];
    for (set, path, needle) in cases {
        assert_names(&errors_with(&[set]), path, needle);
    }
    let errors = errors_with(&["walls.0.motion={ rotate_rad_s = 1.0, centre = [0, 0] }"]);
    assert!(errors.0.iter().any(|e| e.message.contains("unknown key 'centre'")), "{errors}");
}

/// The friction law: an unknown law, an α outside (0, 2), an α the regularised branch is
/// ill posed with, and an α given to the paper's law each name their key and say why.
#[test]
fn particle_shifting_errors_name_their_key() {
    let e = errors_with(&["numerics.particle_shifting=\"lind\""]);
    assert_names(&e, "numerics.particle_shifting", "");
    let e = errors_with(&["numerics.particle_shifting=\"fickian\"", "numerics.shifting_coefficient=0.0"]);
    assert_names(&e, "numerics.shifting_coefficient", "(0, 10]");
    let e = errors_with(&["numerics.shifting_coefficient=1.0"]);
    assert_names(&e, "numerics.shifting_coefficient", "fickian");
    load_scene_str(
        &base(),
        SceneFormat::Toml,
        "column_collapse.toml",
        &["numerics.particle_shifting=\"fickian\"".into(), "numerics.shifting_coefficient=1.0".into()],
    )
    .expect("A = 1 with the shift named is valid");
}

/// The artificial viscosity's α: negative, beyond 1 or not a number names the key and its
/// range; 0 (the default: no stage) and a value inside are valid.
#[test]
fn artificial_viscosity_errors_name_their_key() {
    for bad in ["-0.1", "1.5", "nan"] {
        let e = errors_with(&[&format!("numerics.artificial_viscosity={bad}")]);
        assert_names(&e, "numerics.artificial_viscosity", "");
    }
    let e = errors_with(&["numerics.artificial_viscosity=-0.1"]);
    assert_names(&e, "numerics.artificial_viscosity", "[0, 1]");
    for good in ["0.0", "0.3"] {
        load_scene_str(
            &base(),
            SceneFormat::Toml,
            "column_collapse.toml",
            &[format!("numerics.artificial_viscosity={good}")],
        )
        .expect("α in [0, 1] is valid");
    }
}

#[test]
fn friction_law_errors_name_their_key() {
    let e = errors_with(&["mu_i.law=\"smooth\""]);
    assert_names(&e, "mu_i.law", "");
    let e = errors_with(&["mu_i.law=\"partially_regularised\"", "mu_i.regularisation_alpha=2.5"]);
    assert_names(&e, "mu_i.regularisation_alpha", "(0, 2)");
    let e = errors_with(&["mu_i.regularisation_alpha=1.5"]);
    assert_names(&e, "mu_i.regularisation_alpha", "partially_regularised");
    load_scene_str(
        &base(),
        SceneFormat::Toml,
        "column_collapse.toml",
        &["mu_i.law=\"partially_regularised\"".into(), "mu_i.regularisation_alpha=1.5".into()],
    )
    .expect("α = 1.5 is well posed for the glass beads");
}

/// The viscous operator: an unknown name, `full_stress` with the `explicit_corrector`
/// (which sums the Laplacian in the corrector's pass) or without a viscous term name the
/// key and why; `full_stress` with the other three solvers is valid.
#[test]
fn viscous_operator_errors_name_their_key() {
    let e = errors_with(&["numerics.viscous_operator=\"tensor\""]);
    assert_names(&e, "numerics.viscous_operator", "");
    let full = "numerics.viscous_operator=\"full_stress\"";
    let e = errors_with(&[full, "numerics.viscous_solver=\"explicit_corrector\""]);
    assert_names(&e, "numerics.viscous_operator", "explicit_corrector");
    let e = errors_with(&[full, "physics.rheology=\"none\""]);
    assert_names(&e, "numerics.viscous_operator", "physics.rheology");
    for solver in ["implicit", "substep", "explicit"] {
        load_scene_str(
            &base(),
            SceneFormat::Toml,
            "column_collapse.toml",
            &[full.into(), format!("numerics.viscous_solver=\"{solver}\"")],
        )
        .unwrap_or_else(|e| panic!("full_stress with {solver} is valid: {e}"));
    }
}

#[test]
fn surface_fill_errors_name_their_key() {
    let e = errors_with(&["numerics.surface_fill=1"]);
    assert_names(&e, "numerics.surface_fill", "");
    let e = errors_with(&["numerics.surface_fill=true", "numerics.number_density=\"continuity\""]);
    assert_names(&e, "numerics.surface_fill", "summation");
    let overrides = ["numerics.surface_fill=true".to_string(), "numerics.pressure_gradient=\"symmetric\"".to_string()];
    load_scene_str(&base(), SceneFormat::Toml, "column_collapse.toml", &overrides)
        .unwrap_or_else(|e| panic!("the surface fill with the kernel sum is valid: {e}"));
    let e = errors_with(&["numerics.pressure_gradient=\"symmetric_filled\""]);
    assert_names(&e, "numerics.pressure_gradient", "surface_fill");
    let overrides =
        ["numerics.surface_fill=true".to_string(), "numerics.pressure_gradient=\"symmetric_filled\"".to_string()];
    load_scene_str(&base(), SceneFormat::Toml, "column_collapse.toml", &overrides)
        .unwrap_or_else(|e| panic!("symmetric_filled with the surface fill is valid: {e}"));
    let e = errors_with(&["numerics.pressure_gradient=\"symmetric_ghost\""]);
    assert_names(&e, "numerics.pressure_gradient", "ghost");
    assert_names(&e, "numerics.pressure_gradient", "surface_fill");
    let overrides =
        ["numerics.surface_fill=true".to_string(), "numerics.pressure_gradient=\"symmetric_ghost\"".to_string()];
    load_scene_str(&base(), SceneFormat::Toml, "column_collapse.toml", &overrides)
        .unwrap_or_else(|e| panic!("symmetric_ghost with the surface fill is valid: {e}"));
}

#[test]
fn compression_correction_errors_name_their_key() {
    let key = "numerics.compression_correction";
    assert_names(&errors_with(&["numerics.compression_correction=\"hydrostatic\""]), key, "");
    assert_names(&errors_with(&["numerics.compression_correction=\"self_weight\""]), key, "symmetric_filled");
    let filled = ["numerics.surface_fill=true", "numerics.pressure_gradient=\"symmetric_filled\""];
    let with = |extra: &'static str| {
        let mut o = filled.to_vec();
        o.extend(["numerics.compression_correction=\"self_weight\"", extra]);
        o
    };
    assert_names(&errors_with(&with("numerics.viscous_operator=\"full_stress\"")), key, "Laplacian");
    assert_names(&errors_with(&with("numerics.viscous_solver=\"explicit_corrector\"")), key, "explicit_corrector");
    for form in ["symmetric_filled", "symmetric_ghost"] {
        let overrides = [
            "numerics.surface_fill=true".to_string(),
            format!("numerics.pressure_gradient=\"{form}\""),
            "numerics.compression_correction=\"self_weight\"".to_string(),
        ];
        load_scene_str(&base(), SceneFormat::Toml, "column_collapse.toml", &overrides)
            .unwrap_or_else(|e| panic!("self_weight with {form} is valid: {e}"));
    }
}

#[test]
fn surface_repulsion_errors_name_their_key() {
    let key = "numerics.surface_repulsion";
    assert_names(&errors_with(&["numerics.surface_repulsion=\"normal\""]), key, "");
    let filled = ["numerics.surface_fill=true", "numerics.pressure_gradient=\"symmetric_filled\""];
    let mut with_filled = filled.to_vec();
    with_filled.push("numerics.surface_repulsion=\"tangential\"");
    assert_names(&errors_with(&with_filled), key, "symmetric_ghost");
    let overrides = [
        "numerics.surface_fill=true".to_string(),
        "numerics.pressure_gradient=\"symmetric_ghost\"".to_string(),
        "numerics.surface_repulsion=\"tangential\"".to_string(),
    ];
    load_scene_str(&base(), SceneFormat::Toml, "column_collapse.toml", &overrides)
        .unwrap_or_else(|e| panic!("tangential with symmetric_ghost is valid: {e}"));
}

#[test]
fn viscous_support_ratio_errors_name_their_key() {
    let key = "numerics.viscous_support_ratio";
    assert_names(&errors_with(&["numerics.viscous_support_ratio=5"]), key, "exceeds numerics.support_ratio");
    assert_names(&errors_with(&["numerics.viscous_support_ratio=1.5"]), key, "at least 2");
    let corrector = ["numerics.viscous_support_ratio=3", "numerics.viscous_solver=\"explicit_corrector\""];
    assert_names(&errors_with(&corrector), key, "explicit_corrector");
    let overrides = ["numerics.support_ratio=5".to_string(), "numerics.viscous_support_ratio=4".to_string()];
    load_scene_str(&base(), SceneFormat::Toml, "column_collapse.toml", &overrides)
        .unwrap_or_else(|e| panic!("re = 5 l with the viscous side at 4 l is valid: {e}"));
}
