//! Arc-length path following: the snapping roof of Sze et al. (2004) past its limit point
//! and minimum to the end of the published curve (h = 12.7), and through its snap-back
//! (h = 6.35), on the quarter models with two symmetry planes.

mod common;
use ancf_shell::Simulation;
use common::*;

/// The path (load factor, centre deflection) of a bundled roof scene.
fn path(name: &str, sets: &[&str]) -> (Vec<(f64, f64)>, Simulation) {
    let mut sim = Simulation::new(&scene(name, sets)).unwrap();
    let mut rows = Vec::new();
    sim.solve_static(|s, st| rows.push((st.load_factor, s.output(0)))).unwrap_or_else(|e| panic!("{e}"));
    (rows, sim)
}

/// The vertex of the parabola through three consecutive points, in the increment index:
/// (load factor, deflection) at the extremum of the load factor.
fn vertex(r: &[(f64, f64)], i: usize) -> (f64, f64) {
    let (a, b, c) = (r[i - 1], r[i], r[i + 1]);
    // lambda(s) = b + s (c - a)/2 + s^2 (a - 2b + c)/2, s in [-1, 1]
    let (d1, d2) = (0.5 * (c.0 - a.0), 0.5 * (a.0 - 2.0 * b.0 + c.0));
    let s = -d1 / (2.0 * d2);
    let w = b.1 + s * 0.5 * (c.1 - a.1) + s * s * 0.5 * (a.1 - 2.0 * b.1 + c.1);
    (b.0 + s * d1 + s * s * d2, w)
}

/// The first limit point (maximum of the load factor), the first minimum after it, and the
/// load factor where the deflection reaches `w_end` after the minimum.
fn landmarks(r: &[(f64, f64)], w_end: f64) -> ((f64, f64), (f64, f64), f64) {
    let imax = (1..r.len() - 1).find(|&i| r[i].0 > r[i - 1].0 && r[i].0 >= r[i + 1].0).expect("a limit point");
    let imin = (imax + 1..r.len() - 1).find(|&i| r[i].0 < r[i - 1].0 && r[i].0 <= r[i + 1].0).expect("a minimum");
    let k = (imin..r.len() - 1).find(|&k| r[k].1 <= w_end && r[k + 1].1 >= w_end).expect("the end of the curve");
    let f = (w_end - r[k].1) / (r[k + 1].1 - r[k].1);
    (vertex(r, imax), vertex(r, imin), r[k].0 + f * (r[k + 1].0 - r[k].0))
}

struct Published {
    limit: (f64, f64),
    minimum: (f64, f64),
    end: (f64, f64),
}

fn check_roof(name: &str, sets: &[&str], p: &Published, tol: (f64, f64, f64)) {
    let (rows, sim) = path(name, sets);
    let (lim, min, end) = landmarks(&rows, p.end.1);
    let pct = |a: f64, b: f64| 100.0 * (a / b - 1.0);
    eprintln!(
        "{name} {sets:?}: {} increments, {} Newton iterations, {} cut-backs\n  limit {:.4} at {:.3} ({:+.2} %, {:+.2} %)\n  \
         minimum {:.4} at {:.3} ({:+.2} %, {:+.2} %)\n  end: {:.4} at {:.3} ({:+.2} %)",
        sim.stats.steps,
        sim.stats.newton_iterations,
        sim.stats.cutbacks,
        lim.0,
        lim.1,
        pct(lim.0, p.limit.0),
        pct(lim.1, p.limit.1),
        min.0,
        min.1,
        pct(min.0, p.minimum.0),
        pct(min.1, p.minimum.1),
        end,
        p.end.1,
        pct(end, p.end.0)
    );
    assert!(pct(lim.0, p.limit.0).abs() < tol.0, "limit load {lim:?}");
    assert!(pct(lim.1, p.limit.1).abs() < tol.1, "deflection at the limit {lim:?}");
    assert!((min.0 - p.minimum.0).abs() < tol.2 * 0.01 * p.limit.0, "minimum {min:?}");
    assert!(pct(end, p.end.0).abs() < tol.2, "end {end}");
    // the path reached the end of the published curve
    assert!(rows.last().unwrap().1 >= p.end.1);
}

#[test]
fn roof_passes_its_limit_point_and_minimum_to_the_end() {
    let p = Published { limit: (0.7421, 11.293), minimum: (0.1729, 19.852), end: (1.0835, 29.374) };
    check_roof("snapping_roof.json", &[], &p, (1.0, 5.0, 3.0));
}

#[test]
fn thin_roof_snaps_back_to_the_end() {
    let p = Published { limit: (0.1953, 12.892), minimum: (-0.1288, 15.778), end: (1.0313, 38.450) };
    check_roof("snapping_roof_thin.json", &[], &p, (1.0, 4.0, 4.0));
}

/// A cantilever strip (nu = 0) under an end moment M curls into a circular arc of curvature
/// M / EI: the tip at (sin(k L) / k, (1 - cos(k L)) / k) from the clamp. Arc length to half a
/// circle, every converged point against the closed form.
#[test]
fn arc_length_follows_the_elastica_of_an_end_moment() {
    let e16 = elastica(16);
    let e32 = elastica(32);
    eprintln!("elastica worst tip error: 16 elements {e16:.2e} L, 32 elements {e32:.2e} L, ratio {:.2}", e16 / e32);
    // the path's points lie on the closed form up to the discretization, which shrinks
    // nearly at second order (measured 7.9e-3 and 2.4e-3 L, ratio 3.26)
    assert!(e32 < 3e-3, "{e32:e}");
    assert!(e16 / e32 > 3.0, "order: {e16:e} / {e32:e}");
}

/// The worst distance (relative to L) of the converged tip positions from the closed form.
fn elastica(nx: usize) -> f64 {
    let (l, b, t, e) = (1.0, 0.1, 0.01, 1.0e7);
    let ei = e * b * t * t * t / 12.0;
    let m = std::f64::consts::PI * ei / l;
    let tip: Vec<usize> = vec![nx, 2 * nx + 1];
    let clamp: Vec<usize> = vec![0, nx + 1];
    let v = serde_json::json!({
        "mesh": { "plate": { "length_x": l, "length_y": b, "nx": nx, "ny": 1 } },
        "materials": { "m": { "isotropic": { "E": e, "nu": 0.0, "rho": 1.0 } } },
        "layers": [ { "material": "m", "thickness": t } ],
        "node_sets": { "clamp": { "indices": clamp }, "tip": { "indices": tip }, "tip0": { "indices": [nx] } },
        "constraints": [ { "fix": { "set": "clamp" } } ],
        "loads": [ { "nodal_moment": { "set": "tip", "moment": [0.0, -0.5 * m, 0.0] } } ],
        "outputs": [
            { "name": "ux", "quantity": "displacement", "set": "tip0", "component": "x" },
            { "name": "uz", "quantity": "displacement", "set": "tip0", "component": "z" }
        ],
        "analysis": { "static": { "control": "arc_length", "load_steps": 10, "tolerance": 1e-11,
                                  "arc_length": { "max_load_factor": 1.0 } } }
    });
    let mut sim = Simulation::new(&ancf_shell::Scene::from_value(v).unwrap()).unwrap();
    let mut worst = 0.0f64;
    let mut n = 0;
    sim.solve_static(|s, st| {
        let k = st.load_factor * m / ei;
        let (x, z) = ((k * l).sin() / k - l, (1.0 - (k * l).cos()) / k);
        let err = ((s.output(0) - x).powi(2) + (s.output(1) - z).powi(2)).sqrt() / l;
        worst = worst.max(err);
        n += 1;
    })
    .unwrap();
    eprintln!("elastica, {nx} elements: {n} points up to load factor {:.4}", sim.time());
    assert!(sim.time() >= 1.0 && n >= 5);
    worst
}

/// The pull-out cylinder (Sze et al. 2004, 3.5) on its 1/8 model with three symmetry planes:
/// arc length through the snap between P/Pmax 0.50 and 0.525; W_A, -U_B, -U_C against the
/// published table on both sides of the snap and at P = Pmax.
#[test]
fn pullout_cylinder_snaps_and_reaches_the_published_end() {
    let mut sim = Simulation::new(&scene("pullout_cylinder.json", &[])).unwrap();
    let mut rows: Vec<(f64, [f64; 3])> = Vec::new();
    sim.solve_static(|s, st| rows.push((st.load_factor, [-s.output(0), -s.output(1), -s.output(2)]))).unwrap();
    // (P/Pmax, W_A, -U_B, -U_C)
    let table = [
        (0.05, 1.260, 1.471, 1.493),
        (0.10, 1.707, 2.217, 2.293),
        (0.20, 2.079, 2.904, 3.106),
        (0.30, 2.257, 3.227, 3.452),
        (0.40, 2.376, 3.443, 3.632),
        (0.60, 2.618, 4.274, 3.452),
        (0.80, 2.710, 4.455, 3.332),
        (1.00, 2.768, 4.551, 3.269),
    ];
    // the snap: within P/Pmax 0.46..0.53 the path covers a large part of -U_B's rise while
    // -U_C turns back (the arc length follows it continuously)
    let snap: Vec<_> = rows.iter().filter(|r| (0.46..=0.53).contains(&r.0)).collect();
    let ub = |r: &&(f64, [f64; 3])| r.1[1];
    let rise = snap.iter().map(ub).fold(f64::MIN, f64::max) - snap.iter().map(ub).fold(f64::MAX, f64::min);
    eprintln!(
        "pull-out: {} increments, {} Newton iterations; {} points in P/Pmax 0.46..0.53, -U_B rises {rise:.3} there",
        sim.stats.steps,
        sim.stats.newton_iterations,
        snap.len()
    );
    assert!(snap.len() >= 2 && rise > 0.3, "no snap: {snap:?}");
    assert!(snap[snap.len() - 1].1[2] < snap[0].1[2], "-U_C turns back: {snap:?}");
    let mut worst = 0.0f64;
    for (lf, wa, ub, uc) in table {
        let i = rows.iter().position(|r| r.0 >= lf).expect("the load factor is reached");
        let (a, b) = (rows[i - 1], rows[i]);
        let f = (lf - a.0) / (b.0 - a.0);
        let at = |c: usize| a.1[c] + f * (b.1[c] - a.1[c]);
        let errs = [at(0) / wa - 1.0, at(1) / ub - 1.0, at(2) / uc - 1.0];
        eprintln!(
            "  {lf:.2}: W_A {:.3} ({:+.2} %), -U_B {:.3} ({:+.2} %), -U_C {:.3} ({:+.2} %)",
            at(0),
            100.0 * errs[0],
            at(1),
            100.0 * errs[1],
            at(2),
            100.0 * errs[2]
        );
        worst = errs.iter().fold(worst, |w, e| w.max(e.abs()));
    }
    // measured: 1.08 % at worst (-U_B at 0.60)
    assert!(worst < 0.015, "worst {worst:e}");
}

#[test]
fn arc_length_errors_name_the_field() {
    let p = root().join("fmu/scenes/snapping_roof.json");
    let cases: [(&[&str], &str); 4] = [
        (&["analysis.static.arc_length.stop_output=nope"], "analysis.static.arc_length.stop_output"),
        (&["analysis.static.geometry=linear"], "analysis.static.control"),
        (&["analysis.static.arc_length.desired_iterations=0"], "analysis.static.arc_length.desired_iterations"),
        (&[r#"loads.0.nodal_force.inputs=[null, null, "p"]"#], "does not take FMU inputs"),
    ];
    for (sets, want) in cases {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let err = ancf_shell::Scene::load(&p, &sets).expect_err("refused").to_string();
        eprintln!("{err}");
        assert!(err.contains(want), "want '{want}' in: {err}");
    }
}

#[test]
fn laminated_roof_passes_its_limit_point_to_the_end() {
    let p = Published { limit: (0.3618, 9.884), minimum: (-0.0504, 19.024), end: (1.0192, 33.748) };
    check_roof("snapping_roof_laminate.json", &[], &p, (1.0, 2.0, 3.0));
}

/// Displacement control of the roof's free centre to a deflection of 30 in 60 equal steps.
const CENTRE_TO_30: [&str; 4] = [
    "analysis.static.control=displacement",
    r#"analysis.static.displacement={"output": "centre.w", "target": 30.0}"#,
    "analysis.static.load_steps=60",
    "analysis.static.arc_length.max_ratio=1",
];

/// Displacement control drives the roof's centre deflection to 30 and passes the limit
/// point and the minimum: the same landmarks as arc length.
#[test]
fn displacement_control_follows_the_roof_through_its_limit_point() {
    let (rows, sim) = path("snapping_roof.json", &CENTRE_TO_30);
    let (arc_rows, _) = path("snapping_roof.json", &[]);
    let (lim, min, end) = landmarks(&rows, 29.374);
    let (alim, amin, aend) = landmarks(&arc_rows, 29.374);
    eprintln!(
        "displacement control: {} increments, {} iterations; limit {lim:?} (arc length {alim:?}), minimum {min:?} ({amin:?}), end {end} ({aend})",
        sim.stats.steps, sim.stats.newton_iterations
    );
    assert!((rows.last().unwrap().1 - 30.0).abs() < 1e-9, "target reached: {:?}", rows.last());
    assert!((lim.0 / alim.0 - 1.0).abs() < 1e-3 && (min.0 - amin.0).abs() < 1e-3, "{lim:?} {alim:?} {min:?} {amin:?}");
    // measured: limit 8e-5, minimum 1e-8 apart; the end 3.6e-3, the linear interpolation
    // between the arc-length run's wider points
    assert!((end / aend - 1.0).abs() < 5e-3, "{end} {aend}");
}

/// Displacement control of a support: the roof's centre held by a roller (`fix` of z) that
/// moves by 30 carries, at every deflection, the load that displacement control of the free
/// centre finds for it, through the limit point and the minimum.
#[test]
fn a_driven_support_carries_the_load_of_displacement_control() {
    let (rows, _) = path("snapping_roof.json", &CENTRE_TO_30);
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root().join("fmu/scenes/snapping_roof.json")).unwrap()).unwrap();
    v["loads"] = serde_json::json!([]);
    let roller = serde_json::json!({"fix": {"name": "indenter", "set": "centre", "dofs": ["z"]}});
    v["constraints"].as_array_mut().unwrap().push(roller);
    let reaction = serde_json::json!(
        {"name": "indenter.fz", "quantity": "reaction_force", "constraint": "indenter", "component": "z"});
    v["outputs"].as_array_mut().unwrap().push(reaction);
    v["analysis"]["static"]["control"] = "displacement".into();
    v["analysis"]["static"]["displacement"] = serde_json::json!({"output": "centre.w", "target": 30.0});
    v["analysis"]["static"]["load_steps"] = 60.into();
    let mut sim = Simulation::new(&ancf_shell::Scene::from_value(v).unwrap()).unwrap();
    let mut driven = Vec::new();
    sim.solve_static(|s, st| driven.push((st.load_factor, s.output(0), s.output(2)))).unwrap_or_else(|e| panic!("{e}"));
    eprintln!(
        "driven support: {} increments, {} Newton iterations, {} cut-backs",
        sim.stats.steps, sim.stats.newton_iterations, sim.stats.cutbacks
    );
    let &(frac, w_end, _) = driven.last().unwrap();
    assert!(frac == 1.0 && (w_end - 30.0).abs() < 1e-12, "the support reaches its target: {frac} {w_end}");
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for &(lambda, w) in &rows {
        let Some(&(_, _, r)) = driven.iter().find(|d| (d.1 - w).abs() < 1e-9) else { continue };
        // the roller's reaction (the force it exerts on the roof) is the load 750 lambda of
        // the free centre (N)
        worst = worst.max((r - 750.0 * lambda).abs() / 750.0);
        compared += 1;
    }
    eprintln!("compared {compared} deflections: largest |R - P| / 750 = {worst:.2e}");
    assert!(compared >= 50, "{compared} common deflections");
    // the load factor passes its limit point (0.73 at a deflection of about 10)
    let peak = driven.iter().map(|d| d.2 / 750.0).fold(f64::MIN, f64::max);
    assert!(peak > 0.5, "the limit point is passed: {peak}");
    assert!(worst < 1e-6, "{worst:e}");
    // a coordinate held by a symmetry plane is not a support that moves
    let sets = [
        "analysis.static.control=displacement",
        r#"analysis.static.displacement={"output": "centre.w", "target": 1.0}"#,
        "outputs.0.component=x",
    ];
    let err = Simulation::new(&scene("snapping_roof.json", &sets)).err().expect("refused").to_string();
    assert!(err.contains("analysis.static.displacement.output") && err.contains("symmetry plane 'crown'"), "{err}");
}
