//! Scenes that name none of the stages added since the stage refactor run the same bits as
//! before it: SHA-256 of an existing case's outputs, recorded with the solver at `85f7a1a`
//! (before the refactor, the free-surface stages and the open boundaries).

mod common;
use common::{load, run_scene};
use sha2::{Digest, Sha256};

fn sha256(path: &std::path::Path) -> String {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// The paper's column at l = 5 mm to 0.05 s: the final snapshot and the front probe. A
/// change that moves any bit of a scene that does not ask for it fails here; a deliberate
/// change to the paper's scheme updates these digests and says why in its commit.
#[test]
fn column_collapse_outputs_are_the_same_bits_as_before_the_stage_refactor() {
    let scene = load(
        "column_collapse.toml",
        &["numerics.particle_spacing_m=0.005", "time.end_s=0.05", "output.snapshot_interval_s=0.05"],
    );
    let (m, dir) = run_scene(&scene, "golden-column", 2);
    assert_eq!(m.status, grainflow_solver::output::manifest::RunStatus::Succeeded, "{}", m.message);
    assert_eq!(
        sha256(&dir.join("snapshots/snapshot_00001.vtu")),
        "d484d6855005deca02bedbc32b5f58801c14f998880eac556018946e48ba0b8b"
    );
    assert_eq!(
        sha256(&dir.join("probes/front.csv")),
        "4e0d8e2f63779a5f2f5c5faa2e6531223125d38ee2c08d9a899cb84d678c99e6"
    );
}
