//! The fast corners of the extremes matrix (the whole sweep: `ancf-shell extremes`,
//! docs/extremes.md). Each cell must give a finite result that meets its reference, or stop
//! with a clear error.

use ancf_shell_tools::extremes::{end_force, linear_tip, roll_up, run_scene, Strip};
use serde_json::json;

#[test]
fn very_thin_shells_do_not_lock_with_ans() {
    for h in [1e-1, 1e-2, 1e-3, 1e-4] {
        let (_, err, r) = linear_tip(&Strip { thickness: h, ..Strip::default() });
        println!("h/L {h:e}: tip deflection error vs Timoshenko {:.3} %", 100.0 * err);
        assert!(r.error.is_none() && r.finite(), "{:?}", r.error);
        assert!(err.abs() < 0.006, "h/L {h}: {err}");
    }
    // without ANS the same strip locks: the deflection is orders of magnitude too small
    let (_, err, _) = linear_tip(&Strip { thickness: 1e-3, ans: false, ..Strip::default() });
    println!("h/L 1e-3 without ANS: {:.3} %", 100.0 * err);
    assert!(err < -0.99);
}

#[test]
fn stiffness_range_scales_exactly() {
    let w: Vec<f64> = [1e3, 1e12]
        .iter()
        .map(|&e| {
            let (w, _, r) = linear_tip(&Strip { e, ..Strip::default() });
            assert!(r.error.is_none() && r.finite());
            w * e
        })
        .collect();
    println!("w E: {:?}", w);
    assert!((w[0] - w[1]).abs() < 1e-6 * w[0].abs());
}

#[test]
fn nearly_incompressible_and_strongly_orthotropic_strips() {
    // nu = 0.499: EAS removes most of the Poisson thickness locking; what is left (a known
    // limit, docs/extremes.md) shrinks under refinement along the strip
    let with = linear_tip(&Strip { nu: 0.499, nx: 16, ..Strip::default() });
    let finer = linear_tip(&Strip { nu: 0.499, nx: 32, ..Strip::default() });
    let without = linear_tip(&Strip { nu: 0.499, nx: 16, eas: false, ..Strip::default() });
    println!(
        "nu 0.499: error with EAS {:.2} % (16 elements), {:.2} % (32), without EAS {:.2} % (16)",
        100.0 * with.1,
        100.0 * finer.1,
        100.0 * without.1
    );
    assert!(with.2.finite() && finer.2.finite() && without.2.finite());
    assert!(with.1.abs() < 0.2 && finer.1.abs() < 0.7 * with.1.abs());
    assert!(without.1 < -0.5 && without.1.abs() > 3.0 * with.1.abs());
    // Ex/Ey = 100, plies along and across the strip: the beam with Ex, Ey
    for angle in [0.0, 90.0] {
        let s = Strip { ortho: Some(([2.1e8, 2.1e6, 2.1e6], angle)), ..Strip::default() };
        let (_, err, r) = linear_tip(&s);
        println!("Ex/Ey 100, ply {angle} deg: {:.3} %", 100.0 * err);
        assert!(r.finite() && err.abs() < 0.01);
    }
}

#[test]
fn strip_rolls_up_into_a_full_circle() {
    let (err, r) = roll_up(&Strip { nx: 32, load_steps: 8, ..Strip::default() });
    let tip = r.last();
    println!(
        "roll-up, 32 elements: max tip error {:.4} L over 8 increments; final tip ({:.2e}, {:.2e}); {} Newton its",
        err, tip[0], tip[1], r.newton_iterations
    );
    assert!(r.error.is_none() && r.finite(), "{:?}", r.error);
    assert!(err < 0.01, "{err}");
    // the circle closes: the tip is back at the clamp
    assert!(tip[0].hypot(tip[1]) < 0.01);
}

#[test]
fn end_force_bends_the_strip_past_ninety_degrees() {
    let s = Strip { nx: 16, load_steps: 10, ..Strip::default() };
    let p = 10.0 * s.ei() / s.length.powi(2);
    let (err, angle, reference, r) = end_force(&s, p, 135.0);
    println!("end force: tip angle {angle:.2} deg (elastica {reference:.2}), max tip error {err:.4} L");
    assert!(r.error.is_none() && r.finite());
    assert!(angle > 120.0 && (angle - reference).abs() < 1.0);
    assert!(err < 0.01);
}

#[test]
fn distorted_elements_stay_accurate() {
    for skew in [45.0, 60.0] {
        let (_, err, r) = linear_tip(&Strip { width: 0.05, skew_deg: skew, ..Strip::default() });
        println!("skew {skew} deg: {:.3} %", 100.0 * err);
        assert!(r.finite() && err.abs() < 0.015);
    }
    let (_, err, r) = linear_tip(&Strip { width: 0.1, nx: 8, ny: 2, taper: 0.2, ..Strip::default() });
    println!("taper 0.2: {:.3} %", 100.0 * err);
    assert!(r.finite() && err.abs() < 0.01);
    // aspect ratio 100 (elements 0.01 long, 1 wide)
    let (_, err, r) = linear_tip(&Strip { width: 1.0, nx: 100, ny: 1, ..Strip::default() });
    println!("aspect 1:100: {:.3} %", 100.0 * err);
    assert!(r.finite() && err.abs() < 0.01);
}

#[test]
fn one_element_mesh_and_extreme_steps() {
    let iso = || serde_json::from_str::<serde_json::Value>(include_str!("../../fmu/scenes/iso_plate.json")).unwrap();
    // one element
    let mut v = iso();
    v["mesh"]["plate"]["nx"] = json!(1);
    v["mesh"]["plate"]["ny"] = json!(1);
    v["analysis"]["dynamic"]["t_end"] = json!(0.05);
    let r = run_scene(v);
    assert!(r.error.is_none() && r.finite(), "{:?}", r.error);
    // a 0.1 s step (the whole run in one step) and 1e-6 s steps: both finite and close to a
    // dt = 1e-4 run at 0.1 s
    let at = |dt: f64, t_end: f64| {
        let mut v = iso();
        v["analysis"]["dynamic"] = json!({ "t_end": t_end, "dt": dt, "output_interval": t_end });
        let r = run_scene(v);
        assert!(r.error.is_none() && r.finite(), "dt {dt}: {:?}", r.error);
        (r.last()[2], r)
    };
    let (z_big, r) = at(0.1, 0.1);
    let (z_ref, _) = at(1e-4, 0.1);
    println!("dt 0.1: tip z {z_big:.5} vs {z_ref:.5} (dt 1e-4), {} steps, {} cut-backs", r.steps, r.cutbacks);
    assert!((z_big - z_ref).abs() < 0.05);
    let (z_tiny, r) = at(1e-6, 2e-4);
    let (z_ref, _) = at(1e-5, 2e-4);
    println!("dt 1e-6: tip z {z_tiny:.9} vs {z_ref:.9} (dt 1e-5) after {} steps", r.steps);
    assert!((z_tiny - z_ref).abs() < 1e-6);
}

#[test]
fn large_damping_and_soft_material_stay_finite() {
    let mut v: serde_json::Value = serde_json::from_str(include_str!("../../fmu/scenes/iso_plate.json")).unwrap();
    v["structural_damping"] = json!(10.0);
    v["analysis"]["dynamic"]["t_end"] = json!(0.2);
    let r = run_scene(v);
    assert!(r.error.is_none() && r.finite(), "{:?}", r.error);
    // E = 1e3 Pa under gravity: a plate that cannot carry itself folds down; finite or a clear stop
    let mut v: serde_json::Value = serde_json::from_str(include_str!("../../fmu/scenes/iso_plate.json")).unwrap();
    v["materials"]["steel_like"]["isotropic"]["E"] = json!(1e3);
    v["loads"] = json!([]);
    v["gravity"] = json!([0.0, 0.0, -9.81]);
    v["analysis"]["dynamic"] = json!({ "t_end": 0.2, "dt": 1e-3 });
    let r = run_scene(v);
    println!("E = 1e3 under gravity: {:?}, tip z {:.4}", r.error, r.last()[2]);
    assert!(r.finite());
    if let Some(e) = &r.error {
        assert!(e.contains("failed at the minimum step"), "{e}");
    }
}
