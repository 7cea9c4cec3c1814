//! Hostile and careless requests against a real server process: each must answer a 4xx in
//! the JSON error format quickly, queue nothing, and leave the server alive. Covers the
//! first round of probing in issue 13 (override key paths, the scene's own particle cap,
//! huge walls, quota violations at fine spacing, sweeps on the runtime, anonymous admin
//! tokens, path-suffix auth, `?limit=-1`, JSON duplicate keys) and more of our own.

use crate::common::{TempDir, scene_text};
use crate::process::ServerProcess;
use grainflow_api::{ErrorBody, JobList, SweepAxis, SweepRequest};
use reqwest::{Client, Method, StatusCode};
use std::time::{Duration, Instant};

/// How long a refused request may take: the issue's 100 ms, with room for the unoptimised
/// test profile on a loaded machine.
fn fast() -> Duration {
    if cfg!(debug_assertions) { Duration::from_millis(400) } else { Duration::from_millis(100) }
}

/// A client with a fresh connection per request: a server closes the connection of a
/// request it refuses before reading its body, and a pooled client would trip over that.
fn client() -> Client {
    Client::builder().pool_max_idle_per_host(0).build().unwrap()
}

/// One hostile request and what must come back.
struct Probe {
    name: &'static str,
    method: Method,
    path: String,
    headers: Vec<(&'static str, String)>,
    body: Vec<u8>,
    status: u16,
    code: Option<&'static str>,
    /// Whether the refusal must come within [`fast`].
    quick: bool,
}

fn probe(name: &'static str, method: Method, path: &str, status: u16) -> Probe {
    Probe {
        name,
        method,
        path: path.to_string(),
        headers: Vec::new(),
        body: Vec::new(),
        status,
        code: None,
        quick: true,
    }
}

impl Probe {
    fn header(mut self, name: &'static str, value: impl Into<String>) -> Self {
        self.headers.push((name, value.into()));
        self
    }
    fn toml(self, text: String) -> Self {
        let mut p = self.header("content-type", "application/toml");
        p.body = text.into_bytes();
        p
    }
    fn json(self, text: String) -> Self {
        let mut p = self.header("content-type", "application/json");
        p.body = text.into_bytes();
        p
    }
    fn code(mut self, code: &'static str) -> Self {
        self.code = Some(code);
        self
    }
    fn slow_ok(mut self) -> Self {
        self.quick = false;
        self
    }
}

/// Sends `p` (with `token`), checks status, JSON body, time, and that the server lives;
/// returns how long the answer took.
async fn run(client: &Client, server: &mut ServerProcess, token: Option<&str>, p: Probe) -> Duration {
    let mut request = client.request(p.method.clone(), server.url(&p.path)).body(p.body.clone());
    for (name, value) in &p.headers {
        request = request.header(*name, value);
    }
    if let Some(token) = token {
        request = request.bearer_auth(token);
    }
    let start = Instant::now();
    let response = request.send().await.unwrap_or_else(|e| panic!("{}: no response: {e}", p.name));
    let elapsed = start.elapsed();
    let status = response.status();
    let content_type = response.headers().get("content-type").map(|v| v.to_str().unwrap().to_string());
    let text = response.text().await.unwrap();
    assert_eq!(status.as_u16(), p.status, "{}: {text}", p.name);
    assert_eq!(content_type.as_deref(), Some("application/json"), "{}: not the JSON error format: {text}", p.name);
    let body: ErrorBody = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}: {text}", p.name));
    if let Some(code) = p.code {
        assert_eq!(body.error.code, code, "{}: {text}", p.name);
    }
    if p.quick {
        assert!(elapsed < fast(), "{}: took {elapsed:?}", p.name);
    }
    assert!(server.alive(), "{}: the server died", p.name);
    let health = client.get(server.url("/health")).send().await;
    assert_eq!(health.map(|h| h.status()).ok(), Some(StatusCode::OK), "{}: /health after it", p.name);
    elapsed
}

fn sweep_body(scene: String, overrides: Vec<String>, grid: Vec<(&str, Vec<serde_json::Value>)>) -> String {
    let request = SweepRequest {
        scene,
        overrides,
        grid: grid.into_iter().map(|(key, values)| SweepAxis { key: key.to_string(), values }).collect(),
        ..Default::default()
    };
    serde_json::to_string(&request).unwrap()
}

/// The scene with the particle cap and spacing of issue item 2.
fn memory_bomb() -> Vec<String> {
    vec!["numerics.max_particles=2000000000".into(), "numerics.particle_spacing_m=2e-6".into()]
}

/// Issue item 3: an 80 × 20 m floor at l = 2 mm.
fn huge_floor() -> Vec<String> {
    vec![
        "walls.0.box.min_m=[-40.0, -20.0]".into(),
        "walls.0.box.max_m=[40.0, 0.0]".into(),
        "numerics.particle_spacing_m=0.002".into(),
    ]
}

fn with_overrides(mut p: Probe, overrides: &[String]) -> Probe {
    for o in overrides {
        p = p.header("x-grainflow-override", o.clone());
    }
    p
}

async fn total_jobs(client: &Client, server: &ServerProcess, token: Option<&str>) -> u64 {
    let mut request = client.get(server.url("/jobs"));
    if let Some(token) = token {
        request = request.bearer_auth(token);
    }
    request.send().await.unwrap().json::<JobList>().await.unwrap().total
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hostile_requests_on_an_open_server() {
    let data = TempDir::new();
    let mut server = ServerProcess::start(data.path(), None, &[("GRAINFLOW_WORKERS", "0")]);
    let client = client();
    let deep_key = format!("{}=1", "a.".repeat(20_000).trim_end_matches('.'));
    let long_key = format!("{}=1", "a.".repeat(2_000).trim_end_matches('.'));
    let scene = scene_text();
    let mut probes = Vec::new();
    for path in ["/jobs", "/scenes/validate"] {
        probes.push(
            probe("20 000-segment override key", Method::POST, path, 431)
                .toml(scene.clone())
                .header("x-grainflow-override", deep_key.clone())
                .code("header_too_large"),
        );
        probes.push(
            probe("2 000-segment override key", Method::POST, path, 400)
                .toml(scene.clone())
                .header("x-grainflow-override", long_key.clone()),
        );
        probes.push(
            with_overrides(probe("the scene's own 2e9 particle cap", Method::POST, path, 413), &memory_bomb())
                .toml(scene.clone())
                .code("scene_too_large"),
        );
        probes.push(
            with_overrides(probe("80 × 20 m floor at 2 mm", Method::POST, path, 413), &huge_floor())
                .toml(scene.clone())
                .code("scene_too_large"),
        );
        probes.push(
            probe("override value nested 500 deep", Method::POST, path, 422)
                .toml(scene.clone())
                .header("x-grainflow-override", format!("time.end_s={}", "[".repeat(500)))
                .code("too_deep"),
        );
        probes.push(
            probe("JSON scene nested 10 000 deep", Method::POST, path, 422)
                .json(format!("{}{}", "[".repeat(10_000), "]".repeat(10_000)))
                .code("too_deep"),
        );
        probes.push(
            probe("TOML dotted key of 20 000 segments", Method::POST, path, 422)
                .toml(format!("{scene}\n{} = 1\n", "a.".repeat(20_000).trim_end_matches('.')))
                .code("too_deep"),
        );
        probes.push(
            probe("TOML table header of 20 000 segments", Method::POST, path, 422)
                .toml(format!("{scene}\n[{}]\n", "a.".repeat(20_000).trim_end_matches('.')))
                .code("too_deep"),
        );
        probes.push(
            probe("100 overrides", Method::POST, path, 400)
                .toml(scene.clone())
                .header("x-grainflow-overrides", serde_json::to_string(&vec!["time.end_s=0.1"; 100]).unwrap()),
        );
        probes.push(
            probe("2 MB body", Method::POST, path, 413).toml(format!("{scene}\n#{}", "x".repeat(2 << 20))).slow_ok(),
        );
        probes.push(probe("not UTF-8", Method::POST, path, 400).header("content-type", "application/toml"));
        probes.push(probe("unknown content type", Method::POST, path, 415).header("content-type", "image/png"));
        probes.push(
            probe("10 000 blocks", Method::POST, path, 413)
                .toml(format!(
                    "{scene}\n{}",
                    "[[blocks]]\nrect = { min_m = [0.1, 0.1], max_m = [0.11, 0.11] }\n".repeat(10_000)
                ))
                .code("scene_too_large")
                .slow_ok(),
        );
    }
    // The body of "not UTF-8".
    for p in probes.iter_mut().filter(|p| p.name == "not UTF-8") {
        p.body = vec![0xff, 0xfe, 0xfd];
    }
    let dup = r#"{"name": "a", "name": "b", "domain": {}}"#.to_string();
    probes.push(probe("JSON duplicate keys", Method::POST, "/jobs", 422).json(dup.clone()).code("invalid_scene"));
    probes.push(probe("JSON duplicate keys (validate)", Method::POST, "/scenes/validate", 422).json(dup));
    probes.push(probe("sweep with a 20 000-segment grid key", Method::POST, "/sweeps", 400).json(sweep_body(
        scene.clone(),
        vec![],
        vec![(&"a.".repeat(20_000), vec![serde_json::json!(1)])],
    )));
    probes.push(
        probe("sweep at the scene's own 2e9 cap", Method::POST, "/sweeps", 413)
            .json(sweep_body(scene.clone(), memory_bomb(), vec![("time.end_s", vec![0.1.into(), 0.2.into()])]))
            .code("scene_too_large"),
    );
    probes.push(
        probe("sweep with an 80 × 20 m floor", Method::POST, "/sweeps", 413)
            .json(sweep_body(scene.clone(), huge_floor(), vec![("time.end_s", vec![0.1.into()])]))
            .code("scene_too_large"),
    );
    let values: Vec<serde_json::Value> = (0..1000).map(|i| i.into()).collect();
    probes.push(
        probe("sweep of 10⁹ grid points", Method::POST, "/sweeps", 413)
            .json(sweep_body(
                scene.clone(),
                vec![],
                vec![("time.end_s", values.clone()), ("mu_i.mu_s", values.clone()), ("mu_i.i0", values)],
            ))
            .code("too_many_points"),
    );
    probes.push(probe("sweep point value nested 10 000 deep", Method::POST, "/sweeps", 400).json(format!(
        r#"{{"scene": "", "points": [{{"time.end_s": {}{}}}]}}"#,
        "[".repeat(10_000),
        "]".repeat(10_000)
    )));
    probes.push(probe("?limit=-1", Method::GET, "/jobs?limit=-1", 400).code("bad_request"));
    probes.push(probe("?offset=x", Method::GET, "/jobs?offset=x", 400));
    probes.push(probe("?state=bogus", Method::GET, "/jobs?state=bogus", 400));
    probes.push(probe("path ending in /health", Method::GET, "/jobs/x/health", 404).code("not_found"));
    probes.push(probe("path ending in /openapi.json", Method::GET, "/admin/openapi.json", 404));
    probes.push(probe("wrong method", Method::PUT, "/jobs", 405).code("method_not_allowed"));
    probes.push(probe("unknown job", Method::GET, "/jobs/nope", 404));
    probes.push(probe("traversal", Method::GET, "/jobs/nope/results/files/..%2F..%2Fgrainflow.db", 404));
    probes.push(
        probe("anonymous admin user", Method::POST, "/admin/users", 403)
            .json(r#"{"name": "m", "admin": true}"#.into())
            .code("forbidden"),
    );
    probes.push(probe("anonymous token", Method::POST, "/admin/users/m/tokens", 403).code("forbidden"));
    probes.push(probe("anonymous user list", Method::GET, "/admin/users", 403));
    probes.push(
        probe("Idempotency-Key of 1 000 bytes", Method::POST, "/jobs", 400)
            .toml(scene.clone())
            .header("idempotency-key", "k".repeat(1000)),
    );
    probes.push(
        probe("priority not a number", Method::POST, "/jobs", 400)
            .toml(scene.clone())
            .header("x-grainflow-priority", "high"),
    );
    probes.push(probe("URI of 20 kB", Method::GET, &format!("/jobs?state={}", "q".repeat(20_000)), 414));
    probes.push(probe("a header of 9 kB", Method::GET, "/jobs", 431).header("x-a", "a".repeat(9000)));
    let mut many = probe("headers of 40 kB in many", Method::GET, "/jobs", 431);
    for _ in 0..6 {
        many = many.header("x-filler", "f".repeat(7000));
    }
    probes.push(many);
    probes.push(probe("sweep body not JSON", Method::POST, "/sweeps", 400).json("{".into()));
    probes.push(probe("user body not JSON", Method::POST, "/admin/users", 403).json("[".into()));

    let (count, mut slowest) = (probes.len(), (Duration::ZERO, ""));
    for p in probes {
        let (name, quick) = (p.name, p.quick);
        let took = run(&client, &mut server, None, p).await;
        if quick && took > slowest.0 {
            slowest = (took, name);
        }
    }
    eprintln!("{count} probes; the slowest quick refusal took {:?} ({})", slowest.0, slowest.1);
    assert_eq!(total_jobs(&client, &server, None).await, 0, "nothing was queued");
    // The anonymous admin request changed nothing: local clients still need no token.
    assert_eq!(client.get(server.url("/jobs")).send().await.unwrap().status(), 200);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hostile_requests_on_a_server_with_users() {
    let data = TempDir::new();
    let url = format!("sqlite://{}", data.path().join("grainflow.db").display());
    let store = grainflow_server::Store::connect(&url).await.unwrap();
    let alice = grainflow_server::admin::add_user(&store, "alice", false).await.unwrap();
    store.close().await;
    let mut server = ServerProcess::start(data.path(), None, &[("GRAINFLOW_WORKERS", "0")]);
    let client = client();
    let scene = scene_text();
    let fine = vec!["numerics.particle_spacing_m=5e-5".to_string()];
    let probes = vec![
        with_overrides(probe("particle quota at l = 0.05 mm", Method::POST, "/jobs", 403), &fine)
            .toml(scene.clone())
            .code("quota_exceeded"),
        probe("sweep over the particle quota", Method::POST, "/sweeps", 403)
            .json(sweep_body(scene.clone(), fine.clone(), vec![("time.end_s", vec![0.1.into()])]))
            .code("quota_exceeded"),
        with_overrides(probe("the scene's own cap, as a user", Method::POST, "/jobs", 413), &memory_bomb())
            .toml(scene.clone()),
        probe("non-admin creates a user", Method::POST, "/admin/users", 403)
            .json(r#"{"name": "eve", "admin": true}"#.into()),
        probe("non-admin creates a token", Method::POST, "/admin/users/alice/tokens", 403),
    ];
    for p in probes {
        run(&client, &mut server, Some(&alice), p).await;
    }
    let anonymous = vec![
        probe("no token", Method::GET, "/jobs", 401).code("unauthorized"),
        probe("no token, path ending in /health", Method::GET, "/jobs/x/health", 404),
        probe("no token, admin", Method::POST, "/admin/users", 401).json(r#"{"name": "m", "admin": true}"#.into()),
    ];
    for p in anonymous {
        run(&client, &mut server, None, p).await;
    }
    let wrong = probe("a wrong token", Method::GET, "/jobs", 401).code("unauthorized");
    run(&client, &mut server, Some("gf_0000"), wrong).await;
    let huge = probe("a 10 kB token", Method::GET, "/jobs", 401);
    run(&client, &mut server, Some(&"t".repeat(5000)), huge).await;
    assert_eq!(total_jobs(&client, &server, Some(&alice)).await, 0, "nothing was queued");
}

/// Two 300-point sweeps validate off the async runtime: `/health` stays quick meanwhile.
///
/// Were validation on the runtime, the two sweeps would hold both of its worker threads
/// and a `/health` poll would wait for a whole sweep's validation. So the slowest poll
/// is held to a quarter of the sweeps' wall time: a bound relative to the work, which
/// a loaded CI machine stretches alike, rather than a fixed number of milliseconds (one
/// CI run, with other test binaries on both cores, saw 110 ms against 100).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sweeps_leave_the_server_responsive() {
    let data = TempDir::new();
    let server = ServerProcess::start(data.path(), None, &[("GRAINFLOW_WORKERS", "0")]);
    let client = client();
    let values: Vec<serde_json::Value> = (0..300).map(|i| (0.01 + i as f64 * 1e-4).into()).collect();
    let body = sweep_body(scene_text(), vec!["numerics.particle_spacing_m=0.005".into()], vec![("time.end_s", values)]);
    let sweeps: Vec<_> = (0..2)
        .map(|_| {
            let request =
                client.post(server.url("/sweeps")).header("content-type", "application/json").body(body.clone());
            tokio::spawn(async move { request.send().await.unwrap().status() })
        })
        .collect();
    let sweeps_started = Instant::now();
    let mut slowest = Duration::ZERO;
    let mut polls = 0;
    while !sweeps.iter().all(|s| s.is_finished()) {
        let start = Instant::now();
        assert_eq!(client.get(server.url("/health")).send().await.unwrap().status(), 200);
        slowest = slowest.max(start.elapsed());
        polls += 1;
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let sweeps_wall = sweeps_started.elapsed();
    for sweep in sweeps {
        assert_eq!(sweep.await.unwrap(), StatusCode::CREATED);
    }
    eprintln!("two 300-point sweeps in {sweeps_wall:?}: {polls} /health polls, the slowest {slowest:?}");
    assert!(polls >= 2, "the sweeps took {polls} polls");
    assert!(
        slowest < sweeps_wall / 4,
        "/health took {slowest:?} while sweeps validated for {sweeps_wall:?}: validation holds the runtime"
    );
}

/// Validation past `--validation-timeout-ms` is refused (503) and queues nothing.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn validation_has_a_time_limit() {
    let data = TempDir::new();
    let server = ServerProcess::start(
        data.path(),
        None,
        &[("GRAINFLOW_WORKERS", "0"), ("GRAINFLOW_VALIDATION_TIMEOUT_MS", "150")],
    );
    let client = client();
    let values: Vec<serde_json::Value> = (0..1000).map(|i| (0.01 + i as f64 * 1e-5).into()).collect();
    let body = sweep_body(scene_text(), vec!["numerics.particle_spacing_m=0.001".into()], vec![("time.end_s", values)]);
    let start = Instant::now();
    let response =
        client.post(server.url("/sweeps")).header("content-type", "application/json").body(body).send().await.unwrap();
    let elapsed = start.elapsed();
    assert_eq!(response.status(), 503);
    let error: ErrorBody = response.json().await.unwrap();
    assert_eq!(error.error.code, "validation_timeout");
    assert!(elapsed < Duration::from_millis(150) + fast(), "answered after {elapsed:?}");
    assert_eq!(total_jobs(&client, &server, None).await, 0);
}

/// A client that goes away stops its validation: with one validation at a time, a
/// submission after an abandoned 1000-point sweep is served, not left waiting for it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_abandoned_sweep_stops_validating() {
    let data = TempDir::new();
    let server = ServerProcess::start(
        data.path(),
        None,
        &[
            ("GRAINFLOW_WORKERS", "0"),
            ("GRAINFLOW_MAX_CONCURRENT_VALIDATIONS", "1"),
            ("GRAINFLOW_VALIDATION_TIMEOUT_MS", "20000"),
        ],
    );
    let client = client();
    let values: Vec<serde_json::Value> = (0..1000).map(|i| (0.01 + i as f64 * 1e-5).into()).collect();
    let body = sweep_body(scene_text(), vec!["numerics.particle_spacing_m=0.001".into()], vec![("time.end_s", values)]);
    let request = client.post(server.url("/sweeps")).header("content-type", "application/json").body(body);
    let sweep = tokio::spawn(async move { request.send().await });
    tokio::time::sleep(Duration::from_millis(500)).await;
    assert!(!sweep.is_finished(), "the sweep validated too fast to be abandoned");
    sweep.abort();
    let _ = sweep.await;

    let mut request = client.post(server.url("/jobs")).header("content-type", "application/toml").body(scene_text());
    for o in crate::common::overrides(0.02) {
        request = request.header("x-grainflow-override", o);
    }
    let start = Instant::now();
    let response = request.send().await.unwrap();
    let waited = start.elapsed();
    assert_eq!(response.status(), 201, "{}", response.text().await.unwrap());
    assert!(waited < Duration::from_secs(10), "the next submission waited {waited:?} for the abandoned sweep");
    assert_eq!(total_jobs(&client, &server, None).await, 1, "the abandoned sweep queued nothing");
}
