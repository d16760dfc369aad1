//! Shared helpers of the integration tests: scene loading, golden data, running.
#![allow(dead_code)]

use ancf_shell::{Scene, Simulation};
use std::path::PathBuf;

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A bundled scene with `--set`-style overrides.
pub fn scene(name: &str, sets: &[&str]) -> Scene {
    let p = root().join("fmu/scenes").join(name);
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scene::load(&p, &sets).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Golden rows of a Chrono reference file: the project's committed copy under
/// `tests/data/chrono/` (identical to `../shared/reference/chrono/`).
pub fn golden(file: &str) -> Vec<Vec<f64>> {
    let p = root().join("tests/data/chrono").join(file);
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect()
}

/// Runs a dynamic scene for `steps` steps of its dt, returning the outputs after each step.
pub fn run_steps(sim: &mut Simulation, steps: usize) -> Vec<Vec<f64>> {
    let dt = sim.dynamic_spec().unwrap().dt;
    sim.initialize().unwrap();
    let mut rows = Vec::with_capacity(steps);
    for _ in 0..steps {
        sim.advance(dt).unwrap();
        rows.push(sim.outputs());
    }
    rows
}
