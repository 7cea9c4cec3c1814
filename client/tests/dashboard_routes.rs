//! The dashboard's HTTP side without a browser: the page and its assets, the shipped
//! cases, and overrides sent as one JSON header (what the submit page does).

mod common;

use common::TestServer;
use grainflow_api::{CaseList, ValidateResponse};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn page_assets_cases_and_json_overrides() {
    let server = TestServer::start().await;
    let http = reqwest::Client::new();

    let page = http.get(format!("{}/", server.base)).send().await.unwrap();
    assert_eq!(page.status(), 200);
    assert!(page.headers()["content-type"].to_str().unwrap().starts_with("text/html"));
    let html = page.text().await.unwrap();
    assert!(html.contains("/assets/app.js") && !html.contains("://"), "no external assets");
    for (name, kind) in [("app.js", "text/javascript"), ("plots.js", "text/javascript"), ("style.css", "text/css")] {
        let r = http.get(format!("{}/assets/{name}", server.base)).send().await.unwrap();
        assert_eq!(r.status(), 200, "{name}");
        assert!(r.headers()["content-type"].to_str().unwrap().starts_with(kind), "{name}");
    }
    assert_eq!(http.get(format!("{}/assets/nope.js", server.base)).send().await.unwrap().status(), 404);

    let cases: CaseList = http.get(format!("{}/api/v1/cases", server.base)).send().await.unwrap().json().await.unwrap();
    let case = cases.cases.iter().find(|c| c.name == "column_collapse").expect("column_collapse listed");
    assert!(case.summary.contains("column"), "{case:?}");
    let text = http.get(format!("{}/api/v1/cases/column_collapse", server.base)).send().await.unwrap();
    assert_eq!(text.status(), 200);
    let text = text.text().await.unwrap();
    assert_eq!(text, std::fs::read_to_string(common::SCENE).unwrap());
    assert_eq!(http.get(format!("{}/api/v1/cases/hard/jet", server.base)).send().await.unwrap().status(), 200);
    assert_eq!(http.get(format!("{}/api/v1/cases/nope", server.base)).send().await.unwrap().status(), 404);

    let checked: ValidateResponse = http
        .post(format!("{}/api/v1/scenes/validate", server.base))
        .header("content-type", "application/toml")
        .header("x-grainflow-overrides", r#"["time.end_s=0.05", "numerics.particle_spacing_m=0.005"]"#)
        .body(text.clone())
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(checked.canonical_scene["time"]["end_s"], serde_json::json!(0.05));
    assert_eq!(checked.canonical_scene["numerics"]["particle_spacing_m"], serde_json::json!(0.005));
    let bad = http
        .post(format!("{}/api/v1/scenes/validate", server.base))
        .header("content-type", "application/toml")
        .header("x-grainflow-overrides", "time.end_s=1")
        .body(text)
        .send()
        .await
        .unwrap();
    assert_eq!(bad.status(), 400, "a header that is not a JSON array is refused");
}
