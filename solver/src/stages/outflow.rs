//! Open boundaries: which material particles left the simulation after a step, through an outlet region or across the domain's edge.

use crate::neighbours::{CHUNK, ELEMENTWISE_MIN_CHUNKS};
use crate::scene::{Domain, Outlet};
use rayon::prelude::*;

/// Where a particle left: an outlet (its index) or a side of the domain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    Outlet(usize),
    /// 0: x_min, 1: x_max, 2: y_min, 3: y_max.
    Domain(usize),
}

/// Names of the domain's sides in the manifest, in the order of `Exit::Domain`.
pub const DOMAIN_SIDES: [&str; 4] = ["domain.x_min", "domain.x_max", "domain.y_min", "domain.y_max"];

/// The regions that remove material.
pub struct Boundaries<'a> {
    pub outlets: &'a [Outlet],
    pub domain: &'a Domain,
    /// With a periodic x only the domain's y sides remove material.
    pub periodic_x: bool,
}

impl Boundaries<'_> {
    /// Where `p` has left the simulation, if it has (outlets first, in scene order).
    #[inline]
    pub fn exit(&self, p: [f64; 2]) -> Option<Exit> {
        for (k, o) in self.outlets.iter().enumerate() {
            let r = &o.rect;
            if p[0] >= r.min_m[0] && p[0] <= r.max_m[0] && p[1] >= r.min_m[1] && p[1] <= r.max_m[1] {
                return Some(Exit::Outlet(k));
            }
        }
        let d = self.domain;
        if !self.periodic_x && p[0] < d.min_m[0] {
            Some(Exit::Domain(0))
        } else if !self.periodic_x && p[0] > d.max_m[0] {
            Some(Exit::Domain(1))
        } else if p[1] < d.min_m[1] {
            Some(Exit::Domain(2))
        } else if p[1] > d.max_m[1] {
            Some(Exit::Domain(3))
        } else {
            None
        }
    }
}

/// Every material particle that left, in index order: (index, where). Each chunk scans
/// its own particles and the chunks' lists are joined in order, so the list is the same
/// on any number of threads.
pub fn exits(boundaries: &Boundaries, position: &[[f64; 2]]) -> Vec<(usize, Exit)> {
    let parts: Vec<Vec<(usize, Exit)>> = position
        .par_chunks(CHUNK)
        .with_min_len(ELEMENTWISE_MIN_CHUNKS)
        .enumerate()
        .map(|(c, chunk)| {
            let mut found = Vec::new();
            for (k, p) in chunk.iter().enumerate() {
                if let Some(e) = boundaries.exit(*p) {
                    found.push((c * CHUNK + k, e));
                }
            }
            found
        })
        .collect();
    parts.concat()
}
