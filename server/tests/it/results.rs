//! The files endpoint never serves anything outside the job's result directory.

use crate::common::{Backend, TestDb, TestServer};
use std::time::Duration;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn path_traversal_is_refused() {
    let db = TestDb::new(Backend::Sqlite).await.unwrap();
    std::fs::write(db.data.path().join("secret.txt"), "top secret").unwrap();
    let server = TestServer::start(db.config()).await;
    let job = server.submit(0.02).await;
    server.wait_terminal(&job.id, Duration::from_secs(60)).await;
    let base = server.url(&format!("/jobs/{}/results/files", job.id));

    let ok = server.client.get(format!("{base}/manifest.json")).send().await.unwrap();
    assert_eq!(ok.status(), 200);
    let nested = server.client.get(format!("{base}/probes/surface.csv")).send().await.unwrap();
    assert_eq!(nested.status(), 200);

    for attack in [
        "..%2F..%2Fsecret.txt",
        "..%2F..%2Fgrainflow.db",
        "probes%2F..%2F..%2F..%2Fsecret.txt",
        "%2Fetc%2Fpasswd",
        "..%5C..%5Csecret.txt",
        "probes/..%2F..%2F..%2Fsecret.txt",
    ] {
        let response = server.client.get(format!("{base}/{attack}")).send().await.unwrap();
        let status = response.status();
        let body = response.text().await.unwrap();
        assert!(status == 400 || status == 404, "{attack} answered {status}: {body}");
        assert!(!body.contains("top secret"), "{attack} leaked the file");
        assert!(body.contains("\"error\""), "{attack}: error body {body}");
    }

    // A symlink planted inside the job directory is not followed out of it.
    let dir = db.data.path().join("jobs").join(&job.id);
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(db.data.path().join("secret.txt"), dir.join("link.txt")).unwrap();
        let response = server.client.get(format!("{base}/link.txt")).send().await.unwrap();
        assert_eq!(response.status(), 400);
    }
    server.stop().await;
}
