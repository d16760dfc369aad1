//! The public Rust API in one program: load a bundled scene with an override, build the
//! simulation, advance it in communication steps, read the named outputs, roll back with a
//! saved state, and run a static scene to the end.
//!
//! `cargo run --release --example cantilever`

use ancf_shell::{Scene, Simulation};
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("fmu/scenes");

    // Dynamic: the Iso plate with the default HHT integrator, 10 ms communication steps.
    let scene = Scene::load(&scenes.join("iso_plate.json"), &["analysis.dynamic.integrator={}".into()])?;
    let mut sim = Simulation::new(&scene)?;
    let (nodes, elements, unknowns) = sim.size();
    println!("Iso plate: {nodes} nodes, {elements} elements, {unknowns} unknowns");
    let saved = sim.state.clone();
    for _ in 0..10 {
        sim.advance(0.01)?;
    }
    let names = sim.output_names();
    let z = names.iter().position(|n| n == "tip.z").ok_or("no output tip.z")?;
    println!(
        "t = {:.2} s: tip.z = {:.6} m ({} steps, {} Newton iterations)",
        sim.time(),
        sim.output(z),
        sim.stats.steps,
        sim.stats.newton_iterations
    );
    // roll back to the start and take the first step again: the same result
    sim.state.clone_from(&saved);
    sim.forget_factorization();
    sim.advance(0.01)?;
    println!("after rollback, t = {:.2} s: tip.z = {:.6} m", sim.time(), sim.output(z));

    // Static: the laminated cylinder panel, a row per load increment.
    let scene = Scene::load(&scenes.join("ort_cylinder_static.json"), &[])?;
    let mut sim = Simulation::new(&scene)?;
    let steps = sim.solve_static(|s, step| {
        println!("load factor {:.2}: {:?} ({} iterations)", step.load_factor, s.outputs(), step.iterations)
    })?;
    println!("{} increments", steps.len());

    // The whole run as the CLI does it: a row per load increment.
    let scene = Scene::load(&scenes.join("iso_plate_static.json"), &[])?;
    let mut sim = Simulation::new(&scene)?;
    let result = ancf_shell::run(&mut sim, |_| {})?;
    println!("{:?}", result.names);
    for (load_factor, values) in &result.rows {
        println!("{load_factor} {values:?}");
    }
    Ok(())
}
