//! The report's cases against Chrono's golden tip histories (committed copy in
//! tests/data/chrono, BSD-3), over the first steps and over the whole record.
//!
//! The golden values are printed to 6 significant digits: a tip x or y near 1-1.5 m carries up
//! to `ROUNDING` (5e-6 m) of print rounding, which the x and y bounds add to the solver's
//! deviation; a z between 0.1 and 1 m carries up to 5e-7 m, which is most of the z deviation of
//! the cylinder cases' first steps and of the whole gravity record. The bounds are 2-3x the
//! deviations measured with the bundled Chrono-compatible settings (noted at each assertion).

mod common;
use ancf_shell::Simulation;
use common::*;

/// Print rounding of a ~1 m value written to 6 significant digits (half a unit in 1e-5).
const ROUNDING: f64 = 5e-6;

/// Largest |output - golden| over `rows` (one per step, from the first), and its row.
fn max_dev(rows: &[Vec<f64>], gold: &[Vec<f64>], out_col: usize, gold_col: usize) -> (f64, usize) {
    let mut m = 0.0f64;
    let mut at = 0;
    for (i, r) in rows.iter().enumerate() {
        let d = (r[out_col] - gold[i][gold_col]).abs();
        if d > m {
            m = d;
            at = i;
        }
    }
    (m, at)
}

/// Runs a bundled golden scene over its whole record (t_end / dt steps, one golden row each).
fn run_record(name: &str, gold: &[Vec<f64>]) -> (Simulation, Vec<Vec<f64>>, f64) {
    let mut sim = Simulation::new(&scene(name, &[])).unwrap();
    let spec = sim.dynamic_spec().unwrap();
    let steps = (spec.t_end / spec.dt).round() as usize;
    assert_eq!(steps, gold.len(), "{name}: one golden row per step");
    let t0 = std::time::Instant::now();
    let rows = run_steps(&mut sim, steps);
    (sim, rows, t0.elapsed().as_secs_f64())
}

#[test]
fn iso_plate_matches_golden_history() {
    // outputs: tip.x, tip.y, tip.z ; golden: t, z
    let gold = golden("UT_ANCFShellIso.txt");
    let (sim, rows, secs) = run_record("iso_plate.json", &gold);
    let (first, _) = max_dev(&rows[..10], &gold, 2, 1);
    let (whole, at) = max_dev(&rows, &gold, 2, 1);
    let last = rows[rows.len() - 1][2];
    let end = (last - gold[gold.len() - 1][1]).abs();
    eprintln!(
        "Iso: first 10 steps max |dz| {first:.3e} m; whole 4 s record {whole:.3e} m at t = {}; tip z(4 s) = {last:.6} \
         (golden {}, |dz| {end:.3e}); Newton {:.2} it/step; {secs:.2} s",
        gold[at][0],
        gold[gold.len() - 1][1],
        sim.stats.newton_iterations as f64 / sim.stats.steps as f64
    );
    // measured 5.3e-8, 2.8e-4, 2.7e-4
    assert!(first < 2e-7, "first steps {first}");
    assert!(whole < 6e-4, "whole record {whole}");
    assert!(end < 6e-4, "tip z at 4 s {last}");
    // alpha 0 leaves the accelerations flipping from step to step, which the HHT predictor
    // follows: 2.03 iterations per step measured (4.35 when every step started from a_n)
    let per_step = sim.stats.newton_iterations as f64 / sim.stats.steps as f64;
    assert!(per_step < 2.5, "{per_step} Newton iterations per step");
}

#[test]
fn ort_cylinder_matches_golden_history() {
    // outputs: tip.x, tip.y, tip.z ; golden: t, z, x, y
    let gold = golden("UT_ANCFShellLam.txt");
    let (_, rows, secs) = run_record("ort_cylinder.json", &gold);
    let dev = |r: &[Vec<f64>]| [max_dev(r, &gold, 2, 1).0, max_dev(r, &gold, 0, 2).0, max_dev(r, &gold, 1, 3).0];
    let [dz, dx, dy] = dev(&rows[..8]);
    let [wz, wx, wy] = dev(&rows);
    let at = max_dev(&rows, &gold, 2, 1).1;
    let last = rows[rows.len() - 1][2];
    let end = (last - gold[gold.len() - 1][1]).abs();
    eprintln!(
        "Lam first 8 steps: max |dz| {dz:.3e}, |dx| {dx:.3e}, |dy| {dy:.3e} m; whole 8 s record: |dz| {wz:.3e} m \
         at t = {}, |dx| {wx:.3e}, |dy| {wy:.3e} m; tip z(8 s) = {last:.6} (golden {}, |dz| {end:.3e}); {secs:.2} s",
        gold[at][0],
        gold[gold.len() - 1][1]
    );
    // measured 4.4e-7 (x and y 4.3e-6 and 4.5e-6: print rounding)
    assert!(dz < 1.5e-6, "first steps tip z {dz}");
    assert!(dx < 1.5e-6 + ROUNDING && dy < 1.5e-6 + ROUNDING, "first steps tip x {dx}, y {dy}");
    // measured 1.13e-4, 4.1e-5, 1.7e-5; tip z(8 s) 1.2e-5
    assert!(wz < 3e-4, "whole record tip z {wz}");
    assert!(wx < 1e-4 + ROUNDING, "whole record tip x {wx}");
    assert!(wy < 4e-5 + ROUNDING, "whole record tip y {wy}");
    assert!(end < 3e-5, "tip z at 8 s {last}");
}

#[test]
fn gravity_case_matches_golden_history() {
    // outputs: tip.x, tip.y, tip.z ; golden: t, z, x, y
    let gold = golden("UT_ANCFShellOrtGrav.txt");
    let (_, rows, secs) = run_record("ort_cylinder_gravity.json", &gold);
    let dev = |r: &[Vec<f64>]| [max_dev(r, &gold, 2, 1).0, max_dev(r, &gold, 0, 2).0, max_dev(r, &gold, 1, 3).0];
    let [dz, dx, dy] = dev(&rows[..10]);
    let [wz, wx, wy] = dev(&rows);
    eprintln!(
        "OrtGrav first 10 steps: max |dz| {dz:.3e}, |dx| {dx:.3e}, |dy| {dy:.3e} m; whole 2 s record: |dz| {wz:.3e}, \
         |dx| {wx:.3e}, |dy| {wy:.3e} m; {secs:.2} s"
    );
    // measured 4.4e-7 and 5.2e-7 in z; x and y at most 5.0e-6, which is print rounding
    assert!(dz < 1.2e-6, "first steps tip z {dz}");
    assert!(wz < 1.5e-6, "whole record tip z {wz}");
    assert!(dx < 1.2e-6 + ROUNDING && dy < 1.2e-6 + ROUNDING, "first steps tip x {dx}, y {dy}");
    assert!(wx < 1.5e-6 + ROUNDING && wy < 1.5e-6 + ROUNDING, "whole record tip x {wx}, y {wy}");
}
