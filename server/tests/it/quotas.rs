//! Quotas and fair share: quota and rate refusals, fair-share claiming with priority.

use crate::as_user::*;
use crate::common::{Backend, TestDb, TestServer, overrides};
use crate::on_both_backends;
use grainflow_api::{JobList, JobState};
use grainflow_server::Store;
use grainflow_server::store::NewJob;
use grainflow_server::store::jobs::JobExtras;

async fn quotas_and_rate_limit(backend: Backend) {
    let Some(db) = TestDb::new(backend).await else {
        return;
    };
    let mut config = db.config();
    config.workers = 0;
    config.submit_burst = 6;
    config.submit_rate_per_s = 0.001;
    // Between the test scene's particles, walls and ghosts included, at l = 5 mm (~1100)
    // and at l = 2 mm (~7000).
    config.max_particles = 3000;
    let server = TestServer::start(config).await;
    let alice = user(&db, "alice", false).await;
    let carol = user(&db, "carol", false).await;
    let boss = user(&db, "boss", true).await;
    let set_quota = |quota: serde_json::Value| {
        let server = &server;
        let boss = boss.clone();
        async move {
            let response = server
                .client
                .put(server.url("/admin/users/alice/quota"))
                .bearer_auth(boss)
                .json(&quota)
                .send()
                .await
                .unwrap();
            assert_eq!(response.status(), 200);
        }
    };

    // Queued jobs: the third is refused with the limit and the current use.
    set_quota(serde_json::json!({"max_queued": 2})).await;
    for _ in 0..2 {
        assert_eq!(submit_as(&server, &alice, "", &overrides(0.02)).await.status(), 201);
    }
    let refused = submit_as(&server, &alice, "", &overrides(0.02)).await;
    assert_eq!(refused.status(), 429);
    let body = error_of(refused).await;
    assert_eq!(body.error.code, "quota_exceeded");
    assert!(body.error.message.contains("queued jobs: limit 2, current 2"), "{}", body.error.message);

    // Particles per job (403).
    set_quota(serde_json::json!({"max_particles": 10})).await;
    let refused = submit_as(&server, &alice, "", &overrides(0.02)).await;
    assert_eq!(refused.status(), 403);
    let body = error_of(refused).await;
    assert_eq!(body.error.code, "quota_exceeded");
    assert!(body.error.message.contains("particles per job: limit 10"), "{}", body.error.message);
    // Particle-steps per job (403).
    set_quota(serde_json::json!({"max_particle_steps": 1000})).await;
    let refused = submit_as(&server, &alice, "", &overrides(0.02)).await;
    assert_eq!(refused.status(), 403);
    assert!(error_of(refused).await.error.message.contains("particle-steps per job: limit 1000"));
    let list: JobList = get_as(&server, &alice, "/jobs").await.json().await.unwrap();
    assert_eq!(list.total, 2, "nothing queued by refused submissions");

    // The hard particle limit (413): the scene at a finer resolution.
    let too_big =
        submit_as(&server, &carol, "", &["time.end_s=0.02".to_string(), "numerics.particle_spacing_m=0.002".into()])
            .await;
    assert_eq!(too_big.status(), 413);
    assert_eq!(error_of(too_big).await.error.code, "scene_too_large");

    // Rate limit per token: carol has 5 submissions left of her burst of 6; alice's
    // bucket is her own.
    for _ in 0..5 {
        assert_eq!(submit_as(&server, &carol, "", &overrides(0.02)).await.status(), 201);
    }
    let limited = submit_as(&server, &carol, "", &overrides(0.02)).await;
    assert_eq!(limited.status(), 429);
    assert!(limited.headers().contains_key("retry-after"));
    assert_eq!(error_of(limited).await.error.code, "rate_limited");
    server.stop().await;
}
on_both_backends!(quotas_and_rate_limit);

async fn fair_share_claiming(backend: Backend) {
    let Some(db) = TestDb::new(backend).await else {
        return;
    };
    let store = Store::connect(&db.url).await.unwrap();
    let job = |id: String, owner: &str, at: i64| NewJob {
        id,
        owner: owner.to_string(),
        scene_name: "s".into(),
        scene_sha256: "x".into(),
        scene_json: "{}".into(),
        submitted_at_ms: at,
        max_attempts: 3,
    };
    // Users, so the running-jobs quota applies (jobs of non-users, the open server's, have none).
    for name in ["alice", "bob"] {
        store.add_user(name, false, 0).await.unwrap();
    }
    for n in 0..200 {
        let priority = if n == 150 { 5 } else { 0 };
        let extras = JobExtras { priority, ..Default::default() };
        store.insert_with(&job(format!("alice-{n:03}"), "alice", 1_000 + n), &extras).await.unwrap();
    }
    for n in 0..2 {
        store.insert(&job(format!("bob-{n}"), "bob", 5_000 + n)).await.unwrap();
    }
    let mut now = 10_000;
    let mut claim = async |max: i64| {
        now += 10;
        store.claim_fair("w", &format!("t{now}"), now, now + 60_000, max).await.unwrap().map(|j| j.id)
    };
    // Two at once: alice's priority job, then bob (fewer running), then by least recently served.
    assert_eq!(claim(100).await.as_deref(), Some("alice-150"));
    assert_eq!(claim(100).await.as_deref(), Some("bob-0"));
    assert_eq!(claim(100).await.as_deref(), Some("alice-000"));
    assert_eq!(claim(100).await.as_deref(), Some("bob-1"));
    assert_eq!(claim(100).await.as_deref(), Some("alice-001"));
    // The running-jobs quota: alice (3 running) and bob (done with his queue) get nothing more at 3.
    assert_eq!(claim(3).await, None);
    store.close().await;
}
on_both_backends!(fair_share_claiming);

async fn fair_share_one_worker(backend: Backend) {
    let Some(db) = TestDb::new(backend).await else {
        return;
    };
    // One worker, each job finished before the next claim: bob's jobs are not stuck
    // behind alice's queue.
    let store = Store::connect(&db.url).await.unwrap();
    for n in 0..20 {
        let id = format!("alice-{n:02}");
        let owner = if n >= 18 { "bob" } else { "alice" };
        let id = if n >= 18 { format!("bob-{n}") } else { id };
        let new = NewJob {
            id,
            owner: owner.into(),
            scene_name: "s".into(),
            scene_sha256: "x".into(),
            scene_json: "{}".into(),
            submitted_at_ms: n,
            max_attempts: 3,
        };
        store.insert(&new).await.unwrap();
    }
    let mut order = Vec::new();
    for k in 0..5 {
        let now = 1_000 + k;
        let token = format!("t{k}");
        let job = store.claim_fair("w", &token, now, now + 60_000, 4).await.unwrap().unwrap();
        let outcome = grainflow_server::store::Outcome {
            state: JobState::Succeeded,
            error: None,
            diagnosis_json: None,
            result_bytes: Some(0),
            progress: Default::default(),
        };
        assert!(store.finish(&job.id, &token, now, &outcome).await.unwrap());
        order.push(job.owner);
    }
    assert_eq!(order, ["alice", "bob", "alice", "bob", "alice"]);
    store.close().await;
}
on_both_backends!(fair_share_one_worker);
