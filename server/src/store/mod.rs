//! The job table behind one store type: an SQLite or a PostgreSQL pool, each with its own
//! migrations. Queries shared by both backends live here and in the topic modules (users,
//! quotas, attempts, sweeps, job admission fields); connecting and claiming, which differ,
//! live in the backend modules.

/// Runs `$body` with `$pool` bound to whichever pool the store holds.
macro_rules! on_pool {
    ($store:expr, $pool:ident => $body:expr) => {
        match $store {
            Store::Sqlite($pool) => $body,
            Store::Postgres($pool) => $body,
        }
    };
}

pub mod attempts;
pub mod jobs;
mod postgres;
pub mod quotas;
mod sqlite;
pub mod sweeps;
pub mod users;

use grainflow_api::{JobProgress, JobState};
use sqlx::{PgPool, SqlitePool};

/// The job table on one of the two supported databases.
#[derive(Debug, Clone)]
pub enum Store {
    Sqlite(SqlitePool),
    Postgres(PgPool),
}

/// One row of the job table.
#[derive(Debug, Clone, sqlx::FromRow)]
pub struct JobRow {
    pub id: String,
    pub owner: String,
    pub scene_name: String,
    pub scene_sha256: String,
    pub scene_json: String,
    pub state: String,
    pub submitted_at_ms: i64,
    pub started_at_ms: Option<i64>,
    pub finished_at_ms: Option<i64>,
    pub attempts: i64,
    pub max_attempts: i64,
    pub lease_token: Option<String>,
    pub lease_expires_ms: Option<i64>,
    pub worker: Option<String>,
    pub progress_time_s: f64,
    pub progress_step: i64,
    pub progress_fraction: f64,
    pub error: Option<String>,
    pub diagnosis_json: Option<String>,
    pub result_dir: Option<String>,
    pub result_bytes: Option<i64>,
    pub priority: i64,
    pub solver_version: String,
    pub reused_from: Option<String>,
    pub particles: Option<i64>,
    pub particle_steps: Option<i64>,
    pub sweep_id: Option<String>,
    pub sweep_index: Option<i64>,
    pub sweep_point_json: Option<String>,
}

impl JobRow {
    /// The state column parsed; an unknown value (impossible under the CHECK constraint)
    /// reads as failed.
    pub fn job_state(&self) -> JobState {
        self.state.parse().unwrap_or(JobState::Failed)
    }
}

/// A job to insert.
#[derive(Debug, Clone)]
pub struct NewJob {
    pub id: String,
    pub owner: String,
    pub scene_name: String,
    pub scene_sha256: String,
    pub scene_json: String,
    pub submitted_at_ms: i64,
    pub max_attempts: i64,
}

/// How an attempt ended, written only while the attempt still holds its lease.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub state: JobState,
    pub error: Option<String>,
    pub diagnosis_json: Option<String>,
    pub result_bytes: Option<i64>,
    pub progress: JobProgress,
}

/// An attempt's directory to rename into the job's result directory (an existing one is
/// first renamed to `replaced`).
#[derive(Debug, Clone)]
pub struct Publish {
    pub from: std::path::PathBuf,
    pub to: std::path::PathBuf,
    pub replaced: std::path::PathBuf,
}

impl Publish {
    fn rename(&self) -> std::io::Result<()> {
        if self.to.exists() {
            std::fs::rename(&self.to, &self.replaced)?;
        }
        std::fs::rename(&self.from, &self.to)
    }
}

/// Whether the attempt holding `$2` still holds job `$1`'s lease.
const HOLDS_SQL: &str = "SELECT id FROM jobs WHERE id = $1 AND lease_token = $2 AND state IN ('running', 'cancelling')";

/// [`HOLDS_SQL`] locking the row (PostgreSQL).
const HOLDS_FOR_UPDATE_SQL: &str =
    "SELECT id FROM jobs WHERE id = $1 AND lease_token = $2 AND state IN ('running', 'cancelling') FOR UPDATE";

const FINISH_SQL: &str = "UPDATE jobs SET state = $3, finished_at_ms = $4, error = $5, \
     diagnosis_json = $6, result_bytes = $7, progress_time_s = $8, progress_step = $9, \
     progress_fraction = $10, lease_token = NULL, lease_expires_ms = NULL \
     WHERE id = $1 AND lease_token = $2 AND state IN ('running', 'cancelling')";

// The job's outcome and its attempt's outcome are one transaction, so a process killed
// between the two writes cannot leave a succeeded job whose attempt looks lost.
const FINISH_ATTEMPT_SQL: &str = "UPDATE job_attempts SET ended_at_ms = $3, outcome = $4 \
     WHERE job_id = $1 AND lease_token = $2 AND ended_at_ms IS NULL";

/// The body of [`Store::finish_with`] on one transaction: `Ok(true)` when written.
macro_rules! finish_on {
    ($conn:expr, $holds:expr, $id:expr, $token:expr, $now:expr, $outcome:expr, $publish:expr) => {{
        let conn = $conn;
        let holds: Option<String> =
            sqlx::query_scalar($holds).bind($id).bind($token).fetch_optional(&mut *conn).await?;
        if holds.is_none() {
            Ok::<bool, sqlx::Error>(false)
        } else {
            if let Some(publish) = $publish {
                publish.rename().map_err(sqlx::Error::Io)?;
            }
            let outcome: &Outcome = $outcome;
            sqlx::query(FINISH_SQL)
                .bind($id)
                .bind($token)
                .bind(outcome.state.as_str())
                .bind($now)
                .bind(&outcome.error)
                .bind(&outcome.diagnosis_json)
                .bind(outcome.result_bytes)
                .bind(outcome.progress.time_s)
                .bind(outcome.progress.step as i64)
                .bind(outcome.progress.fraction)
                .execute(&mut *conn)
                .await?;
            sqlx::query(FINISH_ATTEMPT_SQL)
                .bind($id)
                .bind($token)
                .bind($now)
                .bind(outcome.state.as_str())
                .execute(&mut *conn)
                .await?;
            Ok(true)
        }
    }};
}

async fn finish_commit<DB: sqlx::Database>(
    tx: sqlx::Transaction<'_, DB>,
    done: Result<bool, sqlx::Error>,
) -> Result<bool, sqlx::Error> {
    match done {
        Ok(true) => {
            tx.commit().await?;
            Ok(true)
        }
        other => {
            tx.rollback().await?;
            other
        }
    }
}

/// What the sweeper changed.
#[derive(Debug, Clone, Default)]
pub struct Swept {
    pub requeued: Vec<String>,
    pub failed: Vec<String>,
    pub cancelled: Vec<String>,
}

impl Store {
    /// Opens the database named by `url` (`sqlite:` or `postgres:`) and runs its migrations.
    pub async fn connect(url: &str) -> Result<Self, sqlx::Error> {
        if url.starts_with("postgres:") || url.starts_with("postgresql:") {
            postgres::connect(url).await.map(Store::Postgres)
        } else {
            sqlite::connect(url).await.map(Store::Sqlite)
        }
    }

    /// `sqlite` or `postgres`.
    pub fn backend(&self) -> &'static str {
        match self {
            Store::Sqlite(_) => "sqlite",
            Store::Postgres(_) => "postgres",
        }
    }

    pub async fn ping(&self) -> Result<(), sqlx::Error> {
        on_pool!(self, pool => sqlx::query("SELECT 1").execute(pool).await.map(|_| ()))
    }

    pub async fn close(&self) {
        on_pool!(self, pool => pool.close().await)
    }

    pub async fn insert(&self, job: &NewJob) -> Result<(), sqlx::Error> {
        const SQL: &str = "INSERT INTO jobs (id, owner, scene_name, scene_sha256, scene_json, state, \
             submitted_at_ms, attempts, max_attempts) VALUES ($1, $2, $3, $4, $5, 'queued', $6, 0, $7)";
        on_pool!(self, pool => sqlx::query(SQL)
            .bind(&job.id)
            .bind(&job.owner)
            .bind(&job.scene_name)
            .bind(&job.scene_sha256)
            .bind(&job.scene_json)
            .bind(job.submitted_at_ms)
            .bind(job.max_attempts)
            .execute(pool)
            .await
            .map(|_| ()))
    }

    pub async fn get(&self, id: &str) -> Result<Option<JobRow>, sqlx::Error> {
        const SQL: &str = "SELECT * FROM jobs WHERE id = $1";
        on_pool!(self, pool => sqlx::query_as::<_, JobRow>(SQL).bind(id).fetch_optional(pool).await)
    }

    /// One page of jobs, newest first, with the total count under the filter.
    pub async fn list(
        &self,
        state: Option<JobState>,
        limit: i64,
        offset: i64,
    ) -> Result<(Vec<JobRow>, i64), sqlx::Error> {
        let filter = state.map(JobState::as_str);
        const LIST: &str = "SELECT * FROM jobs WHERE ($1 IS NULL OR state = $1) \
             ORDER BY submitted_at_ms DESC, id DESC LIMIT $2 OFFSET $3";
        const COUNT: &str = "SELECT COUNT(*) FROM jobs WHERE ($1 IS NULL OR state = $1)";
        on_pool!(self, pool => {
            let rows = sqlx::query_as::<_, JobRow>(LIST)
                .bind(filter)
                .bind(limit)
                .bind(offset)
                .fetch_all(pool)
                .await?;
            let total: i64 = sqlx::query_scalar(COUNT).bind(filter).fetch_one(pool).await?;
            Ok((rows, total))
        })
    }

    /// Claims the oldest queued job for `worker` with a lease until `lease_expires_ms`,
    /// in one atomic statement.
    pub async fn claim(
        &self,
        worker: &str,
        lease_token: &str,
        now_ms: i64,
        lease_expires_ms: i64,
    ) -> Result<Option<JobRow>, sqlx::Error> {
        self.claim_fair(worker, lease_token, now_ms, lease_expires_ms, i64::MAX).await
    }

    /// Claims the next queued job fairly across owners (see [`quotas::CLAIM_ORDER`]): owners
    /// with fewer running jobs first, then the least recently served owner, then per-job
    /// priority, then submission time; owners at their running-jobs quota
    /// (`default_max_running` unless overridden per user) are skipped.
    pub async fn claim_fair(
        &self,
        worker: &str,
        lease_token: &str,
        now_ms: i64,
        lease_expires_ms: i64,
        default_max_running: i64,
    ) -> Result<Option<JobRow>, sqlx::Error> {
        let max = default_max_running;
        match self {
            Store::Sqlite(pool) => sqlite::claim(pool, worker, lease_token, now_ms, lease_expires_ms, max).await,
            Store::Postgres(pool) => postgres::claim(pool, worker, lease_token, now_ms, lease_expires_ms, max).await,
        }
    }

    /// Renews the lease of the attempt holding `lease_token` and records its progress.
    /// Returns the job's state, or `None` when the attempt no longer holds the lease.
    pub async fn heartbeat(
        &self,
        id: &str,
        lease_token: &str,
        lease_expires_ms: i64,
        progress: Option<JobProgress>,
    ) -> Result<Option<JobState>, sqlx::Error> {
        const SQL: &str = "UPDATE jobs SET lease_expires_ms = $3, \
             progress_time_s = COALESCE($4, progress_time_s), \
             progress_step = COALESCE($5, progress_step), \
             progress_fraction = COALESCE($6, progress_fraction) \
             WHERE id = $1 AND lease_token = $2 AND state IN ('running', 'cancelling') \
             RETURNING state";
        let state: Option<String> = on_pool!(self, pool => sqlx::query_scalar(SQL)
            .bind(id)
            .bind(lease_token)
            .bind(lease_expires_ms)
            .bind(progress.map(|p| p.time_s))
            .bind(progress.map(|p| p.step as i64))
            .bind(progress.map(|p| p.fraction))
            .fetch_optional(pool)
            .await)?;
        Ok(state.map(|s| s.parse().unwrap_or(JobState::Running)))
    }

    /// Records the result directory of the attempt holding `lease_token`.
    pub async fn set_result_dir(&self, id: &str, lease_token: &str, dir: &str) -> Result<bool, sqlx::Error> {
        const SQL: &str = "UPDATE jobs SET result_dir = $3 WHERE id = $1 AND lease_token = $2";
        on_pool!(self, pool => sqlx::query(SQL)
            .bind(id)
            .bind(lease_token)
            .bind(dir)
            .execute(pool)
            .await
            .map(|r| r.rows_affected() == 1))
    }

    /// Writes the outcome of an attempt; refused (false) unless it still holds the lease.
    pub async fn finish(
        &self,
        id: &str,
        lease_token: &str,
        now_ms: i64,
        outcome: &Outcome,
    ) -> Result<bool, sqlx::Error> {
        self.finish_with(id, lease_token, now_ms, outcome, None).await
    }

    /// Writes the outcome of an attempt and, with `publish`, renames its directory into
    /// place, all while the job's row is held with the attempt's lease checked: on
    /// PostgreSQL the row is locked (`FOR UPDATE`), on SQLite the transaction is the only
    /// writer (`BEGIN IMMEDIATE`). The sweeper and other attempts wait for it, so a stale
    /// attempt (lease lost) renames nothing and writes nothing. Refused (false) unless
    /// the attempt still holds the lease.
    pub async fn finish_with(
        &self,
        id: &str,
        lease_token: &str,
        now_ms: i64,
        outcome: &Outcome,
        publish: Option<&Publish>,
    ) -> Result<bool, sqlx::Error> {
        match self {
            Store::Sqlite(pool) => {
                let mut tx = pool.begin_with("BEGIN IMMEDIATE").await?;
                let done = finish_on!(&mut *tx, HOLDS_SQL, id, lease_token, now_ms, outcome, publish);
                finish_commit(tx, done).await
            }
            Store::Postgres(pool) => {
                let mut tx = postgres::begin(pool).await?;
                let done = finish_on!(&mut *tx, HOLDS_FOR_UPDATE_SQL, id, lease_token, now_ms, outcome, publish);
                finish_commit(tx, done).await
            }
        }
    }

    /// Puts a running job back in the queue (graceful shutdown), not counting the attempt.
    pub async fn requeue(&self, id: &str, lease_token: &str) -> Result<bool, sqlx::Error> {
        const SQL: &str = "UPDATE jobs SET state = 'queued', attempts = attempts - 1, \
             lease_token = NULL, lease_expires_ms = NULL, worker = NULL \
             WHERE id = $1 AND lease_token = $2 AND state = 'running'";
        on_pool!(self, pool => sqlx::query(SQL)
            .bind(id)
            .bind(lease_token)
            .execute(pool)
            .await
            .map(|r| r.rows_affected() == 1))
    }

    /// Asks a job to stop: a queued job is cancelled at once, a running one becomes
    /// `cancelling`. Returns the row afterwards.
    pub async fn request_cancel(&self, id: &str, now_ms: i64) -> Result<Option<JobRow>, sqlx::Error> {
        const QUEUED: &str = "UPDATE jobs SET state = 'cancelled', finished_at_ms = $2, \
             error = 'cancelled before it started' WHERE id = $1 AND state = 'queued'";
        const RUNNING: &str = "UPDATE jobs SET state = 'cancelling' WHERE id = $1 AND state = 'running'";
        on_pool!(self, pool => {
            sqlx::query(QUEUED).bind(id).bind(now_ms).execute(pool).await?;
            sqlx::query(RUNNING).bind(id).execute(pool).await?;
        });
        self.get(id).await
    }

    /// Deletes a finished job; false when it is missing or not finished.
    pub async fn delete_finished(&self, id: &str) -> Result<bool, sqlx::Error> {
        const SQL: &str = "DELETE FROM jobs WHERE id = $1 AND state IN ('succeeded', 'failed', 'cancelled')";
        on_pool!(self, pool => sqlx::query(SQL)
            .bind(id)
            .execute(pool)
            .await
            .map(|r| r.rows_affected() == 1))
    }

    /// Re-queues jobs whose lease has expired (up to their maximum attempts), fails those
    /// out of attempts, and completes cancellations whose worker is gone.
    pub async fn sweep(&self, now_ms: i64) -> Result<Swept, sqlx::Error> {
        const REQUEUE: &str = "UPDATE jobs SET state = 'queued', lease_token = NULL, \
             lease_expires_ms = NULL, worker = NULL \
             WHERE state = 'running' AND lease_expires_ms < $1 AND attempts < max_attempts \
             RETURNING id";
        const FAIL: &str = "UPDATE jobs SET state = 'failed', finished_at_ms = $1, \
             error = 'worker stopped heartbeating and the job is out of attempts', \
             lease_token = NULL, lease_expires_ms = NULL \
             WHERE state = 'running' AND lease_expires_ms < $1 AND attempts >= max_attempts \
             RETURNING id";
        const CANCEL: &str = "UPDATE jobs SET state = 'cancelled', finished_at_ms = $1, \
             error = 'cancelled', lease_token = NULL, lease_expires_ms = NULL \
             WHERE state = 'cancelling' AND lease_expires_ms < $1 RETURNING id";
        on_pool!(self, pool => Ok(Swept {
            requeued: sqlx::query_scalar(REQUEUE).bind(now_ms).fetch_all(pool).await?,
            failed: sqlx::query_scalar(FAIL).bind(now_ms).fetch_all(pool).await?,
            cancelled: sqlx::query_scalar(CANCEL).bind(now_ms).fetch_all(pool).await?,
        }))
    }
}
