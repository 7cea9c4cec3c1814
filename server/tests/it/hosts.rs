//! The lab server across processes, with several services in one test on one database and data directory: live views from the first step and through an API process that runs no job, and rate limits and running quotas that hold across processes.

use crate::common::{Backend, TestDb, TestServer, overrides, scene_text, watch};
use crate::on_both_backends;
use grainflow_api::{JobState, JobView, StreamMessage};
use grainflow_server::Store;
use grainflow_server::config::Role;
use grainflow_server::store::users::UserRow;
use std::time::{Duration, Instant};

/// Overrides for a job whose only frames are the initial and the final state: no
/// snapshots between, and live frames at most once a minute.
fn two_frames_only(end_s: f64) -> Vec<String> {
    let mut o = overrides(end_s);
    o.retain(|s| !s.starts_with("output.snapshot_interval_s"));
    o.push(format!("output.snapshot_interval_s={end_s}"));
    o
}

async fn submit_as(server: &TestServer, token: Option<&str>, settings: &[String]) -> reqwest::Response {
    let mut request =
        server.client.post(server.url("/jobs")).header("content-type", "application/toml").body(scene_text());
    if let Some(token) = token {
        request = request.bearer_auth(token);
    }
    for o in settings {
        request = request.header("x-grainflow-override", o);
    }
    request.send().await.unwrap()
}

/// A watcher that connects while the job runs gets the initial state's frame at once,
/// not only at the next snapshot (there is none before the end here).
async fn late_watcher_gets_the_initial_frame(backend: Backend) {
    let Some(db) = TestDb::new(backend).await else {
        return;
    };
    let mut config = db.config();
    config.frame_interval_ms = 60_000;
    let server = TestServer::start(config).await;
    let end_s = if cfg!(debug_assertions) { 0.1 } else { 0.3 };
    let response = server.submit_raw(scene_text(), "application/toml", &two_frames_only(end_s)).await;
    assert_eq!(response.status(), 201);
    let job: JobView = response.json().await.unwrap();
    server.wait_for(&job.id, Duration::from_secs(60), |j| j.state == JobState::Running).await;
    let seen = watch(server.ws_url(&job.id), Duration::from_secs(120)).await;
    assert_eq!(seen.final_job.map(|j| j.state), Some(JobState::Succeeded));
    assert!(seen.frames_before_final >= 1, "a frame before the end: {:?}", seen.frame_steps);
    assert_eq!(seen.frame_steps[0], 0, "the first frame is the initial state: {:?}", seen.frame_steps);
    server.stop().await;
}
on_both_backends!(late_watcher_gets_the_initial_frame);

/// An API service and a worker service (two processes' worth of state, one PostgreSQL and
/// one data directory): a watcher of the API service sees the worker's progress and frames,
/// the initial frame first.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn live_view_through_an_api_process() {
    let Some(db) = TestDb::new(Backend::Postgres).await else {
        return;
    };
    let mut api = db.config();
    api.role = Role::Api;
    let api = TestServer::start(api).await;
    let mut worker = db.config();
    worker.role = Role::Worker;
    worker.frame_interval_ms = 200;
    let worker = TestServer::start(worker).await;
    let end_s = if cfg!(debug_assertions) { 0.15 } else { 0.5 };
    let response = api.submit_raw(scene_text(), "application/toml", &two_frames_only(end_s)).await;
    assert_eq!(response.status(), 201);
    let job: JobView = response.json().await.unwrap();
    let seen = watch(api.ws_url(&job.id), Duration::from_secs(120)).await;
    assert_eq!(seen.final_job.as_ref().map(|j| j.state), Some(JobState::Succeeded), "{:?}", seen.messages);
    let progress: Vec<f64> = seen
        .messages
        .iter()
        .filter_map(|m| match m {
            StreamMessage::Progress { progress } => Some(progress.fraction),
            _ => None,
        })
        .collect();
    assert!(progress.iter().any(|f| *f < 1.0), "progress while running reached the API service: {progress:?}");
    assert!(progress.windows(2).all(|w| w[0] <= w[1]), "progress only moves forward: {progress:?}");
    assert!(seen.frames_before_final >= 2, "the initial frame and live ones: {:?}", seen.frame_steps);
    assert_eq!(seen.frame_steps[0], 0, "the initial state first: {:?}", seen.frame_steps);
    // How far behind the solver: arrival minus (claim time + solver wall time), an upper
    // bound (the solver starts after the claim). Printed, and held to the issue's ~1 s.
    let started = api.service.as_ref().unwrap().state.store.get(&job.id).await.unwrap().unwrap().started_at_ms.unwrap();
    let mut lags: Vec<i64> =
        seen.progress_at.iter().map(|(at, wall_s)| at - started - (wall_s * 1000.0) as i64).collect();
    lags.sort();
    let median = lags[lags.len() / 2];
    eprintln!(
        "live lag through the API service, ms (upper bound): median {median}, max {:?}, n {}",
        lags.last(),
        lags.len()
    );
    assert!(median <= 1000, "progress reaches the API service at most about 1 s behind: {lags:?}");
    worker.stop().await;
    api.stop().await;
}

/// Two API services share each token's submission bucket (it lives in the database).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn rate_limit_holds_across_api_processes() {
    let Some(db) = TestDb::new(Backend::Postgres).await else {
        return;
    };
    let store = Store::connect(&db.url).await.unwrap();
    let token = grainflow_server::admin::add_user(&store, "alice", false).await.unwrap();
    let other = grainflow_server::admin::add_user(&store, "bob", false).await.unwrap();
    store.close().await;
    let config = || {
        let mut c = db.config();
        c.role = Role::Api;
        c.submit_burst = 3;
        c.submit_rate_per_s = 0.01;
        c
    };
    let a = TestServer::start(config()).await;
    let b = TestServer::start(config()).await;
    let settings = overrides(0.01);
    let mut statuses = Vec::new();
    for server in [&a, &b, &a, &b] {
        statuses.push(submit_as(server, Some(&token), &settings).await.status().as_u16());
    }
    assert_eq!(statuses, vec![201, 201, 201, 429], "a burst of 3 across both processes");
    let refused = submit_as(&a, Some(&token), &settings).await;
    assert_eq!(refused.status(), 429);
    assert!(refused.headers().get("retry-after").is_some());
    let body: serde_json::Value = refused.json().await.unwrap();
    assert_eq!(body["error"]["code"], "rate_limited", "{body}");
    assert_eq!(submit_as(&b, Some(&other), &settings).await.status(), 201, "another token has its own bucket");
    a.stop().await;
    b.stop().await;
}

/// Two worker services with two worker tasks each never run more of one user's jobs at
/// once than the user's running-jobs quota.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn running_quota_holds_across_worker_processes() {
    let Some(db) = TestDb::new(Backend::Postgres).await else {
        return;
    };
    let store = Store::connect(&db.url).await.unwrap();
    let token = grainflow_server::admin::add_user(&store, "alice", false).await.unwrap();
    let quota = UserRow {
        name: "alice".into(),
        is_admin: false,
        created_at_ms: 0,
        max_running: Some(1),
        max_queued: None,
        max_particles: None,
        max_particle_steps: None,
        max_result_bytes: None,
    };
    assert!(store.set_quota("alice", &quota).await.unwrap());
    let mut api = db.config();
    api.role = Role::Api;
    let api = TestServer::start(api).await;
    let workers = {
        let mut w = Vec::new();
        for _ in 0..2 {
            let mut c = db.config();
            c.role = Role::Worker;
            c.workers = 2;
            w.push(TestServer::start(c).await);
        }
        w
    };
    let settings = overrides(if cfg!(debug_assertions) { 0.02 } else { 0.05 });
    let mut ids = Vec::new();
    for _ in 0..4 {
        let response = submit_as(&api, Some(&token), &settings).await;
        assert_eq!(response.status(), 201);
        ids.push(response.json::<JobView>().await.unwrap().id);
    }
    let start = Instant::now();
    let mut most = 0;
    loop {
        most = most.max(store.usage("alice").await.unwrap().running);
        let mut done = 0;
        for id in &ids {
            let row = store.get(id).await.unwrap().unwrap();
            if row.job_state().is_terminal() {
                assert_eq!(row.job_state(), JobState::Succeeded, "{row:?}");
                done += 1;
            }
        }
        if done == ids.len() {
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(180), "jobs never finished");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    assert_eq!(most, 1, "one of alice's jobs at a time across both worker processes");
    store.close().await;
    for w in workers {
        w.stop().await;
    }
    api.stop().await;
}
