//! grainflow-server entry point.
fn main() {}
