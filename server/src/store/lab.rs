//! Lab-server queries shared by both backends: users, token hashes, quota overrides and
//! usage, the fair-share claim statement, attempt history, reuse look-up and sweeps.

use super::{JobRow, NewJob, Store};
use sqlx::FromRow;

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

/// A user with their quota overrides (`None` = the server default).
#[derive(Debug, Clone, FromRow)]
pub struct UserRow {
    pub name: String,
    pub is_admin: bool,
    pub created_at_ms: i64,
    pub max_running: Option<i64>,
    pub max_queued: Option<i64>,
    pub max_particles: Option<i64>,
    pub max_particle_steps: Option<i64>,
    pub max_result_bytes: Option<i64>,
}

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

/// A sweep's header row.
#[derive(Debug, Clone, FromRow)]
pub struct SweepRow {
    pub id: String,
    pub owner: String,
    pub name: String,
    pub keys_json: String,
    pub created_at_ms: i64,
}

/// What a user has in the system now.
#[derive(Debug, Clone, Copy, Default)]
pub struct Usage {
    pub running: i64,
    pub queued: i64,
    pub result_bytes: i64,
}

/// Lab fields of a new job beyond [`NewJob`].
#[derive(Debug, Clone, Default)]
pub struct JobExtras {
    pub priority: i64,
    pub solver_version: String,
    pub particles: Option<i64>,
    pub particle_steps: Option<i64>,
    pub sweep_id: Option<String>,
    pub sweep_index: Option<i64>,
    pub sweep_point_json: Option<String>,
}

macro_rules! on_pool {
    ($store:expr, $pool:ident => $body:expr) => {
        match $store {
            Store::Sqlite($pool) => $body,
            Store::Postgres($pool) => $body,
        }
    };
}

impl Store {
    pub async fn user_count(&self) -> Result<i64, sqlx::Error> {
        on_pool!(self, pool => sqlx::query_scalar("SELECT COUNT(*) FROM users").fetch_one(pool).await)
    }

    pub async fn add_user(&self, name: &str, admin: bool, now_ms: i64) -> Result<(), sqlx::Error> {
        const SQL: &str = "INSERT INTO users (name, is_admin, created_at_ms) VALUES ($1, $2, $3)";
        on_pool!(self, pool => sqlx::query(SQL).bind(name).bind(admin).bind(now_ms).execute(pool).await.map(|_| ()))
    }

    pub async fn user(&self, name: &str) -> Result<Option<UserRow>, sqlx::Error> {
        on_pool!(self, pool => sqlx::query_as::<_, UserRow>("SELECT * FROM users WHERE name = $1")
            .bind(name).fetch_optional(pool).await)
    }

    pub async fn users(&self) -> Result<Vec<UserRow>, sqlx::Error> {
        on_pool!(self, pool => sqlx::query_as::<_, UserRow>("SELECT * FROM users ORDER BY name").fetch_all(pool).await)
    }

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

    pub async fn add_token(&self, user: &str, sha256: &str, prefix: &str, now_ms: i64) -> Result<(), sqlx::Error> {
        const SQL: &str = "INSERT INTO tokens (sha256, user_name, prefix, created_at_ms) VALUES ($1, $2, $3, $4)";
        on_pool!(self, pool => sqlx::query(SQL).bind(sha256).bind(user).bind(prefix).bind(now_ms)
            .execute(pool).await.map(|_| ()))
    }

    /// The user holding an unrevoked token with this hash.
    pub async fn user_by_token(&self, sha256: &str) -> Result<Option<UserRow>, sqlx::Error> {
        const SQL: &str = "SELECT u.* FROM users u JOIN tokens t ON t.user_name = u.name \
             WHERE t.sha256 = $1 AND t.revoked_at_ms IS NULL";
        on_pool!(self, pool => sqlx::query_as::<_, UserRow>(SQL).bind(sha256).fetch_optional(pool).await)
    }

    /// Revokes tokens by hash or by the printed prefix, or every token of a user; returns
    /// how many were revoked.
    pub async fn revoke_tokens(
        &self,
        sha256_or_prefix: Option<&str>,
        user: Option<&str>,
        now_ms: i64,
    ) -> Result<u64, sqlx::Error> {
        const SQL: &str = "UPDATE tokens SET revoked_at_ms = $1 WHERE revoked_at_ms IS NULL \
             AND (($2 IS NOT NULL AND (sha256 = $2 OR prefix = $2)) OR ($3 IS NOT NULL AND user_name = $3))";
        on_pool!(self, pool => sqlx::query(SQL).bind(now_ms).bind(sha256_or_prefix).bind(user)
            .execute(pool).await.map(|r| r.rows_affected()))
    }

    /// Tokens of a user: (prefix, created, revoked).
    pub async fn tokens_of(&self, user: &str) -> Result<Vec<(String, i64, Option<i64>)>, sqlx::Error> {
        const SQL: &str = "SELECT prefix, created_at_ms, revoked_at_ms FROM tokens WHERE user_name = $1 \
             ORDER BY created_at_ms";
        on_pool!(self, pool => sqlx::query_as(SQL).bind(user).fetch_all(pool).await)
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

    /// Inserts a queued job with its lab fields.
    pub async fn insert_with(&self, job: &NewJob, extras: &JobExtras) -> Result<(), sqlx::Error> {
        const SQL: &str = "INSERT INTO jobs (id, owner, scene_name, scene_sha256, scene_json, state, \
             submitted_at_ms, attempts, max_attempts, priority, solver_version, particles, particle_steps, \
             sweep_id, sweep_index, sweep_point_json) \
             VALUES ($1, $2, $3, $4, $5, 'queued', $6, 0, $7, $8, $9, $10, $11, $12, $13, $14)";
        on_pool!(self, pool => sqlx::query(SQL)
            .bind(&job.id)
            .bind(&job.owner)
            .bind(&job.scene_name)
            .bind(&job.scene_sha256)
            .bind(&job.scene_json)
            .bind(job.submitted_at_ms)
            .bind(job.max_attempts)
            .bind(extras.priority)
            .bind(&extras.solver_version)
            .bind(extras.particles)
            .bind(extras.particle_steps)
            .bind(&extras.sweep_id)
            .bind(extras.sweep_index)
            .bind(&extras.sweep_point_json)
            .execute(pool)
            .await
            .map(|_| ()))
    }

    /// Marks a just-inserted job as finished from the result of `from` (reuse).
    pub async fn mark_reused(&self, id: &str, from: &JobRow, now_ms: i64, dir: &str) -> Result<(), sqlx::Error> {
        const SQL: &str = "UPDATE jobs SET state = 'succeeded', reused_from = $2, started_at_ms = $3, \
             finished_at_ms = $3, result_dir = $4, result_bytes = $5, progress_time_s = $6, \
             progress_step = $7, progress_fraction = $8 WHERE id = $1 AND state = 'queued'";
        on_pool!(self, pool => sqlx::query(SQL)
            .bind(id)
            .bind(&from.id)
            .bind(now_ms)
            .bind(dir)
            .bind(from.result_bytes)
            .bind(from.progress_time_s)
            .bind(from.progress_step)
            .bind(from.progress_fraction)
            .execute(pool)
            .await
            .map(|_| ()))
    }

    /// The newest succeeded, not itself reused job of `owner` with this canonical scene
    /// and solver version.
    pub async fn reusable(&self, owner: &str, sha256: &str, version: &str) -> Result<Option<JobRow>, sqlx::Error> {
        const SQL: &str = "SELECT * FROM jobs WHERE owner = $1 AND scene_sha256 = $2 AND solver_version = $3 \
             AND state = 'succeeded' AND reused_from IS NULL ORDER BY finished_at_ms DESC LIMIT 1";
        on_pool!(self, pool => sqlx::query_as::<_, JobRow>(SQL).bind(owner).bind(sha256).bind(version)
            .fetch_optional(pool).await)
    }

    /// One page of one owner's jobs (or everyone's), newest first, with the total count.
    pub async fn list_owned(
        &self,
        owner: Option<&str>,
        state: Option<&str>,
        limit: i64,
        offset: i64,
    ) -> Result<(Vec<JobRow>, i64), sqlx::Error> {
        const LIST: &str = "SELECT * FROM jobs WHERE ($1 IS NULL OR state = $1) AND ($2 IS NULL OR owner = $2) \
             ORDER BY submitted_at_ms DESC, id DESC LIMIT $3 OFFSET $4";
        const COUNT: &str = "SELECT COUNT(*) FROM jobs WHERE ($1 IS NULL OR state = $1) AND ($2 IS NULL OR owner = $2)";
        on_pool!(self, pool => {
            let rows = sqlx::query_as::<_, JobRow>(LIST)
                .bind(state).bind(owner).bind(limit).bind(offset).fetch_all(pool).await?;
            let total: i64 = sqlx::query_scalar(COUNT).bind(state).bind(owner).fetch_one(pool).await?;
            Ok((rows, total))
        })
    }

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

    pub async fn insert_sweep(&self, sweep: &SweepRow) -> Result<(), sqlx::Error> {
        const SQL: &str = "INSERT INTO sweeps (id, owner, name, keys_json, created_at_ms) VALUES ($1, $2, $3, $4, $5)";
        on_pool!(self, pool => sqlx::query(SQL)
            .bind(&sweep.id).bind(&sweep.owner).bind(&sweep.name).bind(&sweep.keys_json).bind(sweep.created_at_ms)
            .execute(pool).await.map(|_| ()))
    }

    pub async fn get_sweep(&self, id: &str) -> Result<Option<SweepRow>, sqlx::Error> {
        on_pool!(self, pool => sqlx::query_as::<_, SweepRow>("SELECT * FROM sweeps WHERE id = $1")
            .bind(id).fetch_optional(pool).await)
    }

    pub async fn sweeps_of(&self, owner: Option<&str>) -> Result<Vec<SweepRow>, sqlx::Error> {
        const SQL: &str = "SELECT * FROM sweeps WHERE ($1 IS NULL OR owner = $1) ORDER BY created_at_ms DESC LIMIT 200";
        on_pool!(self, pool => sqlx::query_as::<_, SweepRow>(SQL).bind(owner).fetch_all(pool).await)
    }

    pub async fn sweep_jobs(&self, id: &str) -> Result<Vec<JobRow>, sqlx::Error> {
        const SQL: &str = "SELECT * FROM jobs WHERE sweep_id = $1 ORDER BY sweep_index";
        on_pool!(self, pool => sqlx::query_as::<_, JobRow>(SQL).bind(id).fetch_all(pool).await)
    }
}
