//! PostgreSQL backend: a pool, and the claim as one `UPDATE … RETURNING` over a
//! `FOR UPDATE SKIP LOCKED` sub-select so concurrent workers never take the same job,
//! serialised by an advisory lock so that running-jobs quotas hold under concurrency.

use super::JobRow;
use sqlx::PgPool;
use sqlx::postgres::PgPoolOptions;

/// Opens a transaction that PostgreSQL ends (rolling back, releasing its locks) when its
/// session sits idle in it for 10 s: a process stopped (SIGSTOP) or cut off while holding
/// a claim's advisory lock or a job row's lock cannot stall every other process.
pub(super) async fn begin(pool: &PgPool) -> Result<sqlx::Transaction<'static, sqlx::Postgres>, sqlx::Error> {
    let mut tx = pool.begin().await?;
    sqlx::query("SET LOCAL idle_in_transaction_session_timeout = '10s'").execute(&mut *tx).await?;
    Ok(tx)
}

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
    default_max_running: i64,
) -> Result<Option<JobRow>, sqlx::Error> {
    let sql = super::quotas::claim_sql(" FOR UPDATE OF j SKIP LOCKED");
    // Claims take turns: the running counts the statement reads must include every
    // claim committed before it, or two workers could both take an owner's last slot.
    let mut tx = begin(pool).await?;
    sqlx::query("SELECT pg_advisory_xact_lock(hashtext('grainflow-claim'))").execute(&mut *tx).await?;
    let claimed = sqlx::query_as::<_, JobRow>(sqlx::AssertSqlSafe(sql))
        .bind(lease_token)
        .bind(lease_expires_ms)
        .bind(worker)
        .bind(now_ms)
        .bind(default_max_running)
        .fetch_optional(&mut *tx)
        .await?;
    tx.commit().await?;
    Ok(claimed)
}
