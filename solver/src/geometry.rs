//! Discretisation of a scene's geometry on the particle lattice: solids (walls, gates)
//! into wall and ghost particles, blocks into material particles.
//!
//! Lattice points sit at `o + (i + ½, j + ½) l` (`lattice_origin`), so a wall surface
//! placed on a lattice line lies half a spacing from both its wall particles and the first
//! material particles.

use crate::scene::{Block, Scene, Side};
use crate::stages::wall_motion::Pose;
use std::collections::HashMap;

/// The solid region of a scene: the union of its walls, each a box or a thick polyline.
pub struct Solid {
    shapes: Vec<Shape>,
}

enum ShapeKind {
    Rect {
        min: [f64; 2],
        max: [f64; 2],
    },
    /// Segment from `a` along unit `tangent` for `length`, solid towards `normal`.
    Band {
        a: [f64; 2],
        tangent: [f64; 2],
        normal: [f64; 2],
        length: f64,
        thickness: f64,
    },
}

struct Shape {
    wall: usize,
    is_gate: bool,
    kind: ShapeKind,
}

impl Shape {
    /// Depth of `p` inside the shape (distance to its surface), or None outside.
    fn depth(&self, p: [f64; 2]) -> Option<f64> {
        match &self.kind {
            ShapeKind::Rect { min, max } => {
                if p[0] >= min[0] && p[0] <= max[0] && p[1] >= min[1] && p[1] <= max[1] {
                    let d = (p[0] - min[0]).min(max[0] - p[0]).min(p[1] - min[1]).min(max[1] - p[1]);
                    Some(d)
                } else {
                    None
                }
            }
            ShapeKind::Band { a, tangent, normal, length, thickness } => {
                let r = [p[0] - a[0], p[1] - a[1]];
                let s = r[0] * tangent[0] + r[1] * tangent[1];
                let h = r[0] * normal[0] + r[1] * normal[1];
                if s >= -thickness && s <= length + thickness && h >= 0.0 && h <= *thickness { Some(h) } else { None }
            }
        }
    }
}

impl Solid {
    pub fn new(scene: &Scene) -> Self {
        let l = scene.numerics.particle_spacing_m;
        let thickness = (scene.numerics.support_ratio.ceil() + 2.0) * l;
        let mut shapes = Vec::new();
        for (i, w) in scene.walls.iter().enumerate() {
            let is_gate = w.remove_at_s.is_some();
            if let Some(r) = &w.rect {
                shapes.push(Shape { wall: i, is_gate, kind: ShapeKind::Rect { min: r.min_m, max: r.max_m } });
            }
            if let Some(line) = &w.polyline {
                for pair in line.windows(2) {
                    let (a, b) = (pair[0], pair[1]);
                    let length = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
                    if length <= 0.0 {
                        continue;
                    }
                    let tangent = [(b[0] - a[0]) / length, (b[1] - a[1]) / length];
                    let right = [tangent[1], -tangent[0]];
                    let normal = match w.solid_side {
                        Side::Right => right,
                        Side::Left => [-right[0], -right[1]],
                    };
                    shapes.push(Shape {
                        wall: i,
                        is_gate,
                        kind: ShapeKind::Band { a, tangent, normal, length, thickness },
                    });
                }
            }
        }
        Self { shapes }
    }

    /// The wall whose solid contains `p` (permanent walls win over gates).
    pub fn wall_at(&self, p: [f64; 2]) -> Option<usize> {
        let mut gate = None;
        for s in &self.shapes {
            if s.depth(p).is_some() {
                if !s.is_gate {
                    return Some(s.wall);
                }
                gate.get_or_insert(s.wall);
            }
        }
        gate
    }

    /// Non-penetration: if `p` lies inside an active solid (below its surface), the point
    /// on the surface to put it back on, the outward unit normal there, the depth of `p`
    /// below the surface (m) and the wall's index.
    pub fn push_out(&self, p: [f64; 2], active_gates: &[bool]) -> Option<([f64; 2], [f64; 2], f64, usize)> {
        self.push_out_posed(p, active_gates, None)
    }

    /// [`Solid::push_out`] with moving walls: a wall with a pose is tested in its own
    /// frame (`p` carried back to the reference geometry) and the surface point and normal
    /// carried forward again.
    pub fn push_out_posed(
        &self,
        p: [f64; 2],
        active_gates: &[bool],
        poses: Option<&[Option<Pose>]>,
    ) -> Option<([f64; 2], [f64; 2], f64, usize)> {
        for s in &self.shapes {
            if s.is_gate && !active_gates.get(s.wall).copied().unwrap_or(false) {
                continue;
            }
            let pose = poses.and_then(|poses| poses[s.wall]);
            let q = pose.map_or(p, |pose| pose.invert(p));
            let Some(depth) = s.depth(q) else { continue };
            if depth <= 0.0 {
                continue;
            }
            let normal = match &s.kind {
                ShapeKind::Rect { min, max } => {
                    let gaps = [
                        (q[0] - min[0], [-1.0, 0.0]),
                        (max[0] - q[0], [1.0, 0.0]),
                        (q[1] - min[1], [0.0, -1.0]),
                        (max[1] - q[1], [0.0, 1.0]),
                    ];
                    gaps.iter().min_by(|a, b| a.0.total_cmp(&b.0)).map(|g| g.1).unwrap()
                }
                ShapeKind::Band { normal, .. } => [-normal[0], -normal[1]],
            };
            let surface = [q[0] + normal[0] * depth, q[1] + normal[1] * depth];
            return Some(match pose {
                None => (surface, normal, depth, s.wall),
                Some(pose) => (pose.apply(surface), pose.rotate(normal), depth, s.wall),
            });
        }
        None
    }

    /// Bounding box of all shapes, m.
    fn bounds(&self) -> Option<([f64; 2], [f64; 2])> {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for s in &self.shapes {
            let corners: Vec<[f64; 2]> = match &s.kind {
                ShapeKind::Rect { min, max } => vec![*min, *max],
                ShapeKind::Band { a, tangent, normal, length, thickness } => {
                    let mut v = Vec::new();
                    for (ss, hh) in [
                        (-thickness, 0.0),
                        (-thickness, *thickness),
                        (length + thickness, 0.0),
                        (length + thickness, *thickness),
                    ] {
                        v.push([a[0] + ss * tangent[0] + hh * normal[0], a[1] + ss * tangent[1] + hh * normal[1]]);
                    }
                    v
                }
            };
            for c in corners {
                for k in 0..2 {
                    lo[k] = lo[k].min(c[k]);
                    hi[k] = hi[k].max(c[k]);
                }
            }
        }
        lo[0].is_finite().then_some((lo, hi))
    }
}

/// What a discretised particle is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum ParticleKind {
    /// Material (granular or fluid) particle.
    Material = 0,
    /// Wall particle: first solid layer, pressure from the equation of state.
    Wall = 1,
    /// Ghost particle: inner solid layers, copies its nearest wall particle.
    Ghost = 2,
}

/// Particles of a scene as produced by discretisation, material first, then wall, then ghost.
pub struct Discretised {
    pub position: Vec<[f64; 2]>,
    pub velocity: Vec<[f64; 2]>,
    pub kind: Vec<ParticleKind>,
    /// For solid particles: the index of the wall they belong to.
    pub wall_of: Vec<u32>,
    pub material_count: usize,
    pub wall_count: usize,
}

/// The point the particle lattice is laid from. The lattice passes through the origin's
/// half-spacing planes, so that a face a whole number of spacings from the origin (an
/// incline's bed at y = 0, a column's axis at x = 0) lies on a lattice line at every
/// spacing, wherever the domain's edges are. Where the domain's corner already lies on
/// that lattice it is laid from the corner, as before this rule (the same lattice, and the
/// same bits for scenes laid out in whole spacings); otherwise from the origin. Along a
/// periodic x it is laid from the domain's edge, so that the period holds whole columns.
pub fn lattice_origin(scene: &Scene) -> [f64; 2] {
    let l = scene.numerics.particle_spacing_m;
    let from = |corner: f64| {
        let spacings = corner / l;
        if (spacings - spacings.round()).abs() <= 1e-9 { corner } else { 0.0 }
    };
    let d = &scene.domain;
    [if scene.physics.periodic_x { d.min_m[0] } else { from(d.min_m[0]) }, from(d.min_m[1])]
}

fn lattice_index(origin: f64, l: f64, x: f64) -> i64 {
    ((x - origin) / l - 0.5).round() as i64
}

fn lattice_coord(origin: f64, l: f64, i: i64) -> f64 {
    origin + (i as f64 + 0.5) * l
}

fn point_in_polygon(p: [f64; 2], poly: &[[f64; 2]]) -> bool {
    let mut inside = false;
    let mut j = poly.len() - 1;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[j]);
        if (a[1] > p[1]) != (b[1] > p[1]) && p[0] < (b[0] - a[0]) * (p[1] - a[1]) / (b[1] - a[1]) + a[0] {
            inside = !inside;
        }
        j = i;
    }
    inside
}

impl Block {
    /// Bounding box of the block, m.
    pub fn bounds(&self) -> ([f64; 2], [f64; 2]) {
        if let Some(r) = &self.rect {
            return (r.min_m, r.max_m);
        }
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in self.polygon.iter().flatten() {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        (lo, hi)
    }

    fn contains(&self, p: [f64; 2]) -> bool {
        if let Some(r) = &self.rect {
            return p[0] > r.min_m[0] && p[0] < r.max_m[0] && p[1] > r.min_m[1] && p[1] < r.max_m[1];
        }
        self.polygon.as_ref().is_some_and(|poly| poly.len() >= 3 && point_in_polygon(p, poly))
    }
}

/// Lattice points inside a block and inside the domain.
pub fn lattice_points_in_block(scene: &Scene, block: &Block) -> Vec<[f64; 2]> {
    let l = scene.numerics.particle_spacing_m;
    let d = &scene.domain;
    let o = lattice_origin(scene);
    let (lo, hi) = block.bounds();
    if !(lo[0].is_finite() && hi[0].is_finite() && lo[1].is_finite() && hi[1].is_finite()) {
        return Vec::new();
    }
    let (i0, i1) = (lattice_index(o[0], l, lo[0]) - 1, lattice_index(o[0], l, hi[0]) + 1);
    let (j0, j1) = (lattice_index(o[1], l, lo[1]) - 1, lattice_index(o[1], l, hi[1]) + 1);
    let mut points = Vec::new();
    for j in j0..=j1 {
        for i in i0..=i1 {
            let p = [lattice_coord(o[0], l, i), lattice_coord(o[1], l, j)];
            let inside_domain = p[0] > d.min_m[0] && p[0] < d.max_m[0] && p[1] > d.min_m[1] && p[1] < d.max_m[1];
            if inside_domain && block.contains(p) {
                points.push(p);
            }
        }
    }
    points
}

/// Discretises a validated scene into particles.
pub fn discretise(scene: &Scene) -> Discretised {
    let l = scene.numerics.particle_spacing_m;
    let d = &scene.domain;
    let periodic = scene.physics.periodic_x;
    let o = lattice_origin(scene);
    let solid = Solid::new(scene);

    let mut position = Vec::new();
    let mut velocity = Vec::new();
    for b in &scene.blocks {
        for p in lattice_points_in_block(scene, b) {
            if solid.wall_at(p).is_none() {
                position.push(p);
                velocity.push(b.velocity_m_s);
            }
        }
    }
    let material_count = position.len();
    let mut kind = vec![ParticleKind::Material; material_count];
    let mut wall_of = vec![u32::MAX; material_count];

    let Some((lo, hi)) = solid.bounds() else {
        return Discretised { position, velocity, kind, wall_of, material_count, wall_count: 0 };
    };
    let nx_periodic = ((d.max_m[0] - d.min_m[0]) / l).round() as i64;
    let (i0, i1) = if periodic {
        (0, nx_periodic - 1)
    } else {
        (lattice_index(o[0], l, lo[0]) - 1, lattice_index(o[0], l, hi[0]) + 1)
    };
    let (j0, j1) = (lattice_index(o[1], l, lo[1]) - 1, lattice_index(o[1], l, hi[1]) + 1);
    let wrap = |i: i64| {
        if periodic { i.rem_euclid(nx_periodic) } else { i }
    };
    let mut cells: HashMap<(i64, i64), usize> = HashMap::new();
    for j in j0..=j1 {
        for i in i0..=i1 {
            let p = [lattice_coord(o[0], l, i), lattice_coord(o[1], l, j)];
            if let Some(w) = solid.wall_at(p) {
                cells.insert((i, j), w);
            }
        }
    }
    let ghost_reach = scene.numerics.support_ratio + 1.0 + 1e-9;
    let window = ghost_reach.ceil() as i64;
    let mut walls: Vec<((i64, i64), usize)> = Vec::new();
    let mut ghosts: Vec<((i64, i64), usize)> = Vec::new();
    let mut sorted: Vec<_> = cells.iter().map(|(k, w)| (*k, *w)).collect();
    sorted.sort_by_key(|((i, j), _)| (*j, *i));
    for ((i, j), w) in sorted {
        let mut nearest = f64::INFINITY;
        for dj in -window..=window {
            for di in -window..=window {
                if !cells.contains_key(&(wrap(i + di), j + dj)) {
                    nearest = nearest.min(((di * di + dj * dj) as f64).sqrt());
                }
            }
        }
        if nearest <= 1.5 {
            walls.push(((i, j), w));
        } else if nearest <= ghost_reach {
            ghosts.push(((i, j), w));
        }
    }
    let wall_count = walls.len();
    for ((i, j), w) in walls.into_iter().chain(ghosts) {
        position.push([lattice_coord(o[0], l, i), lattice_coord(o[1], l, j)]);
        velocity.push([0.0, 0.0]);
        kind.push(if kind.len() - material_count < wall_count { ParticleKind::Wall } else { ParticleKind::Ghost });
        wall_of.push(w as u32);
    }
    Discretised { position, velocity, kind, wall_of, material_count, wall_count }
}

/// Upper bounds on what discretising a scene makes and costs, computed from the shapes
/// alone (constant work per block, wall and polyline segment, never enumerating the
/// lattice), for refusing an oversized scene before any of it is built. Counts are `f64`
/// so that absurd scenes (l = 1e-12 m over 80 m) give huge finite or infinite bounds
/// rather than overflow.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LatticeBounds {
    /// Material particles: lattice points in the blocks' bounds inside the domain.
    pub material: f64,
    /// Wall and ghost particles: the solid cells within the ghost reach of a surface.
    pub solid: f64,
    /// Lattice cells the discretisation scans for solids (the solids' bounding box).
    pub scan_cells: f64,
}

impl LatticeBounds {
    /// Material, wall and ghost particles together.
    pub fn particles(&self) -> f64 {
        self.material + self.solid
    }
}

/// Lattice points of spacing `l` inside a closed interval of length `w` (at most).
fn points_in(w: f64, l: f64) -> f64 {
    if w.is_nan() || w < 0.0 { 0.0 } else { (w / l).floor() + 1.0 }
}

/// Upper bounds on the particles and the scan of [`discretise`] for `scene`, which need
/// not be validated: with a spacing that is not a positive number every bound is 0 (the
/// validator refuses the scene before anything is discretised).
pub fn lattice_bounds(scene: &Scene) -> LatticeBounds {
    let l = scene.numerics.particle_spacing_m;
    if l.is_nan() || l <= 0.0 {
        return LatticeBounds::default();
    }
    let d = &scene.domain;
    let clip = |k: usize, lo: f64, hi: f64| hi.min(d.max_m[k]) - lo.max(d.min_m[k]);
    let mut material = 0.0;
    for b in &scene.blocks {
        let (lo, hi) = b.bounds();
        let in_box = points_in(clip(0, lo[0], hi[0]), l) * points_in(clip(1, lo[1], hi[1]), l);
        let bound = match (&b.rect, &b.polygon) {
            (None, Some(poly)) if poly.len() >= 3 => {
                // Each point's l × l cell lies in the polygon grown by r = l/√2, whose area
                // is at most A + 2rP + nπr² (A: the fan's area, which covers the
                // polygon's; P: perimeter; n: vertices).
                let (mut area, mut perimeter) = (0.0, 0.0);
                for k in 0..poly.len() {
                    let (a, c) = (poly[k], poly[(k + 1) % poly.len()]);
                    perimeter += ((c[0] - a[0]).powi(2) + (c[1] - a[1]).powi(2)).sqrt();
                    let (p0, q) = (poly[0], [a[0] - poly[0][0], a[1] - poly[0][1]]);
                    let r = [c[0] - p0[0], c[1] - p0[1]];
                    area += (q[0] * r[1] - q[1] * r[0]).abs() / 2.0;
                }
                in_box.min(area / (l * l) + 1.5 * perimeter / l + 1.6 * poly.len() as f64 + 1.0)
            }
            _ => in_box,
        };
        material += bound;
    }
    // The same reach as `discretise`, with the support ratio clamped to its valid range: a
    // kept solid cell k cells inside a box is at least k from the nearest outside cell,
    // so a box keeps at most floor(reach) layers along its sides.
    let support =
        if scene.numerics.support_ratio.is_finite() { scene.numerics.support_ratio.clamp(2.0, 6.0) } else { 6.0 };
    let window = (support + 1.0 + 1e-9).floor();
    let mut scene = scene.clone();
    scene.numerics.support_ratio = support;
    let solid = Solid::new(&scene);
    let mut kept = 0.0;
    for s in &solid.shapes {
        kept += match &s.kind {
            ShapeKind::Rect { min, max } => {
                let (nx, ny) = (points_in(max[0] - min[0], l), points_in(max[1] - min[1], l));
                (nx * ny).min(2.0 * (nx + ny) * window)
            }
            ShapeKind::Band { length, thickness, .. } => {
                // A rectangle, convex: its points' cells lie in it grown by l/√2, of area
                // at most A + P l/√2 + π l²/2.
                let (long, wide) = (length + 2.0 * thickness, *thickness);
                long * wide / (l * l) + 1.5 * (long + wide) / l + 2.0
            }
        };
    }
    let (scan_cells, scanned) = match solid.bounds() {
        None => (0.0, 0.0),
        Some((lo, hi)) => {
            let across = if scene.physics.periodic_x { d.max_m[0] - d.min_m[0] } else { hi[0] - lo[0] };
            let (nx, ny) = (points_in(across, l), points_in(hi[1] - lo[1], l));
            // Each solid particle is a distinct scanned cell (the scan's index range spans
            // at most three more points than the box holds, by the rounding of its ends).
            ((nx + 2.0) * (ny + 2.0), (nx + 3.0) * (ny + 3.0))
        }
    };
    // Shapes that overlap (the short segments of a polygon drum, each padded along its
    // tangent) count their common cells once per shape; the scan counts each once.
    LatticeBounds { material, solid: kept.min(scanned), scan_cells }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bounds hold for every shipped scene (and its coarse test resolution), and are
    /// tight enough not to refuse a scene far below a limit.
    #[test]
    fn lattice_bounds_cover_the_shipped_cases() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../cases");
        let (mut checked, mut loosest) = (0, 1.0f64);
        for sub in ["", "hard/"] {
            for entry in std::fs::read_dir(format!("{dir}/{sub}")).unwrap().flatten() {
                let path = entry.path();
                if path.extension().and_then(|e| e.to_str()) != Some("toml") {
                    continue;
                }
                for sets in [vec![], vec!["numerics.particle_spacing_m=0.005".to_string()]] {
                    let Ok(loaded) = crate::scene::load_scene_file(&path, &sets) else { continue };
                    let scene = loaded.scene;
                    let exact = discretise(&scene);
                    let bounds = lattice_bounds(&scene);
                    let solid = (exact.position.len() - exact.material_count) as f64;
                    let material = exact.material_count as f64;
                    let name = path.display();
                    assert!(bounds.material >= material, "{name}: {bounds:?} vs {material} material");
                    assert!(bounds.solid >= solid, "{name}: {bounds:?} vs {solid} solid");
                    assert!(bounds.particles() <= 2.0 * (material + solid) + 1000.0, "{name}: {bounds:?} loose");
                    loosest = loosest.max(bounds.particles() / (material + solid));
                    checked += 1;
                }
            }
        }
        assert!(checked >= 10, "{checked} scenes checked");
        eprintln!("{checked} scenes: the bound is at most {loosest:.2} × the exact count");
    }

    /// The incline's bed at y = 0 lies on a lattice line at every spacing of its studies,
    /// though the domain's corner (y = −0.02 m) is a whole number of none of them: the
    /// first material row stands l/2 above the bed and the top wall row l/2 under it, and
    /// the layer holds H/l rows. Laid from the domain's corner, the layer
    /// stood up to l/2 off its y = 0 (0.49 l at l = 1.74 mm, where its rows lay on the
    /// profile probe's bin edges).
    #[test]
    fn an_incline_bed_lies_on_a_lattice_line_at_every_spacing() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../cases/incline_periodic.toml");
        let runs = [
            (0.0029, 0.0464, 0.029),
            (0.00193333333333333, 0.0464, 0.029),
            (0.00145, 0.0464, 0.029),
            (0.00116, 0.0464, 0.029),
            (0.0029, 0.0464, 0.0435),
            (0.00174, 0.04698, 0.0435),
        ];
        for (l, width, depth) in runs {
            let sets = [
                format!("numerics.particle_spacing_m={l}"),
                format!("domain.max_m=[{width}, 0.1]"),
                format!("walls.0.box.max_m=[{width}, 0.0]"),
                format!("blocks.0.rect.max_m=[{width}, {depth}]"),
            ];
            let scene = crate::scene::load_scene_file(std::path::Path::new(path), &sets).unwrap().scene;
            let d = discretise(&scene);
            let heights = |range: std::ops::Range<usize>| d.position[range].iter().map(|p| p[1]).collect::<Vec<_>>();
            let material = heights(0..d.material_count);
            let lowest = material.iter().copied().fold(f64::MAX, f64::min);
            let highest = material.iter().copied().fold(f64::MIN, f64::max);
            let top_wall =
                heights(d.material_count..d.position.len()).into_iter().filter(|&y| y < 0.0).fold(f64::MIN, f64::max);
            assert!((lowest - 0.5 * l).abs() < 1e-9, "l = {l}: lowest row at {lowest} m");
            assert!((top_wall + 0.5 * l).abs() < 1e-9, "l = {l}: top wall row at {top_wall} m");
            assert_eq!(((highest - lowest) / l).round() as i64 + 1, (depth / l).round() as i64, "l = {l}: rows");
        }
    }

    #[test]
    fn lattice_bounds_of_a_huge_floor_are_huge_and_cheap() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../cases/column_collapse.toml");
        let mut scene = crate::scene::load_scene_file(std::path::Path::new(path), &[]).unwrap().scene;
        scene.numerics.particle_spacing_m = 2e-6;
        scene.walls[0].rect = Some(crate::scene::Rect { min_m: [-40.0, -20.0], max_m: [40.0, 0.0] });
        let bounds = lattice_bounds(&scene);
        assert!(bounds.scan_cells > 1e14 && bounds.particles() > 1e9, "{bounds:?}");
        scene.numerics.particle_spacing_m = 0.0;
        assert_eq!(lattice_bounds(&scene), LatticeBounds::default());
    }
}
