//! Constraints per coordinate and symmetry planes: a full model and its symmetric quarter give
//! the same answer to round-off, with the planes along global axes (coordinates fixed) and
//! oblique (coordinates linked); reactions of the planes balance the loads; `dofs` lists equal
//! the equivalent plane; the rigid-body check and validation name what is wrong.

use ancf_shell::math::{matvec, rotation_axis_angle};
use ancf_shell::{Scene, Simulation};
use serde_json::{json, Value};

/// A clamped square plate, side 2 m, 0.02 m thick, under a central point load of 400 N that
/// bends it to about 1.5 thicknesses (well nonlinear), rotated rigidly by `rot`. `quarter`:
/// the quadrant x, y <= 1 with symmetry planes x = 1 and y = 1 (in the rotated frame) and a
/// quarter of the load. Node (i, j) of the generator has index j (n + 1) + i.
fn plate(rot: &[[f64; 3]; 3], quarter: bool, per_side: usize) -> Value {
    let r = |v: [f64; 3]| matvec(rot, &v);
    let (n, side) = if quarter { (per_side / 2, 1.0) } else { (per_side, 2.0) };
    let idx = |i: usize, j: usize| j * (n + 1) + i;
    let mut clamp: Vec<usize> = (0..=n).map(|i| idx(i, 0)).chain((0..=n).map(|j| idx(0, j))).collect();
    if !quarter {
        clamp.extend((0..=n).map(|i| idx(i, n)));
        clamp.extend((0..=n).map(|j| idx(n, j)));
    }
    let centre = if quarter { idx(n, n) } else { idx(n / 2, n / 2) };
    let load = if quarter { 100.0 } else { 400.0 };
    let mut constraints = vec![json!({ "fix": { "name": "clamp", "set": "clamp" } })];
    if quarter {
        for (name, normal) in [("sym_x", [1.0, 0.0, 0.0]), ("sym_y", [0.0, 1.0, 0.0])] {
            constraints.push(json!({ "symmetry": { "name": name, "point": r([1.0, 1.0, 0.0]), "normal": r(normal) } }));
        }
    }
    let mut outputs = Vec::new();
    for (k, c) in ["x", "y", "z"].iter().enumerate() {
        outputs.push(json!({ "name": format!("u{k}"), "quantity": "displacement", "set": "centre", "component": c }));
    }
    for cname in ["clamp", "sym_x", "sym_y"].iter().take(if quarter { 3 } else { 1 }) {
        for c in ["x", "y", "z"] {
            outputs.push(json!({ "name": format!("{cname}.{c}"), "quantity": "reaction_force", "constraint": cname, "component": c }));
        }
    }
    json!({
        "mesh": { "plate": { "origin": [0.0, 0.0, 0.0], "x_axis": r([1.0, 0.0, 0.0]), "y_axis": r([0.0, 1.0, 0.0]),
                             "length_x": side, "length_y": side, "nx": n, "ny": n } },
        "materials": { "m": { "isotropic": { "E": 2.1e8, "nu": 0.3, "rho": 500.0 } } },
        "layers": [ { "material": "m", "thickness": 0.02 } ],
        "node_sets": { "clamp": { "indices": clamp }, "centre": { "indices": [centre] } },
        "constraints": constraints,
        "loads": [ { "nodal_force": { "set": "centre", "force": r([0.0, 0.0, -load]) } } ],
        "outputs": outputs,
        "analysis": { "static": { "load_steps": 4, "tolerance": 1e-13 } }
    })
}

fn solve(v: Value) -> (Vec<f64>, Simulation) {
    let scene = Scene::from_value(v).unwrap_or_else(|e| panic!("{e}"));
    let mut sim = Simulation::new(&scene).unwrap_or_else(|e| panic!("{e}"));
    sim.solve_static(|_, _| {}).unwrap_or_else(|e| panic!("{e}"));
    (sim.outputs(), sim)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The centre displacement of the full and the quarter model, and the size of their
/// difference relative to the deflection.
fn full_vs_quarter(rot: &[[f64; 3]; 3]) -> (f64, Vec<f64>) {
    let (full, _) = solve(plate(rot, false, 8));
    let (quarter, _) = solve(plate(rot, true, 8));
    let w = (full[0] * full[0] + full[1] * full[1] + full[2] * full[2]).sqrt();
    let diff = (0..3).map(|d| (full[d] - quarter[d]).abs()).fold(0.0, f64::max) / w;
    (diff, quarter)
}

#[test]
fn quarter_model_on_global_planes_matches_the_full_model() {
    let id = rotation_axis_angle(&[1.0, 0.0, 0.0], 0.0);
    let (diff, q) = full_vs_quarter(&id);
    eprintln!("global planes: centre deflection {:.9e} m, full vs quarter {diff:.2e} relative", q[2]);
    assert!(q[2] < -0.02, "the load bends the plate by more than a thickness: {}", q[2]);
    assert!(diff < 1e-9, "full vs quarter {diff:e}");
    // reactions: the clamp carries the quarter load; the planes carry no transverse force
    assert!(rel(q[5], 100.0) < 1e-9, "clamp z {}", q[5]);
    assert!(q[8].abs() < 1e-9 * 100.0 && q[11].abs() < 1e-9 * 100.0, "planes z {} {}", q[8], q[11]);
    // the membrane force across each plane balances the clamp's in-plane reaction
    assert!((q[3] + q[6]).abs() < 1e-9 * q[6].abs().max(1.0), "x: clamp {} plane {}", q[3], q[6]);
    assert!((q[4] + q[10]).abs() < 1e-9 * q[10].abs().max(1.0), "y: clamp {} plane {}", q[4], q[10]);
}

#[test]
fn quarter_model_on_oblique_planes_matches_the_full_model() {
    let rot = rotation_axis_angle(&[0.3, -0.8, 0.5], 0.9);
    let (diff, q) = full_vs_quarter(&rot);
    let id = rotation_axis_angle(&[1.0, 0.0, 0.0], 0.0);
    let (_, q0) = full_vs_quarter(&id);
    let u0 = matvec(&rot, &[q0[0], q0[1], q0[2]]);
    let turned = (0..3).map(|d| (u0[d] - q[d]).abs()).fold(0.0, f64::max) / q0[2].abs();
    eprintln!("oblique planes: full vs quarter {diff:.2e}, quarter vs the rotated axis-aligned quarter {turned:.2e}");
    assert!(diff < 1e-9, "full vs quarter {diff:e}");
    // the same plate turned: equal to the rotation invariance of the element (1e-8)
    assert!(turned < 1e-8, "rotated quarter {turned:e}");
    // equilibrium of the quarter: clamp + both planes + load = 0, in every direction
    let load = matvec(&rot, &[0.0, 0.0, -100.0]);
    for d in 0..3 {
        let sum = q[3 + d] + q[6 + d] + q[9 + d] + load[d];
        assert!(sum.abs() < 1e-8 * 100.0, "equilibrium {d}: {sum:e}");
    }
}

#[test]
fn coordinate_list_equals_the_plane_along_an_axis() {
    let id = rotation_axis_angle(&[1.0, 0.0, 0.0], 0.0);
    let mut a = plate(&id, true, 8);
    let mut b = a.clone();
    // plane y = 1 as a symmetry constraint (a) and as fix ["y", "Dy"] on its nodes (b)
    // (the clamped node x = 0 of the line is left to the clamp)
    let line: Vec<usize> = (1..=4).map(|i| 4 * 5 + i).collect();
    a["constraints"][2] =
        json!({ "symmetry": { "name": "sym_y", "set": "line", "point": [0.0, 1.0, 0.0], "normal": [0.0, 2.0, 0.0] } });
    a["node_sets"]["line"] = json!({ "indices": line });
    b["node_sets"]["line"] = json!({ "indices": line });
    b["constraints"][2] = json!({ "fix": { "name": "sym_y", "set": "line", "dofs": ["Dy", "y"] } });
    let (oa, _) = solve(a);
    let (ob, _) = solve(b);
    for (k, (x, y)) in oa.iter().zip(&ob).enumerate() {
        assert_eq!(x.to_bits(), y.to_bits(), "output {k}: {x} vs {y}");
    }
}

#[test]
fn planes_alone_leave_the_transverse_translation_free() {
    let rot = rotation_axis_angle(&[0.3, -0.8, 0.5], 0.9);
    let mut v = plate(&rot, true, 8);
    v["constraints"][0] = json!({ "fix": { "name": "clamp", "set": "clamp", "dofs": ["Dx", "Dy", "Dz"] } });
    let err = Simulation::new(&Scene::from_value(v).unwrap()).err().expect("refused").to_string();
    let n = matvec(&rot, &[0.0, 0.0, 1.0]);
    eprintln!("{err}");
    assert!(err.contains("rigid-body motion free: the translation along"), "{err}");
    let r = |x: f64| format!("{}", (x * 1e6).round() / 1e6);
    let (a, b) = (r(n[0]), r(-n[0]));
    assert!(err.contains(&a) || err.contains(&b), "direction {n:?}: {err}");
}

#[test]
fn constraint_errors_name_the_field() {
    let id = rotation_axis_angle(&[1.0, 0.0, 0.0], 0.0);
    let rot = rotation_axis_angle(&[0.3, -0.8, 0.5], 0.9);
    let cases: Vec<(Value, &str)> = vec![
        (
            {
                let mut v = plate(&id, true, 4);
                v["constraints"][0]["fix"]["dofs"] = json!(["x", "w"]);
                v
            },
            "constraints.0.fix.dofs.1",
        ),
        (
            {
                let mut v = plate(&id, true, 4);
                v["constraints"][0]["fix"]["dofs"] = json!(["x", "x"]);
                v
            },
            "listed twice",
        ),
        (
            {
                let mut v = plate(&id, true, 4);
                v["constraints"][1]["symmetry"]["normal"] = json!([0.0, 0.0, 0.0]);
                v
            },
            "constraints.1.symmetry.normal",
        ),
        (
            {
                let mut v = plate(&id, true, 4);
                v["constraints"][1]["symmetry"]["point"] = json!([5.0, 0.0, 0.0]);
                v
            },
            "constraints.1.symmetry",
        ),
        (
            {
                let mut v = plate(&id, true, 4);
                v["node_sets"]["all"] = json!({ "box": { "min": [-1, -1, -1], "max": [3, 3, 3] } });
                v["constraints"][1]["symmetry"]["set"] = json!("all");
                v
            },
            "constraints.1.symmetry.set",
        ),
        (
            {
                let mut v = plate(&rot, true, 4);
                v["analysis"] = json!({ "dynamic": { "t_end": 0.01, "dt": 0.001 } });
                v
            },
            "static analyses only",
        ),
    ];
    for (v, want) in cases {
        let err = match Scene::from_value(v) {
            Err(e) => e.to_string(),
            Ok(s) => Simulation::new(&s).err().expect("refused").to_string(),
        };
        eprintln!("{err}");
        assert!(err.contains(want), "want '{want}' in: {err}");
    }
}
