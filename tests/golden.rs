//! The report's cases against Chrono's golden tip histories (committed copy in
//! tests/data/chrono, BSD-3). Values there are printed to 6 significant digits.

mod common;
use ancf_shell::Simulation;
use common::*;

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

#[test]
fn iso_plate_matches_golden_history() {
    let gold = golden("UT_ANCFShellIso.txt");
    let mut sim = Simulation::new(&scene("iso_plate.json", &[])).unwrap();
    let rows = run_steps(&mut sim, 4000);
    let (first, _) = max_dev(&rows[..10], &gold, 2, 1);
    let (whole, at) = max_dev(&rows, &gold, 2, 1);
    let last = rows[3999][2];
    eprintln!(
        "Iso: first 10 steps max |dz| {first:.3e} m; whole record {whole:.3e} m at t = {}; tip z(4 s) = {last:.6} \
         (golden -0.643744); Newton {:.2} it/step",
        gold[at][0],
        sim.stats.newton_iterations as f64 / sim.stats.steps as f64
    );
    assert!(first < 5e-5, "first steps {first}");
    assert!((last - -0.643744).abs() < 1e-3, "tip z at 4 s {last}");
}

#[test]
fn ort_cylinder_first_steps_match_golden() {
    let gold = golden("UT_ANCFShellLam.txt");
    let mut sim = Simulation::new(&scene("ort_cylinder.json", &[])).unwrap();
    let rows = run_steps(&mut sim, 8);
    // outputs: tip.x, tip.y, tip.z ; golden: t, z, x, y
    let (dz, _) = max_dev(&rows, &gold, 2, 1);
    let (dx, _) = max_dev(&rows, &gold, 0, 2);
    let (dy, _) = max_dev(&rows, &gold, 1, 3);
    eprintln!("Lam first 8 steps: max |dz| {dz:.3e}, |dx| {dx:.3e}, |dy| {dy:.3e} m");
    assert!(dz < 2e-6, "tip z {dz}");
    // x and y are ~1 m printed to 6 digits: their rounding alone is up to 5e-6 m
    assert!(dx < 2e-6 + 5e-6 && dy < 2e-6 + 5e-6, "tip x {dx}, y {dy}");
}

#[test]
fn gravity_case_first_steps_match_golden() {
    let gold = golden("UT_ANCFShellOrtGrav.txt");
    let mut sim = Simulation::new(&scene("ort_cylinder_gravity.json", &[])).unwrap();
    let rows = run_steps(&mut sim, 10);
    let (dz, _) = max_dev(&rows, &gold, 2, 1);
    let (dx, _) = max_dev(&rows, &gold, 0, 2);
    let (dy, _) = max_dev(&rows, &gold, 1, 3);
    eprintln!("OrtGrav first 10 steps: max |dz| {dz:.3e}, |dx| {dx:.3e}, |dy| {dy:.3e} m");
    assert!(dz < 1e-6, "tip z {dz}");
    assert!(dx < 1e-6 + 5e-6 && dy < 1e-6 + 5e-6, "tip x {dx}, y {dy}");
}
