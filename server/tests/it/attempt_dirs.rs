//! A stalled worker cannot spoil a result: on PostgreSQL with two server processes, the
//! worker running a job is stopped (SIGSTOP) past its lease, the other one finishes the
//! job, and the first is resumed (SIGCONT): the published result stays the finished one.

use crate::common::{Backend, TempDir, TestDb, scene_text};
use crate::process::ServerProcess;
use grainflow_api::{JobState, JobView};
use std::time::{Duration, Instant};

async fn job(client: &reqwest::Client, server: &ServerProcess, id: &str) -> JobView {
    client.get(server.url(&format!("/jobs/{id}"))).send().await.unwrap().json().await.unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stopped_worker_cannot_overwrite_a_finished_result() {
    let Some(db) = TestDb::new(Backend::Postgres).await else {
        return;
    };
    let data = TempDir::new();
    let env = [("GRAINFLOW_WORKERS", "1"), ("GRAINFLOW_LEASE_MS", "1000")];
    let a = ServerProcess::start(data.path(), Some(&db.url), &env);
    let b = ServerProcess::start(data.path(), Some(&db.url), &env);
    let client = reqwest::Client::new();
    // A few seconds of solver time in either profile.
    let end_s = if cfg!(debug_assertions) { "0.12" } else { "0.25" };
    let mut request = client.post(a.url("/jobs")).header("content-type", "application/toml").body(scene_text());
    for o in [
        format!("time.end_s={end_s}"),
        "numerics.particle_spacing_m=0.005".into(),
        "output.snapshot_interval_s=0.01".into(),
    ] {
        request = request.header("x-grainflow-override", o);
    }
    let id = request.send().await.unwrap().json::<JobView>().await.unwrap().id;

    // Stop whichever process runs it, once it has made progress.
    let start = Instant::now();
    let (stopped, other) = loop {
        let now = job(&client, &a, &id).await;
        if now.progress.step > 0 && now.state == JobState::Running {
            let worker = now.history.last().map(|h| h.worker.clone()).unwrap_or_default();
            break if worker.starts_with(&a.worker_prefix()) { (a, b) } else { (b, a) };
        }
        assert!(start.elapsed() < Duration::from_secs(60), "never ran: {now:?}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    stopped.signal(libc::SIGSTOP);

    // The other process takes the job over after the lease and finishes it.
    let done = loop {
        let now = job(&client, &other, &id).await;
        if now.state.is_terminal() {
            break now;
        }
        assert!(start.elapsed() < Duration::from_secs(120), "never finished: {now:?}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    assert_eq!(done.state, JobState::Succeeded, "{done:?}");
    assert_eq!(done.attempts, 2, "{done:?}");
    let manifest_path = data.path().join("jobs").join(&id).join("manifest.json");
    let before = std::fs::read_to_string(&manifest_path).unwrap();
    assert!(before.contains("\"succeeded\""), "{before}");

    // Resumed, the stale attempt finds its lease gone and stops; it ends as `lost`.
    stopped.signal(libc::SIGCONT);
    let start = Instant::now();
    loop {
        let now = job(&client, &other, &id).await;
        if now.history.first().is_some_and(|h| h.outcome == "lost" && h.ended_at.is_some()) {
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(60), "the stale attempt never ended: {:?}", now.history);
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let after = std::fs::read_to_string(&manifest_path).unwrap();
    assert_eq!(after, before, "the stale attempt changed the published manifest");
    let listed: serde_json::Value =
        client.get(other.url(&format!("/jobs/{id}/results"))).send().await.unwrap().json().await.unwrap();
    assert_eq!(listed["manifest"]["status"], "succeeded", "{listed}");
    let log = std::fs::read_to_string(data.path().join("jobs").join(&id).join("log.txt")).unwrap();
    assert_eq!(log.matches("finished: succeeded").count(), 1, "{log}");
    assert!(!log.contains("finished: cancelled"), "{log}");
    let now = job(&client, &other, &id).await;
    assert_eq!(now.state, JobState::Succeeded);
}
