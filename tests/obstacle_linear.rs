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

/// The twisted beam (MacNeal & Harder 1985), linear: tip deflection along a unit in-plane and
/// a unit out-of-plane load against 5.424e-3 and 1.754e-3.
#[test]
fn twisted_beam_tip_deflections() {
    let mut sim = Simulation::new(&scene("twisted_beam.json", &[])).unwrap();
    sim.solve_static(|_, _| {}).unwrap();
    let (uy, uz, fz) = (sim.output(0), sim.output(1), sim.output(2));
    let inplane = uz / 5.424e-3 - 1.0;
    assert!((fz + 1.0).abs() < 1e-6, "the clamp carries the unit load: {fz}");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root().join("fmu/scenes/twisted_beam.json")).unwrap()).unwrap();
    v["loads"][0]["nodal_force"]["force"] = serde_json::json!([0.0, 0.125, 0.0]);
    v["loads"][1]["nodal_force"]["force"] = serde_json::json!([0.0, 0.25, 0.0]);
    let mut out = Simulation::new(&ancf_shell::Scene::from_value(v).unwrap()).unwrap();
    out.solve_static(|_, _| {}).unwrap();
    let outplane = out.output(0) / 1.754e-3 - 1.0;
    eprintln!(
        "twisted beam 24 x 4: in-plane {uz:.4e} ({:+.2} %, cross {uy:.2e}), out-of-plane {:.4e} ({:+.2} %)",
        100.0 * inplane,
        out.output(0),
        100.0 * outplane
    );
    // measured -0.27 % and -0.63 %
    assert!(inplane.abs() < 0.01 && outplane.abs() < 0.01, "{inplane} {outplane}");
}
