//! Error-controlled HHT stepping (`analysis.dynamic.integrator.error_tolerance`) on the Iso
//! plate with the default HHT (consistent a0, alpha = -0.05) over its first swing and rebound
//! (0 to 1 s): the achieved error against a time-converged reference follows the tolerance, a
//! loose tolerance is cheaper, communication steps land exactly on their times without
//! changing the result, and a failed advance leaves the state as it was.

mod common;
use ancf_shell::{Scene, Simulation};
use common::*;
use std::sync::OnceLock;

/// Simulated time (s) and communication step (s).
const T_END: f64 = 1.0;
const COMM: f64 = 0.01;
/// The tip's reference position (m).
const TIP0: [f64; 3] = [1.0, 1.0, 0.0];

/// The Iso plate over 0..T_END with the default integrator and the given overrides.
fn plate(extra: &[&str]) -> Simulation {
    let mut sets = vec!["analysis.dynamic.t_end=1.0", "analysis.dynamic.integrator={}"];
    sets.extend_from_slice(extra);
    Simulation::new(&scene("iso_plate.json", &sets)).unwrap()
}

/// The tip displacement (m).
fn tip(sim: &Simulation) -> [f64; 3] {
    let o = sim.outputs();
    [o[0] - TIP0[0], o[1] - TIP0[1], o[2] - TIP0[2]]
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Advances in communication steps of COMM to T_END as an FMU master does (targets k COMM),
/// checking that each lands exactly on its target; the tip displacement at each.
fn run_comm(sim: &mut Simulation) -> Vec<[f64; 3]> {
    sim.initialize().unwrap();
    let n = (T_END / COMM).round() as usize;
    let mut rows = Vec::with_capacity(n);
    for k in 1..=n {
        let target = k as f64 * COMM;
        sim.advance(target - sim.time()).unwrap();
        assert_eq!(sim.time(), target, "communication point {k} missed");
        rows.push(tip(sim));
    }
    rows
}

/// The time-converged reference: fixed steps of 0.25 ms (16x below the scene's 1 ms, where
/// this HHT is already within 1e-5 of converged), Newton to 1e-8.
fn reference() -> &'static [[f64; 3]] {
    static REF: OnceLock<Vec<[f64; 3]>> = OnceLock::new();
    REF.get_or_init(|| {
        let mut sim = plate(&[
            "analysis.dynamic.dt=2.5e-4",
            "analysis.dynamic.integrator.reltol=1e-8",
            "analysis.dynamic.integrator.abstol=1e-10",
        ]);
        run_comm(&mut sim)
    })
}

/// Largest tip displacement error over the communication points, relative to the peak tip
/// displacement of the reference.
fn achieved_error(rows: &[[f64; 3]]) -> f64 {
    let r = reference();
    let peak = r.iter().map(|u| dist(u, &[0.0; 3])).fold(0.0, f64::max);
    rows.iter().zip(r).map(|(u, v)| dist(u, v)).fold(0.0, f64::max) / peak
}

/// An error-controlled run with steps up to 20 ms and Newton to 1e-6 on the exact tangent (the
/// default symmetric tangent: [`the_default_tangent_stays_within_the_tolerance`]).
fn controlled(tol: f64) -> Simulation {
    controlled_with(tol, "exact")
}

fn controlled_with(tol: f64, tangent: &str) -> Simulation {
    let t = format!("analysis.dynamic.integrator.error_tolerance={tol}");
    let k = format!("analysis.dynamic.integrator.tangent={tangent}");
    plate(&["analysis.dynamic.dt=0.02", "analysis.dynamic.integrator.reltol=1e-6", &t, &k])
}

#[test]
fn achieved_error_follows_the_tolerance() {
    let mut steps = Vec::new();
    for tol in [1e-3, 1e-5] {
        let mut sim = controlled(tol);
        let t0 = std::time::Instant::now();
        let rows = run_comm(&mut sim);
        let secs = t0.elapsed().as_secs_f64();
        let err = achieved_error(&rows);
        let s = &sim.stats;
        eprintln!(
            "error_tolerance {tol:e}: achieved {err:.3e} ({:.2} x), {} steps, {} refused, {} cut-backs, {} Newton \
             iterations, {} factorizations, {secs:.2} s",
            err / tol,
            s.steps,
            s.rejected_steps,
            s.cutbacks,
            s.newton_iterations,
            s.factorizations
        );
        assert!(err <= 3.0 * tol && err >= tol / 3.0, "tolerance {tol:e}: achieved {err:.3e}");
        steps.push(s.steps);
    }
    assert!(3 * steps[0] <= steps[1], "1e-3 took {} steps, 1e-5 {}", steps[0], steps[1]);
}

/// With the default (symmetric) tangent, Newton needs more iterations and fails more often at
/// the larger steps; the cut-backs make the loose tolerance's run more accurate than asked
/// (measured 0.12x at 1e-3, 1.36x at 1e-5), never less accurate than 3x.
#[test]
fn the_default_tangent_stays_within_the_tolerance() {
    for tol in [1e-3, 1e-5] {
        let mut sim = controlled_with(tol, "symmetric");
        let err = achieved_error(&run_comm(&mut sim));
        eprintln!("symmetric tangent, error_tolerance {tol:e}: achieved {err:.3e} ({:.2} x)", err / tol);
        assert!(err <= 3.0 * tol, "tolerance {tol:e}: achieved {err:.3e}");
    }
}

#[test]
fn communication_steps_keep_the_result_and_the_step() {
    let tol = 1e-3;
    let mut chunked = controlled(tol);
    let rows = run_comm(&mut chunked);
    let mut long = controlled(tol);
    long.initialize().unwrap();
    long.advance(T_END).unwrap();
    assert_eq!(long.time(), T_END);
    let peak = rows.iter().map(|u| dist(u, &[0.0; 3])).fold(0.0, f64::max);
    let diff = dist(&rows[rows.len() - 1], &tip(&long)) / peak;
    let (a, b) = (chunked.stats.steps, long.stats.steps);
    eprintln!("tip at {T_END} s: chunked vs one advance {diff:.3e} of the peak; {a} steps chunked, {b} in one");
    assert!(diff <= tol, "{diff:e}");
    // the clipped last step of each chunk does not shrink the step of the next: at most about
    // one extra step per chunk
    let chunks = (T_END / COMM).round() as usize;
    assert!(a <= b + chunks + chunks / 2, "{a} steps in chunks, {b} in one advance");
}

#[test]
fn failed_advance_leaves_the_state_unchanged() {
    // the error control cannot be met above a step floor of 0.1 ms at the sudden load
    let mut sim = plate(&[
        "analysis.dynamic.dt=0.02",
        "analysis.dynamic.integrator.error_tolerance=1e-3",
        "analysis.dynamic.integrator.min_step=1e-4",
    ]);
    sim.initialize().unwrap();
    let before = sim.state.clone();
    let e = sim.advance(COMM).unwrap_err().to_string();
    assert!(e.contains("error estimate"), "{e}");
    assert!(sim.state == before, "the failed advance changed the state");
    // from a moving state (response scale and proposed step set): a non-finite velocity makes
    // every try fail
    let mut sim = controlled(1e-3);
    sim.initialize().unwrap();
    for _ in 0..5 {
        sim.advance(COMM).unwrap();
    }
    let tipz = 6 * (sim.size().0 - 1) + 2;
    sim.state.v[tipz] = f64::NAN;
    let before = format!("{:?}", sim.state);
    assert!(sim.advance(COMM).is_err());
    assert_eq!(format!("{:?}", sim.state), before, "the failed advance changed the state");
    assert!(sim.state.response_scale > 0.0 && sim.state.h_next > 1e-4);
}

#[test]
fn bad_error_settings_are_refused_with_field_and_value() {
    let p = root().join("fmu/scenes/iso_plate.json");
    for (set, field, value) in [
        ("analysis.dynamic.integrator.error_tolerance=-1", "analysis.dynamic.integrator.error_tolerance", "value -1"),
        ("analysis.dynamic.integrator.error_tolerance=0.5", "analysis.dynamic.integrator.error_tolerance", "value 0.5"),
        ("analysis.dynamic.integrator.error_floor=0", "analysis.dynamic.integrator.error_floor", "value 0"),
    ] {
        let e = Scene::load(&p, &[set.to_string()]).expect_err(set).to_string();
        assert!(e.contains(field) && e.contains(value), "{set}: {e}");
    }
}
