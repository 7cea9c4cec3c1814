//! Sweep header rows and a sweep's jobs on both backends (a sweep is inserted with its
//! jobs by `jobs.rs::insert_admitted`).

use super::{JobRow, Store};
use sqlx::FromRow;

/// A sweep's header row.
#[derive(Debug, Clone, FromRow)]
pub struct SweepRow {
    pub id: String,
    pub owner: String,
    pub name: String,
    pub keys_json: String,
    pub created_at_ms: i64,
}

impl Store {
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
