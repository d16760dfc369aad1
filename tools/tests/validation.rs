//! Every kind of bad scene input is refused with an error that names the field, the value and
//! what is allowed — from the library (`Scene` + `Model`), the CLI (`ancf-shell run`) and the
//! FMU (`Instance::new`, what `fmi2Instantiate` logs) alike.

use ancf_shell::fmi_internals::{Instance, Logger, Sink};
use ancf_shell::model::Model;
use ancf_shell::scene::Scene;
use serde_json::{json, Value};
use std::path::Path;

fn base(file: &str) -> Value {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(file)).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// A two-element explicit mesh with node ids (valid as it is).
fn explicit() -> Value {
    let mut v = base("fmu/scenes/iso_plate.json");
    let node = |id: usize, x: f64, y: f64| json!({ "id": id, "position": [x, y, 0.0], "gradient": [0, 0, 1] });
    v["mesh"] = json!({ "explicit": {
        "nodes": [node(10, 0.0, 0.0), node(11, 0.5, 0.0), node(12, 1.0, 0.0),
                  node(20, 0.0, 0.5), node(21, 0.5, 0.5), node(22, 1.0, 0.5)],
        "elements": [[10, 11, 21, 20], [11, 12, 22, 21]]
    } });
    v["node_sets"] = json!({ "clamp": { "indices": [10, 20] }, "tip": { "indices": [22] } });
    v
}

fn set(mut v: Value, pointer: &str, x: Value) -> Value {
    *v.pointer_mut(pointer).unwrap_or_else(|| panic!("no {pointer}")) = x;
    v
}

/// `v` with the top-level field `key` set to `x`.
fn with(mut v: Value, key: &str, x: Value) -> Value {
    v[key] = x;
    v
}

fn remove(mut v: Value, pointer: &str, key: &str) -> Value {
    v.pointer_mut(pointer).unwrap().as_object_mut().unwrap().remove(key);
    v
}

/// (case, scene text, substrings the error must contain: the field path and the value)
fn cases() -> Vec<(&'static str, String, Vec<&'static str>)> {
    let iso = || base("fmu/scenes/iso_plate.json");
    let stat = || base("fmu/scenes/iso_plate_static.json");
    let t = |v: Value| serde_json::to_string_pretty(&v).unwrap();
    let ortho = |nu: [f64; 3]| {
        set(
            iso(),
            "/materials",
            json!({ "steel_like": { "orthotropic": { "E": [1e9, 1e9, 1e9], "nu": nu, "G": [4e8, 4e8, 4e8], "rho": 500.0 } } }),
        )
    };
    let gradient_off = set(explicit(), "/mesh/explicit/nodes/0/gradient", json!([1.0, 0.0, 0.0]));
    let inverted = set(explicit(), "/mesh/explicit/elements/0", json!([10, 20, 21, 11]));
    let collinear = {
        let v = set(explicit(), "/mesh/explicit/nodes/3/position", json!([0.0, 0.0, 0.0]));
        set(v, "/mesh/explicit/nodes/4/position", json!([0.5, 0.0, 0.0]))
    };
    let thickness_text = t(iso()).replace("\"thickness\": 0.01", "\"thickness\": NaN");
    let huge_text = t(iso()).replace("\"thickness\": 0.01", "\"thickness\": 1e999");
    vec![
        ("zero thickness", t(set(iso(), "/layers/0/thickness", json!(0.0))), vec!["layers.0.thickness", "0"]),
        ("negative thickness", t(set(iso(), "/layers/0/thickness", json!(-0.01))), vec!["layers.0.thickness", "-0.01"]),
        (
            "zero density",
            t(set(iso(), "/materials/steel_like/isotropic/rho", json!(0.0))),
            vec!["materials.steel_like.isotropic.rho", "0"],
        ),
        (
            "negative E",
            t(set(iso(), "/materials/steel_like/isotropic/E", json!(-2.1e8))),
            vec!["materials.steel_like.isotropic.E", "-210000000"],
        ),
        (
            "nu = 0.5",
            t(set(iso(), "/materials/steel_like/isotropic/nu", json!(0.5))),
            vec!["materials.steel_like.isotropic.nu", "0.5", "(-1, 0.5)"],
        ),
        (
            "orthotropic not positive definite",
            t(ortho([0.9, 0.9, 0.9])),
            vec!["materials.steel_like", "positive definite"],
        ),
        ("inverted element", t(inverted), vec!["mesh.explicit.elements.0", "det J0", "inverted"]),
        ("zero-area element", t(collinear), vec!["mesh.explicit.elements.0", "det J0"]),
        (
            "duplicate node id",
            t(set(explicit(), "/mesh/explicit/nodes/4/id", json!(11))),
            vec!["mesh.explicit.nodes.4.id", "node id 11 is used twice", "nodes.1"],
        ),
        (
            "some nodes without id",
            t(remove(explicit(), "/mesh/explicit/nodes/2", "id")),
            vec!["mesh.explicit.nodes.2.id", "every node an id or none"],
        ),
        (
            "unknown node id in an element",
            t(set(explicit(), "/mesh/explicit/elements/1/2", json!(99))),
            vec!["mesh.explicit.elements.1.2", "node id 99 does not exist"],
        ),
        (
            "unknown node id in a node set",
            t(set(explicit(), "/node_sets/tip/indices/0", json!(7))),
            vec!["node_sets.tip.indices.0", "node id 7 does not exist"],
        ),
        (
            "unknown node index in a node set",
            t(set(iso(), "/node_sets/tip", json!({ "indices": [25] }))),
            vec!["node_sets.tip.indices.0", "node index 25", "25 nodes"],
        ),
        ("gradient far from the normal", t(gradient_off), vec!["mesh.explicit.nodes.0.gradient", "90.00 degrees"]),
        ("NaN in the file", thickness_text, vec!["invalid JSON", "NaN", "finite"]),
        ("number out of range", huge_text, vec!["invalid JSON", "1e999", "finite"]),
        (
            "NaN through an override (a string)",
            t(set(iso(), "/layers/0/thickness", json!("NaN"))),
            vec!["layers.0.thickness", "NaN", "finite"],
        ),
        (
            "empty mesh",
            t(set(explicit(), "/mesh/explicit/nodes", json!([]))),
            vec!["mesh.explicit.nodes", "empty mesh"],
        ),
        (
            "static problem with rigid-body freedom",
            t(set(stat(), "/constraints/0/fix/dofs", json!("position"))),
            vec!["constraints", "rigid-body motion free", "rotation about the axis [0, 1, 0]"],
        ),
        (
            "static problem without constraints",
            t(set(remove(stat(), "", "outputs"), "/constraints", json!([]))),
            vec!["constraints", "rigid-body motion free", "translation"],
        ),
        (
            "unknown field",
            t(set(iso(), "/layers/0", json!({ "material": "steel_like", "thicknes": 0.01 }))),
            vec!["layers.0", "unknown field `thicknes`"],
        ),
        ("missing field", t(remove(iso(), "/layers/0", "material")), vec!["layers.0", "missing field `material`"]),
        ("wrong type", t(set(iso(), "/mesh/plate/nx", json!("four"))), vec!["mesh.plate.nx", "\"four\""]),
        ("zero time step", t(set(iso(), "/analysis/dynamic/dt", json!(0.0))), vec!["analysis.dynamic.dt", "0"]),
        (
            "unknown node set",
            t(set(iso(), "/loads/0/nodal_force/set", json!("nowhere"))),
            vec!["loads.0.nodal_force.set", "nowhere"],
        ),
        (
            "Young's modulus that overflows",
            t(set(iso(), "/materials/steel_like/isotropic/E", json!(1e300))),
            vec!["materials.steel_like.isotropic.E", "1e300", "overflows", "1e100"],
        ),
        (
            "thickness that underflows",
            t(set(iso(), "/layers/0/thickness", json!(1e-120))),
            vec!["layers.0.thickness", "1e-120", "underflows", "1e-100"],
        ),
        (
            "orthotropic shear modulus that overflows",
            t(set(ortho([0.3, 0.3, 0.3]), "/materials/steel_like/orthotropic/G/2", json!(2e150))),
            vec!["materials.steel_like.orthotropic.G.2", "2e150", "overflows"],
        ),
        (
            "load that overflows",
            t(set(iso(), "/loads/0/nodal_force/force", json!([0.0, 0.0, -1e120]))),
            vec!["loads.0.nodal_force.force", "-1e120", "overflows"],
        ),
        (
            "coordinate that overflows",
            t(set(explicit(), "/mesh/explicit/nodes/2/position", json!([1e150, 0.0, 0.0]))),
            vec!["mesh.explicit.nodes.2.position", "1e150", "overflows"],
        ),
        (
            "stiff material on tiny elements: E / s^4 overflows",
            t(set(
                set(set(iso(), "/materials/steel_like/isotropic/E", json!(1e90)), "/mesh/plate/length_x", json!(1e-40)),
                "/mesh/plate/length_y",
                json!(1e-40),
            )),
            vec!["materials.steel_like.isotropic.E", "1e90", "E / s^4", "overflows the bound 1e250"],
        ),
        (
            "soft material on a huge plate: E / L^4 underflows",
            t(set(
                set(set(iso(), "/materials/steel_like/isotropic/E", json!(1e-90)), "/mesh/plate/length_x", json!(1e50)),
                "/mesh/plate/length_y",
                json!(1e50),
            )),
            vec!["materials.steel_like.isotropic.E", "1e-90", "E / L^4", "underflows the bound 1e-250"],
        ),
        (
            "light material on a thin plate: the mass underflows",
            t(set(
                set(iso(), "/materials/steel_like/isotropic/rho", json!(1e-95)),
                "/layers/0/thickness",
                json!(1e-60),
            )),
            vec!["materials.steel_like.isotropic.rho", "rho s^3", "underflows"],
        ),
        ("zero memory limit", t(with(iso(), "memory_limit", json!(0.0))), vec!["memory_limit", "0", "> 0"]),
    ]
}

fn library_error(text: &str) -> String {
    match Scene::from_json(text) {
        Err(e) => e.to_string(),
        Ok(scene) => match Model::new(&scene) {
            Err(e) => e.to_string(),
            Ok(_) => String::new(),
        },
    }
}

fn check(case: &str, who: &str, err: &str, want: &[&str]) {
    assert!(!err.is_empty(), "{case}: {who} accepted the scene");
    for w in want {
        assert!(err.contains(w), "{case}: {who} error does not mention {w:?}: {err}");
    }
}

#[test]
fn bad_scenes_are_refused_naming_field_and_value() {
    // the valid bases are accepted
    assert_eq!(library_error(&serde_json::to_string(&explicit()).unwrap()), "");
    for (case, text, want) in cases() {
        let err = library_error(&text);
        println!("{case}: {err}");
        check(case, "library", &err, &want);
    }
}

#[test]
fn the_cli_reports_the_same_errors() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("validation-cli");
    std::fs::create_dir_all(&dir).unwrap();
    for (k, (case, text, want)) in cases().into_iter().enumerate() {
        let file = dir.join(format!("case{k}.json"));
        std::fs::write(&file, &text).unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_ancf-shell"))
            .args(["run", file.to_str().unwrap(), "--quiet"])
            .output()
            .unwrap();
        assert!(!out.status.success(), "{case}: the CLI accepted the scene");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{case}: the CLI panicked: {err}");
        check(case, "CLI", &err, &want);
    }
    // the same through --set
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ancf-shell"))
        .args(["run", "fmu/scenes/iso_plate.json", "--quiet", "--set", "layers.0.thickness=nan"])
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .output()
        .unwrap();
    assert!(!out.status.success());
    check("--set nan", "CLI", &String::from_utf8_lossy(&out.stderr), &["layers.0.thickness", "nan", "finite"]);
}

#[test]
fn the_fmu_reports_the_same_errors() {
    for (k, (case, text, want)) in cases().into_iter().enumerate() {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("validation-fmu-{k}")).join("resources");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("scene.json"), &text).unwrap();
        let log = Logger::new(Sink::C { logger: None, env: std::ptr::null_mut() }, "v", false);
        let err = match Instance::new(log, &dir, None, None) {
            Err(e) => e.0,
            Ok(_) => String::new(),
        };
        check(case, "FMU", &err, &want);
    }
}
