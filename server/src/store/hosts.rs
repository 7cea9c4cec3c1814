//! Queries for a lab server spread over hosts: the shared per-token submission buckets, and the Slurm job of a running attempt (recorded, adopted after a worker restart, re-queued by Slurm outcome).

use super::{JobRow, Store};

/// Takes one submission from a bucket in one statement (so every API process shares it):
/// refill by the time since the last update, at most `$2` (burst), then take one if at
/// least one is there. `LEAST`/`GREATEST` are `MIN`/`MAX` on SQLite.
const TAKE: &str = "INSERT INTO rate_buckets (bucket, tokens, updated_ms) VALUES ($1, $2 - 1, $3) \
     ON CONFLICT (bucket) DO UPDATE SET \
       tokens = LEAST($2, rate_buckets.tokens + GREATEST(0, $3 - rate_buckets.updated_ms) * $4 / 1000.0) - 1, \
       updated_ms = GREATEST(rate_buckets.updated_ms, $3) \
     WHERE LEAST($2, rate_buckets.tokens + GREATEST(0, $3 - rate_buckets.updated_ms) * $4 / 1000.0) >= 1 \
     RETURNING tokens";
const LEFT: &str = "SELECT LEAST($2, tokens + GREATEST(0, $3 - updated_ms) * $4 / 1000.0) FROM rate_buckets \
     WHERE bucket = $1";

/// Hands a Slurm job whose worker stopped renewing its lease to `$1` (the attempt keeps its
/// lease token, so its history row stays the same attempt).
const ADOPT: &str = "UPDATE jobs SET worker = $1, lease_expires_ms = $2 WHERE id = (SELECT id FROM jobs \
     WHERE state IN ('running', 'cancelling') AND slurm_job_id IS NOT NULL AND lease_expires_ms < $3 \
     ORDER BY lease_expires_ms, id LIMIT 1{lock}) RETURNING *";

impl Store {
    /// Takes a submission from `bucket` (`burst` at once, refilled at `rate_per_s`):
    /// `Ok(Ok(()))`, or `Ok(Err(seconds until one is free))`.
    pub async fn take_submission(
        &self,
        bucket: &str,
        burst: u32,
        rate_per_s: f64,
        now_ms: i64,
    ) -> Result<Result<(), f64>, sqlx::Error> {
        let burst = f64::from(burst.max(1));
        let (take, left) = match self {
            Store::Sqlite(_) => (
                TAKE.replace("LEAST(", "MIN(").replace("GREATEST(", "MAX("),
                LEFT.replace("LEAST(", "MIN(").replace("GREATEST(", "MAX("),
            ),
            Store::Postgres(_) => (TAKE.to_string(), LEFT.to_string()),
        };
        let taken: Option<f64> = on_pool!(self, pool => sqlx::query_scalar(sqlx::AssertSqlSafe(take))
            .bind(bucket).bind(burst).bind(now_ms).bind(rate_per_s).fetch_optional(pool).await)?;
        if taken.is_some() {
            return Ok(Ok(()));
        }
        let tokens: Option<f64> = on_pool!(self, pool => sqlx::query_scalar(sqlx::AssertSqlSafe(left))
            .bind(bucket).bind(burst).bind(now_ms).bind(rate_per_s).fetch_optional(pool).await)?;
        let missing = 1.0 - tokens.unwrap_or(0.0);
        Ok(Err(if rate_per_s > 0.0 { missing.max(0.0) / rate_per_s } else { f64::INFINITY }))
    }

    /// The Slurm job id recorded for a job's current attempt (`submitting` while `sbatch` runs).
    pub async fn slurm_job_id(&self, id: &str) -> Result<Option<String>, sqlx::Error> {
        const SQL: &str = "SELECT slurm_job_id FROM jobs WHERE id = $1";
        let value: Option<Option<String>> =
            on_pool!(self, pool => sqlx::query_scalar(SQL).bind(id).fetch_optional(pool).await)?;
        Ok(value.flatten())
    }

    /// Records the Slurm job of the attempt holding `lease_token`; false if it lost the lease.
    pub async fn set_slurm_job_id(&self, id: &str, lease_token: &str, slurm: &str) -> Result<bool, sqlx::Error> {
        const JOB: &str = "UPDATE jobs SET slurm_job_id = $3 WHERE id = $1 AND lease_token = $2 \
             AND state IN ('running', 'cancelling')";
        const ATTEMPT: &str = "UPDATE job_attempts SET slurm_job_id = $3 WHERE job_id = $1 AND lease_token = $2";
        on_pool!(self, pool => {
            let done = sqlx::query(JOB).bind(id).bind(lease_token).bind(slurm).execute(pool).await?.rows_affected() == 1;
            if done {
                sqlx::query(ATTEMPT).bind(id).bind(lease_token).bind(slurm).execute(pool).await?;
            }
            Ok(done)
        })
    }

    /// Takes over one Slurm job whose worker is gone (lease expired), keeping its lease token.
    pub async fn adopt_slurm_job(
        &self,
        worker: &str,
        lease_expires_ms: i64,
        now_ms: i64,
    ) -> Result<Option<JobRow>, sqlx::Error> {
        let lock = if matches!(self, Store::Postgres(_)) { " FOR UPDATE SKIP LOCKED" } else { "" };
        let sql = ADOPT.replace("{lock}", lock);
        on_pool!(self, pool => sqlx::query_as::<_, JobRow>(sqlx::AssertSqlSafe(sql))
            .bind(worker).bind(lease_expires_ms).bind(now_ms).fetch_optional(pool).await)
    }

    /// Ends the attempt holding `lease_token` with `outcome` and puts the job back in the
    /// queue; `counted` false gives the attempt back (preemption, like a graceful shutdown).
    pub async fn requeue_attempt(
        &self,
        id: &str,
        lease_token: &str,
        outcome: &str,
        counted: bool,
        now_ms: i64,
    ) -> Result<bool, sqlx::Error> {
        const JOB: &str = "UPDATE jobs SET state = 'queued', attempts = attempts - $3, lease_token = NULL, \
             lease_expires_ms = NULL, worker = NULL, slurm_job_id = NULL \
             WHERE id = $1 AND lease_token = $2 AND state IN ('running', 'cancelling')";
        const ATTEMPT: &str = "UPDATE job_attempts SET ended_at_ms = $3, outcome = $4 \
             WHERE job_id = $1 AND lease_token = $2 AND ended_at_ms IS NULL";
        let give_back: i64 = if counted { 0 } else { 1 };
        on_pool!(self, pool => async {
            let mut tx = pool.begin().await?;
            let done = sqlx::query(JOB).bind(id).bind(lease_token).bind(give_back).execute(&mut *tx).await?
                .rows_affected() == 1;
            if done {
                sqlx::query(ATTEMPT).bind(id).bind(lease_token).bind(now_ms).bind(outcome).execute(&mut *tx).await?;
            }
            tx.commit().await?;
            Ok(done)
        }
        .await)
    }
}
