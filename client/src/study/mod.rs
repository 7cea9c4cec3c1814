//! `grainflow study`: run a family of scenes varying settings, measure each run's error
//! against its reference and its cost, and write `study.csv`, `study.md` and PNG plots.

pub(crate) mod dam_break;
pub(crate) mod metrics;
pub(crate) mod plot;
mod report;

use grainflow_solver::run::{CancelFlag, RunOptions, Silent, run};
use grainflow_solver::scene::{Scene, load_scene_file, toml_to_json_value};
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

/// One run of a study: its varied settings as `--set` text and its scene, checked.
pub struct PlannedRun {
    pub settings: Vec<(String, String)>,
    pub scene: Scene,
}

impl PlannedRun {
    /// The varied settings as the run's messages name them: `key=value` pairs, space
    /// separated.
    pub fn described(&self) -> String {
        describe(&self.settings)
    }
}

fn describe(settings: &[(String, String)]) -> String {
    settings.iter().map(|(a, b)| format!("{a}={b}")).collect::<Vec<_>>().join(" ")
}

/// Reads a study file and checks, before anything runs, every run's scene (the study's
/// `set` and the run's point of the grid applied to the base scene) and that each scene
/// has the probes the reference reads: a bad value in the last run of a long study is
/// reported at once, not after hours of the runs before it.
pub fn plan(path: &Path) -> Result<(Study, Vec<PlannedRun>), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let study: Study = toml_to_json_value(&text)
        .and_then(|v| serde_json::from_value(v).map_err(|e| e.to_string()))
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let points = grid(&study.vary).map_err(|e| format!("{}: {e}", path.display()))?;
    let scene_path = path.parent().unwrap_or(Path::new(".")).join(&study.scene);
    let mut runs = Vec::with_capacity(points.len());
    for (k, point) in points.iter().enumerate() {
        let settings: Vec<(String, String)> = point.iter().map(|(key, v)| (key.clone(), value_text(v))).collect();
        let described = describe(&settings);
        let mut overrides = study.set.clone();
        overrides.extend(settings.iter().map(|(key, v)| format!("{key}={v}")));
        let scene = load_scene_file(&scene_path, &overrides)
            .map_err(|e| format!("{}: run {k} ({described}): scene rejected:\n{e}", path.display()))?
            .scene;
        for name in study.reference.probes_read(study.probe.as_deref()) {
            if !scene.probes.iter().any(|p| p.name == name) {
                let names: Vec<&str> = scene.probes.iter().map(|p| p.name.as_str()).collect();
                return Err(format!(
                    "{}: run {k} ({described}): reference {:?} reads probe `{name}`, which the scene does not have (its probes: {})",
                    path.display(),
                    study.reference,
                    if names.is_empty() { "none".to_string() } else { names.join(", ") }
                ));
            }
        }
        runs.push(PlannedRun { settings, scene });
    }
    Ok((study, runs))
}

pub fn study(path: &Path, out: &Path) -> ExitCode {
    let (study, runs) = match plan(path) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let runs_dir = out.join("runs");
    if let Err(e) = std::fs::create_dir_all(&runs_dir) {
        eprintln!("error: cannot create {}: {e}", runs_dir.display());
        return ExitCode::from(1);
    }
    let mut records = Vec::new();
    for (k, planned) in runs.into_iter().enumerate() {
        let dir = runs_dir.join(format!("run_{k:02}"));
        eprintln!("run {k}: {}", planned.described());
        let PlannedRun { settings, scene } = planned;
        let options = RunOptions { threads: study.threads, write_snapshots: false, ..Default::default() };
        let manifest = match run(&scene, &dir, &options, &CancelFlag::default(), &mut Silent) {
            Ok(m) => m,
            Err(e) => {
                eprintln!("error: run {k}: {e}");
                return ExitCode::from(1);
            }
        };
        let figures = metrics::measure(study.reference, study.probe.as_deref(), &scene, &dir);
        eprintln!(
            "  {:?} in {:.1} s; {}",
            manifest.status,
            manifest.cost.wall_time_s,
            figures.iter().map(|(n, v)| format!("{n} = {}", report::format_figure(*v))).collect::<Vec<_>>().join(", ")
        );
        records.push(RunRecord {
            settings,
            spacing_m: scene.numerics.particle_spacing_m,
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

#[cfg(test)]
mod tests {
    use super::plan;
    use std::path::{Path, PathBuf};

    fn repo() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
    }

    /// A study of the periodic incline (by its absolute path) in a scratch folder, its
    /// reference reading `probe`, over the spacings `spacings_m`.
    fn scratch_study(name: &str, probe: &str, spacings_m: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("grainflow-plan-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("study.toml");
        let scene = repo().join("cases/incline_periodic.toml");
        let text = format!(
            "name = \"s\"\nscene = \"{}\"\nreference = \"incline_analytic\"\nprobe = \"{probe}\"\n\
             [[vary]]\nkey = \"numerics.particle_spacing_m\"\nvalues = {spacings_m}\n",
            scene.display()
        );
        std::fs::write(&path, text).unwrap();
        path
    }

    #[test]
    fn every_shipped_study_plans_all_its_runs() {
        let mut files: Vec<PathBuf> = std::fs::read_dir(repo().join("studies"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        files.sort();
        assert!(files.len() >= 30, "the shipped studies were not found: {files:?}");
        let failures: Vec<String> = files.iter().filter_map(|f| plan(f).err()).collect();
        assert!(failures.is_empty(), "{}", failures.join("\n\n"));
        let (_, runs) = plan(&repo().join("studies/incline_surface_repulsion_long.toml")).unwrap();
        let times = &runs[0].scene.probes[1].times_s;
        assert_eq!((times.len(), times[0], times[250]), (251, 5.0, 10.0), "the joined lines of the times");
    }

    #[test]
    fn a_bad_value_in_the_last_run_is_reported_before_any_run() {
        let path = scratch_study("bad-last", "profile_late", "[0.0029, 0.00145, -0.001]");
        let e = plan(&path).err().expect("the third run's spacing is negative");
        let (run, why) = e.split_once("scene rejected").expect("the scene's own error");
        assert!(run.contains("run 2 (numerics.particle_spacing_m=-0.001)"), "names the run: {e}");
        assert!(why.contains("particle_spacing_m"), "names the field: {e}");
    }

    #[test]
    fn a_probe_the_reference_reads_must_be_in_the_scene() {
        let path = scratch_study("no-probe", "profile_lat", "[0.0029]");
        let e = plan(&path).err().expect("the scene has no probe profile_lat");
        assert!(e.contains("probe `profile_lat`") && e.contains("profile_late"), "{e}");
    }
}
