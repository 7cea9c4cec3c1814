//! SQLite backend: a WAL-mode pool with a busy timeout, and the claim as one
//! `UPDATE … RETURNING` inside `BEGIN IMMEDIATE`.

use super::JobRow;
use sqlx::SqlitePool;
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use std::str::FromStr;
use std::time::Duration;

pub(super) async fn connect(url: &str) -> Result<SqlitePool, sqlx::Error> {
    let options = SqliteConnectOptions::from_str(url)?
        .create_if_missing(true)
        .journal_mode(SqliteJournalMode::Wal)
        .synchronous(SqliteSynchronous::Normal)
        .busy_timeout(Duration::from_secs(10));
    let pool = SqlitePoolOptions::new().max_connections(8).connect_with(options).await?;
    sqlx::migrate!("../migrations/sqlite").run(&pool).await?;
    Ok(pool)
}

pub(super) async fn claim(
    pool: &SqlitePool,
    worker: &str,
    lease_token: &str,
    now_ms: i64,
    lease_expires_ms: i64,
) -> Result<Option<JobRow>, sqlx::Error> {
    const SQL: &str = "UPDATE jobs SET state = 'running', attempts = attempts + 1, \
         lease_token = $1, lease_expires_ms = $2, worker = $3, \
         started_at_ms = COALESCE(started_at_ms, $4) \
         WHERE id = (SELECT id FROM jobs WHERE state = 'queued' \
                     ORDER BY submitted_at_ms, id LIMIT 1) \
         RETURNING *";
    let mut conn = pool.acquire().await?;
    sqlx::query("BEGIN IMMEDIATE").execute(&mut *conn).await?;
    let claimed = sqlx::query_as::<_, JobRow>(SQL)
        .bind(lease_token)
        .bind(lease_expires_ms)
        .bind(worker)
        .bind(now_ms)
        .fetch_optional(&mut *conn)
        .await;
    match claimed {
        Ok(row) => {
            sqlx::query("COMMIT").execute(&mut *conn).await?;
            Ok(row)
        }
        Err(e) => {
            let _ = sqlx::query("ROLLBACK").execute(&mut *conn).await;
            Err(e)
        }
    }
}
