//! Kernel sum completed above the free surface: each particle of the outer surface layer
//! carries a column of virtual particles at the rest spacing l along its outward normal,
//! up to the support radius, and the kernel sum n_i of every particle adds the weights of
//! the virtual particles of its neighbours (and its own). The rows under a surface then
//! see a whole neighbourhood, so the equation of state reads their compression, not the
//! truncation of the kernel (a ghost layer above the surface: the virtual particles are
//! material at rest at n0, without pressure or velocity, and only the number density
//! reads them).

use super::StageContext;
use super::surface_points::{OUTER_LAYER_DENSITY_RATIO, towards_neighbours};
use crate::kernel::Kernel;
use crate::neighbours::CHUNK;
use rayon::prelude::*;

/// Most virtual particles a column holds (support ratios up to 6).
pub const MAX_COLUMN: usize = 6;

/// A virtual particle closer than this many spacings to a real one is not placed, nor
/// are the ones beyond it in its column (the column runs into material or a wall).
pub const OCCUPIED_SPACINGS: f64 = 0.9;

/// The column of virtual particles above one particle: outward unit normal and how many
/// of its points k l ν (k = 1 …) are placed (0: none, not on the outer layer).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Column {
    pub normal: [f64; 2],
    pub count: u8,
}

impl Column {
    pub const NONE: Column = Column { normal: [0.0; 2], count: 0 };
}

/// Writes the column of each material particle `0..out.len()` from its kernel sum and the
/// positions it was found at: particles with a sum under 0.8 n0 (the outer layer: 0.63 n0
/// on a flat surface, 0.91 n0 one layer in) get the points k l ν with k l < re that no
/// real particle occupies.
pub fn place_columns(ctx: &StageContext, position: &[[f64; 2]], kernel_sum: &[f64], out: &mut [Column]) {
    let kernel = ctx.kernel();
    let (n0, l) = (ctx.lattice.n0, ctx.lattice.spacing_m);
    let reach = ((kernel.support_radius_m / l - 1e-9).floor() as usize).min(MAX_COLUMN);
    let occupied2 = (OCCUPIED_SPACINGS * l).powi(2);
    out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        for (k, column) in chunk.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            *column = Column::NONE;
            if kernel_sum[i] >= OUTER_LAYER_DENSITY_RATIO * n0 {
                continue;
            }
            let (towards, length) = towards_neighbours(ctx, position, i, kernel);
            if length == 0.0 {
                continue;
            }
            let normal = [-towards[0] / length, -towards[1] / length];
            // The column ends before the first of its points that a neighbour occupies.
            let mut count = reach;
            for &j in ctx.neighbours.neighbours(i) {
                let d = ctx.space.delta(position[i], position[j as usize]);
                for step in 1..=count {
                    let (x, y) = (d[0] - step as f64 * l * normal[0], d[1] - step as f64 * l * normal[1]);
                    if x * x + y * y < occupied2 {
                        count = step - 1;
                        break;
                    }
                }
            }
            *column = Column { normal, count: count as u8 };
        }
    });
}

/// n_i = Σ_j w_ij + Σ over the columns of i and its material neighbours of w(|r_i − r_v|),
/// for material particles `0..out.len()` (`kernel_sum` the plain sums, `out` the completed),
/// the completion raising n_i to `cap` at most (the columns stand in for material within
/// re of a surface, which carries little weight; a column that runs through a disordered
/// face must not read as a compression).
pub fn complete(
    ctx: &StageContext,
    position: &[[f64; 2]],
    columns: &[Column],
    kernel_sum: &[f64],
    cap: f64,
    out: &mut [f64],
) {
    let kernel = ctx.kernel();
    let l = ctx.lattice.spacing_m;
    let material = out.len();
    out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        for (k, slot) in chunk.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            let mut n = column_weight(columns[i], [0.0; 2], l, kernel);
            for &j in ctx.neighbours.neighbours(i) {
                let j = j as usize;
                if j < material && columns[j].count > 0 {
                    let d = ctx.space.delta(position[i], position[j]);
                    n += column_weight(columns[j], d, l, kernel);
                }
            }
            *slot = kernel_sum[i] + n.min((cap - kernel_sum[i]).max(0.0));
        }
    });
}

/// Σ_k w(|d + k l ν|) over the points of a column whose owner is at `d` from the particle.
fn column_weight(column: Column, d: [f64; 2], l: f64, kernel: Kernel) -> f64 {
    column_points(column, d, l).map(|[x, y]| kernel.weight((x * x + y * y).sqrt())).sum()
}

/// Calls `f(v, ghost)` for each point of the columns of particle i and of its material
/// neighbours (`columns` of the material, in order: i's own first), with v the point's
/// offset from particle i (m) and `ghost` the hydrostatic pressure continued across the
/// surface plane half a spacing above the column's owner (Pa): point k of a column of
/// outward normal ν lies (k − ½) l above that plane and carries −(k − ½) l max(0, w·ν),
/// w = −ρ g (`weight_pa_m`), a tension that makes the field seen across the surface the
/// linear one with p = 0 on the plane.
pub fn for_each_fill_point(
    ctx: &StageContext,
    position: &[[f64; 2]],
    columns: &[Column],
    weight_pa_m: [f64; 2],
    i: usize,
    mut f: impl FnMut([f64; 2], f64),
) {
    let l = ctx.lattice.spacing_m;
    let material = columns.len();
    let mut add = |column: Column, d: [f64; 2]| {
        // The pressure gained per spacing of depth along −ν.
        let per_spacing = (weight_pa_m[0] * column.normal[0] + weight_pa_m[1] * column.normal[1]).max(0.0) * l;
        for (k, v) in column_points(column, d, l).enumerate() {
            f(v, -(k as f64 + 0.5) * per_spacing);
        }
    };
    add(columns[i], [0.0; 2]);
    for &j in ctx.neighbours.neighbours(i) {
        let j = j as usize;
        if j < material && columns[j].count > 0 {
            add(columns[j], ctx.space.delta(position[i], position[j]));
        }
    }
}

/// The offsets d + k l ν (m) from a particle of the points of a column whose owner is at
/// `d` from it, k = 1 … count.
pub fn column_points(column: Column, d: [f64; 2], l: f64) -> impl Iterator<Item = [f64; 2]> {
    (1..=column.count as usize).map(move |step| {
        let s = step as f64 * l;
        [d[0] + s * column.normal[0], d[1] + s * column.normal[1]]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_column_above_a_flat_surface_continues_the_lattice() {
        // The owner at the origin, the particle one spacing below and one to the side:
        // its column's points are at (−1, 1 + k) l from it.
        let (l, re) = (1.0, 4.0);
        let column = Column { normal: [0.0, 1.0], count: 3 };
        for shape in [crate::kernel::KernelShape::Cubic, crate::kernel::KernelShape::WendlandC2] {
            let kernel = Kernel { shape, support_radius_m: re };
            let got = column_weight(column, [-1.0, 1.0], l, kernel);
            let want: f64 = (1..=3).map(|k| kernel.weight((1.0f64 + (1.0 + k as f64).powi(2)).sqrt())).sum();
            assert!((got - want).abs() < 1e-15, "{got} against {want}");
            assert_eq!(column_weight(Column::NONE, [0.0, 0.0], l, kernel), 0.0);
        }
    }
}
