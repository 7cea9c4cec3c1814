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
    pub data: TempDir,
}

impl TestServer {
    pub async fn start() -> TestServer {
        Self::start_with(|_| {}).await
    }

    /// Like [`TestServer::start`], with the configuration changed by `change` first.
    pub async fn start_with(change: impl FnOnce(&mut Config)) -> TestServer {
        let data = TempDir::new("cli-server");
        let mut config = Config::with_data_dir(data.path());
        config.database_url = Some(format!("sqlite://{}", data.path().join("grainflow.db").display()));
        config.heartbeat_ms = 200;
        config.sweep_ms = 200;
        config.frame_interval_ms = 100;
        change(&mut config);
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let service = grainflow_server::start(config, listener).await.expect("start service");
        let base = format!("http://{}", service.addr);
        TestServer { service: Some(service), base, data }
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
