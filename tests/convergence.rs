//! Mesh convergence of the static solutions against the report's references.

mod common;
use ancf_shell::Simulation;
use common::*;

const ANSYS: f64 = -0.80207;

#[test]
fn static_laminate_converges_to_ansys() {
    let mut table = Vec::new();
    for n in [4usize, 8, 16, 32] {
        let nx = format!("mesh.cylinder_panel.nx={n}");
        let ny = format!("mesh.cylinder_panel.ny={n}");
        let mut sim = Simulation::new(&scene("ort_cylinder_static.json", &[&nx, &ny])).unwrap();
        let t0 = std::time::Instant::now();
        let steps = sim.solve_static(|_, _| {}).unwrap();
        let uz = sim.outputs()[0];
        let its: usize = steps.iter().map(|s| s.iterations).sum();
        table.push((n, uz));
        eprintln!(
            "{n:>2}x{n:<2} tip uz {uz:.6} m  error vs ANSYS {:+.3} %  ({} increments, {its} Newton iterations, {:.2} s)",
            100.0 * (uz - ANSYS) / ANSYS.abs(),
            steps.len(),
            t0.elapsed().as_secs_f64()
        );
    }
    let at16 = table[2].1;
    assert!(((at16 - ANSYS) / ANSYS).abs() < 0.005, "16x16: {at16}");
    // successive differences shrink (convergence)
    let d: Vec<f64> = table.windows(2).map(|w| (w[1].1 - w[0].1).abs()).collect();
    assert!(d[1] < d[0] && d[2] < d[1], "not converging: {table:?}");
}

#[test]
fn static_iso_plate_matches_dynamic_end_state() {
    let mut sim = Simulation::new(&scene("iso_plate_static.json", &[])).unwrap();
    sim.solve_static(|_, _| {}).unwrap();
    let z = sim.outputs()[2];
    eprintln!("static Iso 4x4 tip z {z:.6} vs -0.643744 ({:+.3} %)", 100.0 * (z + 0.643744) / 0.643744);
    assert!(((z + 0.643744) / 0.643744).abs() < 0.002, "{z}");
}
