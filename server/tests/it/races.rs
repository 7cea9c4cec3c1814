//! Quotas and idempotency under real concurrency, on both backends: a burst of 40
//! submissions of one user never exceeds the queued quota; concurrent claims never exceed
//! a user's running quota; concurrent retries with one `Idempotency-Key` make one job.

use crate::as_user::*;
use crate::common::{Backend, TestDb, TestServer, overrides, scene_text};
use crate::on_both_backends;
use grainflow_api::{JobList, JobView};
use grainflow_server::Store;
use grainflow_server::store::NewJob;
use grainflow_server::store::jobs::JobExtras;

async fn burst_never_exceeds_the_queued_quota(backend: Backend) {
    let Some(db) = TestDb::new(backend).await else {
        return;
    };
    let mut config = db.config();
    config.workers = 0;
    config.max_concurrent_validations = 8;
    let server = TestServer::start(config).await;
    let alice = user(&db, "alice", false).await;
    exec(&db, "UPDATE users SET max_queued = 5 WHERE name = 'alice'").await;
    let sets = overrides(0.02);
    let statuses = futures_util::future::join_all((0..40).map(|_| submit_as(&server, &alice, "", &sets))).await;
    let accepted = statuses.iter().filter(|r| r.status() == 201).count();
    let refused = statuses.iter().filter(|r| r.status() == 429).count();
    assert_eq!((accepted, refused), (5, 35), "{:?}", statuses.iter().map(|r| r.status()).collect::<Vec<_>>());
    let list: JobList = get_as(&server, &alice, "/jobs").await.json().await.unwrap();
    assert_eq!(list.total, 5);
    server.stop().await;
}
on_both_backends!(burst_never_exceeds_the_queued_quota);

async fn concurrent_claims_keep_the_running_quota(backend: Backend) {
    let Some(db) = TestDb::new(backend).await else {
        return;
    };
    let store = Store::connect(&db.url).await.unwrap();
    store.add_user("bob", false, 0).await.unwrap();
    exec(&db, "UPDATE users SET max_running = 3 WHERE name = 'bob'").await;
    for n in 0..20 {
        let job = NewJob {
            id: format!("bob-{n:02}"),
            owner: "bob".into(),
            scene_name: "s".into(),
            scene_sha256: "x".into(),
            scene_json: "{}".into(),
            submitted_at_ms: n,
            max_attempts: 3,
        };
        store.insert_with(&job, &JobExtras::default()).await.unwrap();
    }
    let claims = (0..16).map(|n| {
        let store = store.clone();
        tokio::spawn(async move {
            let token = format!("t{n}");
            store.claim_fair(&format!("w{n}"), &token, 100, 60_000, 100).await.unwrap().map(|j| j.id)
        })
    });
    let claimed: Vec<String> =
        futures_util::future::join_all(claims).await.into_iter().filter_map(|c| c.unwrap()).collect();
    assert_eq!(claimed.len(), 3, "{claimed:?}");
    assert_eq!(store.usage("bob").await.unwrap().running, 3);
    store.close().await;
}
on_both_backends!(concurrent_claims_keep_the_running_quota);

async fn idempotency_key_makes_one_job(backend: Backend) {
    let Some(db) = TestDb::new(backend).await else {
        return;
    };
    let mut config = db.config();
    config.workers = 0;
    config.max_concurrent_validations = 8;
    let server = TestServer::start(config).await;
    let alice = user(&db, "alice", false).await;
    let post = |key: &'static str, end_s: f64| {
        let mut request = server
            .client
            .post(server.url("/jobs"))
            .bearer_auth(&alice)
            .header("content-type", "application/toml")
            .header("idempotency-key", key)
            .body(scene_text());
        for o in overrides(end_s) {
            request = request.header("x-grainflow-override", o);
        }
        request.send()
    };
    let responses = futures_util::future::join_all((0..10).map(|_| post("retry-1", 0.02))).await;
    let mut ids = Vec::new();
    let mut created = 0;
    for response in responses {
        let response = response.unwrap();
        let status = response.status().as_u16();
        assert!(status == 201 || status == 200, "{status}");
        created += usize::from(status == 201);
        ids.push(response.json::<JobView>().await.unwrap().id);
    }
    assert_eq!(created, 1, "one submission made the job, the others got it back");
    assert!(ids.iter().all(|id| *id == ids[0]), "{ids:?}");
    let again = post("retry-1", 0.02).await.unwrap();
    assert_eq!(again.status(), 200);
    assert_eq!(again.json::<JobView>().await.unwrap().id, ids[0]);
    let other_scene = post("retry-1", 0.03).await.unwrap();
    assert_eq!(other_scene.status(), 409, "the key names another scene");
    assert_eq!(post("retry-2", 0.02).await.unwrap().status(), 201, "a new key is a new job");
    let list: JobList = get_as(&server, &alice, "/jobs").await.json().await.unwrap();
    assert_eq!(list.total, 2);
    server.stop().await;
}
on_both_backends!(idempotency_key_makes_one_job);
