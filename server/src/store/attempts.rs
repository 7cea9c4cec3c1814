//! The history of a job's attempts on both backends: one row per claim, ended by its worker.

use super::{JobRow, Store};
use sqlx::FromRow;

/// One attempt of a job.
#[derive(Debug, Clone, FromRow)]
pub struct AttemptRow {
    pub job_id: String,
    pub attempt: i64,
    pub worker: String,
    pub lease_token: String,
    pub started_at_ms: i64,
    pub ended_at_ms: Option<i64>,
    pub outcome: Option<String>,
}

impl Store {
    pub async fn attempt_started(&self, job: &JobRow, token: &str, now_ms: i64) -> Result<(), sqlx::Error> {
        const SQL: &str = "INSERT INTO job_attempts (job_id, attempt, worker, lease_token, started_at_ms) \
             VALUES ($1, $2, $3, $4, $5)";
        on_pool!(self, pool => sqlx::query(SQL)
            .bind(&job.id)
            .bind(job.attempts)
            .bind(job.worker.as_deref().unwrap_or("?"))
            .bind(token)
            .bind(now_ms)
            .execute(pool)
            .await
            .map(|_| ()))
    }

    pub async fn attempt_ended(&self, id: &str, token: &str, outcome: &str, now_ms: i64) -> Result<(), sqlx::Error> {
        const SQL: &str = "UPDATE job_attempts SET ended_at_ms = $3, outcome = $4 \
             WHERE job_id = $1 AND lease_token = $2 AND ended_at_ms IS NULL";
        on_pool!(self, pool => sqlx::query(SQL).bind(id).bind(token).bind(now_ms).bind(outcome)
            .execute(pool).await.map(|_| ()))
    }

    pub async fn attempts(&self, id: &str) -> Result<Vec<AttemptRow>, sqlx::Error> {
        const SQL: &str = "SELECT * FROM job_attempts WHERE job_id = $1 ORDER BY started_at_ms, attempt";
        on_pool!(self, pool => sqlx::query_as::<_, AttemptRow>(SQL).bind(id).fetch_all(pool).await)
    }
}
