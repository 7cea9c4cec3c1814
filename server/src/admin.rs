//! User administration: the `grainflow-server admin …` commands (run against the
//! database directly), the admin API (`/admin/users…`), `GET /me`, and a job's attempt
//! history as clients see it.

use crate::admission::effective_quota;
use crate::auth::{Caller, new_token, token_prefix};
use crate::config::Config;
use crate::error::ApiError;
use crate::state::AppState;
use crate::store::users::UserRow;
use crate::store::{JobRow, Store};
use crate::time::{now_ms, rfc3339};
use axum::extract::{Extension, Path, State};
use axum::http::StatusCode;
use axum::routing::{get, post, put};
use axum::{Json, Router};
use clap::Subcommand;
use grainflow_api::{AttemptView, MeView, QuotaView, UserView};
use serde::Deserialize;

pub fn router() -> Router<AppState> {
    Router::new().route("/me", get(me)).merge(
        Router::new()
            .route("/admin/users", get(list_users).post(add_user_api))
            .route("/admin/users/{name}/quota", put(set_quota_api))
            .route("/admin/users/{name}/tokens", post(add_token_api))
            .route_layer(axum::middleware::from_fn(crate::auth::require_admin)),
    )
}

/// `grainflow-server admin …`
#[derive(Debug, Clone, Subcommand)]
pub enum AdminCommand {
    /// Users: add, list, set-quota.
    #[command(subcommand)]
    User(UserCommand),
    /// Tokens: add, revoke.
    #[command(subcommand)]
    Token(TokenCommand),
}

#[derive(Debug, Clone, Subcommand)]
pub enum UserCommand {
    /// Add a user and print their first token (shown only once).
    Add {
        name: String,
        /// The user may see and cancel every job and manage users.
        #[arg(long)]
        admin: bool,
    },
    /// List users with their quotas and use.
    List,
    /// Override a user's quotas (flags not given keep their value; `--clear` first resets
    /// all of them to the server defaults).
    SetQuota {
        name: String,
        #[arg(long)]
        clear: bool,
        #[arg(long)]
        max_running: Option<i64>,
        #[arg(long)]
        max_queued: Option<i64>,
        #[arg(long)]
        max_particles: Option<i64>,
        #[arg(long)]
        max_particle_steps: Option<i64>,
        #[arg(long)]
        max_result_bytes: Option<i64>,
    },
}

#[derive(Debug, Clone, Subcommand)]
pub enum TokenCommand {
    /// Print a new additional token for an existing user.
    Add { user: String },
    /// Revoke a token (the full token or its printed prefix `gf_xxxxxxxx`), or `--user NAME`
    /// for all of a user's tokens.
    Revoke {
        token: Option<String>,
        #[arg(long)]
        user: Option<String>,
    },
}

fn valid_name(name: &str) -> Result<(), String> {
    let ok = !name.is_empty()
        && name.len() <= 64
        && name.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
    if ok { Ok(()) } else { Err(format!("user name `{name}` must be 1-64 characters of A-Z a-z 0-9 _ - .")) }
}

/// Adds a user with a first token; returns the token.
pub async fn add_user(store: &Store, name: &str, admin: bool) -> Result<String, String> {
    valid_name(name)?;
    if store.user(name).await.map_err(|e| e.to_string())?.is_some() {
        return Err(format!("user `{name}` exists already (new token: `admin token add {name}`)"));
    }
    store.add_user(name, admin, now_ms()).await.map_err(|e| e.to_string())?;
    add_token(store, name).await
}

async fn add_token(store: &Store, name: &str) -> Result<String, String> {
    if store.user(name).await.map_err(|e| e.to_string())?.is_none() {
        return Err(format!("no user `{name}`"));
    }
    let (token, hash) = new_token();
    store.add_token(name, &hash, &token_prefix(&token), now_ms()).await.map_err(|e| e.to_string())?;
    Ok(token)
}

fn overrides(user: &UserRow) -> QuotaView {
    QuotaView {
        max_running: user.max_running,
        max_queued: user.max_queued,
        max_particles: user.max_particles,
        max_particle_steps: user.max_particle_steps,
        max_result_bytes: user.max_result_bytes,
    }
}

/// Runs an admin command against the configured database and prints its result.
pub async fn run(config: &Config, command: AdminCommand) -> Result<(), crate::BoxError> {
    // As the server does: a new data directory is created (with the SQLite file in it).
    std::fs::create_dir_all(&config.data_dir)
        .map_err(|e| format!("cannot create the data directory {}: {e}", config.data_dir.display()))?;
    let store = Store::connect(&config.database_url()).await?;
    let result = run_on(&store, config, command).await;
    store.close().await;
    result.map_err(Into::into)
}

async fn run_on(store: &Store, config: &Config, command: AdminCommand) -> Result<(), String> {
    let db = |e: sqlx::Error| e.to_string();
    match command {
        AdminCommand::User(UserCommand::Add { name, admin }) => {
            let token = add_user(store, &name, admin).await?;
            eprintln!("added {} `{name}`; the token is shown only this once:", if admin { "admin" } else { "user" });
            println!("{token}");
        }
        AdminCommand::User(UserCommand::List) => {
            println!("{:<20} {:<6} {:>8} {:>8} {:>14} tokens", "name", "admin", "running", "queued", "result_bytes");
            for user in store.users().await.map_err(db)? {
                let usage = store.usage(&user.name).await.map_err(db)?;
                let tokens = store.tokens_of(&user.name).await.map_err(db)?;
                let tokens: Vec<String> = tokens
                    .iter()
                    .map(|(prefix, _, revoked)| {
                        format!("{prefix}…{}", if revoked.is_some() { " (revoked)" } else { "" })
                    })
                    .collect();
                println!(
                    "{:<20} {:<6} {:>8} {:>8} {:>14} {}",
                    user.name,
                    user.is_admin,
                    usage.running,
                    usage.queued,
                    usage.result_bytes,
                    tokens.join(", ")
                );
                let q = overrides(&user);
                if q != QuotaView::default() {
                    println!("{:<20} quota overrides: {}", "", serde_json::to_string(&q).unwrap_or_default());
                }
            }
            println!(
                "defaults: running {}, queued {}, particles {}, particle-steps {}, result bytes {}",
                config.quota_running,
                config.quota_queued,
                config.quota_particles,
                config.quota_particle_steps,
                config.quota_result_bytes
            );
        }
        AdminCommand::User(UserCommand::SetQuota {
            name,
            clear,
            max_running,
            max_queued,
            max_particles,
            max_particle_steps,
            max_result_bytes,
        }) => {
            let mut user = store.user(&name).await.map_err(db)?.ok_or_else(|| format!("no user `{name}`"))?;
            if clear {
                user.max_running = None;
                user.max_queued = None;
                user.max_particles = None;
                user.max_particle_steps = None;
                user.max_result_bytes = None;
            }
            user.max_running = max_running.or(user.max_running);
            user.max_queued = max_queued.or(user.max_queued);
            user.max_particles = max_particles.or(user.max_particles);
            user.max_particle_steps = max_particle_steps.or(user.max_particle_steps);
            user.max_result_bytes = max_result_bytes.or(user.max_result_bytes);
            store.set_quota(&name, &user).await.map_err(db)?;
            println!("{name}: {}", serde_json::to_string(&overrides(&user)).unwrap_or_default());
        }
        AdminCommand::Token(TokenCommand::Add { user }) => {
            let token = add_token(store, &user).await?;
            eprintln!("new token for `{user}`; shown only this once:");
            println!("{token}");
        }
        AdminCommand::Token(TokenCommand::Revoke { token, user }) => {
            if token.is_none() && user.is_none() {
                return Err("name a token (or its prefix) or --user NAME".to_string());
            }
            // A full token is matched by its hash; a prefix by the stored prefix.
            let key = token.map(|t| if t.len() > 11 { crate::auth::token_hash(&t) } else { t });
            let n = store.revoke_tokens(key.as_deref(), user.as_deref(), now_ms()).await.map_err(db)?;
            if n == 0 {
                return Err("no matching active token".to_string());
            }
            println!("revoked {n} token(s)");
        }
    }
    Ok(())
}

/// A job's attempts: an attempt without an outcome is `running` while it holds the job's
/// lease, else `lost` (its worker stopped heartbeating: killed, crashed or cut off).
pub async fn history(state: &AppState, row: &JobRow) -> Result<Vec<AttemptView>, ApiError> {
    let attempts = state.store.attempts(&row.id).await?;
    Ok(attempts
        .into_iter()
        .map(|a| {
            let holds_lease = row.lease_token.as_deref() == Some(a.lease_token.as_str());
            let outcome = a.outcome.clone().unwrap_or_else(|| {
                if holds_lease && !row.job_state().is_terminal() { "running" } else { "lost" }.to_string()
            });
            AttemptView {
                attempt: a.attempt.max(0) as u32,
                worker: a.worker,
                started_at: rfc3339(a.started_at_ms),
                ended_at: a.ended_at_ms.map(rfc3339),
                outcome,
            }
        })
        .collect())
}

async fn user_view(state: &AppState, user: &UserRow) -> Result<UserView, ApiError> {
    let usage = state.store.usage(&user.name).await?;
    Ok(UserView {
        name: user.name.clone(),
        admin: user.is_admin,
        created_at: rfc3339(user.created_at_ms),
        overrides: overrides(user),
        effective: effective_quota(state, Some(user)),
        running: usage.running,
        queued: usage.queued,
        result_bytes: usage.result_bytes,
    })
}

async fn me(State(state): State<AppState>, Extension(caller): Extension<Caller>) -> Result<Json<MeView>, ApiError> {
    let user = state.store.user(&caller.name).await?;
    let usage = state.store.usage(&caller.name).await?;
    Ok(Json(MeView {
        name: caller.name.clone(),
        admin: caller.admin,
        authenticated: caller.authenticated,
        effective: effective_quota(&state, user.as_ref()),
        running: usage.running,
        queued: usage.queued,
        result_bytes: usage.result_bytes,
    }))
}

async fn list_users(State(state): State<AppState>) -> Result<Json<Vec<UserView>>, ApiError> {
    let mut out = Vec::new();
    for user in state.store.users().await? {
        out.push(user_view(&state, &user).await?);
    }
    Ok(Json(out))
}

#[derive(Debug, Deserialize)]
struct NewUser {
    name: String,
    #[serde(default)]
    admin: bool,
}

async fn add_user_api(
    State(state): State<AppState>,
    Json(body): Json<NewUser>,
) -> Result<(StatusCode, Json<serde_json::Value>), ApiError> {
    let token = add_user(&state.store, &body.name, body.admin).await.map_err(ApiError::conflict)?;
    Ok((StatusCode::CREATED, Json(serde_json::json!({"name": body.name, "admin": body.admin, "token": token}))))
}

async fn add_token_api(
    State(state): State<AppState>,
    Path(name): Path<String>,
) -> Result<(StatusCode, Json<serde_json::Value>), ApiError> {
    let token = add_token(&state.store, &name).await.map_err(|_| ApiError::not_found("user"))?;
    Ok((StatusCode::CREATED, Json(serde_json::json!({"name": name, "token": token}))))
}

/// `PUT /admin/users/{name}/quota`: replaces the user's overrides (`null` = default).
async fn set_quota_api(
    State(state): State<AppState>,
    Path(name): Path<String>,
    Json(quota): Json<QuotaView>,
) -> Result<Json<UserView>, ApiError> {
    let mut user = state.store.user(&name).await?.ok_or_else(|| ApiError::not_found("user"))?;
    user.max_running = quota.max_running;
    user.max_queued = quota.max_queued;
    user.max_particles = quota.max_particles;
    user.max_particle_steps = quota.max_particle_steps;
    user.max_result_bytes = quota.max_result_bytes;
    state.store.set_quota(&name, &user).await?;
    Ok(Json(user_view(&state, &user).await?))
}
