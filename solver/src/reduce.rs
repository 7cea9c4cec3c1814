//! Reductions over particle arrays that give the same bits on any number of threads:
//! fixed-size chunks reduced in parallel, then combined in chunk order.

use crate::neighbours::{CHUNK, ELEMENTWISE_MIN_CHUNKS};
use rayon::prelude::*;

/// Σ f(i) for i in 0..n, deterministic.
pub fn sum(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    let partial: Vec<f64> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .with_min_len(ELEMENTWISE_MIN_CHUNKS)
        .map(|c| {
            let mut s = 0.0;
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                s += f(i);
            }
            s
        })
        .collect();
    partial.iter().sum()
}

/// Largest f(i) with its index (first index on ties, NaN winning); None for n = 0.
pub fn max_by(n: usize, f: impl Fn(usize) -> f64 + Sync) -> Option<(usize, f64)> {
    let partial: Vec<Option<(usize, f64)>> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .with_min_len(ELEMENTWISE_MIN_CHUNKS)
        .map(|c| {
            let mut best: Option<(usize, f64)> = None;
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                keep_larger(&mut best, i, f(i));
            }
            best
        })
        .collect();
    partial.into_iter().fold(None, later_if_larger)
}

/// Within a chunk, in index order: keeps (i, v) if v is larger than the best so far or is
/// the first NaN.
#[inline(always)]
pub fn keep_larger(best: &mut Option<(usize, f64)>, i: usize, v: f64) {
    if best.is_none_or(|(_, b)| v > b || (v.is_nan() && !b.is_nan())) {
        *best = Some((i, v));
    }
}

/// Across chunks, in chunk order: the later chunk's best wins only if strictly larger (or
/// the earlier is unordered with it), so ties keep the first index.
pub fn later_if_larger(acc: Option<(usize, f64)>, next: Option<(usize, f64)>) -> Option<(usize, f64)> {
    match (acc, next) {
        (_, None) => acc,
        (Some((_, b)), Some((_, v))) if v.partial_cmp(&b) != Some(std::cmp::Ordering::Greater) => acc,
        _ => next,
    }
}
