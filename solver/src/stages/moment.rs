//! The moment matrix M = (d/n0) Σ w r⊗r / r² of a neighbourhood (the identity on a full
//! lattice) and the first-order correction of MPS gradients by its inverse.

/// Smallest eigenvalue of M below which a neighbourhood is too one-sided to correct
/// (free surface, thin layers): the plain gradient is used there.
pub const MIN_MOMENT_EIGENVALUE: f64 = 0.5;

/// `linear` multiplied by the inverse of M, given as the unscaled sums
/// `[Σ s x², Σ s x y, Σ s y²]` and the gradient coefficient d/n0, so that a linear
/// field's gradient comes out exact; unchanged where M is too close to singular.
#[inline]
pub fn corrected(linear: [f64; 2], moment: [f64; 3], gradient_coefficient: f64) -> [f64; 2] {
    corrected_with_threshold(linear, moment, gradient_coefficient, MIN_MOMENT_EIGENVALUE)
}

/// `linear` multiplied by the inverse of M, or None where M's smallest eigenvalue is
/// under `min_eigenvalue`.
#[inline]
pub fn try_corrected(
    linear: [f64; 2],
    moment: [f64; 3],
    gradient_coefficient: f64,
    min_eigenvalue: f64,
) -> Option<[f64; 2]> {
    let [a, b, c] = moment.map(|m| m * gradient_coefficient);
    let mean = 0.5 * (a + c);
    let spread = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    if mean - spread < min_eigenvalue {
        return None;
    }
    let det = a * c - b * b;
    Some([(c * linear[0] - b * linear[1]) / det, (a * linear[1] - b * linear[0]) / det])
}

/// As `corrected`, with the smallest eigenvalue of M below which `linear` is returned
/// unchanged given by the caller.
#[inline]
pub fn corrected_with_threshold(
    linear: [f64; 2],
    moment: [f64; 3],
    gradient_coefficient: f64,
    min_eigenvalue: f64,
) -> [f64; 2] {
    try_corrected(linear, moment, gradient_coefficient, min_eigenvalue).unwrap_or(linear)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_moment_leaves_the_gradient_unchanged() {
        let g = corrected([3.0, -2.0], [1.0, 0.0, 1.0], 1.0);
        assert!((g[0] - 3.0).abs() < 1e-12 && (g[1] + 2.0).abs() < 1e-12);
    }

    #[test]
    fn sheared_moment_is_inverted() {
        // M = [[1.2, 0.1], [0.1, 0.9]]; M·[1, 2] = [1.4, 1.9].
        let g = corrected([1.4, 1.9], [1.2, 0.1, 0.9], 1.0);
        assert!((g[0] - 1.0).abs() < 1e-12 && (g[1] - 2.0).abs() < 1e-12, "{g:?}");
    }

    #[test]
    fn one_sided_moment_is_not_corrected() {
        let g = corrected([1.0, 1.0], [1.0, 0.0, 0.2], 1.0);
        assert_eq!(g, [1.0, 1.0]);
    }
}
