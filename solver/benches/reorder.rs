//! `cargo bench -p grainflow-solver --bench reorder`: what particle order costs. The
//! granular dam-break of the scaling series (l = 2 mm, tank scaled to ~N particles) run
//! for a fixed number of steps from its lattice order, from a random order, and from a
//! random order with reordering by cell (`numerics.reorder_interval_steps`), and from the
//! lattice order reordered (what reordering costs where it is not needed), on all
//! threads; prints particle-steps/s of each. A random order stands for a long run whose
//! flow has mixed the particles.

use grainflow_solver::pipeline::Simulation;
use grainflow_solver::scene::load_scene_file;
use std::path::Path;
use std::time::Instant;

const STEPS: usize = 20;

fn scene(n: f64, reorder_interval: u32) -> grainflow_solver::scene::Scene {
    let s = (n / 4500.0).sqrt();
    let (x, y) = (0.7 * s, 0.3 * s);
    let set = vec![
        format!("domain.max_m=[{x}, {y}]"),
        format!("walls.0.box.max_m=[{x}, 0.0]"),
        format!("walls.1.box.max_m=[0.0, {y}]"),
        format!("blocks.0.rect.max_m=[{}, {}]", 0.1 * s, 0.18 * s),
        "output.snapshot_interval_s=0".into(),
        "numerics.max_particles=5000000".into(),
        format!("numerics.reorder_interval_steps={reorder_interval}"),
    ];
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/bench/granular_dam_break.toml");
    load_scene_file(&path, &set).expect("bench scene validates").scene
}

/// A fixed pseudo-random permutation of 0..n (Fisher–Yates on a 64-bit LCG).
fn shuffled(n: usize) -> Vec<u32> {
    let mut order: Vec<u32> = (0..n as u32).collect();
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    for i in (1..n).rev() {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        order.swap(i, ((x >> 33) as usize) % (i + 1));
    }
    order
}

fn particle_steps_per_s(n: f64, shuffle: bool, reorder_interval: u32, stages: bool) -> f64 {
    let mut sim = Simulation::new(&scene(n, reorder_interval));
    if shuffle {
        let order = shuffled(sim.state.material_count);
        sim.state.reorder_material(&order);
    }
    // One step outside the timing: the first list build and warm-up.
    sim.step(None).expect("bench step");
    let start = Instant::now();
    for _ in 0..STEPS {
        sim.step(None).expect("bench step");
    }
    let rate = (sim.state.material_count * STEPS) as f64 / start.elapsed().as_secs_f64();
    if stages {
        let times: Vec<String> = sim
            .stage_times()
            .iter()
            .filter(|t| t.seconds > 0.001)
            .map(|t| format!("{} {:.3} s", t.name, t.seconds))
            .collect();
        println!("    shuffled {shuffle}, reorder every {reorder_interval}: {}", times.join(", "));
        println!("    viscous iterations {}", sim.stats.viscous_iterations_total);
    }
    rate
}

fn main() {
    let threads = rayon::current_num_threads();
    println!("granular dam-break, {STEPS} steps, {threads} threads: particle-steps/s");
    println!(
        "{:>10} {:>14} {:>14} {:>18} {:>19}",
        "particles", "lattice order", "random order", "random, reordered", "lattice, reordered"
    );
    // `cargo bench --bench reorder -- 1e5 --stages`: other sizes, and the time per stage.
    let args: Vec<String> = std::env::args().skip(1).collect();
    let stages = args.iter().any(|a| a == "--stages");
    let mut sizes: Vec<f64> = args.iter().filter_map(|a| a.parse().ok()).collect();
    if sizes.is_empty() {
        sizes = vec![1e4, 1e5, 1e6];
    }
    for n in sizes {
        let lattice = particle_steps_per_s(n, false, 0, stages);
        let random = particle_steps_per_s(n, true, 0, stages);
        let reordered = particle_steps_per_s(n, true, 100, stages);
        let lattice_reordered = particle_steps_per_s(n, false, 100, stages);
        println!("{n:>10.0e} {lattice:>14.3e} {random:>14.3e} {reordered:>18.3e} {lattice_reordered:>19.3e}");
    }
}
