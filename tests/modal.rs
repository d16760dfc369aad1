//! Modal analysis of the Iso plate (the bundled 1 x 1 x 0.01 m cantilever) against the
//! square cantilever plate's published frequencies, with mesh refinement, and the scene's
//! modal settings refused with the field named.

use ancf_shell::{Scene, Simulation};

/// Leissa (1969, NASA SP-160), square cantilever plate (C-F-F-F), nu = 0.3: the frequency
/// parameters lambda = omega a^2 sqrt(rho h / D) of the five lowest modes (Ritz values).
const LEISSA: [f64; 5] = [3.492, 8.525, 21.43, 27.33, 31.11];

fn modal_iso(n: usize) -> Vec<f64> {
    let sets = [format!("mesh.plate.nx={n}"), format!("mesh.plate.ny={n}")];
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/scenes/iso_plate_modal.json");
    let mut scene = Scene::load(&path, &sets).unwrap();
    scene.results = None;
    let mut sim = Simulation::new(&scene).unwrap();
    let modes = sim.solve_modal().unwrap();
    (0..5).map(|i| modes.frequency(i)).collect()
}

/// lambda of a frequency (Hz) of the Iso plate: E = 2.1e8 Pa, nu = 0.3, h = 0.01 m,
/// rho = 500 kg/m^3, a = 1 m.
fn lambda(f: f64) -> f64 {
    let d = 2.1e8 * 0.01f64.powi(3) / (12.0 * (1.0 - 0.09));
    2.0 * std::f64::consts::PI * f / (d / (500.0 * 0.01)).sqrt()
}

#[test]
fn iso_plate_frequencies_converge_to_the_published_ones() {
    let coarse = modal_iso(8);
    let fine = modal_iso(16);
    for k in 0..5 {
        let (lc, lf) = (lambda(coarse[k]), lambda(fine[k]));
        let err = (lf - LEISSA[k]) / LEISSA[k];
        // measured: -0.53 %, -0.11 %, +0.18 %, +0.09 %, +0.23 % at 16x16
        assert!(err.abs() < 0.01, "mode {}: lambda {lf:.4} vs Leissa {} ({:+.2} %)", k + 1, LEISSA[k], 100.0 * err);
        // refinement changes the frequencies less and less: 16x16 is nearer 32x32's than 8x8
        assert!((lf - lc).abs() < 0.05 * LEISSA[k], "mode {}: {lc} -> {lf}", k + 1);
    }
    let finer = modal_iso(32);
    for k in 0..5 {
        let (lc, lf, l2) = (lambda(coarse[k]), lambda(fine[k]), lambda(finer[k]));
        assert!((l2 - lf).abs() < (lf - lc).abs(), "mode {}: {lc} -> {lf} -> {l2} does not converge", k + 1);
    }
}

/// With a shift the modes nearest it are found: the Iso plate's third and fourth (4x4: 7.62
/// and 9.33 Hz) about 8.5 Hz, the same frequencies as from the lowest.
#[test]
fn a_shift_finds_the_modes_nearest_it() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/scenes/iso_plate_modal.json");
    let sets = |more: &[&str]| -> Vec<String> {
        ["mesh.plate.nx=4", "mesh.plate.ny=4"].iter().chain(more).map(|s| s.to_string()).collect()
    };
    let all = Simulation::new(&Scene::load(&path, &sets(&[])).unwrap()).unwrap().solve_modal().unwrap();
    let scene = Scene::load(&path, &sets(&["analysis.modal.shift=8.5", "analysis.modal.modes=2"])).unwrap();
    let near = Simulation::new(&scene).unwrap().solve_modal().unwrap();
    for (k, want) in [(0, 2), (1, 3)] {
        let (got, want) = (near.frequency(k), all.frequency(want));
        assert!((got - want).abs() < 1e-8 * want, "{got} Hz vs {want} Hz");
    }
}

#[test]
fn modal_settings_are_checked() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/scenes/iso_plate_modal.json");
    let e = Scene::load(&path, &["analysis.modal.modes=0".into()]).unwrap_err();
    assert_eq!(e.path, "analysis.modal.modes");
    let e = Scene::load(&path, &["analysis.modal.shift=-1".into()]).unwrap_err();
    assert_eq!(e.path, "analysis.modal.shift");
    assert!(e.message.contains("-1"), "{}", e.message);
    let e = Scene::load(&path, &["results.every=0".into()]).unwrap_err();
    assert_eq!(e.path, "results.every");
    let e = Scene::load(&path, &["results.name=\"a/b\"".into()]).unwrap_err();
    assert_eq!(e.path, "results.name");
}

/// The first bending frequency of a cantilever strip pre-loaded by an axial tip force P
/// (static solve, then the modes about it: stress stiffening) against Galef's relation
/// `(f / f0)^2 = 1 + P / P_cr` with the Euler load `P_cr = pi^2 E I / (4 L^2)` (P > 0 tension).
#[test]
fn axial_preload_stiffens_and_softens_a_cantilever() {
    let (l, b, h, e): (f64, f64, f64, f64) = (1.0, 0.05, 0.01, 2.1e11);
    let pcr = std::f64::consts::PI.powi(2) * e * b * h.powi(3) / 12.0 / (4.0 * l * l);
    let first = |p: f64| {
        let scene = serde_json::json!({
            "mesh": { "plate": { "length_x": l, "length_y": b, "nx": 32, "ny": 1 } },
            "materials": { "m": { "isotropic": { "E": e, "nu": 0.0, "rho": 7800.0 } } },
            "layers": [ { "material": "m", "thickness": h } ],
            "node_sets": {
                "clamp": { "box": { "min": [-1e-9, -1.0, -1.0], "max": [1e-9, 1.0, 1.0] } },
                "tip": { "box": { "min": [l - 1e-9, -1.0, -1.0], "max": [l + 1e-9, 1.0, 1.0] } }
            },
            "constraints": [ { "fix": { "set": "clamp", "dofs": "all" } } ],
            "loads": [ { "nodal_force": { "set": "tip", "force": [p / 2.0, 0.0, 0.0] } } ],
            "analysis": { "modal": { "modes": 3, "preload": { "load_steps": 2 } } }
        });
        let mut sim = Simulation::new(&Scene::from_value(scene).unwrap()).unwrap();
        sim.solve_static(|_, _| {}).unwrap();
        let modes = sim.solve_modal().unwrap();
        (0..3).find(|&k| modes.mass_fractions[k][2] > 0.1).map(|k| modes.frequency(k)).unwrap()
    };
    let f0 = first(0.0);
    for ratio in [0.5, -0.3] {
        let f = first(ratio * pcr);
        let want = 1.0 + ratio;
        let got = (f / f0).powi(2);
        // Galef's relation is itself approximate for a cantilever; measured 1.4497 vs 1.5
        // (tension 0.5 P_cr) and 0.7160 vs 0.7 (compression 0.3 P_cr)
        assert!((got - want).abs() < 0.05 * want, "P = {ratio} P_cr: (f/f0)^2 = {got:.4} vs Galef {want:.4}");
    }
}

/// A simply supported square plate (positions held on all four edges, D free): the
/// Navier frequencies `omega_mn = pi^2 (m^2 + n^2) / a^2 sqrt(D / (rho h))`; the (1, 2) and
/// (2, 1) modes are a repeated pair, found as two.
fn simply_supported(n: usize) -> Vec<f64> {
    let scene = serde_json::json!({
        "mesh": { "plate": { "length_x": 1.0, "length_y": 1.0, "nx": n, "ny": n } },
        "materials": { "m": { "isotropic": { "E": 2.1e8, "nu": 0.3, "rho": 500.0 } } },
        "layers": [ { "material": "m", "thickness": 0.01 } ],
        "node_sets": {
            "x0": { "box": { "min": [-1e-9, -1.0, -1.0], "max": [1e-9, 2.0, 1.0] } },
            "x1": { "box": { "min": [1.0 - 1e-9, -1.0, -1.0], "max": [1.0 + 1e-9, 2.0, 1.0] } },
            "y0": { "box": { "min": [0.01, -1e-9, -1.0], "max": [0.99, 1e-9, 1.0] } },
            "y1": { "box": { "min": [0.01, 1.0 - 1e-9, -1.0], "max": [0.99, 1.0 + 1e-9, 1.0] } }
        },
        "constraints": [
            { "fix": { "name": "a", "set": "x0", "dofs": "position" } },
            { "fix": { "name": "b", "set": "x1", "dofs": "position" } },
            { "fix": { "name": "c", "set": "y0", "dofs": "position" } },
            { "fix": { "name": "d", "set": "y1", "dofs": "position" } }
        ],
        "analysis": { "modal": { "modes": 4 } }
    });
    let mut sim = Simulation::new(&Scene::from_value(scene).unwrap()).unwrap();
    let modes = sim.solve_modal().unwrap();
    (0..4).map(|i| modes.frequency(i)).collect()
}

#[test]
fn simply_supported_plate_converges_to_navier() {
    let d = 2.1e8 * 0.01f64.powi(3) / (12.0 * (1.0 - 0.09));
    let navier = |m: f64, k: f64| std::f64::consts::PI * (m * m + k * k) / 2.0 * (d / 5.0).sqrt();
    let want = [navier(1.0, 1.0), navier(1.0, 2.0), navier(2.0, 1.0)];
    let coarse = simply_supported(8);
    let fine = simply_supported(16);
    for k in 0..3 {
        let (ec, ef) = ((coarse[k] - want[k]) / want[k], (fine[k] - want[k]) / want[k]);
        // measured at 16x16: +0.35 % (1, 1), +1.48 % (1, 2) and (2, 1)
        assert!(ef.abs() < 0.02, "mode {}: {} Hz vs Navier {} Hz", k + 1, fine[k], want[k]);
        assert!(ef.abs() < 0.5 * ec.abs(), "mode {}: error {ec} at 8x8, {ef} at 16x16", k + 1);
    }
    assert!((fine[1] - fine[2]).abs() < 1e-6 * fine[1], "the (1, 2) / (2, 1) pair: {fine:?}");
}
