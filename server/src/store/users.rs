//! Users and their tokens (SHA-256 hashes only) on both backends.

use super::Store;
use sqlx::FromRow;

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
}
