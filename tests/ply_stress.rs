//! Recovered ply stresses against closed forms: a symmetric cross-ply laminate in pure
//! membrane tension and in pure bending against classical lamination theory (CLT), and the
//! root stress of an isotropic cantilever against beam theory.

use ancf_shell::results::Face;
use ancf_shell::{Scene, Simulation};
use serde_json::json;

/// Ply constants: E1, E2, nu12, G12 (Pa); E3 = E2, nu13 = nu12, nu23 = 0.3, G13 = G12,
/// G23 = 4 GPa.
const PLY: (f64, f64, f64, f64) = (40e9, 10e9, 0.25, 5e9);
/// Ply thickness (m) of the [0/90/90/0] laminate.
const T: f64 = 0.5e-3;
const L: f64 = 1.0;
const B: f64 = 0.5;
const NX: usize = 8;
const NY: usize = 4;

/// Plane-stress reduced stiffness Q of the ply in its fibre frame, order [11, 22, 12].
fn q() -> [[f64; 3]; 3] {
    let (e1, e2, nu12, g12) = PLY;
    let nu21 = nu12 * e2 / e1;
    let d = 1.0 - nu12 * nu21;
    [[e1 / d, nu12 * e2 / d, 0.0], [nu12 * e2 / d, e2 / d, 0.0], [0.0, 0.0, g12]]
}

/// Q of a 0 or 90 degree ply in the laminate's (x, y) frame.
fn qbar(ninety: bool) -> [[f64; 3]; 3] {
    let mut q = q();
    if ninety {
        q.swap(0, 1);
        for r in q.iter_mut() {
            r.swap(0, 1);
        }
    }
    q
}

/// Solves the 2x2 normal block `a [ex, ey] = [n, 0]` (no shear coupling in a cross-ply).
fn solve_x(a: [[f64; 3]; 3], n: f64) -> [f64; 2] {
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    [n * a[1][1] / det, -n * a[1][0] / det]
}

/// Stress in the fibre frame [11, 22] of a ply from the laminate-frame strains [ex, ey].
fn fibre_stress(ninety: bool, e: [f64; 2]) -> [f64; 2] {
    let qb = qbar(ninety);
    let sx = qb[0][0] * e[0] + qb[0][1] * e[1];
    let sy = qb[1][0] * e[0] + qb[1][1] * e[1];
    if ninety {
        [sy, sx]
    } else {
        [sx, sy]
    }
}

/// The free laminate strip with self-equilibrated loads on both ends (`loads`); one corner
/// node fixed (positions and D) and a y-spring at the other end hold the rigid motions
/// without reacting.
fn laminate(loads: serde_json::Value) -> Simulation {
    let (e1, e2, nu12, g12) = PLY;
    let eps = 1e-9;
    let scene = json!({
        "mesh": { "plate": { "length_x": L, "length_y": B, "nx": NX, "ny": NY } },
        "materials": { "ply": { "orthotropic": { "E": [e1, e2, e2], "nu": [nu12, nu12, 0.3], "G": [g12, g12, 4e9], "rho": 1500.0 } } },
        "layers": [
            { "material": "ply", "thickness": T, "angle_deg": 0.0 },
            { "material": "ply", "thickness": T, "angle_deg": 90.0 },
            { "material": "ply", "thickness": T, "angle_deg": 90.0 },
            { "material": "ply", "thickness": T, "angle_deg": 0.0 }
        ],
        "node_sets": {
            "origin": { "nearest": [0.0, 0.0, 0.0] },
            "far": { "nearest": [L, 0.0, 0.0] },
            "left": { "box": { "min": [-eps, -1.0, -1.0], "max": [eps, 1.0, 1.0] } },
            "right": { "box": { "min": [L - eps, -1.0, -1.0], "max": [L + eps, 1.0, 1.0] } },
            "left_in": { "box": { "min": [-eps, 0.01, -1.0], "max": [eps, B - 0.01, 1.0] } },
            "right_in": { "box": { "min": [L - eps, 0.01, -1.0], "max": [L + eps, B - 0.01, 1.0] } },
            "left_corners": { "indices": [0, NY * (NX + 1)] },
            "right_corners": { "indices": [NX, NY * (NX + 1) + NX] }
        },
        "constraints": [ { "fix": { "set": "origin", "dofs": "all" } } ],
        "springs": [ { "set": "far", "stiffness": [0.0, 1e9, 0.0] } ],
        "loads": loads,
        "analysis": { "static": { "load_steps": 1 } }
    });
    let mut sim = Simulation::new(&Scene::from_value(scene).unwrap()).unwrap();
    sim.solve_static(|_, _| {}).unwrap();
    sim
}

/// The element at the strip's centre.
const CENTRE: usize = (NY / 2) * NX + NX / 2;

fn rel(a: f64, b: f64) -> f64 {
    (a - b) / b
}

#[test]
fn cross_ply_in_membrane_tension_matches_clt() {
    let n = 1000.0; // N/m
    let sim = laminate(json!([
        { "edge_load": { "set": "left", "force_per_length": [-n, 0.0, 0.0] } },
        { "edge_load": { "set": "right", "force_per_length": [n, 0.0, 0.0] } }
    ]));
    let mut a = [[0.0; 3]; 3];
    for ninety in [false, true, true, false] {
        let qb = qbar(ninety);
        for r in 0..3 {
            for c in 0..3 {
                a[r][c] += qb[r][c] * T;
            }
        }
    }
    let e = solve_x(a, n);
    for (ply, ninety) in [(0, false), (1, true)] {
        let want = fibre_stress(ninety, e);
        for face in [Face::Bottom, Face::Top] {
            let got = sim.ply_state(CENTRE, ply, face).unwrap();
            // measured: s11 within 0.03 % (0 ply) and 0.32 % (90 ply), s22 within 0.8 % (0 ply)
            // and 0.05 % (90 ply); s33 below 0.1 % of s11
            assert!(
                rel(got.stress[0], want[0]).abs() < 0.005,
                "ply {ply} {face:?} s11 {} vs CLT {}",
                got.stress[0],
                want[0]
            );
            assert!(
                rel(got.stress[1], want[1]).abs() < 0.01,
                "ply {ply} {face:?} s22 {} vs CLT {}",
                got.stress[1],
                want[1]
            );
            assert!(got.stress[2].abs() < 1e-3 * want[0].abs(), "s12 {}", got.stress[2]);
            assert!(got.stress[3].abs() < 0.01 * want[0].abs(), "s33 {}", got.stress[3]);
        }
    }
}

#[test]
fn cross_ply_in_pure_bending_matches_clt() {
    // N m/m about +y: small, so that the response is linear (a larger moment curls the strip
    // enough for the geometric nonlinearity of anticlastic bending: Searle's parameter
    // b^2 / (R h) = 0.005 here, 4.8 at 1 N m/m)
    let m = 1e-3;
    let inner = m * B / NY as f64;
    let sim = laminate(json!([
        { "nodal_moment": { "set": "right_in", "moment": [0.0, inner, 0.0] } },
        { "nodal_moment": { "set": "right_corners", "moment": [0.0, inner / 2.0, 0.0] } },
        { "nodal_moment": { "set": "left_in", "moment": [0.0, -inner, 0.0] } },
        { "nodal_moment": { "set": "left_corners", "moment": [0.0, -inner / 2.0, 0.0] } }
    ]));
    // D = sum Qbar (z_top^3 - z_bot^3) / 3 over the plies, z from the mid-surface
    let z = [-2.0 * T, -T, 0.0, T, 2.0 * T];
    let mut d = [[0.0; 3]; 3];
    for (k, ninety) in [false, true, true, false].into_iter().enumerate() {
        let qb = qbar(ninety);
        for r in 0..3 {
            for c in 0..3 {
                d[r][c] += qb[r][c] * (z[k + 1].powi(3) - z[k].powi(3)) / 3.0;
            }
        }
    }
    // M_x = integral of z s_x dz = the moment about +y per width
    let kappa = solve_x(d, m);
    for (ply, ninety) in [(0, false), (1, true)] {
        for (face, zf) in [(Face::Bottom, z[ply]), (Face::Top, z[ply + 1])] {
            let want = fibre_stress(ninety, [zf * kappa[0], zf * kappa[1]]);
            let got = sim.ply_state(CENTRE, ply, face).unwrap();
            if want[0].abs() < 1e-3 {
                // the mid-plane: no bending stress
                assert!(got.stress[0].abs() < 1e-2 * fibre_stress(false, [z[0] * kappa[0], z[0] * kappa[1]])[0].abs());
                continue;
            }
            // measured: within 0.01 % (s11) and 0.03 % (s22)
            assert!(
                rel(got.stress[0], want[0]).abs() < 1e-3,
                "ply {ply} {face:?} s11 {} vs CLT {}",
                got.stress[0],
                want[0]
            );
            assert!(
                rel(got.stress[1], want[1]).abs() < 2e-3,
                "ply {ply} {face:?} s22 {} vs CLT {}",
                got.stress[1],
                want[1]
            );
        }
    }
}

#[test]
fn cantilever_root_stress_matches_beam_theory() {
    // isotropic strip, nu = 0 (no anticlastic restraint at the clamp), tip force P
    let (l, b, h, p, n) = (1.0, 0.05, 0.01, 1.0, 32);
    let scene = json!({
        "mesh": { "plate": { "length_x": l, "length_y": b, "nx": n, "ny": 1 } },
        "materials": { "m": { "isotropic": { "E": 2.1e11, "nu": 0.0, "rho": 7800.0 } } },
        "layers": [ { "material": "m", "thickness": h } ],
        "node_sets": {
            "clamp": { "box": { "min": [-1e-9, -1.0, -1.0], "max": [1e-9, 1.0, 1.0] } },
            "tip": { "box": { "min": [l - 1e-9, -1.0, -1.0], "max": [l + 1e-9, 1.0, 1.0] } }
        },
        "constraints": [ { "fix": { "set": "clamp", "dofs": "all" } } ],
        "loads": [ { "nodal_force": { "set": "tip", "force": [0.0, 0.0, -p / 2.0] } } ],
        "analysis": { "static": { "load_steps": 1 } }
    });
    let mut sim = Simulation::new(&Scene::from_value(scene).unwrap()).unwrap();
    sim.solve_static(|_, _| {}).unwrap();
    for e in [0, 1, n / 2] {
        let xc = (e as f64 + 0.5) * l / n as f64;
        // hogging moment P (L - x): tension on the top face (+z), compression below
        let want = 6.0 * p * (l - xc) / (b * h * h);
        let top = sim.ply_state(e, 0, Face::Top).unwrap().stress[0];
        let bottom = sim.ply_state(e, 0, Face::Bottom).unwrap().stress[0];
        assert!(rel(top, want).abs() < 0.01, "element {e}: top {top} vs beam {want}");
        assert!(rel(bottom, -want).abs() < 0.01, "element {e}: bottom {bottom} vs beam {}", -want);
    }
}
