//! Range checks of a scene's probes: names, times, the fields each kind needs, and their targets.

use super::{Checker, is_plain_name};
use crate::scene::{Probe, ProbeKind, Scene};
use std::collections::HashSet;

/// Every probe: a plain, unique name, times where its kind samples at times, the fields its
/// kind needs, positive sizes and an increasing x range.
pub(super) fn check_probes(c: &mut Checker, scene: &Scene) {
    let d = &scene.domain;
    let mut names = HashSet::new();
    for (i, probe) in scene.probes.iter().enumerate() {
        let p = format!("probes.{i}");
        if !is_plain_name(&probe.name) {
            c.fail(
                format!("{p}.name"),
                format!("'{}' must be non-empty and use only letters, digits, '_' and '-'", probe.name),
            );
        }
        if !names.insert(probe.name.clone()) {
            c.fail(format!("{p}.name"), format!("probe name '{}' is used twice", probe.name));
        }
        let needs_times = matches!(probe.kind, ProbeKind::Profile | ProbeKind::WallPressure | ProbeKind::FreeSurface);
        if needs_times && probe.times_s.is_empty() {
            c.fail(format!("{p}.times_s"), format!("a {:?} probe needs at least one time", probe.kind));
        }
        for (k, t) in probe.times_s.iter().enumerate() {
            // Times after time.end_s are allowed (a run shortened with --set skips them).
            c.range(&format!("{p}.times_s.{k}"), *t, 0.0, 1e5, false, false);
        }
        if probe.kind == ProbeKind::Profile {
            match probe.x_m {
                None => c.fail(format!("{p}.x_m"), "a profile probe needs x_m"),
                Some(x) => c.range(&format!("{p}.x_m"), x, d.min_m[0], d.max_m[0], false, false),
            }
        }
        if probe.kind == ProbeKind::WallPressure && probe.y_m.is_none() {
            c.fail(format!("{p}.y_m"), "a wall_pressure probe needs y_m (the wall's surface)");
        }
        check_probe_targets(c, scene, &p, probe);
        if let Some(v) = probe.interval_s {
            c.positive(&format!("{p}.interval_s"), v);
        }
        if let Some(v) = probe.bin_m {
            c.positive(&format!("{p}.bin_m"), v);
        }
        if let Some(v) = probe.half_width_m {
            c.positive(&format!("{p}.half_width_m"), v);
        }
        if let Some(a) = probe.average_s {
            check_average_window(c, &p, probe, a);
        }
        if let Some([a, b]) = probe.x_range_m
            && (b.is_nan() || b <= a)
        {
            c.fail(format!("{p}.x_range_m"), format!("must be increasing, got [{a}, {b}]"));
        }
    }
}

/// A profile's averaging window: positive, after t = 0 and shorter than the gap between
/// any two of its times, so that every row averages a window of its own.
fn check_average_window(c: &mut Checker, p: &str, probe: &Probe, average_s: f64) {
    let field = format!("{p}.average_s");
    if probe.kind != ProbeKind::Profile {
        c.fail(field, format!("only a profile probe averages over a window, not a {:?} probe", probe.kind));
        return;
    }
    if !(average_s.is_finite() && average_s > 0.0) {
        c.fail(field, format!("must be a positive number of seconds, got {average_s}"));
        return;
    }
    let mut times = probe.times_s.clone();
    times.sort_by(f64::total_cmp);
    if let Some(&first) = times.first()
        && average_s > first + 1e-12
    {
        c.fail(field, format!("{average_s} s reaches before t = 0 from the first time, {first} s"));
        return;
    }
    if let Some((a, b)) = times.windows(2).map(|w| (w[0], w[1])).find(|(a, b)| average_s > b - a + 1e-12) {
        let gap = ((b - a) * 1e12).round() / 1e12;
        c.fail(
            field,
            format!(
                "{average_s} s is longer than the {gap} s between the times {a} s and {b} s: the windows would overlap"
            ),
        );
    }
}

/// The outlet of a `discharge` probe and the wall of a `wall_force` probe must exist.
fn check_probe_targets(c: &mut Checker, scene: &Scene, p: &str, probe: &Probe) {
    match probe.kind {
        ProbeKind::Discharge => {
            if scene.outlets.is_empty() {
                c.fail(format!("{p}.kind"), "a discharge probe needs at least one [[outlets]] region");
            }
            if let Some(name) = &probe.outlet
                && !scene.outlets.iter().any(|o| &o.name == name)
            {
                let known: Vec<&str> = scene.outlets.iter().map(|o| o.name.as_str()).collect();
                c.fail(format!("{p}.outlet"), format!("no outlet is named '{name}' (outlets: {known:?})"));
            }
        }
        ProbeKind::WallForce => match &probe.wall {
            None => c.fail(format!("{p}.wall"), "a wall_force probe needs wall (the name of a wall)"),
            Some(name) => {
                if !scene.walls.iter().any(|w| &w.name == name) {
                    let known: Vec<&str> = scene.walls.iter().map(|w| w.name.as_str()).collect();
                    c.fail(format!("{p}.wall"), format!("no wall is named '{name}' (walls: {known:?})"));
                }
            }
        },
        _ => {}
    }
    if probe.outlet.is_some() && probe.kind != ProbeKind::Discharge {
        c.fail(format!("{p}.outlet"), "only a discharge probe reads an outlet");
    }
    if probe.wall.is_some() && probe.kind != ProbeKind::WallForce {
        c.fail(format!("{p}.wall"), "only a wall_force probe reads a wall");
    }
}
