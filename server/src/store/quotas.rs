//! Quotas on both backends: per-user overrides, current usage, and the fair-share claim
//! statement that keeps owners under their running-jobs quota.

use super::Store;
use super::users::UserRow;

/// The order in which queued jobs are claimed, fair across owners.
pub const CLAIM_ORDER: &str = "o.running, o.last_start, j.priority DESC, j.submitted_at_ms, j.id";

/// The one atomic claim statement: per-owner running count and last start in a CTE, the
/// candidate chosen by [`CLAIM_ORDER`] among owners under their running-jobs quota
/// (`$5` is the default quota; owners who are not users, i.e. jobs of the open local
/// server, have none). `lock` is `FOR UPDATE OF j SKIP LOCKED` on PostgreSQL.
/// Binds: `$1` lease token, `$2` lease end, `$3` worker, `$4` now, `$5` default quota.
pub fn claim_sql(lock: &str) -> String {
    format!(
        "WITH o AS (SELECT owner, \
             SUM(CASE WHEN state IN ('running', 'cancelling') THEN 1 ELSE 0 END) AS running, \
             COALESCE(MAX(started_at_ms), -1) AS last_start FROM jobs GROUP BY owner) \
         UPDATE jobs SET state = 'running', attempts = attempts + 1, \
             lease_token = $1, lease_expires_ms = $2, worker = $3, \
             started_at_ms = COALESCE(started_at_ms, $4) \
         WHERE id = (SELECT j.id FROM jobs j JOIN o ON o.owner = j.owner \
                     LEFT JOIN users u ON u.name = j.owner \
                     WHERE j.state = 'queued' AND o.running < COALESCE(u.max_running, CASE WHEN u.name IS NULL THEN 9223372036854775807 ELSE $5 END) \
                     ORDER BY {CLAIM_ORDER} LIMIT 1{lock}) \
         RETURNING *"
    )
}

/// What a user has in the system now.
#[derive(Debug, Clone, Copy, Default)]
pub struct Usage {
    pub running: i64,
    pub queued: i64,
    pub result_bytes: i64,
}

/// Queued jobs and stored result bytes of owner `$1` (reused results share their source's
/// files and count nothing), for the check inside an insert's transaction.
pub const USAGE_SQL_QUEUED_BYTES: &str = "SELECT \
     COALESCE(SUM(CASE WHEN state = 'queued' THEN 1 ELSE 0 END), 0), \
     CAST(COALESCE(SUM(CASE WHEN reused_from IS NULL THEN COALESCE(result_bytes, 0) ELSE 0 END), 0) AS BIGINT) \
     FROM jobs WHERE owner = $1";

impl Store {
    /// Sets every quota override of a user at once (`None` = back to the default).
    pub async fn set_quota(&self, name: &str, q: &UserRow) -> Result<bool, sqlx::Error> {
        const SQL: &str = "UPDATE users SET max_running = $2, max_queued = $3, max_particles = $4, \
             max_particle_steps = $5, max_result_bytes = $6 WHERE name = $1";
        on_pool!(self, pool => sqlx::query(SQL)
            .bind(name)
            .bind(q.max_running)
            .bind(q.max_queued)
            .bind(q.max_particles)
            .bind(q.max_particle_steps)
            .bind(q.max_result_bytes)
            .execute(pool)
            .await
            .map(|r| r.rows_affected() == 1))
    }

    pub async fn usage(&self, owner: &str) -> Result<Usage, sqlx::Error> {
        const SQL: &str = "SELECT \
             COALESCE(SUM(CASE WHEN state IN ('running', 'cancelling') THEN 1 ELSE 0 END), 0), \
             COALESCE(SUM(CASE WHEN state = 'queued' THEN 1 ELSE 0 END), 0), \
             CAST(COALESCE(SUM(CASE WHEN reused_from IS NULL THEN COALESCE(result_bytes, 0) ELSE 0 END), 0) AS BIGINT) \
             FROM jobs WHERE owner = $1";
        let (running, queued, result_bytes): (i64, i64, i64) =
            on_pool!(self, pool => sqlx::query_as(SQL).bind(owner).fetch_one(pool).await)?;
        Ok(Usage { running, queued, result_bytes })
    }
}
