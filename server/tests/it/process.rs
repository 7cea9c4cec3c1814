//! A real `grainflow-server` process on 127.0.0.1:0 for tests that need one: its base URL,
//! its resident memory, stop/continue signals, and kill on drop.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};

pub struct ServerProcess {
    pub child: Child,
    /// `http://127.0.0.1:PORT/api/v1`
    pub base: String,
}

impl ServerProcess {
    /// Starts a server on `data` with `database_url` (None: SQLite in `data`) and extra
    /// environment settings; returns once it listens.
    pub fn start(data: &Path, database_url: Option<&str>, env: &[(&str, &str)]) -> ServerProcess {
        let mut command = Command::new(env!("CARGO_BIN_EXE_grainflow-server"));
        command
            .env("GRAINFLOW_LISTEN", "127.0.0.1:0")
            .env("GRAINFLOW_DATA_DIR", data)
            .env("GRAINFLOW_HEARTBEAT_MS", "200")
            .env("GRAINFLOW_SWEEP_MS", "200")
            .env("NO_COLOR", "1")
            .env("RUST_LOG", "info")
            .stdout(Stdio::piped())
            .stderr(Stdio::null());
        match database_url {
            Some(url) => command.env("DATABASE_URL", url),
            None => command.env_remove("DATABASE_URL"),
        };
        for (key, value) in env {
            command.env(key, value);
        }
        let mut child = command.spawn().expect("start grainflow-server");
        let stdout = child.stdout.take().unwrap();
        let mut lines = BufReader::new(stdout).lines();
        let addr = loop {
            let line = lines.next().expect("server exited before listening").unwrap();
            if let Some(rest) = line.split("addr=").nth(1) {
                break rest.split_whitespace().next().unwrap().to_string();
            }
        };
        std::thread::spawn(move || for _ in lines {});
        ServerProcess { child, base: format!("http://{addr}/api/v1") }
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// The worker-name prefix of this process's workers.
    pub fn worker_prefix(&self) -> String {
        format!("pid{}-", self.pid())
    }

    /// Whether the process is still running.
    pub fn alive(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    /// Resident memory, bytes (Linux `/proc/PID/status`).
    pub fn rss_bytes(&self) -> u64 {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.pid())).unwrap_or_default();
        status
            .lines()
            .find_map(|l| l.strip_prefix("VmRSS:"))
            .and_then(|v| v.split_whitespace().next())
            .and_then(|kb| kb.parse::<u64>().ok())
            .map_or(0, |kb| kb * 1024)
    }

    pub fn signal(&self, signal: i32) {
        // SAFETY: kill(2) with our own child's pid.
        let rc = unsafe { libc::kill(self.pid() as libc::pid_t, signal) };
        assert_eq!(rc, 0, "kill({}, {signal})", self.pid());
    }
}

impl Drop for ServerProcess {
    fn drop(&mut self) {
        let _ = unsafe { libc::kill(self.child.id() as libc::pid_t, libc::SIGCONT) };
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
