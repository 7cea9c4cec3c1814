//! Load: 20 concurrent submissions and 10 concurrent websocket watchers.

use crate::common::{Backend, TestDb, TestServer, watch};
use crate::on_both_backends;
use grainflow_api::JobState;
use std::sync::Arc;
use std::time::Duration;

async fn twenty_jobs_ten_watchers(backend: Backend) {
    let Some(db) = TestDb::new(backend).await else {
        return;
    };
    let mut config = db.config();
    config.workers = 2;
    let server = Arc::new(TestServer::start(config).await);

    let submissions: Vec<_> = (0..20)
        .map(|_| {
            let server = server.clone();
            tokio::spawn(async move { server.submit(0.02).await })
        })
        .collect();
    let mut jobs = Vec::new();
    for s in submissions {
        jobs.push(s.await.unwrap());
    }
    let watchers: Vec<_> = jobs
        .iter()
        .step_by(2)
        .map(|job| tokio::spawn(watch(server.ws_url(&job.id), Duration::from_secs(180))))
        .collect();
    assert_eq!(watchers.len(), 10);
    for w in watchers {
        let seen = w.await.unwrap();
        let last = seen.final_job.expect("watcher sees the final state");
        assert_eq!(last.state, JobState::Succeeded);
    }
    for job in &jobs {
        let done = server.wait_terminal(&job.id, Duration::from_secs(180)).await;
        assert_eq!(done.state, JobState::Succeeded);
        assert_eq!(done.attempts, 1);
    }
    if let Ok(server) = Arc::try_unwrap(server) {
        server.stop().await;
    }
}
on_both_backends!(twenty_jobs_ten_watchers);

/// A watcher that never reads (its socket buffers fill with frames) does not hold back
/// the solver: the job finishes, and a second, reading watcher sees the final state.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stalled_watcher_does_not_slow_the_solver() {
    let db = TestDb::new(Backend::Sqlite).await.unwrap();
    let mut config = db.config();
    config.frame_interval_ms = 1;
    let server = TestServer::start(config).await;
    let job = server.submit(0.05).await;
    let (stalled, _) = tokio_tungstenite::connect_async(server.ws_url(&job.id).as_str()).await.unwrap();
    let reading = tokio::spawn(watch(server.ws_url(&job.id), Duration::from_secs(60)));
    let done = server.wait_terminal(&job.id, Duration::from_secs(60)).await;
    assert_eq!(done.state, JobState::Succeeded);
    let seen = reading.await.unwrap();
    assert_eq!(seen.final_job.unwrap().state, JobState::Succeeded);
    drop(stalled);
    server.stop().await;
}
