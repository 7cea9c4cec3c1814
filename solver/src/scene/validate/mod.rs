//! Range checks of a parsed scene; every problem is reported, each naming its key path.

mod probes;

use super::{RheologyKind, Scene};
use crate::geometry::{Solid, lattice_points_in_block};
use serde::{Deserialize, Serialize};
use std::collections::HashSet;

/// One problem in a scene: where it is and what would be valid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneError {
    /// File name or label of the scene text.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub source_name: Option<String>,
    /// Dotted key path, e.g. `numerics.courant` or `probes.2.x_m`.
    pub path: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub line: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub column: Option<u32>,
    pub message: String,
}

impl SceneError {
    pub fn at(path: &str, message: impl Into<String>) -> Self {
        Self { source_name: None, path: path.to_string(), line: None, column: None, message: message.into() }
    }
}

impl std::fmt::Display for SceneError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some(name) = &self.source_name {
            write!(f, "{name}:")?;
        }
        if let (Some(l), Some(c)) = (self.line, self.column) {
            write!(f, "{l}:{c}:")?;
        }
        if self.source_name.is_some() || self.line.is_some() {
            write!(f, " ")?;
        }
        if self.path.is_empty() {
            write!(f, "error: {}", self.message)
        } else {
            write!(f, "error: {}: {}", self.path, self.message)
        }
    }
}

/// All the problems of one scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneErrors(pub Vec<SceneError>);

impl SceneErrors {
    pub fn single(e: SceneError) -> Self {
        Self(vec![e])
    }
}

impl std::fmt::Display for SceneErrors {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, e) in self.0.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{e}")?;
        }
        Ok(())
    }
}

impl std::error::Error for SceneErrors {}

struct Checker {
    errors: Vec<SceneError>,
}

impl Checker {
    fn fail(&mut self, path: impl AsRef<str>, message: impl Into<String>) {
        self.errors.push(SceneError::at(path.as_ref(), message));
    }
    fn finite(&mut self, path: &str, v: f64) -> bool {
        if !v.is_finite() {
            self.fail(path, format!("must be a finite number, got {v}"));
            return false;
        }
        true
    }
    /// lo < v < hi (open) or lo <= v <= hi (closed), with a readable message.
    fn range(&mut self, path: &str, v: f64, lo: f64, hi: f64, open_lo: bool, open_hi: bool) {
        if !self.finite(path, v) {
            return;
        }
        let ok_lo = if open_lo { v > lo } else { v >= lo };
        let ok_hi = if open_hi { v < hi } else { v <= hi };
        if !(ok_lo && ok_hi) {
            let l = if open_lo { "(" } else { "[" };
            let h = if open_hi { ")" } else { "]" };
            self.fail(path, format!("must be in {l}{lo}, {hi}{h}, got {v}"));
        }
    }
    fn positive(&mut self, path: &str, v: f64) {
        if self.finite(path, v) && v <= 0.0 {
            self.fail(path, format!("must be > 0, got {v}"));
        }
    }
}

/// Checks every value of a parsed scene. Returns all problems found.
pub fn validate(scene: &Scene) -> Vec<SceneError> {
    let mut c = Checker { errors: Vec::new() };
    let d = &scene.domain;
    for axis in 0..2 {
        c.finite(&format!("domain.min_m.{axis}"), d.min_m[axis]);
        c.finite(&format!("domain.max_m.{axis}"), d.max_m[axis]);
        if d.max_m[axis] <= d.min_m[axis] {
            c.fail(
                format!("domain.max_m.{axis}"),
                format!("must be greater than domain.min_m.{axis} ({} <= {})", d.max_m[axis], d.min_m[axis]),
            );
        }
    }
    if let Some(g) = &scene.physics.gravity {
        c.range("physics.gravity.magnitude_m_s2", g.magnitude_m_s2, 0.0, 1000.0, false, false);
        c.range("physics.gravity.incline_deg", g.incline_deg, -90.0, 90.0, true, true);
    }
    c.range("material.density_kg_m3", scene.material.density_kg_m3, 0.0, 1e5, true, false);

    match scene.physics.rheology {
        RheologyKind::MuI => match &scene.mu_i {
            None => c.fail("mu_i", "physics.rheology is 'mu_i' but the [mu_i] table is missing"),
            Some(m) => {
                c.range("mu_i.mu_s", m.mu_s, 0.0, 10.0, false, true);
                c.range("mu_i.mu_2", m.mu_2, 0.0, 10.0, true, true);
                if m.mu_s >= m.mu_2 {
                    c.fail("mu_i.mu_2", format!("must be greater than mu_i.mu_s ({} <= {})", m.mu_2, m.mu_s));
                }
                c.range("mu_i.i0", m.i0, 0.0, 10.0, true, false);
                c.range("mu_i.grain_diameter_m", m.grain_diameter_m, 0.0, 1.0, true, false);
                c.range("mu_i.volume_fraction", m.volume_fraction, 0.0, 1.0, true, false);
                c.range("mu_i.eta_max_pa_s", m.eta_max_pa_s, 0.0, 1e7, true, false);
                c.range("mu_i.regularisation_alpha", m.regularisation_alpha, 0.0, 2.0, true, true);
                let curve_valid = m.mu_2 > m.mu_s && m.mu_s >= 0.0 && m.i0 > 0.0;
                if m.law == crate::scene::FrictionLaw::PartiallyRegularised
                    && curve_valid
                    && m.regularisation_alpha > 0.0
                    && m.regularisation_alpha < 2.0
                    && let Err(why) =
                        crate::stages::well_posedness::PartialRegularisation::new(m, m.regularisation_alpha)
                {
                    c.fail("mu_i.law", why);
                }
                if m.law == crate::scene::FrictionLaw::Paper
                    && m.regularisation_alpha != crate::stages::well_posedness::DEFAULT_ALPHA
                {
                    c.fail("mu_i.regularisation_alpha", "is read only by mu_i.law = \"partially_regularised\"");
                }
            }
        },
        RheologyKind::Newtonian => match &scene.newtonian {
            None => c.fail("newtonian", "physics.rheology is 'newtonian' but the [newtonian] table is missing"),
            Some(n) => c.range("newtonian.viscosity_pa_s", n.viscosity_pa_s, 0.0, 1e7, true, false),
        },
        RheologyKind::None => {}
    }
    if scene.mu_i.is_some() && scene.physics.rheology != RheologyKind::MuI {
        c.fail("mu_i", "a [mu_i] table is given but physics.rheology is not 'mu_i'");
    }
    if scene.newtonian.is_some() && scene.physics.rheology != RheologyKind::Newtonian {
        c.fail("newtonian", "a [newtonian] table is given but physics.rheology is not 'newtonian'");
    }
    match (&scene.pressure_smoothing, scene.physics.noise_control) {
        (Some(ps), super::NoiseControl::PressureSmoothing) => {
            c.range("pressure_smoothing.blend", ps.blend, 0.0, 1.0, true, false)
        }
        (Some(_), super::NoiseControl::None) => c.fail(
            "pressure_smoothing",
            "a [pressure_smoothing] table is given but physics.noise_control is not 'pressure_smoothing'",
        ),
        _ => {}
    }
    match (&scene.particle_collision, scene.physics.particle_collision) {
        (Some(pc), true) => {
            c.range("particle_collision.distance_spacings", pc.distance_spacings, 0.0, 1.0, true, false);
            c.range("particle_collision.restitution", pc.restitution, 0.0, 1.0, false, false);
        }
        (Some(_), false) => c.fail(
            "particle_collision",
            "a [particle_collision] table is given but physics.particle_collision is not true",
        ),
        _ => {}
    }

    let n = &scene.numerics;
    let l = n.particle_spacing_m;
    c.positive("numerics.particle_spacing_m", l);
    let extent = (d.max_m[0] - d.min_m[0]).min(d.max_m[1] - d.min_m[1]);
    if l > 0.0 && extent.is_finite() && l > extent / 4.0 {
        c.fail(
            "numerics.particle_spacing_m",
            format!("{l} m is too coarse for a domain {extent} m across (at most a quarter of it)"),
        );
    }
    c.range("numerics.support_ratio", n.support_ratio, 2.0, 6.0, false, false);
    if let Some(ratio) = n.viscous_support_ratio {
        if !(ratio.is_finite() && ratio >= 2.0) {
            c.fail("numerics.viscous_support_ratio", format!("{ratio} must be at least 2"));
        } else if ratio > n.support_ratio {
            c.fail(
                "numerics.viscous_support_ratio",
                format!(
                    "{ratio} exceeds numerics.support_ratio ({}), the reach of the neighbour list",
                    n.support_ratio
                ),
            );
        } else if scene.physics.rheology == RheologyKind::None {
            c.fail("numerics.viscous_support_ratio", "is read only when physics.rheology names a viscous term");
        } else if n.viscous_solver == crate::scene::ViscousSolver::ExplicitCorrector {
            c.fail(
                "numerics.viscous_support_ratio",
                "explicit_corrector sums the viscous term in the pressure corrector's pass, at \
                 numerics.support_ratio; use \"implicit\", \"substep\" or \"explicit\"",
            );
        }
    }
    c.range("numerics.sound_speed_m_s", n.sound_speed_m_s, 0.0, 1e5, true, false);
    c.range("numerics.courant", n.courant, 0.0, 1.0, true, true);
    if let Some(dt) = n.dt_s {
        c.range("numerics.dt_s", dt, 0.0, 1.0, true, false);
    }
    c.range("numerics.cg_tolerance", n.cg_tolerance, 0.0, 0.1, true, false);
    if n.cg_max_iterations == 0 {
        c.fail("numerics.cg_max_iterations", "must be at least 1");
    }
    c.range("numerics.free_surface_beta", n.free_surface_beta, 0.5, 1.0, false, true);
    c.range("numerics.density_diffusion", n.density_diffusion, 0.0, 1.0, false, false);
    c.range("numerics.artificial_viscosity", n.artificial_viscosity, 0.0, 1.0, false, false);
    c.range("numerics.shifting_coefficient", n.shifting_coefficient, 0.0, 10.0, true, false);
    if n.particle_shifting == crate::scene::ParticleShifting::None
        && n.shifting_coefficient.is_finite()
        && n.shifting_coefficient != super::Numerics::default_shifting_coefficient()
    {
        c.fail("numerics.shifting_coefficient", "is read only by numerics.particle_shifting = \"fickian\"");
    }
    if n.viscous_operator == crate::scene::ViscousOperator::FullStress {
        if scene.physics.rheology == RheologyKind::None {
            c.fail("numerics.viscous_operator", "is read only when physics.rheology names a viscous term");
        } else if n.viscous_solver == crate::scene::ViscousSolver::ExplicitCorrector {
            c.fail(
                "numerics.viscous_operator",
                "full_stress runs with numerics.viscous_solver = \"implicit\", \"substep\" or \"explicit\"; \
                 explicit_corrector sums the Laplacian form in the corrector's pass",
            );
        }
    }
    if n.surface_points && n.pressure_gradient != crate::scene::PressureGradient::Consistent {
        c.fail(
            "numerics.surface_points",
            "the surface points are read only by numerics.pressure_gradient = \"consistent\"",
        );
    }
    if n.surface_fill && n.number_density != crate::scene::NumberDensityForm::Summation {
        c.fail(
            "numerics.surface_fill",
            "the surface fill completes the kernel sum of numerics.number_density = \"summation\"; \
             the continuity density reads no kernel sum",
        );
    }
    if n.pressure_gradient.reads_fill() && !n.surface_fill {
        let reads = match n.pressure_gradient {
            crate::scene::PressureGradient::SymmetricGhost => {
                "symmetric_ghost sums the surface fill's columns as ghost particles"
            }
            _ => "symmetric_filled corrects by the moment matrix completed by the surface fill's columns",
        };
        c.fail("numerics.pressure_gradient", format!("{reads}; it needs numerics.surface_fill = true"));
    }
    if n.compression_correction == crate::scene::CompressionCorrection::SelfWeight {
        let field = "numerics.compression_correction";
        if !n.pressure_gradient.reads_fill() {
            c.fail(
                field,
                "self_weight corrects the repulsive part of numerics.pressure_gradient = \"symmetric_filled\" \
                 or \"symmetric_ghost\"; the other forms read the compression differently",
            );
        }
        if scene.physics.rheology != RheologyKind::None {
            if n.viscous_operator != crate::scene::ViscousOperator::Laplacian {
                c.fail(field, "self_weight's viscous gain C_v is the Laplacian operator's; full_stress has its own");
            } else if n.viscous_solver == crate::scene::ViscousSolver::ExplicitCorrector {
                c.fail(
                    field,
                    "self_weight scales the predictor's viscous increment; explicit_corrector sums it in the \
                     corrector's pass (use \"implicit\", \"substep\" or \"explicit\")",
                );
            }
        }
    }
    if n.surface_repulsion == crate::scene::SurfaceRepulsion::Tangential
        && n.pressure_gradient != crate::scene::PressureGradient::SymmetricGhost
    {
        c.fail(
            "numerics.surface_repulsion",
            "tangential lets the fill's ghost pressures hold the surface row along its normal; it needs \
             numerics.pressure_gradient = \"symmetric_ghost\"",
        );
    }
    c.range("time.end_s", scene.time.end_s, 0.0, 1e5, true, false);
    c.range("guards.max_mach", scene.guards.max_mach, 0.0, 10.0, true, false);
    c.range("guards.max_compression", scene.guards.max_compression, 0.0, 1.0, true, true);
    c.range("guards.max_unplanned_loss_fraction", scene.guards.max_unplanned_loss_fraction, 0.0, 1.0, false, false);
    c.range("output.snapshot_interval_s", scene.output.snapshot_interval_s, 0.0, 1e5, false, false);
    let mut seen_fields = HashSet::new();
    for (i, f) in scene.output.fields.iter().enumerate() {
        if !seen_fields.insert(*f) {
            c.fail(format!("output.fields.{i}"), format!("field {f:?} is listed twice"));
        }
    }

    if scene.physics.periodic_x && l > 0.0 {
        let width = d.max_m[0] - d.min_m[0];
        let cells = width / l;
        if (cells - cells.round()).abs() > 1e-6 * cells.max(1.0) {
            c.fail(
                "domain.max_m.0",
                format!("with physics.periodic_x the domain width ({width} m) must be a whole number of particle spacings ({l} m)"),
            );
        }
        if width < 3.0 * (n.support_ratio + 1.0) * l {
            c.fail(
                "domain.max_m.0",
                format!(
                    "with physics.periodic_x the domain must be at least 3 (re + l) wide ({} m)",
                    3.0 * (n.support_ratio + 1.0) * l
                ),
            );
        }
    }

    for (i, w) in scene.walls.iter().enumerate() {
        let p = format!("walls.{i}");
        match (&w.rect, &w.polyline) {
            (Some(_), Some(_)) => c.fail(&p, "give either 'box' or 'polyline', not both"),
            (None, None) => c.fail(&p, "a wall needs a 'box' or a 'polyline'"),
            (Some(r), None) => check_rect(&mut c, &format!("{p}.box"), r),
            (None, Some(line)) => {
                if line.len() < 2 {
                    c.fail(format!("{p}.polyline"), "needs at least 2 points");
                }
                for (k, pair) in line.windows(2).enumerate() {
                    let len = ((pair[1][0] - pair[0][0]).powi(2) + (pair[1][1] - pair[0][1]).powi(2)).sqrt();
                    if len.is_nan() || len <= 0.0 {
                        c.fail(format!("{p}.polyline.{}", k + 1), "segment of zero length (repeated point)");
                    }
                }
            }
        }
        if let Some(t) = w.remove_at_s {
            c.range(&format!("{p}.remove_at_s"), t, 0.0, 1e5, false, false);
        }
        if let Some(m) = &w.motion {
            check_motion(&mut c, scene, &format!("{p}.motion"), m);
        }
    }

    if scene.blocks.is_empty() {
        c.fail("blocks", "a scene needs at least one block of material");
    }
    for (i, b) in scene.blocks.iter().enumerate() {
        let p = format!("blocks.{i}");
        match (&b.rect, &b.polygon) {
            (Some(_), Some(_)) => c.fail(&p, "give either 'rect' or 'polygon', not both"),
            (None, None) => c.fail(&p, "a block needs a 'rect' or a 'polygon'"),
            (Some(r), None) => check_rect(&mut c, &format!("{p}.rect"), r),
            (None, Some(poly)) => {
                if poly.len() < 3 {
                    c.fail(format!("{p}.polygon"), "needs at least 3 points");
                }
            }
        }
        let (lo, hi) = b.bounds();
        if lo[0] < d.min_m[0] - 1e-9
            || lo[1] < d.min_m[1] - 1e-9
            || hi[0] > d.max_m[0] + 1e-9
            || hi[1] > d.max_m[1] + 1e-9
        {
            c.fail(
                &p,
                format!("block [{:?} .. {:?}] is not inside the domain [{:?} .. {:?}]", lo, hi, d.min_m, d.max_m),
            );
        }
        for k in 0..2 {
            c.finite(&format!("{p}.velocity_m_s.{k}"), b.velocity_m_s[k]);
        }
    }

    check_outlets(&mut c, scene);
    check_inlets(&mut c, scene);

    probes::check_probes(&mut c, scene);

    // Geometry checks need a sane spacing; skip them when earlier checks failed there.
    if c.errors.is_empty() {
        check_geometry(&mut c, scene);
    }
    c.errors
}

/// A wall's motion: one translation or one rotation (with its centre), finite, slower
/// than sound, and not across a periodic x.
fn check_motion(c: &mut Checker, scene: &Scene, p: &str, m: &super::WallMotion) {
    c.range(&format!("{p}.start_s"), m.start_s, 0.0, 1e5, false, false);
    if scene.physics.periodic_x {
        c.fail(p, "moving walls are not supported with physics.periodic_x");
    }
    let c0 = scene.numerics.sound_speed_m_s;
    match (m.translate_m_s, m.rotate_rad_s) {
        (Some(_), Some(_)) => c.fail(p, "give either 'translate_m_s' or 'rotate_rad_s', not both"),
        (None, None) => c.fail(p, "a motion needs 'translate_m_s' or 'rotate_rad_s'"),
        (Some(v), None) => {
            let ok = (0..2).all(|k| c.finite(&format!("{p}.translate_m_s.{k}"), v[k]));
            if ok && v[0].hypot(v[1]) >= c0 {
                c.fail(format!("{p}.translate_m_s"), format!("the wall must move slower than sound ({c0} m/s)"));
            }
            if m.centre_m.is_some() {
                c.fail(format!("{p}.centre_m"), "only a rotation has a centre");
            }
        }
        (None, Some(rate)) => {
            c.range(&format!("{p}.rotate_rad_s"), rate, -1e4, 1e4, false, false);
            match m.centre_m {
                None => c.fail(format!("{p}.centre_m"), "a rotation needs its centre"),
                Some(centre) => {
                    for (k, v) in centre.iter().enumerate() {
                        c.finite(&format!("{p}.centre_m.{k}"), *v);
                    }
                }
            }
        }
    }
}

/// An inlet: finite, slower than sound, a whole number of spacings thick, its segment
/// inside the domain and outside every wall.
fn check_inlets(c: &mut Checker, scene: &Scene) {
    let (l, d, c0) = (scene.numerics.particle_spacing_m, &scene.domain, scene.numerics.sound_speed_m_s);
    for (i, inlet) in scene.inlets.iter().enumerate() {
        let p = format!("inlets.{i}");
        let finite = (0..2).all(|k| c.finite(&format!("{p}.origin_m.{k}"), inlet.origin_m[k]))
            & (0..2).all(|k| c.finite(&format!("{p}.velocity_m_s.{k}"), inlet.velocity_m_s[k]));
        let speed = inlet.velocity_m_s[0].hypot(inlet.velocity_m_s[1]);
        if finite && !(speed > 0.0 && speed < c0) {
            c.fail(format!("{p}.velocity_m_s"), format!("the speed must be in (0, {c0}) m/s (c0), got {speed}"));
        }
        c.positive(&format!("{p}.thickness_m"), inlet.thickness_m);
        let spacings = inlet.thickness_m / l;
        if inlet.thickness_m > 0.0 && l > 0.0 && (spacings < 0.5 || (spacings - spacings.round()).abs() > 1e-6) {
            c.fail(
                format!("{p}.thickness_m"),
                format!("must be a whole number of spacings (l = {l} m), got {spacings:.4} l"),
            );
        }
        if !(finite && speed > 0.0 && inlet.thickness_m > 0.0 && l > 0.0) {
            continue;
        }
        // The segment's far end first, so that its rows (checked below) stay in the domain.
        let (_, across) = crate::stages::inflow::frame(inlet);
        let end = [0, 1].map(|k| inlet.origin_m[k] + inlet.thickness_m * across[k]);
        let within = |q: [f64; 2]| (0..2).all(|k| q[k] >= d.min_m[k] && q[k] <= d.max_m[k]);
        if !within(inlet.origin_m) || !within(end) {
            c.fail(&p, format!("the segment reaches ({:.4}, {:.4}) m, outside the domain", end[0], end[1]));
            continue;
        }
        let solid = Solid::new(scene);
        for q in crate::stages::inflow::row(inlet, l, 0.0) {
            let inside = q[0] > d.min_m[0] && q[0] < d.max_m[0] && q[1] > d.min_m[1] && q[1] < d.max_m[1];
            if !inside {
                c.fail(&p, format!("the segment reaches ({:.4}, {:.4}) m, outside the domain", q[0], q[1]));
                break;
            }
            if let Some(w) = solid.wall_at(q) {
                c.fail(&p, format!("the segment crosses walls.{w} at ({:.4}, {:.4}) m", q[0], q[1]));
                break;
            }
        }
    }
}

/// Names valid in a file name or key: letters, digits, '_' and '-'.
fn is_plain_name(name: &str) -> bool {
    !name.is_empty() && name.chars().all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-')
}

fn check_outlets(c: &mut Checker, scene: &Scene) {
    let d = &scene.domain;
    let mut names = HashSet::new();
    for (i, o) in scene.outlets.iter().enumerate() {
        let p = format!("outlets.{i}");
        if !o.name.is_empty() && !is_plain_name(&o.name) {
            c.fail(format!("{p}.name"), format!("'{}' must use only letters, digits, '_' and '-'", o.name));
        }
        if !o.name.is_empty() && !names.insert(o.name.clone()) {
            c.fail(format!("{p}.name"), format!("outlet name '{}' is used twice", o.name));
        }
        let r = &o.rect;
        check_rect(c, &format!("{p}.box"), r);
        let overlaps = (0..2).all(|k| r.min_m[k] < d.max_m[k] && r.max_m[k] > d.min_m[k]);
        let ordered = (0..2).all(|k| r.max_m[k] > r.min_m[k]);
        if ordered && !overlaps {
            c.fail(
                format!("{p}.box"),
                format!("[{:?} .. {:?}] lies outside the domain [{:?} .. {:?}]", r.min_m, r.max_m, d.min_m, d.max_m),
            );
        }
        for (b, block) in scene.blocks.iter().enumerate() {
            let (lo, hi) = block.bounds();
            if (0..2).all(|k| lo[k] < r.max_m[k] && hi[k] > r.min_m[k]) {
                c.fail(format!("{p}.box"), format!("overlaps blocks.{b}: material would leave at the first step"));
            }
        }
    }
}

fn check_rect(c: &mut Checker, path: &str, r: &super::Rect) {
    for k in 0..2 {
        if c.finite(&format!("{path}.min_m.{k}"), r.min_m[k])
            && c.finite(&format!("{path}.max_m.{k}"), r.max_m[k])
            && r.max_m[k] <= r.min_m[k]
        {
            c.fail(
                format!("{path}.max_m.{k}"),
                format!("must be greater than min_m.{k} ({} <= {})", r.max_m[k], r.min_m[k]),
            );
        }
    }
}

fn check_geometry(c: &mut Checker, scene: &Scene) {
    let l = scene.numerics.particle_spacing_m;
    let area: f64 = scene
        .blocks
        .iter()
        .map(|b| {
            let (lo, hi) = b.bounds();
            (hi[0] - lo[0]) * (hi[1] - lo[1])
        })
        .sum();
    let estimate = area / (l * l);
    if estimate > scene.numerics.max_particles as f64 {
        c.fail(
            "numerics.particle_spacing_m",
            format!(
                "blocks would hold about {estimate:.0} particles at l = {l} m, above numerics.max_particles = {}",
                scene.numerics.max_particles
            ),
        );
        return;
    }
    let solid = Solid::new(scene);
    let mut total = 0usize;
    for (i, b) in scene.blocks.iter().enumerate() {
        let points = lattice_points_in_block(scene, b);
        if points.is_empty() {
            c.fail(format!("blocks.{i}"), format!("holds no lattice point at l = {l} m (too small)"));
        }
        if let Some(&p) = points.iter().find(|p| solid.wall_at(**p).is_some()) {
            let w = solid.wall_at(p).unwrap();
            c.fail(
                format!("blocks.{i}"),
                format!("overlaps walls.{w} at ({:.4}, {:.4}) m; blocks must lie outside walls", p[0], p[1]),
            );
        }
        total += points.len();
    }
    for (i, a) in scene.blocks.iter().enumerate() {
        for (j, b) in scene.blocks.iter().enumerate().skip(i + 1) {
            let pa = lattice_points_in_block(scene, a);
            let in_b: HashSet<(i64, i64)> = lattice_points_in_block(scene, b)
                .iter()
                .map(|p| ((p[0] / l).round() as i64, (p[1] / l).round() as i64))
                .collect();
            if pa.iter().any(|p| in_b.contains(&((p[0] / l).round() as i64, (p[1] / l).round() as i64))) {
                c.fail(format!("blocks.{j}"), format!("overlaps blocks.{i}"));
            }
        }
    }
    if total as u64 > scene.numerics.max_particles {
        c.fail(
            "numerics.max_particles",
            format!("the blocks hold {total} particles, above the limit {}", scene.numerics.max_particles),
        );
    }
}
