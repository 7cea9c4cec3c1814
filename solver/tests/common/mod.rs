//! Helpers shared by the solver's integration tests: load a case with overrides, run it
//! into a fresh directory, read its CSV probes.
#![allow(dead_code)]

use grainflow_solver::output::manifest::{Manifest, RunStatus};
use grainflow_solver::run::{CancelFlag, RunOptions, Silent, run};
use grainflow_solver::scene::{Scene, load_scene_file};
use std::path::{Path, PathBuf};

/// The free-surface scheme for layers that flow (docs/method.md, "Surface fill"): the
/// kernel sum completed above the surface, the filled symmetric gradient, the tangential
/// wall, no noise control, and μ(I) confined by the neighbourhood's mean pressure.
pub const FREE_SURFACE_SCHEME: [&str; 5] = [
    "numerics.surface_fill=true",
    "numerics.pressure_gradient=\"symmetric_filled\"",
    "numerics.wall_no_slip=\"tangential\"",
    "physics.noise_control=\"none\"",
    "numerics.confining_pressure=\"neighbourhood_mean\"",
];

/// Path of a file under the repository's `cases/`.
pub fn case(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join("cases").join(name)
}

/// A fresh, empty output directory under the target dir.
pub fn out_dir(label: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../target/test-runs")
        .join(format!("{label}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub fn load(name: &str, overrides: &[&str]) -> Scene {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    match load_scene_file(&case(name), &overrides) {
        Ok(l) => l.scene,
        Err(e) => panic!("{name} does not validate:\n{e}"),
    }
}

pub fn run_scene(scene: &Scene, label: &str, threads: usize) -> (Manifest, PathBuf) {
    let dir = out_dir(label);
    let options = RunOptions { threads: Some(threads), ..Default::default() };
    let manifest = run(scene, &dir, &options, &CancelFlag::default(), &mut Silent).unwrap();
    (manifest, dir)
}

/// Loads the case `name` with `overrides`, runs it on `threads` threads and asserts it
/// succeeded; returns its output directory.
pub fn run_case(name: &str, overrides: &[&str], label: &str, threads: usize) -> PathBuf {
    let (m, dir) = run_scene(&load(name, overrides), label, threads);
    assert_eq!(m.status, RunStatus::Succeeded, "{label}: {}", m.message);
    dir
}

/// Reads a CSV file into its header and rows of numbers.
pub fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    (header, rows)
}

pub fn column(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}
