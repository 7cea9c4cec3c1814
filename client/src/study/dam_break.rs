//! The `dam_break` study reference: a water dam-break's front against Koshizuka & Oka's
//! experiment scaled to the column, its fastest particle, the energy it dissipated and its
//! compression before and after the front meets the far wall.

use super::metrics::{col, read_csv};
use grainflow_solver::scene::Scene;
use std::path::Path;

/// Koshizuka & Oka (1996)'s front, for a 1 m wide column (the bench's data file).
const EXPERIMENT: &str = include_str!("../../../cases/bench/data/water_dam_break_front.csv");

/// The note the report prints on this reference.
pub const NOTE: &str = "Reference: Koshizuka & Oka's front (1996, cases/bench/data/water_dam_break_front.csv) scaled to the column by x ∝ L, t ∝ √L, compared while the front is short of the far wall; the fastest particle (every step) against 2 √(2 g H); energy dissipated = 1 − kinetic energy / work of gravity; compression = largest interior n*/n0 − 1 before the front meets the far wall and from 0.1 s after it (outside the impact).";

/// Time after the front meets the far wall that counts as the impact, s.
pub const IMPACT_WINDOW_S: f64 = 0.1;

/// The experiment's (t, x) scaled from its 1 m column to one of width `width_m`.
pub fn experiment_front(width_m: f64) -> Vec<(f64, f64)> {
    EXPERIMENT
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .filter_map(|l| l.split_once(','))
        .filter_map(|(t, x)| Some((t.parse::<f64>().ok()? * width_m.sqrt(), x.parse::<f64>().ok()? * width_m)))
        .collect()
}

/// Linear interpolation of the series (t, v) at `t`, None outside it.
pub fn interpolate(series: &[(f64, f64)], t: f64) -> Option<f64> {
    let w = series.windows(2).find(|w| w[0].0 <= t && w[1].0 >= t)?;
    let a = if w[1].0 > w[0].0 { (t - w[0].0) / (w[1].0 - w[0].0) } else { 0.0 };
    Some(w[0].1 + a * (w[1].1 - w[0].1))
}

/// The figures of one run: front errors, fastest particle and its bound, energy
/// dissipated and compression before and after the impact.
pub fn measure(scene: &Scene, dir: &Path) -> Vec<(String, f64)> {
    let Some((h, rows)) = read_csv(&dir.join("probes/front.csv")) else { return Vec::new() };
    let (Some(ct), Some(cx)) = (col(&h, "time_s"), col(&h, "front_x_m")) else { return Vec::new() };
    let front: Vec<(f64, f64)> = rows.iter().map(|r| (r[ct], r[cx])).collect();
    let l = scene.numerics.particle_spacing_m;
    let (lo, hi) = scene.blocks[0].bounds();
    let (width, height) = (hi[0] - lo[0], hi[1] - lo[1]);
    let g = scene.physics.gravity.as_ref().map_or(9.81, |g| g.magnitude_m_s2);
    // The far wall: where the front stops; the impact when the front first comes within
    // 1.5 l of it.
    let reach = front.iter().map(|f| f.1).fold(f64::NEG_INFINITY, f64::max);
    let impact = front.iter().find(|f| f.1 >= reach - 1.5 * l).map(|f| f.0);
    let mut out = Vec::new();
    let errors: Vec<f64> = experiment_front(width)
        .into_iter()
        .filter(|(t, _)| impact.is_none_or(|ti| *t < ti))
        .filter_map(|(t, x)| interpolate(&front, t).map(|f| (f - x) / x))
        .collect();
    if let Some(worst) = errors.iter().copied().max_by(|a, b| a.abs().total_cmp(&b.abs())) {
        out.push(("front_error_worst".into(), worst));
        out.push(("front_error_rms".into(), (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt()));
    }
    let manifest: Option<serde_json::Value> =
        std::fs::read_to_string(dir.join("manifest.json")).ok().and_then(|t| serde_json::from_str(&t).ok());
    if let Some(v) = manifest.as_ref().and_then(|m| m["accuracy"]["max_speed_m_s"].as_f64()) {
        out.push(("fastest_particle_m_s".into(), v));
    }
    out.push(("speed_bound_m_s".into(), 2.0 * (2.0 * g * height).sqrt()));
    if let Some(t) = impact {
        out.push(("impact_time_s".into(), t));
    }
    out.extend(energy_figures(dir, impact));
    if let Some(t) = impact {
        out.extend(compression_figures(dir, t));
    }
    out
}

/// 1 − kinetic energy / work of gravity when the front meets the far wall and at the end.
fn energy_figures(dir: &Path, impact: Option<f64>) -> Vec<(String, f64)> {
    let Some((h, rows)) = read_csv(&dir.join("probes/energy.csv")) else { return Vec::new() };
    let (Some(ct), Some(ck), Some(cw)) =
        (col(&h, "time_s"), col(&h, "kinetic_energy_j_per_m"), col(&h, "gravity_work_j_per_m"))
    else {
        return Vec::new();
    };
    let dissipated = |r: &Vec<f64>| if r[cw] > 0.0 { 1.0 - r[ck] / r[cw] } else { 0.0 };
    let nearest = |t: f64| rows.iter().min_by(|a, b| (a[ct] - t).abs().total_cmp(&(b[ct] - t).abs()));
    let mut out = Vec::new();
    if let Some(r) = impact.and_then(nearest) {
        out.push(("dissipated_before_impact".into(), dissipated(r)));
    }
    if let Some(r) = rows.last() {
        out.push(("dissipated_at_end".into(), dissipated(r)));
    }
    out
}

/// The largest interior compression n*/n0 − 1 before the impact at `impact_s`, within
/// `IMPACT_WINDOW_S` after it, and later.
fn compression_figures(dir: &Path, impact_s: f64) -> Vec<(String, f64)> {
    let Some((h, rows)) = read_csv(&dir.join("probes/compression.csv")) else { return Vec::new() };
    let (Some(ct), Some(cc)) = (col(&h, "time_s"), col(&h, "max_compression")) else { return Vec::new() };
    let largest = |keep: &dyn Fn(f64) -> bool| {
        rows.iter().filter(|r| keep(r[ct])).map(|r| r[cc]).fold(f64::NEG_INFINITY, f64::max)
    };
    let mut out = vec![("compression_before_impact".to_string(), largest(&|s| s < impact_s))];
    let after = largest(&|s| s > impact_s + IMPACT_WINDOW_S);
    if after.is_finite() {
        out.push(("compression_after_impact".into(), after));
    }
    out.push(("compression_at_impact".into(), largest(&|s| s >= impact_s && s <= impact_s + IMPACT_WINDOW_S)));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_experiment_scales_with_the_column_width() {
        let full = experiment_front(1.0);
        let quarter = experiment_front(0.25);
        assert_eq!(full.len(), quarter.len());
        assert!(full.len() > 10);
        assert!((quarter[0].0 - full[0].0 * 0.5).abs() < 1e-12 && (quarter[0].1 - full[0].1 * 0.25).abs() < 1e-12);
    }

    /// A synthetic run of the shipped case: a front that reaches the far wall (x = 1 m) at
    /// t = 0.3 s, a compression spike at 0.35 s, and energies with a known dissipation.
    #[test]
    fn measure_splits_the_run_at_the_impact() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/water_dam_break.toml");
        let scene = grainflow_solver::scene::load_scene_file(&path, &[]).unwrap().scene;
        let dir = std::env::temp_dir().join(format!("grainflow-dam-break-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("probes")).unwrap();
        let (mut front, mut energy, mut compression) = (
            String::from("time_s,front_x_m,rear_x_m,height_m\n"),
            String::from("time_s,kinetic_energy_j_per_m,gravity_work_j_per_m,max_speed_m_s\n"),
            String::from("time_s,max_compression,max_density_deviation\n"),
        );
        for k in 0..=120 {
            let t = k as f64 * 0.005;
            let x = (0.25 + 2.5 * t).min(0.998);
            front.push_str(&format!("{t},{x},0,0.5\n"));
            let kinetic = if t <= 0.3 { 0.9 * 100.0 * t } else { 0.5 * 100.0 * t };
            energy.push_str(&format!("{t},{kinetic},{},3\n", 100.0 * t));
            let c = if (t - 0.35).abs() < 1e-9 { 0.07 } else { 0.004 + 0.001 * (t > 0.5) as u8 as f64 };
            compression.push_str(&format!("{t},{c},0.03\n"));
        }
        std::fs::write(dir.join("probes/front.csv"), front).unwrap();
        std::fs::write(dir.join("probes/energy.csv"), energy).unwrap();
        std::fs::write(dir.join("probes/compression.csv"), compression).unwrap();
        std::fs::write(dir.join("manifest.json"), r#"{"accuracy": {"max_speed_m_s": 5.5}}"#).unwrap();
        let figures = measure(&scene, &dir);
        let get = |name: &str| figures.iter().find(|(n, _)| n == name).map(|f| f.1).unwrap();
        // The front is within 1.5 l = 7.5 mm of where it stops from t = 0.2970 s on.
        assert!((get("impact_time_s") - 0.3).abs() < 1e-9, "{figures:?}");
        assert!((get("dissipated_before_impact") - 0.1).abs() < 1e-9);
        assert!((get("dissipated_at_end") - 0.5).abs() < 1e-9);
        assert_eq!(get("compression_at_impact"), 0.07);
        assert_eq!(get("compression_before_impact"), 0.004);
        assert_eq!(get("compression_after_impact"), 0.005);
        assert_eq!(get("fastest_particle_m_s"), 5.5);
        assert!((get("speed_bound_m_s") - 2.0 * (2.0 * 9.81 * 0.5f64).sqrt()).abs() < 1e-12);
        assert!(get("front_error_rms") > 0.0 && get("front_error_worst").abs() >= get("front_error_rms"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn interpolation_is_linear_and_none_outside() {
        let s = [(0.0, 0.0), (1.0, 2.0)];
        assert_eq!(interpolate(&s, 0.25), Some(0.5));
        assert_eq!(interpolate(&s, 1.5), None);
    }
}
