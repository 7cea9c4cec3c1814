//! Local commands: run a scene with a progress bar, validate a scene.

use grainflow_solver::output::manifest::RunStatus;
use grainflow_solver::run::{CancelFlag, Progress, RunObserver, RunOptions, run as run_scene};
use grainflow_solver::scene::load_scene_file;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::Path;
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// Progress on a terminal as a bar; elsewhere as plain lines every few seconds.
struct Reporter {
    bar: Option<ProgressBar>,
    last_line: Instant,
}

impl RunObserver for Reporter {
    fn progress(&mut self, p: &Progress) {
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

pub fn run(scene_path: &Path, out: &Path, threads: Option<usize>, set: &[String], json: bool) -> ExitCode {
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
    let mut reporter = Reporter { bar, last_line: Instant::now() };
    let options = RunOptions { threads, ..Default::default() };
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
    if json {
        println!("{}", serde_json::to_string_pretty(&manifest).expect("manifest serialises"));
    } else {
        println!("{}", manifest.message);
        println!(
            "{} particles, {} steps, {:.3e} particle-steps/s on {} threads; max |n/n0-1| = {:.4}, max speed {:.3} m/s",
            manifest.particles.material,
            manifest.cost.steps,
            manifest.cost.particle_steps_per_second,
            manifest.cost.threads,
            manifest.accuracy.max_density_deviation,
            manifest.accuracy.max_speed_m_s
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
