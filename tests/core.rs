//! Solver-core checks at model level: global tangent (elements, damping, follower pressure,
//! moments, springs) vs central finite differences of the global residual; quadratic Newton
//! convergence; invariance under a rigid rotation of the scene; reactions, energies, load
//! totals; mass.

#![allow(clippy::needless_range_loop)]

mod common;
use ancf_shell::assembly::{Assembly, LoadPoint, TangentWeights};
use ancf_shell::math::{matvec, rotation_axis_angle};
use ancf_shell::model::Model;
use ancf_shell::{Scene, Simulation};
use common::*;
use serde_json::json;

/// A small curved two-ply scene with every load kind that has a state-dependent force.
fn loaded_panel() -> serde_json::Value {
    json!({
        "mesh": { "cylinder_panel": { "radius": 1.0, "angle_deg": 40.0, "length": 0.6, "nx": 3, "ny": 2 } },
        "materials": { "ply": { "orthotropic": { "E": [2e8, 1e8, 1e8], "nu": [0.3, 0.25, 0.3], "G": [4e7, 3e7, 3.5e7], "rho": 500.0 } } },
        "layers": [ { "material": "ply", "thickness": 0.006, "angle_deg": 30.0 },
                    { "material": "ply", "thickness": 0.004, "angle_deg": -15.0 } ],
        "structural_damping": 0.03,
        "gravity": [0.0, -3.0, -9.81],
        "node_sets": { "clamp": { "indices": [0, 4, 8] }, "tip": { "indices": [11] }, "edge": { "indices": [3, 7, 11] },
                       "spring": { "indices": [5] } },
        "constraints": [ { "fix": { "set": "clamp" } } ],
        "loads": [
            { "nodal_force": { "set": "tip", "force": [1.0, 2.0, -30.0] } },
            { "nodal_moment": { "set": "tip", "moment": [3.0, -2.0, 1.0] } },
            { "edge_load": { "set": "edge", "force_per_length": [0.0, 0.0, -20.0] } },
            { "pressure": { "pressure": 150.0 } }
        ],
        "point_masses": [ { "set": "tip", "mass": 0.2 } ],
        "springs": [ { "set": "spring", "stiffness": [100.0, 200.0, 300.0], "damping": [1.0, 2.0, 3.0] } ],
        "outputs": [ { "name": "tip.z", "quantity": "position", "set": "tip", "component": "z" } ],
        "analysis": { "static": { "load_steps": 2 } }
    })
}

/// Residual R(x, v) = f_int - f_ext on free coordinates and the matrix ck K + cd D.
fn residual(model: &Model, asm: &mut Assembly, x: &[f64], v: &[f64], ck: f64, cd: f64, want: bool) -> Vec<f64> {
    let n = model.ndof();
    let mut fi = vec![0.0; n];
    let mut fe = vec![0.0; n];
    let mut eas = vec![[0.0; 5]; model.elements.len() * model.section.layers.len()];
    asm.internal(model, (x, v), want.then_some(TangentWeights { ck, cd, symmetric: false }), &mut eas, &mut fi)
        .unwrap();
    asm.external(
        model,
        &LoadPoint { t: 0.0, x, inputs: &[], load_factor: 1.0 },
        want.then_some(TangentWeights { ck, cd, symmetric: false }),
        &mut fe,
    )
    .unwrap();
    model.free.iter().map(|&g| fi[g] - fe[g]).collect()
}

fn dense(asm: &Assembly) -> Vec<Vec<f64>> {
    let mut m = vec![vec![0.0; asm.n]; asm.n];
    for c in 0..asm.n {
        for k in asm.col_ptr[c]..asm.col_ptr[c + 1] {
            m[asm.row_idx[k]][c] = asm.vals[k];
        }
    }
    m
}

#[test]
fn global_tangent_matches_finite_differences() {
    let scene = Scene::from_value(loaded_panel()).unwrap();
    let model = Model::new(&scene).unwrap();
    let mut asm = Assembly::new(&model).expect("assembly");
    // a deformed, moving state
    let mut x = model.reference_state();
    let mut v = vec![0.0; x.len()];
    for (i, &g) in model.free.iter().enumerate() {
        x[g] += 0.01 * ((i as f64) * 0.7).sin();
        v[g] = 0.3 * ((i as f64) * 1.3).cos();
    }
    for (ck, cd, label) in [(1.0, 0.0, "stiffness"), (0.0, 1.0, "damping")] {
        residual(&model, &mut asm, &x, &v, ck, cd, true);
        let k = dense(&asm);
        let h = 1e-7;
        let (mut num, mut den) = (0.0f64, 0.0f64);
        for (j, &g) in model.free.iter().enumerate() {
            let (mut xp, mut xm, mut vp, mut vm) = (x.clone(), x.clone(), v.clone(), v.clone());
            if ck != 0.0 {
                xp[g] += h;
                xm[g] -= h;
            } else {
                vp[g] += h;
                vm[g] -= h;
            }
            let rp = residual(&model, &mut asm, &xp, &vp, 0.0, 0.0, false);
            let rm = residual(&model, &mut asm, &xm, &vm, 0.0, 0.0, false);
            for i in 0..asm.n {
                let fd = (rp[i] - rm[i]) / (2.0 * h);
                num = num.max((fd - k[i][j]).abs());
                den = den.max(k[i][j].abs());
            }
        }
        eprintln!("global {label} tangent: max |FD - K| / max |K| = {:.3e}", num / den);
        assert!(num / den < 1e-6, "{label}: {}", num / den);
    }
}

#[test]
fn static_newton_converges_quadratically() {
    // Converge the static Iso plate, perturb every free coordinate by ~1e-5, then solve the
    // full load again in one increment: with the exact tangent the error contracts
    // quadratically, e_{k+1} <= C e_k^2, down to the round-off floor.
    let sets = ["analysis.static.load_steps=1", "analysis.static.tolerance=1e-15", "analysis.static.max_iterations=6"];
    let mut sim = Simulation::new(&scene("iso_plate_static.json", &["analysis.static.load_steps=5"])).unwrap();
    sim.solve_static(|_, _| {}).unwrap();
    let xstar = sim.state.x.clone();
    let free = sim.model.free.clone();
    let mut probe = Simulation::new(&scene("iso_plate_static.json", &sets)).unwrap();
    probe.state.x = xstar.clone();
    for (i, &g) in free.iter().enumerate() {
        probe.state.x[g] += 1e-5 * ((i as f64) * 0.37).sin();
    }
    let steps = probe.solve_static(|_, _| {}).unwrap();
    let r = &steps[0].residuals;
    let e: f64 = free.iter().map(|&g| (probe.state.x[g] - xstar[g]).powi(2)).sum::<f64>().sqrt();
    eprintln!(
        "Newton from a perturbed solution, residuals (N): {:?}; final |x - x*| = {e:.2e} m",
        r.iter().map(|v| format!("{v:.2e}")).collect::<Vec<_>>()
    );
    // quadratic: from 1e2 N to the 1e-9 N round-off floor in at most 4 iterations, each
    // contraction r_{k+1}/r_k^2 bounded (linear convergence would make it grow like 1/r_k)
    assert!(steps[0].iterations <= 4, "{} iterations: {r:?}", steps[0].iterations);
    for k in 1..r.len() - 1 {
        if r[k + 1] > 1e-9 {
            let c = r[k + 1] / (r[k] * r[k]);
            eprintln!("  r_{}/r_{}^2 = {c:.2e}", k + 1, k);
            assert!(c < 10.0, "not quadratic: {r:?}");
        }
    }
    assert!(e < 1e-12, "{e}");
}

/// The Iso plate with mesh, load and gravity rotated rigidly; clamp and tip by node index.
fn iso_scene(rot: &[[f64; 3]; 3], analysis: serde_json::Value) -> Scene {
    let r = |v: [f64; 3]| matvec(rot, &v);
    let n = 4;
    let clamp: Vec<usize> = (0..=n).map(|j| j * (n + 1)).collect();
    Scene::from_value(json!({
        "mesh": { "plate": { "origin": r([0.1, -0.2, 0.3]), "x_axis": r([1.0, 0.0, 0.0]), "y_axis": r([0.0, 1.0, 0.0]),
                             "length_x": 1.0, "length_y": 1.0, "nx": n, "ny": n } },
        "materials": { "m": { "isotropic": { "E": 2.1e8, "nu": 0.3, "rho": 500.0 } } },
        "layers": [ { "material": "m", "thickness": 0.01 } ],
        "structural_damping": 0.08,
        "gravity": r([0.0, 0.0, -9.81]),
        "node_sets": { "clamp": { "indices": clamp }, "tip": { "indices": [(n + 1) * (n + 1) - 1] } },
        "constraints": [ { "fix": { "set": "clamp" } } ],
        "loads": [ { "nodal_force": { "set": "tip", "force": r([0.0, 0.0, -50.0]) } } ],
        "outputs": [
            { "name": "x", "quantity": "position", "set": "tip", "component": "x" },
            { "name": "y", "quantity": "position", "set": "tip", "component": "y" },
            { "name": "z", "quantity": "position", "set": "tip", "component": "z" },
            { "name": "fx", "quantity": "reaction_force", "constraint": "clamp", "component": "x" },
            { "name": "fy", "quantity": "reaction_force", "constraint": "clamp", "component": "y" },
            { "name": "fz", "quantity": "reaction_force", "constraint": "clamp", "component": "z" },
            { "name": "ke", "quantity": "kinetic_energy" },
            { "name": "se", "quantity": "strain_energy" }
        ],
        "analysis": analysis
    }))
    .unwrap()
}

#[test]
fn rotated_scene_gives_rotated_outputs() {
    let rot = rotation_axis_angle(&[0.3, -0.8, 0.5], 2.2);
    let analyses = [
        json!({ "static": { "load_steps": 2, "tolerance": 1e-13 } }),
        json!({ "dynamic": { "t_end": 0.03, "dt": 1e-3, "integrator": { "reltol": 1e-10, "abstol": 1e-8, "max_iterations": 30 } } }),
    ];
    for an in analyses {
        let dynamic = an.get("dynamic").is_some();
        let mut a = Simulation::new(&iso_scene(&rotation_axis_angle(&[1.0, 0.0, 0.0], 0.0), an.clone())).unwrap();
        let mut b = Simulation::new(&iso_scene(&rot, an)).unwrap();
        if dynamic {
            run_steps(&mut a, 30);
            run_steps(&mut b, 30);
            assert_eq!((a.stats.cutbacks, b.stats.cutbacks), (0, 0));
        } else {
            let sa = a.solve_static(|_, _| {}).unwrap();
            let sb = b.solve_static(|_, _| {}).unwrap();
            for (x, y) in sa.iter().zip(&sb) {
                eprintln!("residuals a {:?}\n          b {:?}", x.residuals, y.residuals);
            }
        }
        let (oa, ob) = (a.outputs(), b.outputs());
        let shift = matvec(&rot, &[0.1, -0.2, 0.3]);
        let pa = matvec(&rot, &[oa[0] + 0.0, oa[1], oa[2]]);
        let fa = matvec(&rot, &[oa[3], oa[4], oa[5]]);
        let scale_p = 1.0;
        for d in 0..3 {
            // scene a has origin (0.1,-0.2,0.3) unrotated: subtract it before rotating
            let pa_d = matvec(&rot, &[oa[0] - 0.1, oa[1] + 0.2, oa[2] - 0.3])[d] + shift[d];
            let _ = pa;
            assert!((pa_d - ob[d]).abs() < 1e-8 * scale_p, "position {d}: {pa_d} vs {}", ob[d]);
            assert!((fa[d] - ob[3 + d]).abs() < 1e-8 * 50.0, "reaction {d}: {} vs {}", fa[d], ob[3 + d]);
        }
        assert!((oa[6] - ob[6]).abs() <= 1e-8 * oa[6].abs().max(1e-12), "kinetic {} {}", oa[6], ob[6]);
        assert!((oa[7] - ob[7]).abs() <= 1e-8 * oa[7].abs(), "strain {} {}", oa[7], ob[7]);
        eprintln!("rotation invariance ({}) ok: tip {:?}", if dynamic { "dynamic" } else { "static" }, &ob[..3]);
    }
}

#[test]
fn static_reactions_balance_loads_and_energy_is_half_work_in_linear_range() {
    let mut sim = Simulation::new(&iso_scene(
        &rotation_axis_angle(&[1.0, 0.0, 0.0], 0.0),
        json!({ "static": { "load_steps": 5, "tolerance": 1e-13 } }),
    ))
    .unwrap();
    // the full nonlinear load (no gravity): the clamp carries exactly the 50 N
    sim.model.gravity = [0.0; 3];
    sim.solve_static(|_, _| {}).unwrap();
    let o = sim.outputs();
    assert!((o[5] - 50.0).abs() < 1e-9 * 50.0, "reaction z {}", o[5]);
    assert!(o[3].abs() < 1e-9 * 50.0 && o[4].abs() < 1e-9 * 50.0);
    // linear range: energy = F u / 2 (to the O(u/L) nonlinearity of a 0.01 N load)
    if let ancf_shell::model::Load::NodalForce { force, .. } = &mut sim.model.loads[0] {
        *force = [0.0, 0.0, -0.01];
    }
    sim.state.x = sim.model.reference_state();
    sim.solve_static(|_, _| {}).unwrap();
    let o = sim.outputs();
    let uz = o[2] - 0.3;
    let work = 0.5 * 0.01 * (-uz);
    assert!(((o[7] - work) / work).abs() < 1e-4, "strain energy {} vs F u / 2 = {work}", o[7]);
}

#[test]
fn load_totals_and_mass() {
    let scene = Scene::from_value(loaded_panel()).unwrap();
    let model = Model::new(&scene).unwrap();
    let mut asm = Assembly::new(&model).expect("assembly");
    let x = model.reference_state();
    let mut fe = vec![0.0; x.len()];
    asm.external(&model, &LoadPoint { t: 0.0, x: &x, inputs: &[], load_factor: 1.0 }, None, &mut fe).unwrap();
    // gravity only: total = m g
    let mut m2 = model.clone();
    m2.loads.clear();
    let mut asm2 = Assembly::new(&m2).expect("assembly");
    asm2.external(&m2, &LoadPoint { t: 0.0, x: &x, inputs: &[], load_factor: 1.0 }, None, &mut fe).unwrap();
    let fz: f64 = (0..m2.mesh.num_nodes()).map(|n| fe[6 * n + 2]).sum();
    assert!((fz - m2.total_mass * -9.81).abs() < 1e-10 * m2.total_mass * 9.81, "{fz}");
    // edge load: q * L along the edge at phi = 40 deg (length 0.6)
    let mut m3 = model.clone();
    m3.gravity = [0.0; 3];
    m3.loads.retain(|l| matches!(l, ancf_shell::model::Load::Nodal { .. }));
    asm.external(&m3, &LoadPoint { t: 0.0, x: &x, inputs: &[], load_factor: 1.0 }, None, &mut fe).unwrap();
    let fz: f64 = (0..m3.mesh.num_nodes()).map(|n| fe[6 * n + 2]).sum();
    assert!((fz - -20.0 * 0.6).abs() < 1e-12, "edge {fz}");
    // the report plate: 5 kg
    let iso = Model::new(&scene_iso()).unwrap();
    assert!((iso.total_mass - 5.0).abs() < 1e-12);
}

fn scene_iso() -> Scene {
    scene("iso_plate.json", &[])
}

#[test]
fn pressure_on_flat_plate_totals_p_times_area() {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root().join("fmu/scenes/iso_plate_static.json")).unwrap())
            .unwrap();
    v["loads"] = json!([{ "pressure": { "pressure": 7.0 } }]);
    let model = Model::new(&Scene::from_value(v).unwrap()).unwrap();
    let mut asm = Assembly::new(&model).expect("assembly");
    let x = model.reference_state();
    let mut fe = vec![0.0; x.len()];
    asm.external(&model, &LoadPoint { t: 0.0, x: &x, inputs: &[], load_factor: 1.0 }, None, &mut fe).unwrap();
    let fz: f64 = (0..model.mesh.num_nodes()).map(|n| fe[6 * n + 2]).sum();
    assert!((fz - 7.0).abs() < 1e-12, "{fz}");
}

#[test]
fn scene_errors_name_field_and_value() {
    let base: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root().join("fmu/scenes/iso_plate.json")).unwrap()).unwrap();
    let cases: Vec<(&str, serde_json::Value, &str)> = vec![
        ("materials.steel_like.isotropic.nu", json!(0.5), "nu"),
        ("layers.0.thickness", json!(-0.01), "layers.0.thickness"),
        ("materials.steel_like.isotropic.rho", json!(0.0), "rho"),
        ("analysis.dynamic.dt", json!(0.0), "analysis.dynamic.dt"),
        ("analysis.dynamic.integrator.alpha", json!(-0.5), "alpha"),
        ("mesh.plate.nx", json!(0), "mesh.plate.nx"),
        ("bogus_field", json!(1), "bogus_field"),
        ("structural_damping", json!(-1.0), "structural_damping"),
        ("layers.0.material", json!("nope"), "nope"),
    ];
    for (path, value, needle) in cases {
        let mut v = base.clone();
        ancf_shell::scene::apply_override(&mut v, &format!("{path}={value}")).unwrap();
        let err = match Scene::from_value(v) {
            Ok(s) => Model::new(&s).err().map(|e| e.to_string()).unwrap_or_default(),
            Err(e) => e.to_string(),
        };
        assert!(err.contains(needle), "{path}={value}: message '{err}' does not name '{needle}'");
        eprintln!("{path}={value}: {err}");
    }
}

#[test]
fn prescribed_motion_reaction_matches_inertia() {
    // A free plate carried by a prescribed translation of one edge: with no other load the
    // clamp force equals the total inertial force, sum(M a).
    let v = json!({
        "mesh": { "plate": { "length_x": 0.5, "length_y": 0.2, "nx": 4, "ny": 2 } },
        "materials": { "m": { "isotropic": { "E": 1e8, "nu": 0.3, "rho": 800.0 } } },
        "layers": [ { "material": "m", "thickness": 0.01 } ],
        "node_sets": { "edge": { "box": { "min": [-1e-9, -1.0, -1.0], "max": [1e-9, 1.0, 1.0] } } },
        "constraints": [ { "prescribed_motion": { "name": "drive", "set": "edge",
            "translation": [ {"constant": 0.0}, {"constant": 0.0}, {"sine": {"amplitude": 0.01, "frequency": 2.0}} ] } } ],
        "outputs": [ { "name": "fz", "quantity": "reaction_force", "constraint": "drive", "component": "z" } ],
        "analysis": { "dynamic": { "t_end": 0.1, "dt": 1e-3, "integrator": { "alpha": 0.0, "reltol": 1e-10, "abstol": 1e-8 } } }
    });
    let mut sim = Simulation::new(&Scene::from_value(v).unwrap()).unwrap();
    sim.initialize().unwrap();
    for _ in 0..100 {
        sim.advance(1e-3).unwrap();
        let mut ma = vec![0.0; sim.state.a.len()];
        let st = sim.state.clone();
        let asm = Assembly::new(&sim.model).expect("assembly");
        asm.mass_times(&sim.model, &st.a, &mut ma);
        let total: f64 = (0..sim.model.mesh.num_nodes()).map(|n| ma[6 * n + 2]).sum();
        let fz = sim.outputs()[0];
        assert!((fz - total).abs() < 1e-6 * total.abs().max(1e-3), "reaction {fz} vs inertia {total}");
    }
}

#[test]
fn threaded_element_loop_matches_serial() {
    // two and three threads add straight into the one matrix (each its chunk's interior
    // elements, the chunk borders after): the sums of one thread to round-off
    let base = scene("iso_plate_static.json", &["mesh.plate.nx=20", "mesh.plate.ny=20", "threads=1"]);
    let with = |threads: usize| {
        let mut s = base.clone();
        s.threads = threads;
        s
    };
    let mut results = Vec::new();
    for scene in [with(1), with(2), with(3)] {
        let model = Model::new(&scene).unwrap();
        let mut asm = Assembly::new(&model).expect("assembly");
        assert_eq!(asm.threads_for(model.elements.len()), scene.threads, "400 elements: the threads run");
        let mut x = model.reference_state();
        for (i, &g) in model.free.iter().enumerate() {
            x[g] += 1e-3 * (i as f64 * 0.3).sin();
        }
        let v = vec![0.1; x.len()];
        let mut f = vec![0.0; x.len()];
        let mut eas = vec![[0.0; 5]; model.elements.len()];
        asm.internal(&model, (&x, &v), Some(TangentWeights { ck: 1.0, cd: 0.5, symmetric: false }), &mut eas, &mut f)
            .unwrap();
        results.push((f, asm.vals.clone(), eas));
    }
    let a = &results[0];
    let fmax = a.0.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let kmax = a.1.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for b in &results[1..] {
        for (x, y) in a.0.iter().zip(&b.0) {
            assert!((x - y).abs() <= 1e-13 * fmax);
        }
        for (x, y) in a.1.iter().zip(&b.1) {
            assert!((x - y).abs() <= 1e-13 * kmax);
        }
        assert_eq!(a.2, b.2, "EAS parameters are per element and must be identical");
    }
}

#[test]
fn fidelity_preset_fills_unset_fields_only() {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root().join("fmu/scenes/ort_cylinder_static.json")).unwrap())
            .unwrap();
    v["fidelity"] = json!("coarse");
    v["analysis"] = json!({ "static": { "load_steps": 3 } });
    let s = Scene::from_value(v.clone()).unwrap();
    match &s.analysis {
        ancf_shell::scene::AnalysisSpec::Static(st) => {
            assert_eq!(st.tolerance, 1e-4);
            assert_eq!(st.load_steps, 3, "an explicit field wins over the preset");
        }
        _ => panic!(),
    }
    v["fidelity"] = json!("ultra");
    let e = Scene::from_value(v).unwrap_err().to_string();
    assert!(e.contains("fidelity") && e.contains("ultra"), "{e}");
}

#[test]
fn cut_back_step_regrows_across_advance_calls() {
    // One advance(dt) per output row (or FMU communication step): a step that was cut back
    // to dt/8 must double back to dt after 4 good steps each time, not stay small.
    let mut sim = Simulation::new(&scene("iso_plate.json", &[])).unwrap();
    let dt = sim.dynamic_spec().unwrap().dt;
    sim.initialize().unwrap();
    sim.state.h_next = dt / 8.0;
    for _ in 0..12 {
        sim.advance(dt).unwrap();
    }
    assert_eq!(sim.state.h_next, dt, "step did not regrow");
    // 8 + 4 (at dt/8, dt/4 over 2 calls) ... bounded well below 12 x 8
    assert!(sim.stats.steps <= 12 + 8 + 4 + 2, "{} steps", sim.stats.steps);
    assert!((sim.time() - 12.0 * dt).abs() < 1e-12);
}

#[test]
fn mass_times_matches_the_assembled_mass_matrix() {
    // the element-by-element product (gather, 8x8 scalar mass on three components, scatter)
    // against the consistent mass matrix on the solver's pattern, with a point mass, over the
    // free coordinates of a clamped plate
    let v = json!({
        "mesh": { "plate": { "length_x": 0.5, "length_y": 0.2, "nx": 4, "ny": 3 } },
        "materials": { "m": { "isotropic": { "E": 1e8, "nu": 0.3, "rho": 800.0 } } },
        "layers": [ { "material": "m", "thickness": 0.01 } ],
        "node_sets": { "edge": { "box": { "min": [-1e-9, -1.0, -1.0], "max": [1e-9, 1.0, 1.0] } },
                       "tip": { "nearest": [0.5, 0.2, 0.0] } },
        "constraints": [ { "fix": { "set": "edge" } } ],
        "point_masses": [ { "set": "tip", "mass": 0.37 } ],
        "analysis": { "static": {} }
    });
    let model = Model::new(&Scene::from_value(v).unwrap()).unwrap();
    let asm = Assembly::new(&model).expect("assembly");
    let n = model.dofs.len();
    let mut a = vec![0.0; n];
    let mut free = Vec::new();
    for (g, d) in model.dofs.iter().enumerate() {
        if let ancf_shell::model::Dof::Free(i) = d {
            a[g] = (0.37 * g as f64).sin() + 0.1;
            free.push((g, *i));
        }
    }
    let mut ma = vec![0.0; n];
    asm.mass_times(&model, &a, &mut ma);
    let mut af = vec![0.0; asm.n];
    for &(g, i) in &free {
        af[i] = a[g];
    }
    let mut y = vec![0.0; asm.n];
    for c in 0..asm.n {
        for k in asm.col_ptr[c]..asm.col_ptr[c + 1] {
            y[asm.row_idx[k]] += asm.mass_vals[k] * af[c];
        }
    }
    let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(scale > 0.0);
    for &(g, i) in &free {
        assert!((ma[g] - y[i]).abs() <= 1e-13 * scale, "coordinate {g}: {} vs {}", ma[g], y[i]);
    }
    // and the kinetic energy is the same quadratic form
    let e: f64 = 0.5 * free.iter().map(|&(g, i)| a[g] * y[i]).sum::<f64>();
    assert!((asm.kinetic_energy(&model, &a) - e).abs() <= 1e-12 * e);
}
