//! A six-point sweep: expansion, states and figures.

use crate::as_user::*;
use crate::common::{Backend, TestDb, TestServer, scene_text};
use crate::on_both_backends;
use grainflow_api::{JobList, SweepAxis, SweepRequest, SweepView};
use std::time::{Duration, Instant};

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
