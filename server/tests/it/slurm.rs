//! The Slurm executor against a real one-node Slurm on localhost (`.ci/slurm.sh`: Debian's slurm-wlm and munge): an API process and a `--role worker --executor slurm` process; a job watched live through the API, one cancelled, one `scancel`led by hand and re-queued, one whose worker is SIGKILLed and restarted, all with results through the API.

use crate::common::{Backend, Process, TempDir, TestDb, overrides, result_file_text, scene_text, watch};
use grainflow_api::{JobState, JobView, StreamMessage};
use grainflow_server::Store;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Starts (or finds) the one-node cluster; `None` after a loud message where it cannot,
/// a panic under CI.
fn slurm_ready() -> Option<()> {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../.ci/slurm.sh");
    let output = std::process::Command::new("bash").arg(script).output();
    let why = match output {
        Ok(o) if o.status.success() => return Some(()),
        Ok(o) => format!("{} {}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr)),
        Err(e) => e.to_string(),
    };
    if std::env::var_os("CI").is_some() {
        panic!("Slurm could not be started under CI by {script}: {why}");
    }
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "\n*** SKIPPED: Slurm test: {script} failed: {} ***\n", why.trim());
    None
}

/// The `grainflow` CLI beside the server binary (built by `cargo test --workspace`).
fn grainflow_cli() -> Option<PathBuf> {
    let server = PathBuf::from(env!("CARGO_BIN_EXE_grainflow-server"));
    let cli = server.with_file_name("grainflow");
    if cli.is_file() {
        return Some(cli);
    }
    if std::env::var_os("CI").is_some() {
        panic!("{} missing: build the workspace (cargo test --workspace)", cli.display());
    }
    use std::io::Write;
    let _ = writeln!(
        std::io::stderr(),
        "\n*** SKIPPED: Slurm test: {} missing (cargo build -p grainflow-client) ***\n",
        cli.display()
    );
    None
}

fn squeue_active(slurm_id: &str) -> bool {
    let out = std::process::Command::new("squeue").args(["-h", "-j", slurm_id, "-o", "%T"]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    out.status.success() && !text.trim().is_empty()
}

struct Api {
    base: String,
    token: String,
    client: reqwest::Client,
}

impl Api {
    async fn submit(&self, settings: &[String]) -> JobView {
        let mut request = self
            .client
            .post(format!("{}/jobs", self.base))
            .bearer_auth(&self.token)
            .header("content-type", "application/toml")
            .body(scene_text());
        for o in settings {
            request = request.header("x-grainflow-override", o);
        }
        let response = request.send().await.unwrap();
        assert_eq!(response.status(), 201);
        response.json().await.unwrap()
    }

    async fn job(&self, id: &str) -> JobView {
        let url = format!("{}/jobs/{id}", self.base);
        self.client.get(url).bearer_auth(&self.token).send().await.unwrap().json().await.unwrap()
    }

    async fn wait(&self, id: &str, what: &str, done: impl Fn(&JobView) -> bool) -> JobView {
        let start = Instant::now();
        loop {
            let job = self.job(id).await;
            if done(&job) {
                return job;
            }
            assert!(start.elapsed() < Duration::from_secs(300), "timed out waiting for {what}: {job:?}");
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }

    /// The text of the result file `path` below `results/files/`.
    async fn file_text(&self, id: &str, path: &str) -> String {
        result_file_text(&self.client, &self.base, id, path, Some(&self.token)).await
    }

    async fn file_status(&self, id: &str, path: &str) -> u16 {
        let url = format!("{}/jobs/{id}/results/{path}", self.base);
        self.client.get(url).bearer_auth(&self.token).send().await.unwrap().status().as_u16()
    }
}

/// The Slurm job of a job's current attempt, once `sbatch` has answered.
async fn slurm_id(store: &Store, id: &str) -> String {
    let start = Instant::now();
    loop {
        if let Some(s) = store.slurm_job_id(id).await.unwrap()
            && s != "submitting"
        {
            return s;
        }
        assert!(start.elapsed() < Duration::from_secs(120), "job {id} never reached Slurm");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// Waits until the Slurm job runs and its solver reports progress.
async fn wait_running(api: &Api, id: &str) -> JobView {
    api.wait(id, "progress", |j| j.state == JobState::Running && j.progress.step > 0).await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn slurm_executor_on_a_one_node_cluster() {
    let Some(db) = TestDb::new(Backend::Postgres).await else {
        return;
    };
    let (Some(()), Some(cli)) = (slurm_ready(), grainflow_cli()) else {
        return;
    };
    let store = Store::connect(&db.url).await.unwrap();
    let token = grainflow_server::admin::add_user(&store, "alice", false).await.unwrap();
    let data = TempDir::new();
    let cli_text = cli.display().to_string();
    let worker_env = [
        ("GRAINFLOW_WORKERS", "3"),
        ("GRAINFLOW_LEASE_MS", "3000"),
        ("GRAINFLOW_SLURM_POLL_MS", "300"),
        ("GRAINFLOW_QUOTA_RUNNING", "10"),
    ];
    let worker_args = ["--executor", "slurm", "--slurm-grainflow", &cli_text, "--slurm-sbatch-arg=--mem=200M"];
    let api_process = Process::start("api", &db.url, &data);
    let mut worker = Process::start_with("worker", &db.url, &data, &worker_env, &worker_args);
    let api = Api { base: api_process.base.clone(), token, client: reqwest::Client::new() };
    // Long enough (about 2 s of wall time in release) that the run sees its watcher and the
    // API's relay polls its live files several times before it ends: at 0.1 s simulated
    // (0.2 s of wall time) the only progress that reached the API was sometimes the last.
    let quick = if cfg!(debug_assertions) { overrides(0.2) } else { overrides(1.0) };
    let long = overrides(5.0);
    // Long enough to outlive the kill in steps 3 and 4: at 0.4 s simulated (2.5 s of wall
    // time on an idle machine) a job once ran to success between being seen running and
    // the scancel taking effect.
    let medium = if cfg!(debug_assertions) { overrides(0.15) } else { overrides(1.5) };

    // 1. Watched live through the API process while Slurm runs it.
    let watched = api.submit(&quick).await;
    let url = format!("{}/jobs/{}/stream?token={}", api.base.replace("http://", "ws://"), watched.id, api.token);
    let seen = watch(url, Duration::from_secs(240)).await;
    let done = seen.final_job.clone().expect("final message");
    assert_eq!(done.state, JobState::Succeeded, "{done:?}");
    assert!(
        seen.messages.iter().any(|m| matches!(m, StreamMessage::Progress { progress } if progress.fraction < 1.0)),
        "progress of the Slurm job reached the API's websocket: {:?}",
        seen.messages
    );
    assert!(seen.frames_before_final >= 1, "frames of the Slurm job reached the API's websocket");
    assert!(
        crate::common::probes_while_running(&seen.messages),
        "probe rows of the Slurm job (its `grainflow run --live` writes probes.json) reached the API's websocket while it ran"
    );
    assert_eq!(api.file_status(&watched.id, "files/manifest.json").await, 200);
    assert_eq!(api.file_status(&watched.id, "archive").await, 200);
    let done = api.job(&watched.id).await;
    assert_eq!(done.history.len(), 1, "{:?}", done.history);
    assert_eq!(done.history[0].outcome, "succeeded", "{:?}", done.history);

    // 2. Cancelled through the API: scancel, and the job ends cancelled.
    let cancelled = api.submit(&long).await;
    let cancelled_slurm = slurm_id(&store, &cancelled.id).await;
    wait_running(&api, &cancelled.id).await;
    let response = api
        .client
        .post(format!("{}/jobs/{}/cancel", api.base, cancelled.id))
        .bearer_auth(&api.token)
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), 200);
    let end = api.wait(&cancelled.id, "cancellation", |j| j.state.is_terminal()).await;
    assert_eq!(end.state, JobState::Cancelled, "{end:?}");
    assert_eq!(end.history.last().map(|a| a.outcome.as_str()), Some("cancelled"), "{:?}", end.history);
    assert!(!squeue_active(&cancelled_slurm), "the Slurm job {cancelled_slurm} is gone");

    // 3. Killed from outside (scancel by hand): the attempt is `killed`, the job re-queued
    //    (attempts remain) and run again to success.
    let killed = api.submit(&medium).await;
    let first_slurm = slurm_id(&store, &killed.id).await;
    wait_running(&api, &killed.id).await;
    let status = std::process::Command::new("scancel").arg(&first_slurm).status().unwrap();
    assert!(status.success());
    let end = api.wait(&killed.id, "the re-run", |j| j.state.is_terminal()).await;
    assert_eq!(end.state, JobState::Succeeded, "{end:?}");
    let outcomes: Vec<&str> = end.history.iter().map(|a| a.outcome.as_str()).collect();
    assert_eq!(outcomes, vec!["killed", "succeeded"], "{:?}", end.history);
    assert_eq!(end.attempts, 2);
    assert_eq!(api.file_status(&killed.id, "files/manifest.json").await, 200);
    let log = api.file_text(&killed.id, "log.txt").await;
    assert!(log.contains(&format!("as Slurm job {first_slurm}")), "{log}");
    assert_eq!(log.matches("submitted by worker").count(), 2, "{log}");

    // 4. The worker is SIGKILLed while its Slurm job runs; a new worker finds the job again,
    //    and it finishes as the same single attempt (never run twice).
    let survivor = api.submit(&medium).await;
    let survivor_slurm = slurm_id(&store, &survivor.id).await;
    wait_running(&api, &survivor.id).await;
    worker.child.kill().unwrap();
    worker.child.wait().unwrap();
    let _worker2 = Process::start_with("worker", &db.url, &data, &worker_env, &worker_args);
    let end = api.wait(&survivor.id, "the adopted job", |j| j.state.is_terminal()).await;
    assert_eq!(end.state, JobState::Succeeded, "{end:?}");
    assert_eq!(end.attempts, 1, "{end:?}");
    assert_eq!(end.history.len(), 1, "{:?}", end.history);
    assert_eq!(end.history[0].outcome, "succeeded");
    let log = api.file_text(&survivor.id, "log.txt").await;
    assert!(log.contains(&format!("took over Slurm job {survivor_slurm}")), "{log}");
    assert_eq!(api.file_status(&survivor.id, "files/manifest.json").await, 200);
    store.close().await;
}
