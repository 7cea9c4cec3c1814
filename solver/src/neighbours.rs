//! Neighbour search: a cell grid of size re + skin with particles sorted by cell into
//! contiguous ranges (the DualSPHysics layout), turned into one compressed neighbour
//! list per step that every stage shares.

use rayon::prelude::*;

/// Particles per parallel work unit; fixed so that results never depend on thread count.
pub const CHUNK: usize = 256;

/// Chunks one task takes at least in element-wise passes and reductions, which cost a few
/// ns per particle: below 32 × 256 particles they run on the calling thread, where a
/// fork–join would cost more than the work. Chunk boundaries (and so results) are the same.
pub const ELEMENTWISE_MIN_CHUNKS: usize = 32;

/// Geometry of the periodic or bounded space particles live in.
#[derive(Debug, Clone, Copy)]
pub struct Space {
    /// Periodic along x with this period, m.
    pub period_x_m: Option<f64>,
    pub min_m: [f64; 2],
}

impl Space {
    /// Vector from `a` to `b`, with the minimum image along a periodic x.
    #[inline(always)]
    pub fn delta(&self, a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
        let mut dx = b[0] - a[0];
        if let Some(p) = self.period_x_m {
            if dx > 0.5 * p {
                dx -= p;
            } else if dx < -0.5 * p {
                dx += p;
            }
        }
        [dx, b[1] - a[1]]
    }

    /// Puts a point that left a periodic strip through one end back in through the other.
    #[inline(always)]
    pub fn wrap(&self, p: &mut [f64; 2]) {
        if let Some(period) = self.period_x_m {
            let xmin = self.min_m[0];
            if p[0] < xmin {
                p[0] += period;
            } else if p[0] >= xmin + period {
                p[0] -= period;
            }
        }
    }
}

/// Smallest and largest coordinates of the points, m.
fn bounding_box(position: &[[f64; 2]]) -> ([f64; 2], [f64; 2]) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in position {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

/// Order of the particles at `position` by the cell of size `cell_m` they lie in (cells
/// row by row, particles of one cell in index order): listing the particles in this order
/// makes each cell's particles contiguous, so a neighbour walk reads memory in runs.
pub fn cell_order(position: &[[f64; 2]], cell_m: f64) -> Vec<u32> {
    let (lo, hi) = bounding_box(position);
    if position.is_empty() {
        return Vec::new();
    }
    let nx = (((hi[0] - lo[0]) / cell_m).floor() as usize + 1).max(1);
    let ny = (((hi[1] - lo[1]) / cell_m).floor() as usize + 1).max(1);
    let key: Vec<usize> = position
        .iter()
        .map(|p| {
            let cx = (((p[0] - lo[0]) / cell_m).floor() as usize).min(nx - 1);
            let cy = (((p[1] - lo[1]) / cell_m).floor() as usize).min(ny - 1);
            cy * nx + cx
        })
        .collect();
    let mut start = vec![0u32; nx * ny + 1];
    for &k in &key {
        start[k + 1] += 1;
    }
    for c in 0..nx * ny {
        start[c + 1] += start[c];
    }
    let mut order = vec![0u32; position.len()];
    for (i, &k) in key.iter().enumerate() {
        order[start[k] as usize] = i as u32;
        start[k] += 1;
    }
    order
}

/// Neighbour lists of the particles `0..owners` in compressed-row form: entries
/// `start[i]..start[i + 1]` of the concatenated list are the neighbours of `i`, stored as
/// one block per chunk of `CHUNK` rows (each filled by its own task, never copied). Material particles (`0..material`) list every
/// neighbour; wall particles (`material..owners`) list only material neighbours, which is
/// all their stages (no-slip velocity, pressure extrapolation) read.
#[derive(Debug, Default)]
pub struct NeighbourList {
    pub start: Vec<usize>,
    /// The entries of rows `c CHUNK..(c + 1) CHUNK`, for each chunk c.
    blocks: Vec<Vec<u32>>,
    /// Search radius the list was built with (re + skin), m.
    pub radius_m: f64,
    // Scratch of the cell sort, kept to avoid allocating every step.
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    sorted: Vec<u32>,
    /// Positions in cell order (`sorted_position[k] = position[sorted[k]]`), so the
    /// candidate loop reads memory contiguously.
    sorted_position: Vec<[f64; 2]>,
}

impl NeighbourList {
    pub fn neighbours(&self, i: usize) -> &[u32] {
        let base = self.start[i - i % CHUNK];
        &self.blocks[i / CHUNK][self.start[i] - base..self.start[i + 1] - base]
    }

    /// Splits per-entry storage of rows `0..rows` into the entry ranges of each chunk of
    /// `CHUNK` rows, so that parallel tasks each write only their own rows' entries.
    pub fn entry_chunks_mut<'a, T>(&self, rows: usize, mut rest: &'a mut [T]) -> Vec<&'a mut [T]> {
        let mut pieces = Vec::with_capacity(rows.div_ceil(CHUNK));
        for c in 0..rows.div_ceil(CHUNK) {
            let (a, b) = (self.start[c * CHUNK], self.start[((c + 1) * CHUNK).min(rows)]);
            let (head, tail) = std::mem::take(&mut rest).split_at_mut(b - a);
            pieces.push(head);
            rest = tail;
        }
        pieces
    }

    /// Mean neighbour count of the first `count` particles (the material ones).
    pub fn mean_count(&self, count: usize) -> f64 {
        if count == 0 || self.start.len() <= count { 0.0 } else { self.start[count] as f64 / count as f64 }
    }

    /// Rebuilds the lists for owners `0..owners` against all `position`s.
    pub fn build(&mut self, position: &[[f64; 2]], material: usize, owners: usize, radius_m: f64, space: Space) {
        self.radius_m = radius_m;
        let n = position.len();
        let (lo, hi) = bounding_box(position);
        let (nx, cell_x, origin_x) = match space.period_x_m {
            Some(period) => {
                let nx = ((period / radius_m).floor() as usize).max(1);
                (nx, period / nx as f64, space.min_m[0])
            }
            None => {
                let nx = (((hi[0] - lo[0]) / radius_m).floor() as usize + 1).max(1);
                (nx, radius_m, lo[0])
            }
        };
        let ny = (((hi[1] - lo[1]) / radius_m).floor() as usize + 1).max(1);
        let cell_y = radius_m;
        let origin_y = lo[1];
        let cell_coords = |p: [f64; 2]| -> (usize, usize) {
            let cx = (((p[0] - origin_x) / cell_x).floor() as i64).clamp(0, nx as i64 - 1) as usize;
            let cy = (((p[1] - origin_y) / cell_y).floor() as i64).clamp(0, ny as i64 - 1) as usize;
            (cx, cy)
        };
        // Counting sort of particles by cell, stable in particle index.
        self.cell_of.clear();
        self.cell_of.par_extend(position.par_iter().map(|p| {
            let (cx, cy) = cell_coords(*p);
            (cy * nx + cx) as u32
        }));
        self.cell_start.clear();
        self.cell_start.resize(nx * ny + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..nx * ny {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.sorted.clear();
        self.sorted.resize(n, 0);
        self.sorted_position.clear();
        self.sorted_position.resize(n, [0.0; 2]);
        let mut fill = self.cell_start.clone();
        for (i, &c) in self.cell_of.iter().enumerate() {
            let k = fill[c as usize] as usize;
            self.sorted[k] = i as u32;
            self.sorted_position[k] = position[i];
            fill[c as usize] += 1;
        }

        // Each chunk of rows fills its own block, kept from build to build; no final
        // concatenated copy is made (it held the list twice at the peak).
        let r2 = radius_m * radius_m;
        let periodic = space.period_x_m.is_some();
        let (cell_start, sorted, cell_of) = (&self.cell_start, &self.sorted, &self.cell_of);
        let sorted_position = &self.sorted_position;
        let grid =
            Grid { nx, ny, periodic, r2, material, position, space, cell_start, sorted, sorted_position, cell_of };
        self.start.clear();
        self.start.resize(owners + 1, 0);
        self.blocks.resize_with(owners.div_ceil(CHUNK), Vec::new);
        self.blocks.par_iter_mut().zip(self.start[1..].par_chunks_mut(CHUNK)).enumerate().for_each(
            |(c, (block, counts))| {
                block.clear();
                for (k, n) in counts.iter_mut().enumerate() {
                    let before = block.len();
                    grid.visit(c * CHUNK + k, |j| block.push(j));
                    *n = block.len() - before;
                }
                // Bound the slack that doubling growth leaves (at most 1/8 of the block).
                if block.capacity() > block.len() + block.len() / 8 {
                    block.shrink_to(block.len() + block.len() / 16);
                }
            },
        );
        for i in 0..owners {
            self.start[i + 1] += self.start[i];
        }
    }
}

/// The cell grid of one build, borrowed.
struct Grid<'a> {
    nx: usize,
    ny: usize,
    periodic: bool,
    r2: f64,
    material: usize,
    position: &'a [[f64; 2]],
    space: Space,
    cell_start: &'a [u32],
    sorted: &'a [u32],
    sorted_position: &'a [[f64; 2]],
    cell_of: &'a [u32],
}

impl Grid<'_> {
    /// Calls `found(j)` for each neighbour j of `i` within the radius, in cell order (wall
    /// particles get material neighbours only).
    #[inline(always)]
    fn visit(&self, i: usize, mut found: impl FnMut(u32)) {
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        let c = self.cell_of[i] as usize;
        let (cx, cy) = ((c % self.nx) as i64, (c / self.nx) as i64);
        let pi = self.position[i];
        let wall = i >= self.material;
        let mut candidates = |range: std::ops::Range<usize>| {
            for (&j, &pj) in self.sorted[range.clone()].iter().zip(&self.sorted_position[range]) {
                if j as usize == i || (wall && j as usize >= self.material) {
                    continue;
                }
                let d = self.space.delta(pi, pj);
                if d[0] * d[0] + d[1] * d[1] < self.r2 {
                    found(j);
                }
            }
        };
        for y in (cy - 1).max(0)..=(cy + 1).min(ny - 1) {
            let row = (y as usize) * self.nx;
            if !self.periodic {
                // The three cells of a row are consecutive in cell order: one range.
                let (x0, x1) = ((cx - 1).max(0) as usize, (cx + 1).min(nx - 1) as usize);
                candidates(self.cell_start[row + x0] as usize..self.cell_start[row + x1 + 1] as usize);
                continue;
            }
            for dx in -1..=1i64 {
                // Validation keeps periodic domains at least 3 cells wide, so the wrapped
                // cells are distinct.
                let cell = row + (cx + dx).rem_euclid(nx) as usize;
                candidates(self.cell_start[cell] as usize..self.cell_start[cell + 1] as usize);
            }
        }
    }
}
