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

/// The Raasch hook's strip (scripts/raasch_hook_mesh.py): arc 1 (radius 14, 60 degrees,
/// centre (0, 30)) from the clamp at (0, 16), arc 2 (radius 46, 150 degrees) curving the other
/// way from the tangent joint to the free end, width 20 along z; nodes along the strip first,
/// then across the width, the gradient the unit normal t x e_z.
fn raasch_hook(n1: usize, n2: usize, nw: usize) -> serde_json::Value {
    use std::f64::consts::FRAC_PI_2;
    let (a1, a2) = (60f64.to_radians(), 150f64.to_radians());
    let c2 = [60.0 * a1.sin(), 30.0 - 60.0 * a1.cos()];
    let mut line = Vec::new();
    for k in 0..=n1 {
        let phi = a1 * k as f64 / n1 as f64;
        line.push(([14.0 * phi.sin(), 30.0 - 14.0 * phi.cos()], [phi.cos(), phi.sin()]));
    }
    for k in 1..=n2 {
        let psi = FRAC_PI_2 + a1 - a2 * k as f64 / n2 as f64;
        line.push(([c2[0] + 46.0 * psi.cos(), c2[1] + 46.0 * psi.sin()], [psi.sin(), -psi.cos()]));
    }
    let n = line.len();
    let mut nodes = Vec::new();
    for j in 0..=nw {
        let z = 20.0 * j as f64 / nw as f64;
        for (p, t) in &line {
            nodes.push(serde_json::json!({"position": [p[0], p[1], z], "gradient": [t[1], -t[0], 0.0]}));
        }
    }
    let elements: Vec<[usize; 4]> = (0..nw)
        .flat_map(|j| (0..n - 1).map(move |i| [i + j * n, i + 1 + j * n, i + 1 + (j + 1) * n, i + (j + 1) * n]))
        .collect();
    let tip: Vec<usize> = (0..=nw).map(|j| n - 1 + j * n).collect();
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root().join("fmu/scenes/raasch_hook.json")).unwrap()).unwrap();
    v["mesh"]["explicit"] = serde_json::json!({"nodes": nodes, "elements": elements});
    v["node_sets"]["clamp"]["indices"] = serde_json::json!((0..=nw).map(|j| j * n).collect::<Vec<_>>());
    v["node_sets"]["tip_ends"]["indices"] = serde_json::json!([tip[0], tip[nw]]);
    v["node_sets"]["tip_inner"]["indices"] = serde_json::json!(tip[1..nw]);
    v["node_sets"]["tip"]["indices"] = serde_json::json!([tip[nw / 2]]);
    v["loads"][0]["nodal_force"]["force"] = serde_json::json!([0.0, 0.0, 0.5 / nw as f64]);
    v["loads"][1]["nodal_force"]["force"] = serde_json::json!([0.0, 0.0, 1.0 / nw as f64]);
    v
}

/// The Raasch hook (Knight 1997), linear: the tip deflection along a unit in-plane shear load
/// against 5.02, with a mesh convergence table; the bundled scene is the generator's 6 + 48 x 16.
#[test]
fn raasch_hook_tip_deflection() {
    const REFERENCE: f64 = 5.02;
    let bundled = scene("raasch_hook.json", &[]);
    let mine = ancf_shell::Scene::from_value(raasch_hook(6, 48, 16)).unwrap();
    let (ancf_shell::scene::MeshSpec::Explicit(a), ancf_shell::scene::MeshSpec::Explicit(b)) =
        (&bundled.mesh, &mine.mesh)
    else {
        panic!("explicit meshes")
    };
    assert_eq!(a.elements, b.elements);
    for (p, q) in a.nodes.iter().zip(&b.nodes) {
        for k in 0..3 {
            assert!((p.position[k] - q.position[k]).abs() < 1e-10 && (p.gradient[k] - q.gradient[k]).abs() < 1e-12);
        }
    }
    let mut sim = Simulation::new(&bundled).unwrap();
    sim.solve_static(|_, _| {}).unwrap();
    let (uz, fz) = (sim.output(2), sim.output(3));
    assert!((fz + 1.0).abs() < 1e-6, "the clamp carries the unit load: {fz}");
    // the deflection converges with the elements across the width (the strip's in-plane
    // bending over its depth of 20), hardly with those along it
    eprintln!("| mesh (arc 1 + arc 2 x width) | tip deflection along the load | vs 5.02 |");
    let mut last = 0.0;
    for (n1, n2, nw) in [(3, 24, 4), (6, 48, 8), (6, 48, 16), (12, 96, 32)] {
        let mut s = Simulation::new(&ancf_shell::Scene::from_value(raasch_hook(n1, n2, nw)).unwrap()).unwrap();
        s.solve_static(|_, _| {}).unwrap();
        let w = s.output(2);
        eprintln!("| {n1} + {n2} x {nw} | {w:.4} | {:+.2} % |", 100.0 * (w / REFERENCE - 1.0));
        assert!(w > last, "the deflection grows as the mesh refines");
        last = w;
    }
    let err = uz / REFERENCE - 1.0;
    eprintln!("raasch hook 6 + 48 x 16: {uz:.4} ({:+.2} %)", 100.0 * err);
    // measured -1.33 % (bundled) and -0.75 % (12 + 96 x 32)
    assert!(err.abs() < 0.015, "6 + 48 x 16: {uz}");
    assert!((last / REFERENCE - 1.0).abs() < 0.01, "12 + 96 x 32: {last}");
}
