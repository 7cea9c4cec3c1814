//! The study's report: `study.csv` (one row per run), `study.md` (a table, the reference,
//! the observed order of convergence) and the plots.

use super::{RunRecord, Study, plot};
use std::fmt::Write as _;
use std::path::Path;

/// A figure as the report prints it: four decimals, or four significant digits for the
/// small values (speeds in m/s, a disturbance) that four decimals would print as zero.
pub fn format_figure(v: f64) -> String {
    if is_small(v) { format!("{v:.3e}") } else { format!("{v:.4}") }
}

/// Whether fixed decimals would print `v` as (nearly) zero.
fn is_small(v: f64) -> bool {
    v != 0.0 && v.abs() < 1e-3
}

/// The main error figure of a study's reference.
pub fn primary_error(records: &[RunRecord]) -> Option<&'static str> {
    ["velocity_l2_error", "runout_error", "disturbance_rms_m_s"]
        .into_iter()
        .find(|name| records.iter().any(|r| r.figure(name).is_some()))
}

/// Least-squares slope of log(error) against log(l): the observed order of convergence.
pub fn observed_order(records: &[RunRecord], figure: &str) -> Option<f64> {
    let pts: Vec<(f64, f64)> = records
        .iter()
        .filter_map(|r| r.figure(figure).filter(|e| *e > 0.0).map(|e| (r.spacing_m.ln(), e.ln())))
        .collect();
    let distinct = pts.iter().map(|p| (p.0 * 1e9) as i64).collect::<std::collections::BTreeSet<_>>().len();
    if distinct < 2 {
        return None;
    }
    Some(super::metrics::least_squares_slope(&pts))
}

pub fn write(study: &Study, records: &[RunRecord], notes: &[String], out: &Path, command: &str) -> std::io::Result<()> {
    let mut figure_names: Vec<String> = Vec::new();
    for r in records {
        for (n, _) in &r.figures {
            if !figure_names.contains(n) {
                figure_names.push(n.clone());
            }
        }
    }
    let keys: Vec<String> = study.vary.iter().flat_map(|v| v.key.iter().chain(&v.keys).cloned()).collect();
    let mut csv = String::new();
    let mut header: Vec<String> = keys.clone();
    header.extend(
        [
            "spacing_m",
            "particles",
            "steps",
            "particle_steps",
            "wall_time_s",
            "status",
            "max_density_deviation",
            "pressure_ringing",
        ]
        .map(String::from),
    );
    header.extend(figure_names.iter().cloned());
    csv.push_str(&header.join(","));
    csv.push('\n');
    for r in records {
        let mut row: Vec<String> = r.settings.iter().map(|(_, v)| v.replace(',', ";")).collect();
        row.extend([
            r.spacing_m.to_string(),
            r.particles.to_string(),
            r.steps.to_string(),
            r.particle_steps.to_string(),
            format!("{:.3}", r.wall_time_s),
            r.status.clone(),
            format!("{:.5}", r.max_density_deviation),
            format!("{:.5}", r.pressure_ringing),
        ]);
        row.extend(figure_names.iter().map(|n| {
            r.figure(n).map_or(String::new(), |v| if is_small(v) { format!("{v:.6e}") } else { format!("{v:.6}") })
        }));
        csv.push_str(&row.join(","));
        csv.push('\n');
    }
    std::fs::write(out.join("study.csv"), csv)?;

    let mut md = String::new();
    let _ = writeln!(md, "# Study `{}`\n\n{}\n\nRegenerate with `{command}`.\n", study.name, study.description.trim());
    let _ = writeln!(
        md,
        "| {} | l (m) | particles | steps | particle-steps | wall (s) | status | {} |",
        keys.join(" | "),
        figure_names.join(" | ")
    );
    let _ = writeln!(md, "|{}", "---|".repeat(keys.len() + 6 + figure_names.len()));
    for r in records {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {:.3e} | {:.1} | {} | {} |",
            r.settings.iter().map(|(_, v)| v.as_str()).collect::<Vec<_>>().join(" | "),
            r.spacing_m,
            r.particles,
            r.steps,
            r.particle_steps as f64,
            r.wall_time_s,
            r.status,
            figure_names.iter().map(|n| r.figure(n).map_or("–".into(), format_figure)).collect::<Vec<_>>().join(" | ")
        );
    }
    md.push('\n');
    for n in notes {
        let _ = writeln!(md, "- {n}");
    }
    if let Some(primary) = primary_error(records) {
        if let Some(order) = observed_order(records, primary) {
            let _ = writeln!(md, "- Observed order of convergence of `{primary}` in l: {order:.2}");
        }
        plot::error_vs_wall_time(&out.join("error_vs_wall_time.png"), records, primary)?;
        plot::error_vs_spacing(&out.join("error_vs_spacing.png"), records, primary, observed_order(records, primary))?;
        let _ = writeln!(
            md,
            "\n![error against wall time](error_vs_wall_time.png)\n\n![error against l](error_vs_spacing.png)"
        );
    }
    std::fs::write(out.join("study.md"), md)
}
