//! The tall column's deposit against the spacing: the two surface treatments whose
//! collapse is converged in the step put its summit on either side of the full-stress
//! model's, and close on it as l falls (docs/accuracy.md, "The two surface treatments over
//! the aspect ratio"; `studies/column_aspect_resolution.toml`).

mod common;
use common::{column, read_csv, run_case};

/// The paper's Dirichlet p = 0 on the kernel sum's surface particles, with the full stress
/// (the paper's η_t = 500 Pa·s).
const DIRICHLET_FULL_STRESS: [&str; 1] = ["numerics.viscous_operator=\"full_stress\""];

/// The surface fill's ghost pressures with the full stress, at η_t = 5000 Pa·s.
const GHOSTS_FULL_STRESS: [&str; 4] = [
    "numerics.surface_fill=true",
    "numerics.pressure_gradient=\"symmetric_ghost\"",
    "numerics.viscous_operator=\"full_stress\"",
    "mu_i.eta_max_pa_s=5000.0",
];

/// Summit of the a = 4 column's deposit at 0.6 s (H0 = 0.05 m, half-width 0.0125 m), m:
/// the highest surface-probe bin at the last time, as the studies read it.
fn summit_m(scheme: &[&str], spacing_m: f64, label: &str) -> f64 {
    let spacing = format!("numerics.particle_spacing_m={spacing_m}");
    let mut overrides = vec![
        "output.snapshot_interval_s=0",
        "blocks.0.rect={ min_m = [-0.0125, 0.0], max_m = [0.0125, 0.05] }",
        spacing.as_str(),
    ];
    overrides.extend_from_slice(scheme);
    let dir = run_case("column_collapse.toml", &overrides, label, 1);
    let (h, rows) = read_csv(&dir.join("probes/surface.csv"));
    let (ct, cs) = (column(&h, "time_s"), column(&h, "surface_y_m"));
    let last = rows.iter().map(|r| r[ct]).fold(f64::NEG_INFINITY, f64::max);
    rows.iter().filter(|r| r[ct] == last).map(|r| r[cs]).fold(0.0, f64::max)
}

/// Runs `scheme` at l = 2.5 and 1.77 mm side by side, one thread each: the two summits, m.
fn at_two_spacings(scheme: &[&str], label: &str) -> (f64, f64) {
    std::thread::scope(|s| {
        let coarse = s.spawn(|| summit_m(scheme, 0.0025, &format!("{label}_coarse")));
        let fine = s.spawn(|| summit_m(scheme, 0.0017677670, &format!("{label}_fine")));
        (coarse.join().unwrap(), fine.join().unwrap())
    })
}

/// Reference: the full-stress model's own limit l → 0, which the two treatments bracket
/// (the Dirichlet condition's summit rises with every refinement, the ghosts' falls; at
/// l = 1.25 mm 0.0186 and 0.0219 m, Lube et al. 2005's law 0.0218 m). Measured at
/// l = 2.5 / 1.77 mm: Dirichlet 0.0158 / 0.0175 m, ghosts 0.0246 / 0.0229 m, a gap of
/// 8.8 / 5.4 mm. Bounds: the ghosts above the Dirichlet condition at both spacings, and the
/// gap shrinking by at least a fifth from one spacing to the next (measured 39 %; a
/// single run's summit carries about ±4 % of round-off spread, 0.8 mm here).
#[test]
fn the_two_surface_treatments_close_on_the_tall_columns_summit_as_l_falls() {
    let (d_coarse, d_fine) = at_two_spacings(&DIRICHLET_FULL_STRESS, "dirichlet");
    let (g_coarse, g_fine) = at_two_spacings(&GHOSTS_FULL_STRESS, "ghosts");
    println!(
        "summit at l = 2.5 / 1.77 mm: Dirichlet {d_coarse:.4} / {d_fine:.4} m, ghosts {g_coarse:.4} / {g_fine:.4} m"
    );
    assert!(g_coarse > d_coarse && g_fine > d_fine, "the ghosts' summit is not above the Dirichlet condition's");
    let (gap_coarse, gap_fine) = (g_coarse - d_coarse, g_fine - d_fine);
    assert!(gap_fine <= 0.8 * gap_coarse, "gap {gap_coarse:.4} m at 2.5 mm, {gap_fine:.4} m at 1.77 mm");
}
