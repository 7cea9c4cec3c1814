//! Test helpers: a grainflow server in-process on port 0, temporary directories, and a
//! runner for the real `grainflow` binary.
#![allow(dead_code)]

use grainflow_server::{Config, Service};
use std::path::{Path, PathBuf};
use std::time::Duration;

pub const SCENE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../cases/column_collapse.toml");

/// `--set` arguments for a run of `end_s` simulated seconds at the coarse test resolution.
pub fn quick(end_s: f64) -> Vec<String> {
    let mut args = Vec::new();
    for o in [
        format!("time.end_s={end_s}"),
        "numerics.particle_spacing_m=0.005".to_string(),
        "output.snapshot_interval_s=0.01".to_string(),
    ] {
        args.push("--set".to_string());
        args.push(o);
    }
    args
}

/// A temporary directory removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(label: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("grainflow-{label}-{}", uuid::Uuid::new_v4()));
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A service on 127.0.0.1:0 with a SQLite database in a temporary directory.
pub struct TestServer {
    pub service: Option<Service>,
    pub base: String,
    /// The data directory, when this server owns it.
    pub data: Option<TempDir>,
}

impl TestServer {
    pub async fn start() -> TestServer {
        Self::start_with(|_| {}).await
    }

    /// Like [`TestServer::start`], with the configuration changed by `change` first.
    pub async fn start_with(change: impl FnOnce(&mut Config)) -> TestServer {
        let data = TempDir::new("cli-server");
        let mut server = Self::start_in(data.path(), change).await;
        server.data = Some(data);
        server
    }

    /// A service on the data directory `dir` (which the caller keeps).
    pub async fn start_in(dir: &Path, change: impl FnOnce(&mut Config)) -> TestServer {
        let mut config = Config::with_data_dir(dir);
        config.database_url = Some(format!("sqlite://{}", dir.join("grainflow.db").display()));
        config.heartbeat_ms = 200;
        config.sweep_ms = 200;
        config.frame_interval_ms = 100;
        change(&mut config);
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let service = grainflow_server::start(config, listener).await.expect("start service");
        let base = format!("http://{}", service.addr);
        TestServer { service: Some(service), base, data: None }
    }

    pub async fn stop(&mut self) {
        if let Some(service) = self.service.take() {
            service.shutdown().await;
        }
    }
}

impl Drop for TestServer {
    fn drop(&mut self) {
        if let Some(service) = &self.service {
            service.state.shutdown.send_replace(true);
        }
    }
}

/// What a run of the binary printed.
#[derive(Debug)]
pub struct Output {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
}

/// Runs `grainflow ARGS` against `server` (no token, no inherited server variables).
pub async fn grainflow(server: &str, args: &[&str]) -> Output {
    grainflow_with(server, args, &[]).await
}

pub async fn grainflow_with(server: &str, args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut command = tokio::process::Command::new(env!("CARGO_BIN_EXE_grainflow"));
    command
        .args(args)
        .env("GRAINFLOW_SERVER", server)
        .env_remove("GRAINFLOW_TOKEN")
        .env_remove("GRAINFLOW_OWNER")
        .env("USER", "cli-tests")
        .kill_on_drop(true);
    for (k, v) in env {
        command.env(k, v);
    }
    let out = tokio::time::timeout(Duration::from_secs(300), command.output())
        .await
        .expect("grainflow finished in time")
        .expect("grainflow runs");
    Output {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

pub mod webdriver;

/// A fresh PostgreSQL database on 127.0.0.1:5432 (user `postgres`, or
/// `GRAINFLOW_TEST_PG_URL`), dropped on drop; `None` after a loud SKIPPED where PostgreSQL
/// is unreachable, a panic under `CI`.
pub struct PgDb {
    pub url: String,
    admin: String,
    name: String,
}

impl PgDb {
    pub async fn new() -> Option<PgDb> {
        use sqlx::Connection;
        let admin = std::env::var("GRAINFLOW_TEST_PG_URL")
            .unwrap_or_else(|_| "postgres://postgres@127.0.0.1:5432/test".to_string());
        let mut conn = match tokio::time::timeout(Duration::from_secs(5), sqlx::PgConnection::connect(&admin)).await {
            Ok(Ok(conn)) => conn,
            other => {
                let why = match other {
                    Ok(Err(e)) => e.to_string(),
                    Err(_) => "timed out".to_string(),
                    Ok(Ok(_)) => unreachable!(),
                };
                if std::env::var_os("CI").is_some() {
                    panic!("PostgreSQL not reachable at {admin} under CI: {why}");
                }
                use std::io::Write;
                let _ = writeln!(std::io::stderr(), "\n*** SKIPPED: PostgreSQL not reachable at {admin}: {why} ***\n");
                return None;
            }
        };
        let name = format!("grainflow_cli_test_{}", std::process::id());
        let _ = sqlx::query(sqlx::AssertSqlSafe(format!("DROP DATABASE IF EXISTS {name} WITH (FORCE)")))
            .execute(&mut conn)
            .await;
        sqlx::query(sqlx::AssertSqlSafe(format!("CREATE DATABASE {name}")))
            .execute(&mut conn)
            .await
            .expect("create database");
        let _ = conn.close().await;
        let base = admin.rsplit_once('/').map_or(admin.as_str(), |(b, _)| b);
        Some(PgDb { url: format!("{base}/{name}"), admin, name })
    }
}

impl Drop for PgDb {
    fn drop(&mut self) {
        let (admin, name) = (self.admin.clone(), self.name.clone());
        let _ = std::thread::spawn(move || {
            let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
            rt.block_on(async move {
                use sqlx::Connection;
                if let Ok(mut conn) = sqlx::PgConnection::connect(&admin).await {
                    let _ = sqlx::query(sqlx::AssertSqlSafe(format!("DROP DATABASE IF EXISTS {name} WITH (FORCE)")))
                        .execute(&mut conn)
                        .await;
                }
            });
        })
        .join();
    }
}

/// An API service and a worker service on one PostgreSQL database and data directory:
/// what a lab runs as separate processes (here in one, sharing nothing but those two).
pub struct ApiAndWorker {
    pub api: TestServer,
    pub worker: TestServer,
    pub db: PgDb,
}

impl ApiAndWorker {
    pub async fn start() -> Option<ApiAndWorker> {
        let db = PgDb::new().await?;
        let data = TempDir::new("cli-api-worker");
        let url = db.url.clone();
        let dir = data.path().to_path_buf();
        let api = TestServer::start_in(&dir, |c| {
            c.database_url = Some(url.clone());
            c.role = grainflow_server::config::Role::Api;
        })
        .await;
        let worker = TestServer::start_in(&dir, |c| {
            c.database_url = Some(url.clone());
            c.role = grainflow_server::config::Role::Worker;
        })
        .await;
        // The directory lives as long as the API server's.
        let mut api = api;
        api.data = Some(data);
        Some(ApiAndWorker { api, worker, db })
    }
}
