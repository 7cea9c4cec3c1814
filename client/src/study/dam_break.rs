//! The `dam_break` study reference: a water dam-break's front against Koshizuka & Oka's
//! experiment scaled to the column, its fastest particle, the energy it dissipated and its
//! compression before and after the front meets the far wall.

use super::metrics::read_csv;
use grainflow_solver::scene::Scene;
use std::path::Path;

/// Koshizuka & Oka (1996)'s front, for a 1 m wide column (the bench's data file).
const EXPERIMENT: &str = include_str!("../../../cases/bench/data/water_dam_break_front.csv");

/// The note the report prints on this reference.
pub const NOTE: &str = "Reference: Koshizuka & Oka's front (1996, cases/bench/data/water_dam_break_front.csv) scaled to the column by x ∝ L, t ∝ √L, compared while the front is short of the far wall; the fastest particle (every step) against 2 √(2 g H); energy dissipated = 1 − kinetic energy / work of gravity; compression = largest interior n*/n0 − 1 before the front meets the far wall and from 0.1 s after it (outside the impact).";

/// Time after the front meets the far wall that counts as the impact, s.
pub const IMPACT_WINDOW_S: f64 = 0.1;

fn col(h: &[String], name: &str) -> Option<usize> {
    h.iter().position(|c| c == name)
}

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
fn interpolate(series: &[(f64, f64)], t: f64) -> Option<f64> {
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
    if let Some((h, rows)) = read_csv(&dir.join("probes/energy.csv")) {
        if let (Some(ct), Some(ck), Some(cw)) =
            (col(&h, "time_s"), col(&h, "kinetic_energy_j_per_m"), col(&h, "gravity_work_j_per_m"))
        {
            let dissipated = |r: &Vec<f64>| if r[cw] > 0.0 { 1.0 - r[ck] / r[cw] } else { 0.0 };
            let nearest = |t: f64| rows.iter().min_by(|a, b| (a[ct] - t).abs().total_cmp(&(b[ct] - t).abs()));
            if let Some(r) = impact.and_then(nearest) {
                out.push(("dissipated_before_impact".into(), dissipated(r)));
            }
            if let Some(r) = rows.last() {
                out.push(("dissipated_at_end".into(), dissipated(r)));
            }
        }
    }
    if let Some((h, rows)) = read_csv(&dir.join("probes/compression.csv")) {
        if let (Some(ct), Some(cd), Some(t)) = (col(&h, "time_s"), col(&h, "max_compression"), impact) {
            let largest = |keep: &dyn Fn(f64) -> bool| {
                rows.iter().filter(|r| keep(r[ct])).map(|r| r[cd]).fold(f64::NEG_INFINITY, f64::max)
            };
            out.push(("compression_before_impact".into(), largest(&|s| s < t)));
            let after = largest(&|s| s > t + IMPACT_WINDOW_S);
            if after.is_finite() {
                out.push(("compression_after_impact".into(), after));
            }
            out.push(("compression_at_impact".into(), largest(&|s| s >= t && s <= t + IMPACT_WINDOW_S)));
        }
    }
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

    #[test]
    fn interpolation_is_linear_and_none_outside() {
        let s = [(0.0, 0.0), (1.0, 2.0)];
        assert_eq!(interpolate(&s, 0.25), Some(0.5));
        assert_eq!(interpolate(&s, 1.5), None);
    }
}
