//! PostgreSQL backend: a pool, and the claim as one `UPDATE … RETURNING` over a
//! `FOR UPDATE SKIP LOCKED` sub-select so concurrent workers never take the same job.

use super::JobRow;
use sqlx::PgPool;
use sqlx::postgres::PgPoolOptions;

pub(super) async fn connect(url: &str) -> Result<PgPool, sqlx::Error> {
    let pool = PgPoolOptions::new().max_connections(10).connect(url).await?;
    sqlx::migrate!("../migrations/postgres").run(&pool).await?;
    Ok(pool)
}

pub(super) async fn claim(
    pool: &PgPool,
    worker: &str,
    lease_token: &str,
    now_ms: i64,
    lease_expires_ms: i64,
) -> Result<Option<JobRow>, sqlx::Error> {
    const SQL: &str = "UPDATE jobs SET state = 'running', attempts = attempts + 1, \
         lease_token = $1, lease_expires_ms = $2, worker = $3, \
         started_at_ms = COALESCE(started_at_ms, $4) \
         WHERE id = (SELECT id FROM jobs WHERE state = 'queued' \
                     ORDER BY submitted_at_ms, id LIMIT 1 FOR UPDATE SKIP LOCKED) \
         RETURNING *";
    sqlx::query_as::<_, JobRow>(SQL)
        .bind(lease_token)
        .bind(lease_expires_ms)
        .bind(worker)
        .bind(now_ms)
        .fetch_optional(pool)
        .await
}
