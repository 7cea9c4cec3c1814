//! Helpers for tests with users: add a user, run SQL, submit and read with a token, wait.

use crate::common::{TestDb, TestServer, scene_text};
use grainflow_api::{ErrorBody, JobView};
use grainflow_server::Store;
use std::time::{Duration, Instant};

pub async fn user(db: &TestDb, name: &str, admin: bool) -> String {
    let store = Store::connect(&db.url).await.unwrap();
    let token = grainflow_server::admin::add_user(&store, name, admin).await.unwrap();
    store.close().await;
    token
}

pub async fn exec(db: &TestDb, sql: &str) {
    let store = Store::connect(&db.url).await.unwrap();
    match &store {
        Store::Sqlite(pool) => sqlx::query(sqlx::AssertSqlSafe(sql.to_string())).execute(pool).await.map(|_| ()),
        Store::Postgres(pool) => sqlx::query(sqlx::AssertSqlSafe(sql.to_string())).execute(pool).await.map(|_| ()),
    }
    .unwrap();
    store.close().await;
}

pub async fn submit_as(server: &TestServer, token: &str, query: &str, sets: &[String]) -> reqwest::Response {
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

pub async fn get_as(server: &TestServer, token: &str, path: &str) -> reqwest::Response {
    server.client.get(server.url(path)).bearer_auth(token).send().await.unwrap()
}

pub async fn error_of(response: reqwest::Response) -> ErrorBody {
    response.json().await.unwrap()
}

pub async fn wait_done(server: &TestServer, token: &str, id: &str) -> JobView {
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
