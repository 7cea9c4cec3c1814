//! Every case in `cases/` runs (shortened) and writes ParaView-valid VTU/PVD, CSV probes
//! with headers, and a manifest listing exactly the stages its physics names; results
//! are bitwise identical on 1 and 2 threads.

mod common;
use common::{load, read_csv, run_scene};
use grainflow_solver::output::manifest::RunStatus;
use std::path::Path;

/// The `id` array and the point coordinates (x, y) of a VTU snapshot.
fn ids_and_points(path: &Path) -> (Vec<u32>, Vec<[f64; 2]>) {
    let text = std::fs::read_to_string(path).unwrap();
    let body = |from: &str| -> Vec<f64> {
        let rest = text.split(from).nth(1).unwrap();
        let rest = rest.split_once('>').unwrap().1;
        rest.split("</DataArray>").next().unwrap().split_whitespace().map(|v| v.parse().unwrap()).collect()
    };
    let ids = body("Name=\"id\"").into_iter().map(|v| v as u32).collect();
    let xyz = body("<Points>\n<DataArray");
    (ids, xyz.chunks(3).map(|c| [c[0], c[1]]).collect())
}

/// Reordering particles by cell changes only the order of floating-point sums, so the
/// flow must be the same flow. Reference: the same scene without reordering. Tolerance:
/// every particle (matched by its id) within 1e-4 l of its place in the reference run
/// after 0.05 s of collapse: a few f32 steps of the snapshot coordinates, which is all
/// the rounding of reordered sums shows (measured: 0), while a field not carried through
/// the permutation moves particles by O(l) (leaving u* unpermuted: 8.8 mm = 3.5 l). The
/// ids must be a permutation of the discretisation's indices.
#[test]
fn reordering_by_cell_keeps_the_flow_and_the_particle_ids() {
    let base = ["time.end_s=0.05", "output.snapshot_interval_s=0.05"];
    let with = [&base[..], &["numerics.reorder_interval_steps=10"]].concat();
    let without = [&base[..], &["numerics.reorder_interval_steps=0"]].concat();
    let (m1, d1) = run_scene(&load("column_collapse.toml", &with), "reorder-on", 2);
    let (m0, d0) = run_scene(&load("column_collapse.toml", &without), "reorder-off", 2);
    assert_eq!(m1.status, RunStatus::Succeeded, "{}", m1.message);
    assert!(m1.statistics.reorders > 5, "{} reorders", m1.statistics.reorders);
    assert_eq!(m0.statistics.reorders, 0);
    let last = m1.snapshots.last().unwrap();
    let (ids1, p1) = ids_and_points(&d1.join(last));
    let (ids0, p0) = ids_and_points(&d0.join(last));
    let mut sorted = ids1.clone();
    sorted.sort_unstable();
    assert!(sorted.iter().enumerate().all(|(k, &id)| id as usize == k), "ids are not a permutation");
    assert!(ids0.iter().enumerate().all(|(k, &id)| id as usize == k), "without reordering ids stay in place");
    assert_ne!(ids1, ids0, "the reordered run kept the initial order");
    let l = load("column_collapse.toml", &base).numerics.particle_spacing_m;
    let mut worst: f64 = 0.0;
    for (k, &id) in ids1.iter().enumerate() {
        let (a, b) = (p1[k], p0[id as usize]);
        worst = worst.max((a[0] - b[0]).hypot(a[1] - b[1]));
    }
    assert!(worst < 1e-4 * l, "a particle moved {worst:.3e} m from its place without reordering (l = {l} m)");
}

/// Minimal structural check of a VTU file: the XML header, the piece size and one
/// value per point in every point-data array.
fn check_vtu(path: &Path) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.starts_with("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\""), "{}", path.display());
    assert!(text.trim_end().ends_with("</VTKFile>"));
    let n: usize = text.split("NumberOfPoints=\"").nth(1).unwrap().split('"').next().unwrap().parse().unwrap();
    assert!(n > 0);
    let mut arrays = 0;
    for chunk in text.split("<DataArray ").skip(1) {
        let (head, rest) = chunk.split_once('>').unwrap();
        let body = rest.split("</DataArray>").next().unwrap();
        let components: usize =
            head.split("NumberOfComponents=\"").nth(1).map_or(1, |s| s.split('"').next().unwrap().parse().unwrap());
        let values = body.split_whitespace().count();
        assert_eq!(values, n * components, "{}: array {head}", path.display());
        assert!(
            body.split_whitespace().all(|v| v.parse::<f64>().is_ok_and(f64::is_finite)),
            "non-finite value in {head}"
        );
        arrays += 1;
    }
    assert_eq!(text.matches("</DataArray>").count(), arrays);
    assert!(arrays >= 6, "kind, position, connectivity, offsets, types and fields");
}

fn check_outputs(dir: &Path) {
    let pvd = std::fs::read_to_string(dir.join("snapshots.pvd")).unwrap();
    assert!(pvd.starts_with("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\""));
    let files: Vec<&str> = pvd.split("file=\"").skip(1).map(|s| s.split('"').next().unwrap()).collect();
    assert!(files.len() >= 2, "initial and final snapshots");
    for f in &files {
        check_vtu(&dir.join(f));
    }
    for entry in std::fs::read_dir(dir.join("probes")).unwrap() {
        let path = entry.unwrap().path();
        let (header, rows) = read_csv(&path);
        assert_eq!(header[0], "time_s", "{}", path.display());
        assert!(header.iter().all(|h| !h.is_empty()));
        assert!(rows.iter().all(|r| r.len() == header.len()), "{}", path.display());
    }
}

#[test]
fn every_case_runs_and_writes_valid_outputs() {
    for (case, end) in [
        ("column_collapse.toml", "0.01"),
        ("dam_break.toml", "0.004"),
        ("incline_periodic.toml", "0.01"),
        ("incline_channel.toml", "0.002"),
        ("water_dam_break.toml", "0.004"),
        ("silo.toml", "0.002"),
        ("rotating_drum.toml", "0.004"),
        ("inclined_feed.toml", "0.004"),
        ("column_gate.toml", "0.004"),
        ("barrier_impact.toml", "0.004"),
    ] {
        let scene = load(case, &[&format!("time.end_s={end}"), "output.snapshot_interval_s=0.002"]);
        let (m, dir) = run_scene(&scene, &format!("case-{case}"), 2);
        assert_eq!(m.status, RunStatus::Succeeded, "{case}: {}", m.message);
        check_outputs(&dir);
        let manifest: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
        assert_eq!(manifest["scene_sha256"].as_str().unwrap().len(), 64);
        assert!(manifest["cost"]["particle_steps_per_second"].as_f64().unwrap() > 0.0);
        let stages: Vec<&str> = manifest["stages"].as_array().unwrap().iter().map(|s| s.as_str().unwrap()).collect();
        if case == "water_dam_break.toml" {
            assert!(stages.contains(&"newtonian_rheology") || stages.contains(&"viscous_implicit_cg"), "{stages:?}");
            assert!(!stages.iter().any(|s| s.contains("mu_i") || s.contains("strain_rate")), "{stages:?}");
        } else {
            assert!(stages.contains(&"mu_i_rheology") && stages.contains(&"strain_rate"), "{stages:?}");
        }
    }
}

#[test]
fn an_inviscid_scene_without_probes_runs_no_viscous_and_no_probe_stage() {
    let text = std::fs::read_to_string(common::case("water_dam_break.toml")).unwrap();
    let text = text
        .replace("rheology = \"newtonian\"", "rheology = \"none\"")
        .replace("[newtonian]\nviscosity_pa_s = 0.001", "");
    let text = text.split("[[probes]]").next().unwrap().to_string();
    let scene = grainflow_solver::scene::load_scene_str(
        &text,
        grainflow_solver::scene::SceneFormat::Toml,
        "x",
        &["time.end_s=0.002".into()],
    )
    .unwrap()
    .scene;
    let (m, dir) = run_scene(&scene, "inviscid", 1);
    assert_eq!(m.status, RunStatus::Succeeded);
    assert!(!m.stages.iter().any(|s| s.contains("viscous") || s.contains("wall_no_slip")), "{:?}", m.stages);
    assert!(m.probes.is_empty() && !dir.join("probes").exists());
}

#[test]
fn results_are_bitwise_identical_on_one_and_two_threads() {
    // Reordering by cell every 20 steps, so the runs reorder several times; once with the
    // paper's scheme and once with the particle-shifting stage (which moves particles after
    // the integration from a pass of its own).
    for (label, shifting) in [("plain", "none"), ("shifted", "fickian")] {
        let shift = format!("numerics.particle_shifting=\"{shifting}\"");
        let scene = load(
            "column_collapse.toml",
            &["time.end_s=0.02", "output.snapshot_interval_s=0.01", "numerics.reorder_interval_steps=20", &shift],
        );
        let (m1, d1) = run_scene(&scene, &format!("threads-1-{label}"), 1);
        let (m2, d2) = run_scene(&scene, &format!("threads-2-{label}"), 2);
        assert_eq!(m1.stages.contains(&"particle_shifting".to_string()), shifting == "fickian");
        assert!(m1.statistics.reorders > 1, "{} reorders", m1.statistics.reorders);
        assert_eq!(m1.cost.threads, 1);
        assert_eq!(m2.cost.threads, 2);
        assert_eq!(m1.cost.steps, m2.cost.steps);
        assert_eq!(
            m1.accuracy.final_kinetic_energy_j_per_m.to_bits(),
            m2.accuracy.final_kinetic_energy_j_per_m.to_bits(),
            "{label}"
        );
        for f in &m1.snapshots {
            assert_eq!(std::fs::read(d1.join(f)).unwrap(), std::fs::read(d2.join(f)).unwrap(), "{label}: {f} differs");
        }
        for f in &m1.probes {
            assert_eq!(std::fs::read(d1.join(f)).unwrap(), std::fs::read(d2.join(f)).unwrap(), "{label}: {f} differs");
        }
    }
}
