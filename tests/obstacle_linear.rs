//! The linear obstacle course: the pinched cylinder with rigid diaphragms (MacNeal & Harder
//! 1985) on its one-eighth model with three symmetry planes, against 1.8248e-5, with a mesh
//! convergence table; linear statics against the nonlinear solve at a small load.

mod common;
use ancf_shell::Simulation;
use common::*;

fn pinched(n: usize, sets: &[&str], scale: f64) -> f64 {
    let mut all = vec![format!("mesh.cylinder_panel.nx={n}"), format!("mesh.cylinder_panel.ny={n}")];
    all.extend(sets.iter().map(|s| s.to_string()));
    let refs: Vec<&str> = all.iter().map(String::as_str).collect();
    let mut sim = Simulation::new(&scene("pinched_cylinder.json", &refs)).unwrap();
    let steps = sim.solve_static(|_, _| {}).unwrap();
    assert_eq!(steps.len(), 1);
    let o = sim.outputs();
    // the diaphragm and the plane through the axis carry the quarter load: measured to
    // 2.7e-6 of it (7e-7 on 32 x 32), the accuracy of the solve on this thin shell (R/t =
    // 100): the nonlinear Newton stalls at the same level
    let load = 0.25 * scale;
    // (the nonlinear solve at a small load meets its residual tolerance only)
    assert!(scale != 1.0 || ((o[1] + o[2] + load).abs() < 1e-5 * load), "z reactions {} + {} vs {load}", o[1], o[2]);
    o[0]
}

#[test]
fn pinched_cylinder_converges_to_the_reference() {
    const REFERENCE: f64 = 1.8248e-5;
    eprintln!("| mesh (1/8 model) | radial displacement | vs 1.8248e-5 |");
    let mut last = 0.0;
    for n in [4, 8, 16, 32] {
        let w = pinched(n, &[], 1.0);
        eprintln!("| {n} x {n} | {w:.5e} | {:+.2} % |", 100.0 * (w / REFERENCE - 1.0));
        assert!(w > last, "the displacement grows with the mesh (locking removed as it refines)");
        last = w;
    }
    // the bundled (finest) mesh, 32 x 32
    assert!((last / REFERENCE - 1.0).abs() < 0.02, "32 x 32: {last:e}");
}

#[test]
fn linear_statics_is_the_small_load_limit_of_the_nonlinear_solve() {
    // the same scene at a thousandth of the load, solved nonlinearly: equal to the linear
    // answer scaled, to the order of the displacement over the radius
    let lin = pinched(8, &[], 1.0);
    let non = pinched(
        8,
        &["analysis.static.geometry=nonlinear", "loads.0.nodal_force.force.2=0.00025", "analysis.static.load_steps=1"],
        1e-3,
    );
    let rel = (non * 1000.0 / lin - 1.0).abs();
    eprintln!("linear {lin:e}, nonlinear at 1/1000 load x 1000 {:e}: {rel:.2e}", non * 1000.0);
    assert!(rel < 1e-6, "{rel:e}");
}
