//! `grainflow study`: run a family of scenes varying settings, measure each run's error
//! against its reference and its cost, and write `study.csv`, `study.md` and PNG plots.

pub(crate) mod dam_break;
pub(crate) mod metrics;
pub(crate) mod plot;
mod report;

use grainflow_solver::run::{CancelFlag, RunOptions, Silent, run};
use grainflow_solver::scene::{load_scene_file, toml_to_json_value};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

pub use metrics::Reference;

/// A study file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Study {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Base scene, relative to the study file.
    pub scene: PathBuf,
    /// Overrides applied to every run (same key paths as `--set`).
    #[serde(default)]
    pub set: Vec<String>,
    pub reference: Reference,
    /// Name of the probe the reference reads (profile for the incline, free surface for
    /// a collapse).
    #[serde(default)]
    pub probe: Option<String>,
    #[serde(default)]
    pub threads: Option<usize>,
    /// Settings varied: one list per key; several keys form a grid.
    pub vary: Vec<Vary>,
}

/// One axis of the grid: `key` with its `values`, or several `keys` varied together,
/// each value then a list with one entry per key (a layer's depth with its spacing).
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct Vary {
    #[serde(default)]
    pub key: Option<String>,
    #[serde(default)]
    pub keys: Vec<String>,
    pub values: Vec<serde_json::Value>,
}

impl Vary {
    /// The (key, value) pairs of the axis's `index`-th value, or why the axis is malformed.
    fn settings(&self, index: usize) -> Result<Vec<(String, serde_json::Value)>, String> {
        let value = &self.values[index];
        match (&self.key, self.keys.is_empty()) {
            (Some(key), true) => Ok(vec![(key.clone(), value.clone())]),
            (None, false) => match value.as_array() {
                Some(items) if items.len() == self.keys.len() => {
                    Ok(self.keys.iter().cloned().zip(items.iter().cloned()).collect())
                }
                _ => Err(format!(
                    "vary.keys {:?}: value {index} must be a list of {} values",
                    self.keys,
                    self.keys.len()
                )),
            },
            _ => Err("vary: give either key or keys".into()),
        }
    }
}

/// One run of the study with its settings, cost and measured figures.
#[derive(Debug, Clone)]
pub struct RunRecord {
    pub settings: Vec<(String, String)>,
    pub spacing_m: f64,
    pub particles: usize,
    pub steps: u64,
    pub particle_steps: u64,
    pub wall_time_s: f64,
    pub status: String,
    pub max_density_deviation: f64,
    /// The run's pressure ringing at its end (`accuracy.final_pressure_ringing`).
    pub pressure_ringing: f64,
    pub figures: Vec<(String, f64)>,
}

impl RunRecord {
    pub fn figure(&self, name: &str) -> Option<f64> {
        self.figures.iter().find(|(n, _)| n == name).map(|(_, v)| *v)
    }
}

fn grid(vary: &[Vary]) -> Result<Vec<Vec<(String, serde_json::Value)>>, String> {
    let mut points = vec![Vec::new()];
    for v in vary {
        let mut next = Vec::new();
        for p in &points {
            for index in 0..v.values.len() {
                let mut q = p.clone();
                q.extend(v.settings(index)?);
                next.push(q);
            }
        }
        points = next;
    }
    Ok(points)
}

/// A study value as `--set` text: TOML, so a table (a block's `rect`) is an inline table.
fn value_text(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => format!("\"{s}\""),
        serde_json::Value::Object(map) => {
            let entries: Vec<String> = map.iter().map(|(k, v)| format!("{k} = {}", value_text(v))).collect();
            format!("{{{}}}", entries.join(", "))
        }
        serde_json::Value::Array(items) => {
            format!("[{}]", items.iter().map(value_text).collect::<Vec<_>>().join(", "))
        }
        other => other.to_string(),
    }
}

pub fn study(path: &Path, out: &Path) -> ExitCode {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: cannot read {}: {e}", path.display());
            return ExitCode::from(2);
        }
    };
    let study: Study =
        match toml_to_json_value(&text).and_then(|v| serde_json::from_value(v).map_err(|e| e.to_string())) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("{}: error: {e}", path.display());
                return ExitCode::from(2);
            }
        };
    let points = match grid(&study.vary) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("{}: error: {e}", path.display());
            return ExitCode::from(2);
        }
    };
    let scene_path = path.parent().unwrap_or(Path::new(".")).join(&study.scene);
    let runs_dir = out.join("runs");
    if let Err(e) = std::fs::create_dir_all(&runs_dir) {
        eprintln!("error: cannot create {}: {e}", runs_dir.display());
        return ExitCode::from(1);
    }
    let mut records = Vec::new();
    for (k, point) in points.iter().enumerate() {
        let mut overrides = study.set.clone();
        overrides.extend(point.iter().map(|(key, v)| format!("{key}={}", value_text(v))));
        let loaded = match load_scene_file(&scene_path, &overrides) {
            Ok(l) => l,
            Err(e) => {
                eprintln!("run {k}: scene rejected:\n{e}");
                return ExitCode::from(2);
            }
        };
        let dir = runs_dir.join(format!("run_{k:02}"));
        let settings: Vec<(String, String)> = point.iter().map(|(key, v)| (key.clone(), value_text(v))).collect();
        eprintln!("run {k}: {}", settings.iter().map(|(a, b)| format!("{a}={b}")).collect::<Vec<_>>().join(" "));
        let options = RunOptions { threads: study.threads, write_snapshots: false, ..Default::default() };
        let manifest = match run(&loaded.scene, &dir, &options, &CancelFlag::default(), &mut Silent) {
            Ok(m) => m,
            Err(e) => {
                eprintln!("error: run {k}: {e}");
                return ExitCode::from(1);
            }
        };
        let figures = metrics::measure(study.reference, study.probe.as_deref(), &loaded.scene, &dir);
        eprintln!(
            "  {:?} in {:.1} s; {}",
            manifest.status,
            manifest.cost.wall_time_s,
            figures.iter().map(|(n, v)| format!("{n} = {}", report::format_figure(*v))).collect::<Vec<_>>().join(", ")
        );
        records.push(RunRecord {
            settings,
            spacing_m: loaded.scene.numerics.particle_spacing_m,
            particles: manifest.particles.material,
            steps: manifest.cost.steps,
            particle_steps: manifest.cost.particle_steps,
            wall_time_s: manifest.cost.wall_time_s,
            status: format!("{:?}", manifest.status).to_lowercase(),
            max_density_deviation: manifest.accuracy.max_density_deviation,
            pressure_ringing: manifest.accuracy.final_pressure_ringing,
            figures,
        });
    }
    let errors = metrics::errors_against_reference(study.reference, &mut records);
    let command = format!("grainflow study {} --out {}", path.display(), out.display());
    if let Err(e) = report::write(&study, &records, &errors, out, &command) {
        eprintln!("error: writing the report: {e}");
        return ExitCode::from(1);
    }
    println!("wrote {}/study.csv, study.md and plots", out.display());
    ExitCode::SUCCESS
}
