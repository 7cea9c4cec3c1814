//! Service configuration from flags and environment variables.

use clap::Parser;
use std::net::SocketAddr;
use std::path::PathBuf;

/// grainflow simulation service.
#[derive(Debug, Clone, Parser)]
#[command(name = "grainflow-server", version)]
pub struct Config {
    /// Address to listen on.
    #[arg(long, env = "GRAINFLOW_LISTEN", default_value = "127.0.0.1:8080")]
    pub listen: SocketAddr,
    /// Database URL: `sqlite://…` or `postgres://…`; default an SQLite file in the data directory.
    #[arg(long, env = "DATABASE_URL")]
    pub database_url: Option<String>,
    /// Directory holding the SQLite database (by default) and job results.
    #[arg(long, env = "GRAINFLOW_DATA_DIR", default_value = "./grainflow-data")]
    pub data_dir: PathBuf,
    /// Worker tasks, i.e. jobs run at once.
    #[arg(long, env = "GRAINFLOW_WORKERS", default_value_t = 1)]
    pub workers: usize,
    /// Solver threads per job.
    #[arg(long, env = "GRAINFLOW_SOLVER_THREADS", default_value_t = 1)]
    pub solver_threads: usize,
    /// Lease of a claimed job, ms; a job whose worker misses it is re-queued.
    #[arg(long, env = "GRAINFLOW_LEASE_MS", default_value_t = 15_000)]
    pub lease_ms: u64,
    /// Heartbeat interval of a running job (lease renewal, progress, cancel check), ms.
    #[arg(long, env = "GRAINFLOW_HEARTBEAT_MS", default_value_t = 1_000)]
    pub heartbeat_ms: u64,
    /// Interval of the sweeper looking for expired leases, ms.
    #[arg(long, env = "GRAINFLOW_SWEEP_MS", default_value_t = 2_000)]
    pub sweep_ms: u64,
    /// Attempts a job gets before it is failed.
    #[arg(long, env = "GRAINFLOW_MAX_ATTEMPTS", default_value_t = 3)]
    pub max_attempts: u32,
    /// Largest accepted request body, bytes.
    #[arg(long, env = "GRAINFLOW_MAX_BODY_BYTES", default_value_t = 1024 * 1024)]
    pub max_body_bytes: usize,
    /// Least interval between live snapshot frames sent to watchers, ms.
    #[arg(long, env = "GRAINFLOW_FRAME_INTERVAL_MS", default_value_t = 250)]
    pub frame_interval_ms: u64,
}

impl Config {
    /// Defaults for everything, data under `data_dir` (for tests and embedding).
    pub fn with_data_dir(data_dir: impl Into<PathBuf>) -> Self {
        let mut config = Config::parse_from(["grainflow-server"]);
        config.data_dir = data_dir.into();
        config.database_url = None;
        config
    }

    /// The database URL, defaulting to `grainflow.db` in the data directory.
    pub fn database_url(&self) -> String {
        self.database_url
            .clone()
            .unwrap_or_else(|| format!("sqlite://{}", self.data_dir.join("grainflow.db").display()))
    }

    /// Where job result directories live.
    pub fn jobs_dir(&self) -> PathBuf {
        self.data_dir.join("jobs")
    }
}
