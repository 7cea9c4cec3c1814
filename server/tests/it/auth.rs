//! Users and tokens: 401 without a token, isolation (another user's job, stream and
//! files are 404), admin powers, the `admin` commands, and the worker role refused on SQLite.

use crate::as_user::*;
use crate::common::{Backend, TestDb, TestServer, overrides, scene_text};
use crate::on_both_backends;
use grainflow_api::{JobList, JobState, JobView};
use grainflow_server::Store;
use std::time::Duration;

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

#[tokio::test]
async fn worker_role_on_sqlite_is_an_error() {
    let db = TestDb::new(Backend::Sqlite).await.unwrap();
    let mut config = db.config();
    config.role = grainflow_server::config::Role::Worker;
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let error = grainflow_server::start(config, listener).await.err().expect("refused");
    assert!(error.to_string().contains("PostgreSQL"), "{error}");
}

/// `admin user add` on a data directory that does not exist yet creates it (as the server
/// does), and the server it then serves needs that admin's token.
#[tokio::test]
async fn admin_user_add_creates_the_data_directory() {
    let parent = crate::common::TempDir::new();
    let data = parent.path().join("new").join("data");
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_grainflow-server"))
        .arg("--data-dir")
        .arg(&data)
        .env_remove("DATABASE_URL")
        .env_remove("GRAINFLOW_DATA_DIR")
        .args(["admin", "user", "add", "root", "--admin"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let token = String::from_utf8_lossy(&output.stdout).trim().to_string();
    assert!(token.starts_with("gf_"), "{token}");
    assert!(data.join("grainflow.db").is_file());
    let url = format!("sqlite://{}", data.join("grainflow.db").display());
    let store = Store::connect(&url).await.unwrap();
    let user = store.user("root").await.unwrap().unwrap();
    assert!(user.is_admin);
    store.close().await;
}

/// On an open local server nobody anonymous makes users or tokens, and after the attempt
/// local clients still need none.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn anonymous_callers_cannot_make_admins() {
    let db = TestDb::new(Backend::Sqlite).await.unwrap();
    let mut config = db.config();
    config.workers = 0;
    let server = TestServer::start(config).await;
    let response = server
        .client
        .post(server.url("/admin/users"))
        .json(&serde_json::json!({"name": "m", "admin": true}))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), 403);
    assert!(response.text().await.unwrap().contains("grainflow-server admin user add"));
    let response = server.client.post(server.url("/admin/users/m/tokens")).send().await.unwrap();
    assert_eq!(response.status(), 403);
    let store = Store::connect(&db.url).await.unwrap();
    assert_eq!(store.user_count().await.unwrap(), 0);
    store.close().await;
    assert_eq!(server.client.get(server.url("/jobs")).send().await.unwrap().status(), 200);
    server.stop().await;
}
