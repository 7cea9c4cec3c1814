//! `grainflow`: run, validate and estimate scenes locally.

mod bench;
mod local;
mod study;
mod sweep;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "grainflow", version, about = "Dense granular flow simulation (WC-MPS with μ(I) rheology)")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene locally and write its results into DIR.
    Run {
        scene: PathBuf,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Solver threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Override a scene value: key.path=value (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Print the manifest as JSON when done.
        #[arg(long)]
        json: bool,
    },
    /// Check a scene file and print every problem found.
    Validate {
        scene: PathBuf,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        #[arg(long)]
        json: bool,
    },
    /// Run a family of scenes and report error against cost (study.csv, study.md, plots).
    Study {
        study: PathBuf,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// Run the benchmark scenes of cases/bench on 1 and all threads and print the figures.
    Bench {
        /// Shorter runs and no 10^6-particle scene.
        #[arg(long)]
        quick: bool,
        /// Where the benchmark runs write their results.
        #[arg(long, default_value = "target/bench")]
        out: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Print particle count, Δt, steps and a predicted wall time (calibrated by a short run, cached).
    Estimate {
        scene: PathBuf,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        #[arg(long)]
        threads: Option<usize>,
        /// Re-measure the throughput even if a cached figure exists.
        #[arg(long)]
        recalibrate: bool,
        #[arg(long)]
        json: bool,
    },
    /// Submit a parameter sweep to a server (one job per combination), wait, print the table.
    Sweep {
        scene: PathBuf,
        /// A varied key path and its values: key.path=v1,v2,… (repeatable; every combination runs).
        #[arg(long = "vary", value_name = "KEY=V1,V2,...", required = true)]
        vary: Vec<String>,
        /// Override a scene value at every point: key.path=value (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Server URL.
        #[arg(long, env = "GRAINFLOW_SERVER", default_value = "http://127.0.0.1:8080")]
        server: String,
        /// Name of the sweep (default: the scene's name).
        #[arg(long)]
        name: Option<String>,
        /// Priority within your queue (higher first).
        #[arg(long, default_value_t = 0)]
        priority: i64,
        /// Reuse earlier finished results of identical points.
        #[arg(long)]
        reuse: bool,
        /// Print the submitted sweep and return without waiting.
        #[arg(long)]
        no_wait: bool,
        /// Print the sweep view as JSON.
        #[arg(long)]
        json: bool,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run { scene, out, threads, set, json } => local::run(&scene, &out, threads, &set, json),
        Command::Validate { scene, set, json } => local::validate(&scene, &set, json),
        Command::Bench { quick, out, json } => bench::bench(quick, &out, json),
        Command::Study { study: file, out } => study::study(&file, &out),
        Command::Estimate { scene, set, threads, recalibrate, json } => {
            local::estimate(&scene, &set, threads, recalibrate, json)
        }
        Command::Sweep { scene, vary, set, server, name, priority, reuse, no_wait, json } => {
            sweep::run(sweep::SweepArgs {
                scene: &scene,
                vary: &vary,
                set: &set,
                server: &server,
                name,
                priority,
                reuse,
                no_wait,
                json,
            })
        }
    }
}
