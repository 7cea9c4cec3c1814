//! Reuse of an identical earlier result: hit and miss, and no reuse of a result whose
//! manifest is gone.

use crate::as_user::*;
use crate::common::{Backend, TestDb, TestServer, overrides};
use crate::on_both_backends;
use grainflow_api::{JobState, JobView, ResultsView};
use grainflow_server::Store;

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

    // A result whose manifest was deleted is not reused: the job runs instead.
    for id in [&first.id, &plain.id] {
        std::fs::remove_file(db.data.path().join("jobs").join(id).join("manifest.json")).unwrap();
    }
    let missing: JobView = submit_as(&server, &alice, "?reuse=true", &overrides(0.02)).await.json().await.unwrap();
    assert_eq!(missing.reused_from, None, "{missing:?}");
    assert_ne!(missing.state, JobState::Succeeded);
    let ran = wait_done(&server, &alice, &missing.id).await;
    assert_eq!(ran.state, JobState::Succeeded);
    assert!(db.data.path().join("jobs").join(&missing.id).join("manifest.json").is_file());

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
