//! Figures of merit of one run and errors against its reference: the analytic incline
//! profile (docs/method.md §8, Eqs. 21–23) and the continuum spin-up from rest, or the
//! finest run / Richardson extrapolation for collapse runout and final height, with the 2D
//! column-collapse scaling law; or, for the well-posedness of μ(I), the growth of the
//! disturbance of a steady flow.

use super::RunRecord;
use grainflow_solver::incline_reference::InclineLayer;
use grainflow_solver::scene::Scene;
use serde::Deserialize;
use std::path::Path;

/// What a study measures its runs against.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Reference {
    /// The analytic steady profile of the μ(I) rheology on an incline.
    InclineAnalytic,
    /// Runout and final height of a collapse against the finest run (Richardson
    /// extrapolation with three or more resolutions).
    Finest,
    /// Runout and summit of a collapse against the 2D experiments' scaling laws (Lube et
    /// al. 2005; Lajeunesse et al. 2005), for studies over the aspect ratio.
    ScalingLaw,
    /// No reference value: the disturbance of a steady uniform incline (its bed-normal
    /// velocity, from a `normal_velocity` probe), its growth rate and its late size, to
    /// show against l whether the flow is well posed (Barker et al. 2015).
    Disturbance,
    /// A water dam-break against Koshizuka & Oka's front (1996), scaled to the column, with
    /// the fastest particle against 2 √(2 g H), the energy dissipated and the compression
    /// before and after the front reaches the far wall.
    DamBreak,
}

/// A CSV file's header and its rows of numbers (rows that do not parse are skipped).
pub(crate) fn read_csv(path: &Path) -> Option<(Vec<String>, Vec<Vec<f64>>)> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut lines = text.lines();
    let header: Vec<String> = lines.next()?.split(',').map(String::from).collect();
    let rows = lines.filter_map(|l| l.split(',').map(|v| v.parse().ok()).collect()).collect();
    Some((header, rows))
}

/// Least-squares slope of y against x through `points` (x, y).
pub(crate) fn least_squares_slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (mx, my) = (points.iter().map(|p| p.0).sum::<f64>() / n, points.iter().map(|p| p.1).sum::<f64>() / n);
    points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / points.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>()
}

pub(crate) fn col(h: &[String], name: &str) -> Option<usize> {
    h.iter().position(|c| c == name)
}

impl Reference {
    /// The probes this reference reads from every run, given the study's `probe` (the
    /// first is the one `probe` names; without it, the reference's default).
    pub fn probes_read(self, probe: Option<&str>) -> Vec<&str> {
        match self {
            Reference::InclineAnalytic => vec![probe.unwrap_or("profile")],
            Reference::Finest | Reference::ScalingLaw => vec![probe.unwrap_or("surface")],
            Reference::Disturbance => vec![probe.unwrap_or("disturbance")],
            Reference::DamBreak => vec!["front", "energy", "compression"],
        }
    }
}

/// Measures the figures a reference needs from a finished run's probes.
pub fn measure(reference: Reference, probe: Option<&str>, scene: &Scene, dir: &Path) -> Vec<(String, f64)> {
    let read = reference.probes_read(probe)[0];
    match reference {
        Reference::InclineAnalytic => incline(scene, dir, read),
        Reference::Finest | Reference::ScalingLaw => collapse(scene, dir, read),
        Reference::Disturbance => disturbance(dir, read),
        Reference::DamBreak => super::dam_break::measure(scene, dir),
    }
}

/// The disturbance of a `normal_velocity` probe: its rms over the last quarter of the run
/// (m/s), its largest |v|, and the growth rate of its rms (1/s), the least-squares slope of
/// ln(rms) against t over the second half (the first half holds the start from rest). An
/// ill-posed flow grows, and grows faster the finer l (Barker et al. 2015, J. Fluid Mech.
/// 779); a well-posed one settles at a size that falls with l.
fn disturbance(dir: &Path, probe: &str) -> Vec<(String, f64)> {
    let Some((h, rows)) = read_csv(&dir.join(format!("probes/{probe}.csv"))) else { return Vec::new() };
    let (Some(ct), Some(cr), Some(cm)) =
        (col(&h, "time_s"), col(&h, "rms_normal_velocity_m_s"), col(&h, "max_normal_velocity_m_s"))
    else {
        return Vec::new();
    };
    let end = rows.iter().map(|r| r[ct]).fold(f64::NEG_INFINITY, f64::max);
    let late: Vec<&Vec<f64>> = rows.iter().filter(|r| r[ct] >= 0.75 * end).collect();
    let fit: Vec<(f64, f64)> =
        rows.iter().filter(|r| r[ct] >= 0.5 * end && r[cr] > 0.0).map(|r| (r[ct], r[cr].ln())).collect();
    if late.is_empty() || fit.len() < 2 {
        return Vec::new();
    }
    let rate = least_squares_slope(&fit);
    vec![
        ("disturbance_rms_m_s".into(), late.iter().map(|r| r[cr]).sum::<f64>() / late.len() as f64),
        ("disturbance_max_m_s".into(), late.iter().map(|r| r[cm]).fold(0.0, f64::max)),
        ("disturbance_growth_rate_1_s".into(), rate),
    ]
}

/// The figures of an incline run's profile probe: the velocity against the steady profile
/// of the scene's own μ(I) curve and against the continuum spin-up from rest at the probe's
/// times (`incline_reference`), the pressure's slope and noise, the bulk μ, and how much
/// the depth-averaged speed still changes over the probe's last 2 s, in the run and in the
/// continuum (a run is steady only where its reference is).
fn incline(scene: &Scene, dir: &Path, probe: &str) -> Vec<(String, f64)> {
    let Some((h, rows)) = read_csv(&dir.join(format!("probes/{probe}.csv"))) else { return Vec::new() };
    let (Some(ct), Some(cy), Some(cn), Some(cu), Some(cp), Some(cmu)) = (
        col(&h, "time_s"),
        col(&h, "y_m"),
        col(&h, "count"),
        col(&h, "u_m_s"),
        col(&h, "pressure_pa"),
        col(&h, "friction_mu"),
    ) else {
        return Vec::new();
    };
    let Some(layer) = InclineLayer::of_scene(scene) else { return Vec::new() };
    let (theta, depth) = (layer.slope_rad, layer.depth_m);
    let mut times: Vec<f64> = rows.iter().map(|r| r[ct]).collect();
    times.sort_by(f64::total_cmp);
    times.dedup();
    let spin_up = layer.spin_up(SPIN_UP_CELLS, SPIN_UP_STEP_S, &times);
    let mut bins: std::collections::BTreeMap<i64, Vec<&Vec<f64>>> = Default::default();
    for r in &rows {
        bins.entry((r[cy] * 1e7).round() as i64).or_default().push(r);
    }
    let (mut err2, mut ref2, mut spin_err2, mut spin_ref2) = (0.0, 0.0, 0.0, 0.0);
    let (mut ys, mut ps, mut mus) = (Vec::new(), Vec::new(), Vec::new());
    for members in bins.values() {
        let y = members[0][cy];
        if y > 0.9 * depth {
            continue;
        }
        let mean = |c: usize| members.iter().map(|r| r[c]).sum::<f64>() / members.len() as f64;
        if let Some(ua) = layer.steady_velocity(y) {
            err2 += (mean(cu) - ua).powi(2);
            ref2 += ua * ua;
        }
        // The continuum at the same times as the rows this bin averages.
        let us = members.iter().map(|r| spin_up.velocity(times.partition_point(|t| *t < r[ct]), y)).sum::<f64>()
            / members.len() as f64;
        spin_err2 += (mean(cu) - us).powi(2);
        spin_ref2 += us * us;
        ys.push(y);
        ps.push(mean(cp));
        mus.push(mean(cmu));
    }
    if ys.len() < 2 {
        return Vec::new();
    }
    let n = ys.len() as f64;
    let (my, mp) = (ys.iter().sum::<f64>() / n, ps.iter().sum::<f64>() / n);
    let points: Vec<(f64, f64)> = ys.iter().copied().zip(ps.iter().copied()).collect();
    let slope = least_squares_slope(&points);
    // The same fit through the means of adjacent bins, which cancel a row-by-row zigzag
    // p_k = p̄_k + (−1)^k a to first order: the mean gradient, apart from the rows' pattern.
    let pairs: Vec<(f64, f64)> =
        points.windows(2).map(|w| (0.5 * (w[0].0 + w[1].0), 0.5 * (w[0].1 + w[1].1))).collect();
    let expected_slope = layer.bulk_density_kg_m3 * layer.gravity_m_s2 * theta.cos();
    let residual = (ys.iter().zip(&ps).map(|(y, p)| (p - (mp + slope * (y - my))).powi(2)).sum::<f64>() / n).sqrt();
    let bulk: Vec<f64> = ys.iter().zip(&mus).filter(|(y, _)| **y < 0.7 * depth).map(|(_, m)| *m).collect();
    let mu_bulk = bulk.iter().sum::<f64>() / bulk.len().max(1) as f64;
    let mut figures = vec![
        ("velocity_l2_error".into(), if ref2 > 0.0 { (err2 / ref2).sqrt() } else { f64::NAN }),
        ("velocity_l2_error_spin_up".into(), (spin_err2 / spin_ref2).sqrt()),
        ("pressure_slope_error".into(), (-slope - expected_slope).abs() / expected_slope),
        (
            "pressure_slope_error_two_row".into(),
            if pairs.len() >= 2 {
                (-least_squares_slope(&pairs) - expected_slope).abs() / expected_slope
            } else {
                f64::NAN
            },
        ),
        ("mu_bulk_error".into(), (mu_bulk - theta.tan()).abs() / theta.tan()),
        ("pressure_noise".into(), residual / (expected_slope * depth)),
    ];
    // Drift over the last 2 s the probe covers: the depth-averaged (count-weighted) speed
    // at its last time against its time 2 s before, or its first time if it covers less.
    if times.len() >= 2 {
        let last = times.len() - 1;
        let first = times.partition_point(|t| *t < times[last] - DRIFT_WINDOW_S - 1e-9).min(last - 1);
        let mean_speed = |t: f64| {
            let at: Vec<&Vec<f64>> = rows.iter().filter(|r| r[ct] == t).collect();
            let count: f64 = at.iter().map(|r| r[cn]).sum();
            at.iter().map(|r| r[cn] * r[cu]).sum::<f64>() / count
        };
        figures.push(("speed_drift".into(), mean_speed(times[last]) / mean_speed(times[first]) - 1.0));
        figures.push(("spin_up_speed_drift".into(), spin_up.mean_velocity(last) / spin_up.mean_velocity(first) - 1.0));
    }
    figures
}

/// Cells in depth and step of the continuum spin-up: converged to 0.1 % of the surface
/// speed (`incline_reference::tests::spin_up_is_converged_at_the_studies_resolution`).
const SPIN_UP_CELLS: usize = 100;
const SPIN_UP_STEP_S: f64 = 2.5e-4;
/// The window of the drift figures, s (criterion: under 1 % over the last 2 s).
const DRIFT_WINDOW_S: f64 = 2.0;

fn collapse(scene: &Scene, dir: &Path, probe: &str) -> Vec<(String, f64)> {
    let Some((h, rows)) = read_csv(&dir.join(format!("probes/{probe}.csv"))) else { return Vec::new() };
    let (Some(ct), Some(cx), Some(cs)) = (col(&h, "time_s"), col(&h, "x_m"), col(&h, "surface_y_m")) else {
        return Vec::new();
    };
    let last = rows.iter().map(|r| r[ct]).fold(f64::NEG_INFINITY, f64::max);
    let l = scene.numerics.particle_spacing_m;
    let (lo, _) = scene.blocks[0].bounds();
    // The deposit: bins at least two particle layers thick (single sliding particles
    // ahead of the front are not the deposit).
    let deposit: Vec<(f64, f64)> =
        rows.iter().filter(|r| r[ct] == last && r[cs] >= 2.0 * l).map(|r| (r[cx], r[cs])).collect();
    if deposit.is_empty() {
        return Vec::new();
    }
    let front = deposit.iter().map(|d| d.0).fold(f64::NEG_INFINITY, f64::max);
    let height = deposit.iter().map(|d| d.1).fold(0.0, f64::max);
    let (_, hi) = scene.blocks[0].bounds();
    // A column centred on x = 0 spreads both ways (half width L); one against a wall at
    // its left spreads one way (width L).
    let (centre, half_width) = if lo[0] < 0.0 { (0.0, hi[0]) } else { (lo[0], hi[0] - lo[0]) };
    let bin_m = scene.probes.iter().find(|p| p.name == probe).and_then(|p| p.bin_m).unwrap_or(2.0 * l);
    let occupied: Vec<f64> = rows.iter().filter(|r| r[ct] == last).map(|r| r[cx]).collect();
    let toe = contiguous_front(&occupied, centre, bin_m);
    let aspect = (hi[1] - lo[1]) / half_width;
    // Lube et al. (2005, Phys. Rev. E 72, 041301), 2D columns: ΔL/L = 1.2 a for a ≲ 2.3,
    // 1.9 a^(2/3) above.
    let spread = if aspect <= 2.3 { 1.2 * aspect } else { 1.9 * aspect.powf(2.0 / 3.0) };
    // Summit: H∞/L = a for a ≲ 1.15 (the top of the column does not move), ≈ a^(2/5)
    // above (Lube et al. 2005; Lajeunesse et al. 2005 find the same trend).
    let summit = if aspect <= 1.15 { aspect } else { aspect.powf(0.4) };
    vec![
        ("aspect_ratio".into(), aspect),
        ("runout_m".into(), front - centre),
        ("runout_contiguous_m".into(), toe - centre),
        ("final_height_m".into(), height),
        ("scaling_law_runout_m".into(), half_width * (1.0 + spread)),
        ("scaling_law_height_m".into(), half_width * summit),
    ]
}

/// The deposit's furthest bin towards +x joined to the body by occupied bins: from the
/// bin at `centre_m`, outwards while the next bin's centre is one bin width on (a single
/// layer counts, a lone grain beyond an empty bin does not). A tall column's toe is
/// thinner than the two layers `runout_m` asks at coarse l; the two measures bracket it.
fn contiguous_front(occupied_x_m: &[f64], centre_m: f64, bin_m: f64) -> f64 {
    let mut x: Vec<f64> = occupied_x_m.iter().copied().filter(|x| *x >= centre_m - 0.5 * bin_m).collect();
    x.sort_by(f64::total_cmp);
    let Some(&first) = x.first() else { return centre_m };
    let mut front = first;
    for &next in &x[1..] {
        if next - front > 1.5 * bin_m {
            break;
        }
        front = next;
    }
    front
}

/// Fills each record's `*_error` figures against the reference; returns a note on the
/// reference used (e.g. the Richardson-extrapolated values).
pub fn errors_against_reference(reference: Reference, records: &mut [RunRecord]) -> Vec<String> {
    let mut notes = Vec::new();
    if reference == Reference::DamBreak {
        notes.push(super::dam_break::NOTE.into());
        return notes;
    }
    if reference == Reference::Disturbance {
        notes.push(
            "No reference value: the disturbance (rms bed-normal velocity) of each run, its late size and growth rate, against l."
                .into(),
        );
        return notes;
    }
    if reference == Reference::InclineAnalytic {
        notes.push(
            "Reference: the analytic steady profile of docs/method.md §8 (Eqs. 21–23), computed from each run's scene; `_spin_up` figures: the same rheology's continuum solution from rest at the probe's times (docs/method.md, \"The spin-up of a uniform layer\")."
                .into(),
        );
        return notes;
    }
    if reference == Reference::ScalingLaw {
        notes.push(
            "Reference: the 2D scaling laws of Lube et al. (2005): runout L (1 + 1.2 a) for a ≲ 2.3, L (1 + 1.9 a^(2/3)) above; summit H∞ = a L for a ≲ 1.15, a^(2/5) L above. `runout_m`: the furthest surface-probe bin at least two layers thick; `runout_contiguous_m`: the furthest bin joined to the body by occupied bins, a single layer counting."
                .into(),
        );
        for r in records.iter_mut() {
            for (figure, law) in [
                ("runout_m", "scaling_law_runout_m"),
                ("runout_contiguous_m", "scaling_law_runout_m"),
                ("final_height_m", "scaling_law_height_m"),
            ] {
                if let (Some(v), Some(reference_value)) = (r.figure(figure), r.figure(law)) {
                    let name = format!("{}_error", figure.trim_end_matches("_m"));
                    r.figures.push((name, (v - reference_value) / reference_value));
                }
            }
        }
        return notes;
    }
    for figure in ["runout_m", "final_height_m"] {
        let mut by_l: Vec<(f64, f64)> =
            records.iter().filter_map(|r| r.figure(figure).map(|v| (r.spacing_m, v))).collect();
        by_l.sort_by(|a, b| a.0.total_cmp(&b.0));
        by_l.dedup_by(|a, b| a.0 == b.0);
        if by_l.is_empty() {
            continue;
        }
        let finest = by_l[0];
        let mut reference_value = finest.1;
        let mut note = format!("{figure}: reference = finest run (l = {} m) = {:.4}", finest.0, finest.1);
        if by_l.len() >= 3 {
            let (f1, f2, f3) = (by_l[0].1, by_l[1].1, by_l[2].1);
            let r = by_l[1].0 / by_l[0].0;
            let ratio = (f3 - f2) / (f2 - f1);
            if ratio.is_finite() && ratio > 1.0 && ((by_l[2].0 / by_l[1].0) - r).abs() < 1e-6 * r {
                let p = ratio.ln() / r.ln();
                reference_value = f1 + (f1 - f2) / (r.powf(p) - 1.0);
                note = format!(
                    "{figure}: Richardson extrapolation of the three finest runs (observed order {p:.2}) = {reference_value:.4}"
                );
            } else {
                note.push_str(" (the three finest are not in the asymptotic range: no Richardson extrapolation)");
            }
        }
        notes.push(note);
        for r in records.iter_mut() {
            if let Some(v) = r.figure(figure) {
                r.figures.push((
                    format!("{}_error", figure.trim_end_matches("_m")),
                    (v - reference_value).abs() / reference_value.abs(),
                ));
            }
        }
    }
    notes
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bins of 5 mm from the axis out: the body, a single-layer toe, an empty bin, then a
    /// lone grain. The contiguous front stops at the toe; bins on the other side of the
    /// axis and a centre off the bins' grid do not move it.
    #[test]
    fn the_contiguous_front_stops_at_the_first_empty_bin() {
        let occupied = [-0.0125, -0.0075, -0.0025, 0.0025, 0.0075, 0.0125, 0.0175, 0.0275];
        assert!((contiguous_front(&occupied, 0.0, 0.005) - 0.0175).abs() < 1e-12);
        assert!((contiguous_front(&occupied, 0.001, 0.005) - 0.0175).abs() < 1e-12);
        assert_eq!(contiguous_front(&[], 0.0, 0.005), 0.0);
    }

    /// A hydrostatic profile with a row-by-row zigzag of ±10 % of the bed pressure: the
    /// per-row fit sees the zigzag, the fit through the means of adjacent rows does not.
    #[test]
    fn the_two_row_pressure_slope_cancels_a_row_by_row_zigzag() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/incline_periodic.toml");
        let scene = grainflow_solver::scene::load_scene_file(&path, &[]).unwrap().scene;
        let depth = InclineLayer::of_scene(&scene).unwrap().depth_m;
        let theta = scene.physics.gravity.as_ref().unwrap().incline_deg.to_radians();
        let slope = scene.material.density_kg_m3 * 9.81 * theta.cos();
        let dir = std::env::temp_dir().join(format!("grainflow-zigzag-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("probes")).unwrap();
        let mut csv = String::from(
            "time_s,y_m,count,u_m_s,v_m_s,speed_m_s,pressure_pa,friction_mu,shear_stress_pa,inertial_number\n",
        );
        let rows = 20;
        for k in 0..rows {
            let y = (k as f64 + 0.5) * depth / rows as f64;
            let zigzag = if k % 2 == 0 { 0.1 } else { -0.1 } * slope * depth;
            csv.push_str(&format!("5,{y},8,0.1,0,0.1,{},0.45,1,0.1\n", slope * (depth - y) + zigzag));
        }
        std::fs::write(dir.join("probes/profile.csv"), csv).unwrap();
        let figures = incline(&scene, &dir, "profile");
        let get = |name: &str| figures.iter().find(|(n, _)| n == name).map(|f| f.1).unwrap();
        assert!(get("pressure_slope_error") > 0.01, "{figures:?}");
        assert!(get("pressure_slope_error_two_row") < 1e-9, "{figures:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A probe that reads the continuum spin-up itself (the thick layer at 28°, still
    /// accelerating at 8–10 s) has no error against it, the spin-up's drift as its own, and
    /// the steady profile's L2 of a layer that has not arrived.
    #[test]
    fn a_run_that_follows_the_continuum_spin_up_has_no_spin_up_error() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/incline_periodic.toml");
        let overrides =
            ["physics.gravity.incline_deg=28", "blocks.0.rect.max_m=[0.0464, 0.0435]", "domain.max_m=[0.0464, 0.1]"]
                .map(String::from);
        let scene = grainflow_solver::scene::load_scene_file(&path, &overrides).unwrap().scene;
        let layer = InclineLayer::of_scene(&scene).unwrap();
        let times = [8.0, 9.0, 10.0];
        let reference = layer.spin_up(SPIN_UP_CELLS, SPIN_UP_STEP_S, &times);
        let dir = std::env::temp_dir().join(format!("grainflow-spin-up-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("probes")).unwrap();
        let mut csv = String::from(
            "time_s,y_m,count,u_m_s,v_m_s,speed_m_s,pressure_pa,friction_mu,shear_stress_pa,inertial_number\n",
        );
        let rows = 25;
        for (i, t) in times.iter().enumerate() {
            for k in 0..rows {
                let y = (k as f64 + 0.5) * layer.depth_m / rows as f64;
                let u = reference.velocity(i, y);
                csv.push_str(&format!("{t},{y},8,{u},0,{u},{},0.53,1,0.37\n", 1000.0 * (layer.depth_m - y)));
            }
        }
        std::fs::write(dir.join("probes/profile.csv"), csv).unwrap();
        let figures = incline(&scene, &dir, "profile");
        let get = |name: &str| figures.iter().find(|(n, _)| n == name).map(|f| f.1).unwrap();
        assert!(get("velocity_l2_error_spin_up") < 1e-12, "{figures:?}");
        // 25 bins of equal count: their mean is the midpoint rule of the spin-up's depth mean.
        assert!((get("speed_drift") - get("spin_up_speed_drift")).abs() < 2e-3, "{figures:?}");
        assert!(get("spin_up_speed_drift") > 0.01, "the layer still accelerates: {figures:?}");
        assert!(get("velocity_l2_error") > 0.02, "it is not the steady profile yet: {figures:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_disturbance_growth_rate_is_the_slope_of_its_log_over_the_second_half() {
        let dir = std::env::temp_dir().join(format!("grainflow-disturbance-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("probes")).unwrap();
        // rms = 1e-5 e^{2t} from t = 1 on (after a start that the fit must leave out).
        let mut csv = String::from("time_s,rms_normal_velocity_m_s,max_normal_velocity_m_s\n");
        for k in 0..=100 {
            let t = k as f64 * 0.02;
            let rms = if t < 1.0 { 1e-3 } else { 1e-5 * (2.0 * t).exp() };
            csv.push_str(&format!("{t},{rms},{}\n", 3.0 * rms));
        }
        std::fs::write(dir.join("probes/disturbance.csv"), csv).unwrap();
        let figures = disturbance(&dir, "disturbance");
        let get = |name: &str| figures.iter().find(|(n, _)| n == name).map(|f| f.1).unwrap();
        assert!((get("disturbance_growth_rate_1_s") - 2.0).abs() < 1e-9, "{figures:?}");
        // The late size is the mean over t ≥ 1.5 s, the largest |v| its maximum there.
        let late: Vec<f64> = (75..=100).map(|k| 1e-5 * (2.0 * k as f64 * 0.02).exp()).collect();
        let mean = late.iter().sum::<f64>() / late.len() as f64;
        assert!((get("disturbance_rms_m_s") / mean - 1.0).abs() < 1e-12);
        assert!((get("disturbance_max_m_s") / (3.0 * 1e-5 * 4f64.exp()) - 1.0).abs() < 1e-12);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
