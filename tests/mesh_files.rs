//! Meshes from Gmsh (files written by Gmsh itself, tests/data/meshes/make_meshes.py) and from an
//! Abaqus input file, against the same geometry built by the scene's generators.

mod common;
use ancf_shell::{Scene, Simulation};
use common::*;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

fn meshes() -> PathBuf {
    root().join("tests/data/meshes")
}

/// A bundled scene with its mesh replaced by `mesh` (and its node sets by `sets`), written into
/// the mesh directory (the mesh path is relative to the scene file) and loaded from there.
fn scene_with(base: &str, name: &str, mesh: Value, sets: Option<Value>, overrides: &[&str]) -> Result<Scene, String> {
    let text = std::fs::read_to_string(root().join("fmu/scenes").join(base)).unwrap();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v["mesh"] = mesh;
    if let Some(s) = sets {
        v["node_sets"] = s;
    }
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("mesh-files");
    std::fs::create_dir_all(&dir).unwrap();
    for f in std::fs::read_dir(meshes()).unwrap() {
        let p = f.unwrap().path();
        std::fs::copy(&p, dir.join(p.file_name().unwrap())).unwrap();
    }
    let path = dir.join(name);
    std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    let sets: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scene::load(&path, &sets).map_err(|e| format!("{e}"))
}

fn tip_history(scene: &Scene, steps: usize) -> Vec<Vec<f64>> {
    let mut sim = Simulation::new(scene).unwrap();
    run_steps(&mut sim, steps)
}

fn max_diff(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    a.iter().zip(b).flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (p - q).abs())).fold(0.0, f64::max)
}

#[test]
fn gmsh_and_abaqus_iso_plates_give_the_generated_meshs_tip_history() {
    // the whole 4 s record of the report case
    let steps = 4000;
    let generated = tip_history(&scene("iso_plate.json", &[]), steps);
    // the clamp set: the Gmsh physical group "clamp", the Abaqus *NSET CLAMP
    for (file, name, clamp) in
        [("iso_plate_4x4.msh", "iso_gmsh.json", "clamp"), ("iso_plate_4x4.inp", "iso_abaqus.json", "CLAMP")]
    {
        let tip = json!({ "tip": { "nearest": [1.0, 1.0, 0.0] } });
        let set = format!("constraints.0.fix.set={clamp}");
        let s = scene_with("iso_plate.json", name, json!({ "file": { "path": file } }), Some(tip), &[&set]).unwrap();
        let h = tip_history(&s, steps);
        let d = max_diff(&generated, &h);
        eprintln!("{file}: max |tip - generated| over {steps} steps = {d:.3e} m");
        assert!(d < 1e-12, "{file}: {d}");
    }
}

#[test]
fn node_sets_of_the_files_hold_constraints_and_loads() {
    // clamp from the Gmsh physical group / the Abaqus *NSET; tip from *NSET TIP
    let gm = scene_with(
        "iso_plate_static.json",
        "static_gmsh.json",
        json!({ "file": { "path": "iso_plate_4x4.msh", "format": "gmsh" } }),
        Some(json!({ "tip": { "nearest": [1.0, 1.0, 0.0] } })),
        &[],
    )
    .unwrap();
    let ab = scene_with(
        "iso_plate_static.json",
        "static_abaqus.json",
        json!({ "file": { "path": "iso_plate_4x4.inp" } }),
        Some(json!({})),
        &[
            "constraints.0.fix.set=CLAMP",
            "loads.0.nodal_force.set=TIP",
            "outputs.0.set=TIP",
            "outputs.1.set=TIP",
            "outputs.2.set=TIP",
        ],
    );
    let ab = match ab {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    };
    let reference = {
        let mut s = Simulation::new(&scene("iso_plate_static.json", &[])).unwrap();
        s.solve_static(|_, _| {}).unwrap();
        s.outputs()
    };
    for (label, sc) in [("gmsh", gm), ("abaqus", ab)] {
        let mut s = Simulation::new(&sc).unwrap();
        s.solve_static(|_, _| {}).unwrap();
        let d = max_diff(std::slice::from_ref(&reference), &[s.outputs()]);
        eprintln!("{label}: static tip against the generated mesh {d:.3e} m");
        assert!(d < 1e-12, "{label}: {d}");
    }
}

#[test]
fn gmsh_cylinder_panel_matches_the_generator_within_the_normal_approximation() {
    // 8x8 quarter cylinder: the file's nodes lie on the same cylinder; D is the average of the
    // element normals (the generator's is the exact normal), which differs at the edges by half
    // an element angle
    let mesh = json!({ "file": { "path": "cylinder_panel_8x8.msh" } });
    let tip = json!({ "tip": { "nearest": [1.0, 1.0, 1.0] } });
    let file = scene_with("ort_cylinder_static.json", "cyl_gmsh.json", mesh, Some(tip), &[]).unwrap();
    let generated = scene("ort_cylinder_static.json", &["mesh.cylinder_panel.nx=8", "mesh.cylinder_panel.ny=8"]);
    let solve = |sc: &Scene| {
        let mut s = Simulation::new(sc).unwrap();
        s.solve_static(|_, _| {}).unwrap();
        s.outputs()[0]
    };
    let (a, b) = (solve(&file), solve(&generated));
    let rel = (a - b).abs() / b.abs();
    eprintln!("cylinder panel 8x8: tip uz {a:.6} (Gmsh) vs {b:.6} (generator), {:.3} %", 100.0 * rel);
    assert!(rel < 0.02, "{rel}");
}

#[test]
fn gmsh_plate_with_a_hole_runs_and_its_gradients_are_the_surface_normal() {
    let mesh = json!({ "file": { "path": "plate_hole.msh" } });
    let sets = json!({ "tip": { "nearest": [1.0, 1.0, 0.0] } });
    let sc = scene_with("iso_plate_static.json", "hole.json", mesh.clone(), Some(sets.clone()), &[]).unwrap();
    let mut s = Simulation::new(&sc).unwrap();
    let (nodes, elements, _) = s.size();
    s.solve_static(|_, _| {}).unwrap();
    let z = s.output_names().iter().position(|n| n == "tip.z").unwrap();
    let uz = s.outputs()[z];
    eprintln!("plate with a hole: {nodes} nodes, {elements} quads, tip z {uz:.6} m");
    assert!(elements > 100 && uz.is_finite() && uz < -0.1, "{uz}");
    // flipped normals: the same plate seen from below, D = -z
    let flipped = json!({ "file": { "path": "plate_hole.msh", "normals": "flip" } });
    let sc = scene_with("iso_plate_static.json", "hole_flip.json", flipped, Some(sets), &[]).unwrap();
    let ancf_shell::scene::MeshSpec::Explicit(m) = &sc.mesh else { panic!("not resolved") };
    assert!(m.nodes.iter().all(|n| n.gradient == [0.0, 0.0, -1.0]), "{:?}", m.nodes[0].gradient);
}

#[test]
fn unsupported_files_are_refused_naming_the_field_and_the_element() {
    let tip = Some(json!({ "tip": { "nearest": [1.0, 1.0, 0.0] } }));
    let e =
        scene_with("iso_plate.json", "tri.json", json!({ "file": { "path": "plate_tri.msh" } }), tip, &[]).unwrap_err();
    eprintln!("{e}");
    assert!(e.contains("mesh.file.path") && e.contains("Gmsh type Tri3") && e.contains("element"), "{e}");
    let e =
        scene_with("iso_plate.json", "none.json", json!({ "file": { "path": "missing.msh" } }), None, &[]).unwrap_err();
    assert!(e.contains("mesh.file.path") && e.contains("cannot read the mesh file"), "{e}");
    let e = scene_with(
        "iso_plate.json",
        "fmt.json",
        json!({ "file": { "path": "iso_plate_4x4.inp", "format": "stl" } }),
        None,
        &[],
    )
    .unwrap_err();
    assert!(e.contains("mesh.file") && e.contains("stl"), "{e}");
    // a node set of the file that the scene defines too
    let e = scene_with(
        "iso_plate.json",
        "clash.json",
        json!({ "file": { "path": "iso_plate_4x4.msh" } }),
        Some(json!({ "clamp": { "nearest": [0.0, 0.0, 0.0] }, "tip": { "nearest": [1.0, 1.0, 0.0] } })),
        &[],
    )
    .unwrap_err();
    assert!(e.contains("node_sets.clamp"), "{e}");
    // a scene from text cannot resolve a relative mesh file
    let text = r#"{"mesh": {"file": {"path": "x.msh"}}, "materials": {}, "layers": [], "analysis": {"static": {}}}"#;
    let e = format!("{}", Scene::from_json(text).and_then(|s| s.validate().map(|_| s)).unwrap_err());
    assert!(e.contains("mesh.file"), "{e}");
}
