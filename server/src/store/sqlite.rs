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
    default_max_running: i64,
) -> Result<Option<JobRow>, sqlx::Error> {
    let sql = super::quotas::claim_sql("");
    let mut conn = pool.acquire().await?;
    sqlx::query("BEGIN IMMEDIATE").execute(&mut *conn).await?;
    let claimed = sqlx::query_as::<_, JobRow>(sqlx::AssertSqlSafe(sql))
        .bind(lease_token)
        .bind(lease_expires_ms)
        .bind(worker)
        .bind(now_ms)
        .bind(default_max_running)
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
