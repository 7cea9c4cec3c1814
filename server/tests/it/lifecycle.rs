//! Cancelling running and queued jobs, and deleting finished ones.

use crate::common::{Backend, TestDb, TestServer, watch};
use crate::on_both_backends;
use grainflow_api::{JobState, JobView, ResultsView};
use std::time::{Duration, Instant};

async fn cancel_running_job(backend: Backend) {
    let Some(db) = TestDb::new(backend).await else {
        return;
    };
    let server = TestServer::start(db.config()).await;
    let job = server.submit(5.0).await;
    server.wait_for(&job.id, Duration::from_secs(60), |j| j.state == JobState::Running && j.progress.step > 0).await;
    let watcher = tokio::spawn(watch(server.ws_url(&job.id), Duration::from_secs(30)));
    tokio::time::sleep(Duration::from_millis(200)).await;

    let asked = Instant::now();
    let response = server.client.post(server.url(&format!("/jobs/{}/cancel", job.id))).send().await.unwrap();
    assert_eq!(response.status(), 200);
    let view: JobView = response.json().await.unwrap();
    assert!(matches!(view.state, JobState::Cancelling | JobState::Cancelled));
    let done = server.wait_terminal(&job.id, Duration::from_secs(2)).await;
    assert!(asked.elapsed() < Duration::from_secs(2));
    assert_eq!(done.state, JobState::Cancelled, "{done:?}");
    assert!(done.progress.fraction < 1.0);

    let seen = watcher.await.unwrap();
    assert_eq!(seen.final_job.unwrap().state, JobState::Cancelled);

    let results: ResultsView =
        server.client.get(server.url(&format!("/jobs/{}/results", job.id))).send().await.unwrap().json().await.unwrap();
    assert_eq!(results.manifest.unwrap()["status"], "cancelled");
    assert!(results.files.iter().any(|f| f.path == "log.txt"));
    assert!(results.total_size_bytes > 0, "partial results are kept");

    // A finished job can be deleted, with its files.
    let dir = done.result_location.clone().unwrap();
    let response = server.client.delete(server.url(&format!("/jobs/{}", job.id))).send().await.unwrap();
    assert_eq!(response.status(), 204);
    assert!(!std::path::Path::new(&dir).exists());
    let response = server.client.get(server.url(&format!("/jobs/{}", job.id))).send().await.unwrap();
    assert_eq!(response.status(), 404);
    server.stop().await;
}
on_both_backends!(cancel_running_job);

async fn cancel_queued_and_refuse_deleting_running(backend: Backend) {
    let Some(db) = TestDb::new(backend).await else {
        return;
    };
    let server = TestServer::start(db.config()).await;
    let long = server.submit(5.0).await;
    let queued = server.submit(0.02).await;
    server.wait_for(&long.id, Duration::from_secs(60), |j| j.state == JobState::Running).await;
    let response = server.client.delete(server.url(&format!("/jobs/{}", long.id))).send().await.unwrap();
    assert_eq!(response.status(), 409);

    let view: JobView = server
        .client
        .post(server.url(&format!("/jobs/{}/cancel", queued.id)))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(view.state, JobState::Cancelled);
    assert_eq!(view.attempts, 0);
    server.client.post(server.url(&format!("/jobs/{}/cancel", long.id))).send().await.unwrap();
    let done = server.wait_terminal(&long.id, Duration::from_secs(2)).await;
    assert_eq!(done.state, JobState::Cancelled);
    server.stop().await;
}
on_both_backends!(cancel_queued_and_refuse_deleting_running);
