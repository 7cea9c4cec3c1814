//! `grainflow`: run, validate and estimate scenes locally.

mod bench;
mod local;
mod study;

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
    }
}
