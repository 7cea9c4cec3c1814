//! Local commands: run a scene with a progress bar, validate a scene.

use grainflow_api::live::LiveWriter;
use grainflow_api::{FrameView, LiveProbes, StreamProgress, encode_frame};
use grainflow_solver::output::manifest::RunStatus;
use grainflow_solver::run::{CancelFlag, Frame, ProbeSample, Progress, RunObserver, RunOptions, run as run_scene};
use grainflow_solver::scene::load_scene_file;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::Path;
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// Progress on a terminal as a bar; elsewhere as plain lines every few seconds. With
/// `--live DIR`, progress, probe rows and (while someone watches) frames also go to the live files.
struct Reporter {
    bar: Option<ProgressBar>,
    last_line: Instant,
    live: Option<LiveWriter>,
    frames: u64,
    /// The time-series probes' rows so far, and whether some came since the last write.
    probes: LiveProbes,
    probes_new: bool,
}

impl RunObserver for Reporter {
    fn frame(&mut self, f: &Frame) {
        let Some(live) = &self.live else { return };
        // The first frame always, so a watcher sees the initial state at once.
        if self.frames > 0 && !live.watched() {
            return;
        }
        let view =
            FrameView { time_s: f.time_s, step: f.step, positions: &f.positions, kinds: &f.kinds, fields: &f.fields };
        if let Ok(bytes) = encode_frame(view) {
            live.frame(bytes);
            self.frames += 1;
        }
    }

    fn probe_sample(&mut self, sample: &ProbeSample) {
        if self.live.is_some() {
            self.probes.push(sample.probe, sample.kind, sample.columns, sample.values);
            self.probes_new = true;
        }
    }

    fn progress(&mut self, p: &Progress) {
        if let Some(live) = &self.live {
            // The rows before the progress, as the server's worker writes them; only while
            // someone watches (as frames), who then gets every row so far.
            if self.probes_new && live.watched() {
                live.probes(std::sync::Arc::new(self.probes.clone()));
                self.probes_new = false;
            }
            live.progress(&StreamProgress {
                time_s: p.time_s,
                end_time_s: p.end_time_s,
                step: p.step,
                fraction: p.fraction,
                steps_per_second: p.steps_per_second,
                wall_s: p.wall_s,
                eta_s: p.eta_s,
                dt_s: p.dt_s,
                max_speed_m_s: p.max_speed_m_s,
            });
        }
        let msg = format!(
            "t = {:.4}/{:.4} s, {:.0} steps/s, ETA {:.0} s",
            p.time_s,
            p.end_time_s,
            p.steps_per_second,
            p.eta_s.min(1e9)
        );
        match &self.bar {
            Some(bar) => {
                bar.set_position((p.fraction * 1000.0) as u64);
                bar.set_message(msg);
            }
            None => {
                if self.last_line.elapsed() >= Duration::from_secs(5) || p.fraction >= 1.0 {
                    eprintln!("progress: {:5.1}% {msg}", p.fraction * 100.0);
                    self.last_line = Instant::now();
                }
            }
        }
    }
    fn log(&mut self, line: &str) {
        match &self.bar {
            Some(bar) => bar.println(line),
            None => eprintln!("{line}"),
        }
    }
}

/// Where a run reports live progress and frames (`grainflow run --live DIR`), for the
/// server's Slurm executor; `None` for a plain run.
pub struct LiveOptions<'a> {
    pub dir: Option<&'a Path>,
    pub frame_interval_ms: u64,
}

pub fn run(
    scene_path: &Path,
    out: &Path,
    threads: Option<usize>,
    set: &[String],
    json: bool,
    live: LiveOptions,
) -> ExitCode {
    let loaded = match load_scene_file(scene_path, set) {
        Ok(l) => l,
        Err(errors) => {
            eprintln!("{errors}");
            eprintln!("{} error(s); nothing was run", errors.0.len());
            return ExitCode::from(2);
        }
    };
    let cancel = CancelFlag::default();
    {
        let cancel = cancel.clone();
        let _ = ctrlc::set_handler(move || {
            eprintln!("\ninterrupted: stopping after this step and writing what was computed");
            cancel.cancel();
        });
    }
    let bar = std::io::stderr().is_terminal().then(|| {
        let bar = ProgressBar::new(1000);
        bar.set_style(ProgressStyle::with_template("{bar:40} {percent:>3}% {msg}").expect("valid template"));
        bar
    });
    let live_writer = match live.dir.map(LiveWriter::start).transpose() {
        Ok(w) => w,
        Err(e) => {
            eprintln!("error: cannot write live files to {}: {e}", live.dir.unwrap_or(out).display());
            return ExitCode::from(1);
        }
    };
    let mut options = RunOptions { threads, ..Default::default() };
    if live_writer.is_some() {
        options.progress_interval = Duration::from_millis(100);
        options.frame_interval = Some(Duration::from_millis(live.frame_interval_ms.max(20)));
    }
    let mut reporter = Reporter {
        bar,
        last_line: Instant::now(),
        live: live_writer,
        frames: 0,
        probes: LiveProbes::for_new_run(),
        probes_new: false,
    };
    let manifest = match run_scene(&loaded.scene, out, &options, &cancel, &mut reporter) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: cannot write results to {}: {e}", out.display());
            return ExitCode::from(1);
        }
    };
    if let Some(bar) = &reporter.bar {
        bar.finish_and_clear();
    }
    if let Some(live) = reporter.live.take() {
        live.close();
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&manifest).expect("manifest serialises"));
    } else {
        println!("{}", manifest.message);
        println!(
            "{} particles, {} steps, {:.3e} particle-steps/s on {} threads; max |n/n0-1| = {:.4}, max speed {:.3} m/s, pressure ringing {:.4} (final {:.4})",
            manifest.particles.material,
            manifest.cost.steps,
            manifest.cost.particle_steps_per_second,
            manifest.cost.threads,
            manifest.accuracy.max_density_deviation,
            manifest.accuracy.max_speed_m_s,
            manifest.accuracy.pressure_ringing,
            manifest.accuracy.final_pressure_ringing
        );
        println!("results in {}", out.display());
    }
    match manifest.status {
        RunStatus::Succeeded => ExitCode::SUCCESS,
        RunStatus::Failed => ExitCode::from(1),
        RunStatus::Cancelled => ExitCode::from(130),
    }
}

pub fn validate(scene_path: &Path, set: &[String], json: bool) -> ExitCode {
    match load_scene_file(scene_path, set) {
        Ok(loaded) => {
            if json {
                println!(
                    "{}",
                    serde_json::json!({"valid": true, "scene": loaded.scene, "sha256": loaded.scene.sha256()})
                );
            } else {
                println!("{}: valid (sha256 {})", scene_path.display(), loaded.scene.sha256());
            }
            ExitCode::SUCCESS
        }
        Err(errors) => {
            if json {
                println!("{}", serde_json::json!({"valid": false, "errors": errors.0}));
            } else {
                eprintln!("{errors}");
                eprintln!("{} error(s)", errors.0.len());
            }
            ExitCode::from(2)
        }
    }
}

/// Where measured throughput figures are cached: `$GRAINFLOW_CACHE_DIR`, else
/// `$XDG_CACHE_HOME/grainflow`, else `~/.cache/grainflow`.
fn cache_file() -> std::path::PathBuf {
    let dir = std::env::var_os("GRAINFLOW_CACHE_DIR")
        .map(std::path::PathBuf::from)
        .or_else(|| std::env::var_os("XDG_CACHE_HOME").map(|d| std::path::PathBuf::from(d).join("grainflow")))
        .or_else(|| std::env::var_os("HOME").map(|h| std::path::PathBuf::from(h).join(".cache/grainflow")))
        .unwrap_or_else(|| std::path::PathBuf::from(".grainflow-cache"));
    dir.join("throughput.json")
}

pub fn estimate(scene_path: &Path, set: &[String], threads: Option<usize>, recalibrate: bool, json: bool) -> ExitCode {
    use grainflow_solver::estimate::{calibrate, estimate as estimate_scene};
    let loaded = match load_scene_file(scene_path, set) {
        Ok(l) => l,
        Err(errors) => {
            eprintln!("{errors}");
            return ExitCode::from(2);
        }
    };
    let threads_used = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let key = format!("{}:{threads_used}", loaded.scene.sha256());
    let path = cache_file();
    let mut cache: serde_json::Map<String, serde_json::Value> =
        std::fs::read_to_string(&path).ok().and_then(|t| serde_json::from_str(&t).ok()).unwrap_or_default();
    let cached = if recalibrate { None } else { cache.get(&key).and_then(|v| v.as_f64()) };
    let (throughput, source) = match cached {
        Some(t) => (t, "cached"),
        None => {
            let t = calibrate(&loaded.scene, Some(threads_used), 60);
            cache.insert(key, serde_json::json!(t));
            if let Some(dir) = path.parent() {
                let _ = std::fs::create_dir_all(dir);
            }
            let _ = std::fs::write(&path, serde_json::to_string_pretty(&cache).unwrap_or_default());
            (t, "measured now")
        }
    };
    let e = estimate_scene(&loaded.scene, Some(throughput));
    if json {
        println!("{}", serde_json::to_string_pretty(&e).expect("estimate serialises"));
    } else {
        println!("{}", scene_path.display());
        println!("  particles        {} material, {} in all", e.material_particles, e.total_particles);
        println!("  time step        {:.3e} s ({} limit)", e.dt_s, e.dt_limit);
        println!("  steps            {}", e.steps);
        println!("  particle-steps   {:.3e}", e.particle_steps as f64);
        println!("  throughput       {:.3e} particle-steps/s on {threads_used} threads ({source})", throughput);
        println!("  predicted wall   {:.1} s", e.predicted_wall_s.unwrap_or(0.0));
    }
    ExitCode::SUCCESS
}
