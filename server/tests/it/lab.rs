//! The shared lab server: tokens (401), isolation (another user's job, stream and files
//! are 404), admin powers, quota and rate refusals, fair-share claiming with priority,
//! reuse hit and miss, a six-point sweep, and the worker role refused on SQLite.

use crate::common::{Backend, TestDb, TestServer, overrides, scene_text};
use crate::on_both_backends;
use grainflow_api::{ErrorBody, JobList, JobState, JobView, ResultsView, SweepAxis, SweepRequest, SweepView};
use grainflow_server::Store;
use grainflow_server::store::NewJob;
use grainflow_server::store::lab::JobExtras;
use std::time::{Duration, Instant};

async fn user(db: &TestDb, name: &str, admin: bool) -> String {
    let store = Store::connect(&db.url).await.unwrap();
    let token = grainflow_server::admin::add_user(&store, name, admin).await.unwrap();
    store.close().await;
    token
}

async fn exec(db: &TestDb, sql: &str) {
    let store = Store::connect(&db.url).await.unwrap();
    match &store {
        Store::Sqlite(pool) => sqlx::query(sqlx::AssertSqlSafe(sql.to_string())).execute(pool).await.map(|_| ()),
        Store::Postgres(pool) => sqlx::query(sqlx::AssertSqlSafe(sql.to_string())).execute(pool).await.map(|_| ()),
    }
    .unwrap();
    store.close().await;
}

async fn submit_as(server: &TestServer, token: &str, query: &str, sets: &[String]) -> reqwest::Response {
    let mut request = server
        .client
        .post(server.url(&format!("/jobs{query}")))
        .bearer_auth(token)
        .header("content-type", "application/toml")
        .body(scene_text());
    for o in sets {
        request = request.header("x-grainflow-override", o);
    }
    request.send().await.unwrap()
}

async fn get_as(server: &TestServer, token: &str, path: &str) -> reqwest::Response {
    server.client.get(server.url(path)).bearer_auth(token).send().await.unwrap()
}

async fn error_of(response: reqwest::Response) -> ErrorBody {
    response.json().await.unwrap()
}

async fn wait_done(server: &TestServer, token: &str, id: &str) -> JobView {
    let start = Instant::now();
    loop {
        let job: JobView = get_as(server, token, &format!("/jobs/{id}")).await.json().await.unwrap();
        if job.state.is_terminal() {
            return job;
        }
        assert!(start.elapsed() < Duration::from_secs(120), "never finished: {job:?}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

async fn tokens_and_isolation(backend: Backend) {
    let Some(db) = TestDb::new(backend).await else {
        return;
    };
    let server = TestServer::start(db.config()).await;
    // No users on loopback: open.
    assert_eq!(server.client.get(server.url("/jobs")).send().await.unwrap().status(), 200);
    let alice = user(&db, "alice", false).await;
    let bob = user(&db, "bob", false).await;
    let boss = user(&db, "boss", true).await;
    assert!(alice.len() >= 3 + 32, "at least 128 bits of hex: {alice}");

    // Users exist: no token or a wrong one is 401 in the error format; health stays open.
    let none = server.client.get(server.url("/jobs")).send().await.unwrap();
    assert_eq!(none.status(), 401);
    assert!(none.headers().contains_key("www-authenticate"));
    assert_eq!(error_of(none).await.error.code, "unauthorized");
    let anon_submit = server.submit_raw(scene_text(), "application/toml", &overrides(0.02)).await;
    assert_eq!(anon_submit.status(), 401);
    assert_eq!(get_as(&server, "gf_wrong", "/jobs").await.status(), 401);
    assert_eq!(server.client.get(server.url("/health")).send().await.unwrap().status(), 200);
    let doc: serde_json::Value =
        server.client.get(server.url("/openapi.json")).send().await.unwrap().json().await.unwrap();
    for path in ["/sweeps", "/sweeps/{id}", "/me", "/admin/users", "/admin/users/{name}/quota"] {
        assert!(doc["paths"][path].is_object(), "openapi covers {path}");
    }
    assert!(doc["components"]["securitySchemes"]["bearer"].is_object());

    let response = submit_as(&server, &alice, "", &overrides(0.02)).await;
    assert_eq!(response.status(), 201);
    let job: JobView = response.json().await.unwrap();
    assert_eq!(job.owner, "alice");

    // Alice watches her own job through `?token=` (browsers) and downloads its files.
    let seen =
        crate::common::watch(format!("{}?token={alice}", server.ws_url(&job.id)), Duration::from_secs(120)).await;
    assert_eq!(seen.final_job.expect("final").state, JobState::Succeeded);
    assert_eq!(get_as(&server, &alice, &format!("/jobs/{}/results/files/manifest.json", job.id)).await.status(), 200);
    let shown: JobView = get_as(&server, &alice, &format!("/jobs/{}", job.id)).await.json().await.unwrap();
    assert_eq!(shown.history.len(), 1);
    assert_eq!(shown.history[0].outcome, "succeeded");

    // Bob: 404 on the job, its stream, its files; his list is empty.
    for path in [
        format!("/jobs/{}", job.id),
        format!("/jobs/{}/results", job.id),
        format!("/jobs/{}/results/files/manifest.json", job.id),
        format!("/jobs/{}/results/archive", job.id),
    ] {
        let response = get_as(&server, &bob, &path).await;
        assert_eq!(response.status(), 404, "{path}");
        assert_eq!(error_of(response).await.error.code, "not_found");
    }
    match tokio_tungstenite::connect_async(format!("{}?token={bob}", server.ws_url(&job.id))).await {
        Err(tokio_tungstenite::tungstenite::Error::Http(response)) => assert_eq!(response.status(), 404),
        other => panic!("bob's websocket must be refused with 404: {:?}", other.map(|_| ())),
    }
    let cancel =
        server.client.post(server.url(&format!("/jobs/{}/cancel", job.id))).bearer_auth(&bob).send().await.unwrap();
    assert_eq!(cancel.status(), 404);
    let list: JobList = get_as(&server, &bob, "/jobs").await.json().await.unwrap();
    assert_eq!(list.total, 0);
    let list: JobList = get_as(&server, &boss, "/jobs").await.json().await.unwrap();
    assert_eq!(list.total, 1);

    // The admin sees and cancels anyone's job; admin endpoints refuse users with 403.
    let long = submit_as(&server, &alice, "", &overrides(5.0)).await.json::<JobView>().await.unwrap();
    let cancel =
        server.client.post(server.url(&format!("/jobs/{}/cancel", long.id))).bearer_auth(&boss).send().await.unwrap();
    assert_eq!(cancel.status(), 200);
    assert_eq!(wait_done(&server, &alice, &long.id).await.state, JobState::Cancelled);
    let forbidden = get_as(&server, &alice, "/admin/users").await;
    assert_eq!(forbidden.status(), 403);
    assert_eq!(error_of(forbidden).await.error.code, "forbidden");
    assert_eq!(get_as(&server, &boss, "/admin/users").await.status(), 200);
    let me: serde_json::Value = get_as(&server, &alice, "/me").await.json().await.unwrap();
    assert_eq!(me["name"], "alice");

    // A revoked token is 401.
    let store = Store::connect(&db.url).await.unwrap();
    assert_eq!(store.revoke_tokens(None, Some("bob"), 0).await.unwrap(), 1);
    store.close().await;
    assert_eq!(get_as(&server, &bob, "/jobs").await.status(), 401);
    server.stop().await;
}
on_both_backends!(tokens_and_isolation);

async fn quotas_and_rate_limit(backend: Backend) {
    let Some(db) = TestDb::new(backend).await else {
        return;
    };
    let mut config = db.config();
    config.workers = 0;
    config.submit_burst = 6;
    config.submit_rate_per_s = 0.001;
    config.max_particles = 200;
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

    // The hard particle limit (413): the scene at a finer resolution (~1000 particles).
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

async fn reuse_hit_and_miss(backend: Backend) {
    let Some(db) = TestDb::new(backend).await else {
        return;
    };
    let server = TestServer::start(db.config()).await;
    let alice = user(&db, "alice", false).await;
    let bob = user(&db, "bob", false).await;
    let first: JobView = submit_as(&server, &alice, "", &overrides(0.02)).await.json().await.unwrap();
    assert_eq!(wait_done(&server, &alice, &first.id).await.state, JobState::Succeeded);

    // Hit: finished at once, marked, with the earlier job's files.
    let response = submit_as(&server, &alice, "?reuse=true", &overrides(0.02)).await;
    assert_eq!(response.status(), 201);
    let hit: JobView = response.json().await.unwrap();
    assert_eq!(hit.state, JobState::Succeeded);
    assert_eq!(hit.reused_from.as_deref(), Some(first.id.as_str()));
    let results: ResultsView =
        get_as(&server, &alice, &format!("/jobs/{}/results", hit.id)).await.json().await.unwrap();
    assert_eq!(results.manifest.unwrap()["status"], "succeeded");

    // Misses: a different scene; no reuse asked; another user's identical scene.
    let other: JobView = submit_as(&server, &alice, "?reuse=true", &overrides(0.025)).await.json().await.unwrap();
    assert_eq!(other.reused_from, None);
    assert_ne!(other.state, JobState::Succeeded);
    let plain: JobView = submit_as(&server, &alice, "", &overrides(0.02)).await.json().await.unwrap();
    assert_eq!(plain.reused_from, None);
    let bobs: JobView = submit_as(&server, &bob, "?reuse=true", &overrides(0.02)).await.json().await.unwrap();
    assert_eq!(bobs.reused_from, None);
    for id in [&other.id, &plain.id] {
        wait_done(&server, &alice, id).await;
    }
    wait_done(&server, &bob, &bobs.id).await;

    // A failed job is never reused.
    exec(&db, &format!("UPDATE jobs SET state = 'failed' WHERE id = '{}'", other.id)).await;
    let again: JobView = submit_as(&server, &alice, "?reuse=true", &overrides(0.025)).await.json().await.unwrap();
    assert_eq!(again.reused_from, None);
    assert_ne!(again.state, JobState::Succeeded);
    wait_done(&server, &alice, &again.id).await;

    // Stored result bytes: over the limit, the next submission is refused.
    let store = Store::connect(&db.url).await.unwrap();
    let mut row = store.user("alice").await.unwrap().unwrap();
    row.max_result_bytes = Some(1);
    assert!(store.set_quota("alice", &row).await.unwrap());
    store.close().await;
    let refused = submit_as(&server, &alice, "", &overrides(0.02)).await;
    assert_eq!(refused.status(), 429);
    let message = error_of(refused).await.error.message;
    assert!(message.contains("stored result bytes") && message.contains("limit 1, current"), "{message}");
    server.stop().await;
}
on_both_backends!(reuse_hit_and_miss);

#[tokio::test]
async fn admin_commands_print_token_once() {
    let data = crate::common::TempDir::new();
    let admin = |args: &[&str]| {
        let output = std::process::Command::new(env!("CARGO_BIN_EXE_grainflow-server"))
            .env("GRAINFLOW_DATA_DIR", data.path())
            .env_remove("DATABASE_URL")
            .arg("admin")
            .args(args)
            .output()
            .unwrap();
        (output.status.success(), String::from_utf8_lossy(&output.stdout).trim().to_string())
    };
    let (ok, token) = admin(&["user", "add", "alice"]);
    assert!(ok);
    assert!(token.starts_with("gf_") && token.len() == 67, "stdout is the token alone: {token}");
    assert!(!admin(&["user", "add", "alice"]).0, "a user is added once");
    let (ok, list) = admin(&["user", "list"]);
    assert!(ok && list.contains("alice") && list.contains(&token[..11]) && !list.contains(&token), "{list}");
    let (ok, _) = admin(&["user", "set-quota", "alice", "--max-queued", "7"]);
    assert!(ok);
    let (ok, out) = admin(&["token", "revoke", &token[..11]]);
    assert!(ok && out.contains("revoked 1"), "{out}");
    let url = format!("sqlite://{}", data.path().join("grainflow.db").display());
    let store = Store::connect(&url).await.unwrap();
    let hash = grainflow_server::auth::token_hash(&token);
    assert!(store.user_by_token(&hash).await.unwrap().is_none(), "revoked");
    assert_eq!(store.user("alice").await.unwrap().unwrap().max_queued, Some(7));
    store.close().await;
}

async fn six_point_sweep(backend: Backend) {
    let Some(db) = TestDb::new(backend).await else {
        return;
    };
    let mut config = db.config();
    config.workers = 2;
    let server = TestServer::start(config).await;
    let alice = user(&db, "alice", false).await;
    let bob = user(&db, "bob", false).await;
    let request = SweepRequest {
        scene: scene_text(),
        overrides: vec!["output.snapshot_interval_s=0.01".into()],
        grid: vec![
            SweepAxis { key: "time.end_s".into(), values: vec![0.01.into(), 0.02.into()] },
            SweepAxis {
                key: "numerics.particle_spacing_m".into(),
                values: vec![0.005.into(), 0.0055.into(), 0.006.into()],
            },
        ],
        ..Default::default()
    };
    let response = server.client.post(server.url("/sweeps")).bearer_auth(&alice).json(&request).send().await.unwrap();
    assert_eq!(response.status(), 201, "{}", response.text().await.unwrap());
    let sweep: SweepView = response.json().await.unwrap();
    assert_eq!(sweep.points.len(), 6);
    assert_eq!(sweep.keys, ["time.end_s", "numerics.particle_spacing_m"]);
    assert_eq!(sweep.points[4].values["time.end_s"], 0.02);
    assert_eq!(sweep.points[4].values["numerics.particle_spacing_m"], 0.0055);

    let start = Instant::now();
    let done = loop {
        let view: SweepView = get_as(&server, &alice, &format!("/sweeps/{}", sweep.id)).await.json().await.unwrap();
        if view.done {
            break view;
        }
        assert!(start.elapsed() < Duration::from_secs(300), "sweep never finished: {view:?}");
        tokio::time::sleep(Duration::from_millis(200)).await;
    };
    assert_eq!(done.counts.get("succeeded"), Some(&6), "{done:?}");
    for point in &done.points {
        let f = &point.figures;
        assert!(f.wall_time_s.unwrap() > 0.0, "{point:?}");
        assert!(f.particle_steps_per_second.unwrap() > 0.0, "{point:?}");
        assert!(f.max_speed_m_s.is_some(), "{point:?}");
        assert!(f.runout_m.unwrap() > 0.0, "{point:?}");
    }
    // Finer spacing, more particles.
    assert!(done.points[0].figures.particles > done.points[2].figures.particles);
    assert_eq!(get_as(&server, &bob, &format!("/sweeps/{}", sweep.id)).await.status(), 404);
    let mine: Vec<SweepView> = get_as(&server, &alice, "/sweeps").await.json().await.unwrap();
    assert_eq!(mine.len(), 1);

    // An invalid point refuses the whole sweep: nothing is queued.
    let mut bad = request.clone();
    bad.grid = vec![SweepAxis { key: "time.end_s".into(), values: vec![0.01.into(), (-1.0).into()] }];
    let refused = server.client.post(server.url("/sweeps")).bearer_auth(&alice).json(&bad).send().await.unwrap();
    assert_eq!(refused.status(), 422);
    let list: JobList = get_as(&server, &alice, "/jobs").await.json().await.unwrap();
    assert_eq!(list.total, 6);
    server.stop().await;
}
on_both_backends!(six_point_sweep);

#[tokio::test]
async fn worker_role_on_sqlite_is_an_error() {
    let db = TestDb::new(Backend::Sqlite).await.unwrap();
    let mut config = db.config();
    config.role = grainflow_server::config::Role::Worker;
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let error = grainflow_server::start(config, listener).await.err().expect("refused");
    assert!(error.to_string().contains("PostgreSQL"), "{error}");
}
