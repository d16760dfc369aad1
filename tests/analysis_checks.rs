//! Checks of the discretisation and the time integrator against properties known exactly:
//!
//! - the membrane patch test on distorted elements (a homogeneous in-plane deformation
//!   prescribed on the boundary must be reproduced inside), with and without EAS;
//! - energy conservation of HHT at alpha = 0 (the trapezoidal rule) in undamped free vibration;
//! - numerical dissipation of HHT at alpha < 0 in the same free vibration;
//! - second-order convergence in time.

mod common;
use ancf_shell::{Scene, Simulation};
use common::*;
use serde_json::json;

// ---------------------------------------------------------------------------------------------
// Membrane patch test
// ---------------------------------------------------------------------------------------------

/// A flat patch of elements in the plane z = 0, with the nodes whose positions are prescribed.
struct Patch {
    nodes: Vec<[f64; 2]>,
    elements: Vec<[usize; 4]>,
    boundary: Vec<usize>,
}

impl Patch {
    /// 2x2 elements on the unit square with the centre node (node 4) moved to `centre`.
    fn two_by_two(centre: [f64; 2]) -> Patch {
        let mut nodes: Vec<[f64; 2]> = (0..9).map(|k| [0.5 * (k % 3) as f64, 0.5 * (k / 3) as f64]).collect();
        nodes[4] = centre;
        Patch {
            nodes,
            elements: vec![[0, 1, 4, 3], [1, 2, 5, 4], [3, 4, 7, 6], [4, 5, 8, 7]],
            boundary: vec![0, 1, 2, 3, 5, 6, 7, 8],
        }
    }

    /// The same patch sheared into a parallelogram (x += 0.3 y).
    fn sheared(mut self) -> Patch {
        for p in &mut self.nodes {
            p[0] += 0.3 * p[1];
        }
        self
    }

    /// MacNeal and Harder's membrane patch: a 0.24 x 0.12 rectangle of five general
    /// quadrilaterals around four interior nodes.
    fn macneal_harder() -> Patch {
        Patch {
            nodes: vec![
                [0.0, 0.0],
                [0.24, 0.0],
                [0.24, 0.12],
                [0.0, 0.12],
                [0.04, 0.02],
                [0.18, 0.03],
                [0.16, 0.08],
                [0.08, 0.08],
            ],
            elements: vec![[0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7], [4, 5, 6, 7]],
            boundary: vec![0, 1, 2, 3],
        }
    }

    /// Area of the patch: the sum of the elements' areas (shoelace formula).
    fn area(&self) -> f64 {
        self.elements
            .iter()
            .map(|e| {
                (0..4)
                    .map(|k| {
                        let (a, b) = (self.nodes[e[k]], self.nodes[e[(k + 1) % 4]]);
                        0.5 * (a[0] * b[1] - b[0] * a[1])
                    })
                    .sum::<f64>()
            })
            .sum()
    }

    /// Largest coordinate extent of the patch (the scale of the positions' round-off).
    fn size(&self) -> f64 {
        let ext = |c: usize| {
            let (lo, hi) = self.nodes.iter().fold((f64::MAX, f64::MIN), |(l, h), p| (l.min(p[c]), h.max(p[c])));
            hi - lo
        };
        ext(0).max(ext(1))
    }
}

/// In-plane deformation gradients: 1e-4 strains and a 5 % one, both with a rotation part.
const SMALL: [[f64; 2]; 2] = [[1.0 + 1e-4, 0.5e-4], [0.3e-4, 1.0 - 0.6e-4]];
const LARGE: [[f64; 2]; 2] = [[1.05, 0.02], [-0.03, 0.97]];

const E: f64 = 1e6;
const NU: f64 = 0.25;
const THICKNESS: f64 = 0.001;

fn apply(f: &[[f64; 2]; 2], p: [f64; 2]) -> [f64; 3] {
    [f[0][0] * p[0] + f[0][1] * p[1], f[1][0] * p[0] + f[1][1] * p[1], 0.0]
}

/// What a patch solve reproduced, against the exact homogeneous state.
struct PatchResult {
    /// max |x - F X| over all nodes, in units of f64 round-off of the patch size (eps L).
    x_ulps: f64,
    /// max |x - F X| / max |F X - X|: the defect relative to the displacements.
    x_rel: f64,
    /// max |D_i - D_0| over the nodes (D is free at every node).
    d_spread: f64,
    /// max |D_i - (0, 0, lambda_3)| with lambda_3 the exact plane-stress thickness stretch.
    d_err: f64,
    /// strain energy / exact energy - 1.
    u_rel: f64,
    iterations: usize,
}

/// Prescribes x = F X on the positions of the boundary nodes (gradients free everywhere, the
/// interior nodes free) and solves statically. Each boundary node is its own set with a
/// constant translation (F - I) X; the static solve applies it in full at load factor 1.
fn solve_patch(p: &Patch, f: &[[f64; 2]; 2], ans: bool, eas: bool) -> PatchResult {
    let n = p.nodes.len();
    let nodes: Vec<_> =
        p.nodes.iter().map(|q| json!({ "position": [q[0], q[1], 0.0], "gradient": [0, 0, 1] })).collect();
    let mut sets = serde_json::Map::new();
    let mut outputs = Vec::new();
    let mut constraints = Vec::new();
    for (i, &q) in p.nodes.iter().enumerate() {
        let set = format!("n{i}");
        sets.insert(set.clone(), json!({ "indices": [i] }));
        for (quantity, tag) in [("position", "x"), ("gradient", "D")] {
            for c in ["x", "y", "z"] {
                outputs
                    .push(json!({ "name": format!("{tag}{i}.{c}"), "quantity": quantity, "set": set, "component": c }));
            }
        }
        if p.boundary.contains(&i) {
            let x = apply(f, q);
            constraints.push(json!({ "prescribed_motion": { "set": set, "dofs": "position",
                "translation": [{ "constant": x[0] - q[0] }, { "constant": x[1] - q[1] }, { "constant": 0.0 }] } }));
        }
    }
    outputs.push(json!({ "name": "U", "quantity": "strain_energy" }));
    let scene = json!({
        "mesh": { "explicit": { "nodes": nodes, "elements": p.elements } },
        "materials": { "m": { "isotropic": { "E": E, "nu": NU, "rho": 1.0 } } },
        "layers": [ { "material": "m", "thickness": THICKNESS } ],
        "element": { "ans": ans, "eas": eas },
        "node_sets": sets,
        "constraints": constraints,
        "outputs": outputs,
        "analysis": { "static": { "load_steps": 1, "tolerance": 1e-14 } }
    });
    let mut sim = Simulation::new(&Scene::from_value(scene).unwrap()).unwrap();
    let steps = sim.solve_static(|_, _| {}).unwrap();
    let o = sim.outputs();

    // exact state: Green-Lagrange E = (F^T F - I)/2 in plane, plane stress (S_zz = 0) gives
    // E_zz = -nu/(1 - nu) (E_xx + E_yy), so D = (0, 0, sqrt(1 + 2 E_zz)) everywhere
    let g = |a: usize, b: usize| 0.5 * (f[0][a] * f[0][b] + f[1][a] * f[1][b] - if a == b { 1.0 } else { 0.0 });
    let (exx, eyy, exy) = (g(0, 0), g(1, 1), g(0, 1));
    let lambda3 = (1.0 - 2.0 * NU / (1.0 - NU) * (exx + eyy)).sqrt();
    let u_exact = 0.5
        * p.area()
        * THICKNESS
        * (E / (1.0 - NU * NU) * (exx * exx + eyy * eyy + 2.0 * NU * exx * eyy) + 2.0 * E / (1.0 + NU) * exy * exy);

    let (mut dx, mut umax, mut spread, mut derr) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for i in 0..n {
        let x = apply(f, p.nodes[i]);
        for c in 0..3 {
            dx = dx.max((o[6 * i + c] - x[c]).abs());
            spread = spread.max((o[6 * i + 3 + c] - o[3 + c]).abs());
            derr = derr.max((o[6 * i + 3 + c] - [0.0, 0.0, lambda3][c]).abs());
        }
        umax = umax.max((x[0] - p.nodes[i][0]).hypot(x[1] - p.nodes[i][1]));
    }
    PatchResult {
        x_ulps: dx / (f64::EPSILON * p.size()),
        x_rel: dx / umax,
        d_spread: spread,
        d_err: derr,
        u_rel: o[6 * n] / u_exact - 1.0,
        iterations: steps.iter().map(|s| s.iterations).sum(),
    }
}

fn report(label: &str, r: &PatchResult) {
    eprintln!(
        "{label:<34} max|x - FX| {:.2} eps L ({:.3e} of max|u|); D spread {:.3e}, D vs exact {:.3e}; \
         U/U_exact - 1 {:+.3e}; {} Newton iterations",
        r.x_ulps, r.x_rel, r.d_spread, r.d_err, r.u_rel, r.iterations
    );
}

/// Asserts that the patch reproduced the exact homogeneous state to round-off: positions,
/// the same (exact plane-stress) gradient at every node, and the exact strain energy.
fn assert_exact(label: &str, r: &PatchResult, small: bool) {
    // measured at most 0.52 eps L for the positions and 1.8e-15 for the gradients; the
    // energy of the 1e-4 strains carries the positions' round-off relative to the
    // displacements (3.5e-13 measured), that of the 5 % strains 3.3e-15
    assert!(r.x_ulps < 2.0, "{label}: positions off by {} eps L", r.x_ulps);
    assert!(r.d_spread < 5e-15 && r.d_err < 5e-15, "{label}: D spread {}, D error {}", r.d_spread, r.d_err);
    let u_bound = if small { 1e-12 } else { 1e-14 };
    assert!(r.u_rel.abs() < u_bound, "{label}: strain energy off by {}", r.u_rel);
}

/// Without EAS (ANS on or off) the element is isoparametric in its in-plane strains and passes
/// the membrane patch test on general quadrilaterals, at small and large strain: the interior
/// nodes land on x = F X to round-off, every node has the exact plane-stress gradient, and the
/// strain energy is the exact one.
#[test]
fn membrane_patch_test_without_eas_is_exact_on_distorted_elements() {
    for (pname, patch) in
        [("2x2, centre (0.62, 0.41)", Patch::two_by_two([0.62, 0.41])), ("MacNeal-Harder", Patch::macneal_harder())]
    {
        for (fname, f) in [("1e-4", SMALL), ("5 %", LARGE)] {
            for ans in [true, false] {
                let label = format!("{pname}, {fname}, ANS {ans}");
                let r = solve_patch(&patch, &f, ans, false);
                report(&label, &r);
                assert_exact(&label, &r, fname == "1e-4");
            }
        }
    }
}

/// With EAS (the default element, ANS and EAS on) the patch test passes to round-off as long as
/// the element's xi direction X_xi does not turn inside an element: here trapezoids (the centre
/// node moved along xi, so det J varies inside each element) and the same on a sheared patch.
#[test]
fn eas_membrane_patch_test_is_exact_while_xi_keeps_its_direction() {
    for (pname, patch) in [
        ("2x2, centre (0.62, 0.5)", Patch::two_by_two([0.62, 0.5])),
        ("sheared 2x2, centre moved along x", Patch::two_by_two([0.6, 0.5]).sheared()),
    ] {
        for (fname, f) in [("1e-4", SMALL), ("5 %", LARGE)] {
            let label = format!("{pname}, {fname}, EAS");
            let r = solve_patch(&patch, &f, true, true);
            report(&label, &r);
            assert_exact(&label, &r, fname == "1e-4");
        }
    }
}

/// A known property of the formulation, kept as a documented expectation: with EAS, elements
/// whose xi direction turns inside the element do NOT pass the membrane patch test.
///
/// The compatible strains are transformed to each integration point's own frame (axis 1 along
/// that point's X_xi, as in Chrono's ChElementShellANCF_3423, whose golden data the element
/// reproduces), while the EAS modes G = detJ0/detJ T0 M use the element-centre frame T0. Where
/// X_xi turns, a constant stress has point-dependent components in the point frames, the
/// orthogonality condition (integral of G^T S over the element = 0) fails for it, the enhanced
/// parameters are not zero, and the interior nodes settle about 1 % of the displacement off
/// x = F X with a 2 % softer energy. Without EAS, or with X_xi of constant direction, the same
/// patches are exact to round-off (the two tests above).
///
/// The measured defects are asserted within a factor 2 either way: a change of the EAS
/// formulation shows here. A formulation that passes (e.g. both frames at the element centre)
/// belongs in the test above instead.
#[test]
fn eas_membrane_patch_defect_on_general_quadrilaterals() {
    // (patch, F, measured max|x - FX| / max|u|, measured U/U_exact - 1)
    let cases = [
        ("2x2, centre (0.5, 0.62)", Patch::two_by_two([0.5, 0.62]), SMALL, 1.575e-2),
        ("2x2, centre (0.62, 0.41)", Patch::two_by_two([0.62, 0.41]), SMALL, 1.346e-2),
        ("MacNeal-Harder", Patch::macneal_harder(), SMALL, 1.234e-2),
        ("2x2, centre (0.5, 0.62)", Patch::two_by_two([0.5, 0.62]), LARGE, 1.335e-2),
        ("MacNeal-Harder", Patch::macneal_harder(), LARGE, 1.109e-2),
    ];
    for (pname, patch, f, measured) in cases {
        let fname = if f == SMALL { "1e-4" } else { "5 %" };
        let label = format!("{pname}, {fname}, EAS");
        let r = solve_patch(&patch, &f, true, true);
        report(&label, &r);
        assert!(
            r.x_rel > 0.5 * measured && r.x_rel < 2.0 * measured,
            "{label}: EAS patch defect {} (documented {measured}): the EAS formulation changed",
            r.x_rel
        );
        // the enhanced modes only add freedom: the energy is below the exact one (measured
        // -1.0e-2 to -2.3e-2)
        assert!(r.u_rel < -5e-3, "{label}: energy {}", r.u_rel);
        // the same cases without EAS are exact (round-off)
        let r0 = solve_patch(&patch, &f, true, false);
        assert_exact(&format!("{label} off"), &r0, f == SMALL);
    }
}

// ---------------------------------------------------------------------------------------------
// HHT energy behaviour in free vibration
// ---------------------------------------------------------------------------------------------

const FREE_DT: f64 = 2e-3;
const LOAD_OFF: f64 = 0.25;
const FREE_END: f64 = 3.0;

/// Total energy (kinetic + strain) of the undamped Iso plate at every step after its tip load
/// is switched off, from the first step with no load, and the step statistics.
struct FreeVibration {
    energy: Vec<f64>,
    cutbacks: usize,
    iterations_per_step: f64,
}

/// The Iso plate without structural damping, a tip force `force` (N, downwards) held until
/// t = 0.25 s and released within the next step (a `table` profile), then free vibration to
/// t = 3 s (about three periods of the first mode) at dt = 2e-3 s, with HHT `alpha`, full
/// Newton to tight tolerances and a consistent initial acceleration.
fn free_vibration(force: f64, alpha: f64) -> FreeVibration {
    let loads = format!(
        r#"loads=[{{"nodal_force": {{"set": "tip", "force": [0.0, 0.0, {}],
           "profile": {{"table": [[0.0, 1.0], [{LOAD_OFF}, 1.0], [{}, 0.0]]}}}}}}]"#,
        -force,
        LOAD_OFF + 0.5 * FREE_DT
    );
    let integrator = format!(
        r#"analysis.dynamic.integrator={{"alpha": {alpha}, "reltol": 1e-8, "abstol": 1e-8,
           "jacobian": "every_iteration", "initial_acceleration": "consistent", "max_iterations": 50}}"#
    );
    let outputs =
        r#"outputs=[{"name": "K", "quantity": "kinetic_energy"}, {"name": "U", "quantity": "strain_energy"}]"#;
    let dt = format!("analysis.dynamic.dt={FREE_DT}");
    let t_end = format!("analysis.dynamic.t_end={FREE_END}");
    let sets = ["structural_damping=0", &loads, &integrator, outputs, &dt, &t_end];
    let mut sim = Simulation::new(&scene("iso_plate.json", &sets)).unwrap();
    let rows = run_steps(&mut sim, (FREE_END / FREE_DT).round() as usize);
    // rows[k] is t = (k + 1) dt: the first row without load is t = LOAD_OFF + dt
    let first = (LOAD_OFF / FREE_DT).round() as usize;
    FreeVibration {
        energy: rows[first..].iter().map(|r| r[0] + r[1]).collect(),
        cutbacks: sim.stats.cutbacks,
        iterations_per_step: sim.stats.newton_iterations as f64 / sim.stats.steps as f64,
    }
}

/// (max - min) / E0 over the record.
fn spread(e: &[f64]) -> f64 {
    let (lo, hi) = e.iter().fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
    (hi - lo) / e[0]
}

/// The largest rise of the energy above an earlier value, max over j > i of (E_j - E_i) / E0:
/// zero for a non-increasing record.
fn largest_rise(e: &[f64]) -> f64 {
    let mut low = e[0];
    let mut rise = 0.0f64;
    for &v in e {
        low = low.min(v);
        rise = rise.max(v - low);
    }
    rise / e[0]
}

/// HHT at alpha = 0 is the trapezoidal rule, which conserves the energy of a linear undamped
/// system exactly. After the load is off, kinetic + strain energy stays constant to 1e-8 over
/// three periods at a 0.4 mm tip amplitude; the deviation that remains is the geometric
/// nonlinearity (Saint-Venant-Kirchhoff), which grows as the amplitude squared: ten times the
/// load gives a hundred times the drift.
#[test]
fn hht_alpha_zero_conserves_energy_in_free_vibration() {
    let small = free_vibration(0.01, 0.0);
    let large = free_vibration(0.1, 0.0);
    let (ds, dl) = (spread(&small.energy), spread(&large.energy));
    eprintln!(
        "alpha 0, free vibration over {:.2} s: energy (max - min)/E0 {ds:.3e} at 0.01 N (E0 {:.4e} J, {:.2} it/step), \
         {dl:.3e} at 0.1 N (E0 {:.4e} J); ratio {:.2} (amplitude squared: 100)",
        FREE_END - LOAD_OFF - FREE_DT,
        small.energy[0],
        small.iterations_per_step,
        large.energy[0],
        dl / ds
    );
    assert_eq!(small.cutbacks + large.cutbacks, 0, "the steps must all be the nominal one");
    // measured 4.23e-9 and 4.22e-7, ratio 99.7
    assert!(ds < 1e-8, "energy drift {ds}");
    assert!(dl < 1e-6, "energy drift {dl}");
    assert!((dl / ds / 100.0 - 1.0).abs() < 0.01, "drift ratio {} (amplitude squared: 100)", dl / ds);
}

/// HHT with alpha < 0 dissipates: the total energy after the load is off never exceeds its
/// value at release, the maxima over successive 0.1 s windows fall, and the run loses a
/// measurable fraction (more for alpha = -0.3 than for -0.1; alpha = 0 loses 2e-9).
///
/// It is not monotone step by step: kinetic + strain energy rises in single steps by up to
/// 2.2e-5 E0 (4e-5 E0 over consecutive steps). That is a property of HHT itself, neither Newton
/// noise (the alpha = 0 record moves by 1e-10 per step) nor the nonlinearity (a tenth of the
/// amplitude gives the same relative rises): the scalar linear recurrence of HHT-alpha shows
/// the same, e.g. rises of 3.5e-5 E per step at omega h = 0.1 for alpha = -0.1. The rises are
/// bounded here at 2.5x their measured size.
#[test]
fn hht_negative_alpha_dissipates_energy_in_free_vibration() {
    let mut losses = Vec::new();
    // (alpha, measured loss, measured largest rise above an earlier value)
    for (alpha, loss_measured, rise_measured) in [(-0.1, 7.77e-3, 4.0e-5), (-0.3, 9.49e-3, 1.9e-5)] {
        let run = free_vibration(0.01, alpha);
        let e = &run.energy;
        let e0 = e[0];
        let above = e.iter().fold(f64::MIN, |m, &v| m.max(v)) / e0 - 1.0;
        let maxima: Vec<f64> = e
            .chunks((0.1 / FREE_DT).round() as usize)
            .map(|c| c.iter().fold(f64::MIN, |m, &v| m.max(v)) / e0)
            .collect();
        let window_rise = maxima.windows(2).map(|w| w[1] - w[0]).fold(f64::MIN, f64::max);
        let step_rise = e.windows(2).map(|w| w[1] - w[0]).fold(f64::MIN, f64::max) / e0;
        let rise = largest_rise(e);
        let loss = 1.0 - e[e.len() - 1] / e0;
        eprintln!(
            "alpha {alpha}: energy lost {loss:.3e} of E0 over {:.2} s; max E/E0 - 1 {above:.1e}; 0.1 s window maxima \
             change by at most {window_rise:+.3e}; largest single-step rise {step_rise:.3e}, largest rise above an \
             earlier value {rise:.3e} of E0; {:.2} it/step",
            FREE_END - LOAD_OFF - FREE_DT,
            run.iterations_per_step
        );
        assert_eq!(run.cutbacks, 0);
        assert!(above <= 1e-12, "alpha {alpha}: energy {above} above its value at release");
        assert!(window_rise < 0.0, "alpha {alpha}: window maxima rose by {window_rise}");
        assert!(rise < 2.5 * rise_measured, "alpha {alpha}: energy rose by {rise} of E0");
        assert!(loss > 0.5 * loss_measured && loss < 2.0 * loss_measured, "alpha {alpha}: lost {loss}");
        losses.push(loss);
    }
    // measured 9.49e-3 / 7.77e-3 = 1.22
    assert!(losses[1] > 1.1 * losses[0], "alpha -0.3 lost {} vs -0.1 {}", losses[1], losses[0]);
}

// ---------------------------------------------------------------------------------------------
// Order of accuracy in time
// ---------------------------------------------------------------------------------------------

/// Tip z of the Iso plate (HHT alpha = -0.05, full Newton on the exact tangent to 1e-8, consistent initial
/// acceleration) over the first 0.2 s at step `dt`, sampled every `every` steps.
fn iso_tip_z(dt: f64, every: usize) -> Vec<f64> {
    let integrator = r#"analysis.dynamic.integrator={"alpha": -0.05, "reltol": 1e-8, "abstol": 1e-8,
        "jacobian": "every_iteration", "tangent": "exact", "initial_acceleration": "consistent", "max_iterations": 50}"#;
    let dts = format!("analysis.dynamic.dt={dt}");
    let mut sim = Simulation::new(&scene("iso_plate.json", &[integrator, &dts, "analysis.dynamic.t_end=0.2"])).unwrap();
    let rows = run_steps(&mut sim, (0.2 / dt).round() as usize);
    assert_eq!(sim.stats.cutbacks, 0, "dt {dt}: the steps must all be the nominal one");
    rows.iter().skip(every - 1).step_by(every).map(|r| r[2]).collect()
}

/// HHT-alpha is second-order accurate: the error of the tip history at dt = 4, 2, 1 ms against
/// dt/32 falls by 4 per halving. The error is the largest over the samples (every 4 ms) of the
/// second half, 0.1-0.2 s: the first steps carry the start-up response of the sudden load's
/// unresolved high modes, which is not in the asymptotic range (over the whole record the ratios
/// are 9.4 and 3.0, the largest error at the first sample). With the reference's own error the
/// expected ratios are 4.01 and 4.05.
#[test]
fn hht_converges_at_second_order_in_time() {
    let dt = 4e-3;
    let reference = iso_tip_z(dt / 32.0, 32);
    let errors: Vec<f64> = [1usize, 2, 4]
        .iter()
        .map(|&k| {
            let z = iso_tip_z(dt / k as f64, k);
            assert_eq!(z.len(), reference.len());
            let half = z.len() / 2;
            z[half..].iter().zip(&reference[half..]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
        })
        .collect();
    for (k, w) in errors.windows(2).enumerate() {
        let ratio = w[0] / w[1];
        eprintln!(
            "dt/{} -> dt/{}: tip z error {:.3e} -> {:.3e} m, ratio {ratio:.3}, observed order {:.3}",
            1 << k,
            2 << k,
            w[0],
            w[1],
            ratio.log2()
        );
        // measured 4.041 and 4.056
        assert!(ratio > 3.85 && ratio < 4.25, "error ratio {ratio}");
    }
}
