//! Result files of a run: VTU snapshots with a PVD index, CSV probes, the JSON manifest.

pub mod manifest;
pub mod vtu;
