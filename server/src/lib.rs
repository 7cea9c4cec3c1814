//! grainflow simulation service: an axum HTTP API over a job table (SQLite or
//! PostgreSQL), worker tasks that run the solver, websocket streams and stored results.

pub mod admin;
pub mod admission;
pub mod auth;
pub mod bounds;
pub mod config;
pub mod error;
pub mod hub;
pub mod openapi;
pub mod routes;
pub mod state;
pub mod store;
pub mod strict_json;
pub mod time;
pub mod validation;
pub mod worker;

pub use config::Config;
pub use routes::app;
pub use state::AppState;
pub use store::Store;

use std::net::SocketAddr;
use tokio::net::TcpListener;
use tokio::task::JoinHandle;

/// Any start-up error.
pub type BoxError = Box<dyn std::error::Error + Send + Sync>;

/// A started service: HTTP server, workers and sweeper.
pub struct Service {
    pub addr: SocketAddr,
    pub state: AppState,
    server: JoinHandle<()>,
    workers: Vec<JoinHandle<()>>,
}

/// Opens the store (running migrations), creates the data directory, and starts the HTTP
/// server on `listener` with the workers.
///
/// `--role api` starts no workers (the sweeper still runs); `--role worker` serves only
/// `/api/v1/health` and needs PostgreSQL.
pub async fn start(mut config: Config, listener: TcpListener) -> Result<Service, BoxError> {
    let url = config.database_url();
    let on_postgres = url.starts_with("postgres:") || url.starts_with("postgresql:");
    if config.role == config::Role::Worker && !on_postgres {
        return Err("--role worker needs a shared PostgreSQL database (DATABASE_URL=postgres://…); \
                    SQLite is the single-process embedded store: use --role all"
            .into());
    }
    if config.role == config::Role::Api {
        config.workers = 0;
    }
    std::fs::create_dir_all(config.jobs_dir())?;
    let store = Store::connect(&url).await?;
    let role = config.role;
    let state = AppState::new(store, config);
    let addr = listener.local_addr()?;
    let router = if role == config::Role::Worker { routes::health_only(state.clone()) } else { app(state.clone()) };
    let mut shutdown = state.shutdown.subscribe();
    let server = tokio::spawn(async move {
        let stopping = async move {
            let _ = shutdown.wait_for(|stop| *stop).await;
        };
        if let Err(e) = axum::serve(listener, router.into_make_service_with_connect_info::<SocketAddr>())
            .with_graceful_shutdown(stopping)
            .await
        {
            tracing::error!("http server: {e}");
        }
    });
    let workers = worker::spawn_workers(&state);
    tracing::info!(%addr, database = state.store.backend(), role = ?role, "grainflow-server listening");
    Ok(Service { addr, state, server, workers })
}

impl Service {
    /// Graceful shutdown: stop claiming, stop running solvers and re-queue their jobs,
    /// stop serving, close the pool.
    pub async fn shutdown(self) {
        self.state.shutdown.send_replace(true);
        for flag in self.state.running.lock().expect("running lock").values() {
            flag.cancel();
        }
        for handle in self.workers {
            let _ = handle.await;
        }
        // Open websockets keep the server busy; give it a moment, then stop it.
        let mut server = self.server;
        if tokio::time::timeout(std::time::Duration::from_secs(3), &mut server).await.is_err() {
            server.abort();
        }
        self.state.store.close().await;
    }
}
