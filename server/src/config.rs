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
    /// Which parts run here: `api` (HTTP, no workers), `worker` (workers and the sweeper;
    /// PostgreSQL only) or `all`.
    #[arg(long, env = "GRAINFLOW_ROLE", value_enum, default_value_t = Role::All)]
    pub role: Role,
    /// Require a token even on a loopback address with no users.
    #[arg(long, env = "GRAINFLOW_REQUIRE_AUTH")]
    pub require_auth: bool,
    /// Largest particle count of any job, material, wall and ghost particles together
    /// (413 above it; bounded from the geometry before anything is built).
    #[arg(long, env = "GRAINFLOW_MAX_PARTICLES", default_value_t = 5_000_000)]
    pub max_particles: u64,
    /// Most lattice cells the discretisation of a job's walls may scan (their bounding
    /// box at the particle spacing; 413 above it).
    #[arg(long, env = "GRAINFLOW_MAX_LATTICE_CELLS", default_value_t = 25_000_000)]
    pub max_lattice_cells: u64,
    /// Largest total size of a request's headers, bytes (431 above it).
    #[arg(long, env = "GRAINFLOW_MAX_HEADER_BYTES", default_value_t = 32 * 1024)]
    pub max_header_bytes: usize,
    /// Time limit of validating and estimating one submission (a sweep's points together), ms
    /// (503 after it).
    #[arg(long, env = "GRAINFLOW_VALIDATION_TIMEOUT_MS", default_value_t = 30_000)]
    pub validation_timeout_ms: u64,
    /// Validations (of submissions, sweeps, `/scenes/validate`) run at once, each on a
    /// blocking thread; more wait, within their time limit.
    #[arg(long, env = "GRAINFLOW_MAX_CONCURRENT_VALIDATIONS", default_value_t = 2)]
    pub max_concurrent_validations: usize,
    /// Most points in one sweep.
    #[arg(long, env = "GRAINFLOW_MAX_SWEEP_POINTS", default_value_t = 1_000)]
    pub max_sweep_points: usize,
    /// Submissions (jobs or sweeps) per second each token may make, sustained.
    #[arg(long, env = "GRAINFLOW_SUBMIT_RATE", default_value_t = 2.0)]
    pub submit_rate_per_s: f64,
    /// Submissions a token may make in a burst.
    #[arg(long, env = "GRAINFLOW_SUBMIT_BURST", default_value_t = 60)]
    pub submit_burst: u32,
    /// Default quota: jobs of one user running at once (more wait in the queue).
    #[arg(long, env = "GRAINFLOW_QUOTA_RUNNING", default_value_t = 4)]
    pub quota_running: i64,
    /// Default quota: queued jobs per user.
    #[arg(long, env = "GRAINFLOW_QUOTA_QUEUED", default_value_t = 1_000)]
    pub quota_queued: i64,
    /// Default quota: particles per job.
    #[arg(long, env = "GRAINFLOW_QUOTA_PARTICLES", default_value_t = 1_000_000)]
    pub quota_particles: i64,
    /// Default quota: estimated particle-steps per job.
    #[arg(long, env = "GRAINFLOW_QUOTA_PARTICLE_STEPS", default_value_t = 10_000_000_000_000)]
    pub quota_particle_steps: i64,
    /// Default quota: stored result bytes per user.
    #[arg(long, env = "GRAINFLOW_QUOTA_RESULT_BYTES", default_value_t = 50 * 1024 * 1024 * 1024)]
    pub quota_result_bytes: i64,
}

/// The parts of the service a process runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Role {
    Api,
    Worker,
    All,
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
