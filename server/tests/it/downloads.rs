//! Downloads stream with bounded memory: three concurrent downloads of a 256 MiB result
//! file and one of the whole archive keep a real server's resident memory under 160 MiB.

use crate::common::{TempDir, overrides, scene_text};
use crate::process::ServerProcess;
use grainflow_api::JobView;
use std::time::{Duration, Instant};

/// The bound on the server's resident memory during the downloads.
const RSS_BOUND: u64 = 160 << 20;
const FILE_BYTES: u64 = 256 << 20;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn concurrent_downloads_keep_memory_bounded() {
    let data = TempDir::new();
    let server = ServerProcess::start(data.path(), None, &[]);
    let client = reqwest::Client::new();
    let mut request = client.post(server.url("/jobs")).header("content-type", "application/toml").body(scene_text());
    for o in overrides(0.01) {
        request = request.header("x-grainflow-override", o);
    }
    let job: JobView = request.send().await.unwrap().json().await.unwrap();
    let start = Instant::now();
    loop {
        let now: JobView =
            client.get(server.url(&format!("/jobs/{}", job.id))).send().await.unwrap().json().await.unwrap();
        if now.state.is_terminal() {
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(60), "{now:?}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    // A large result file, written out (a sparse one would travel as holes in the tar).
    let big = data.path().join("jobs").join(&job.id).join("big.bin");
    let mut file = std::io::BufWriter::new(std::fs::File::create(&big).unwrap());
    let block: Vec<u8> = (0..1 << 20).map(|i| (i % 251) as u8).collect();
    for _ in 0..FILE_BYTES >> 20 {
        std::io::Write::write_all(&mut file, &block).unwrap();
    }
    std::io::Write::flush(&mut file).unwrap();
    drop(file);
    let before = server.rss_bytes();

    let mut paths: Vec<String> = (0..3).map(|_| format!("/jobs/{}/results/files/big.bin", job.id)).collect();
    paths.push(format!("/jobs/{}/results/archive", job.id));
    let downloads: Vec<_> = paths
        .into_iter()
        .map(|path| {
            let request = client.get(server.url(&path));
            tokio::spawn(async move {
                let mut response = request.send().await.unwrap();
                assert_eq!(response.status(), 200);
                let mut total = 0u64;
                while let Some(chunk) = response.chunk().await.unwrap() {
                    total += chunk.len() as u64;
                }
                total
            })
        })
        .collect();
    let mut peak = 0;
    while !downloads.iter().all(|d| d.is_finished()) {
        peak = peak.max(server.rss_bytes());
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let mut sizes = Vec::new();
    for d in downloads {
        sizes.push(d.await.unwrap());
    }
    assert_eq!(&sizes[..3], &[FILE_BYTES; 3]);
    assert!(sizes[3] > FILE_BYTES, "the archive holds the big file: {} bytes", sizes[3]);
    eprintln!("server RSS before {} MiB, peak during downloads {} MiB", before >> 20, peak >> 20);
    assert!(peak > 0 && peak < RSS_BOUND, "peak RSS {} MiB (before {} MiB)", peak >> 20, before >> 20);
}
