//! Element-level checks: rigid-body invariance, tangent vs central finite differences of the
//! internal force (stiffness and damping parts), energy consistency, mass.

use super::*;
use crate::material::Material;
use crate::math::*;
use crate::section::{Layer, Section};

pub(crate) fn two_layer_section(damping: f64) -> Section {
    let m = Material { e: [2e8, 1e8, 1e8], nu: [0.3; 3], g: [3.84615e7; 3], rho: 500.0 };
    Section {
        layers: vec![
            Layer { material: m.clone(), thickness: 0.005, angle: 20f64.to_radians() },
            Layer { material: m, thickness: 0.004, angle: -35f64.to_radians() },
        ],
        damping,
    }
}

/// A distorted, curved element: trapezoid-ish in-plane shape on a doubly curved surface with
/// gradients set to the surface normal at each node.
pub(crate) fn curved_element() -> [V3; 8] {
    let xy = [[0.0, 0.0], [0.31, -0.02], [0.27, 0.22], [-0.03, 0.18]];
    let surf = |x: f64, y: f64| 0.4 * x * x - 0.3 * y * y + 0.2 * x * y;
    let mut q = [[0.0; 3]; 8];
    for k in 0..4 {
        let (x, y) = (xy[k][0], xy[k][1]);
        q[2 * k] = [x, y, surf(x, y)];
        let dzdx = 0.8 * x + 0.2 * y;
        let dzdy = -0.6 * y + 0.2 * x;
        q[2 * k + 1] = normalize(&[-dzdx, -dzdy, 1.0]);
    }
    q
}

fn deformed(q0: &[V3; 8]) -> [V3; 8] {
    let mut q = *q0;
    let rot = rotation_axis_angle(&[0.3, -0.5, 0.8], 0.7);
    for j in 0..8 {
        let p = [0.011 * (j as f64 + 1.0).sin(), 0.007 * (2.0 * j as f64).cos(), 0.013 * (0.5 * j as f64).sin()];
        let v = add(&q0[j], &p);
        q[j] = if j % 2 == 0 { add(&matvec(&rot, &v), &[0.1, -0.2, 0.3]) } else { matvec(&rot, &v) };
    }
    q
}

fn velocity() -> [V3; 8] {
    let mut v = [[0.0; 3]; 8];
    for j in 0..8 {
        v[j] = [0.3 * (j as f64).cos(), -0.2 * (1.3 * j as f64).sin(), 0.25 * (0.7 * j as f64 + 0.4).cos()];
    }
    v
}

fn eval(er: &ElementRef, q: &[V3; 8], qd: &[V3; 8], ck: f64, cd: f64) -> ElementOutput {
    eval_request(er, &EvalRequest { q, qd, ck, cd, want_tangent: true, symmetric: false, next: None })
}

fn eval_request(er: &ElementRef, req: &EvalRequest) -> ElementOutput {
    let mut ws = Workspace::new(er.points.len());
    let mut alpha = vec![[0.0; 5]; er.layers];
    let mut out = ElementOutput::default();
    evaluate(er, req, &mut ws, &mut alpha, &mut out).unwrap();
    out
}

/// The symmetric tangent of a damped element is symmetric as computed, has the exact tangent's
/// forces, and differs from the exact tangent's symmetric part only by the term it leaves out,
/// `ck alpha_d B^T C B(qd)` (and its EAS condensation), which is linear in the velocities: the
/// difference vanishes at rest and doubles with them.
#[test]
fn symmetric_damped_tangent_leaves_out_only_the_rate_term() {
    for ans in [true, false] {
        symmetric_damped_tangent_check(Remedies { ans, eas: true });
    }
}

fn symmetric_damped_tangent_check(remedies: Remedies) {
    let q0 = curved_element();
    let er = ElementRef::new(&q0, &two_layer_section(0.05), Quadrature::default(), remedies).unwrap();
    let q = deformed(&q0);
    // the difference from the exact tangent's symmetric part, and the tangent's size
    let difference = |scale: f64| {
        let qd: [V3; 8] = std::array::from_fn(|j| std::array::from_fn(|d| scale * velocity()[j][d]));
        let req = EvalRequest { q: &q, qd: &qd, ck: 1.0, cd: 0.3, want_tangent: true, symmetric: false, next: None };
        let exact = eval_request(&er, &req);
        let sym = eval_request(&er, &EvalRequest { symmetric: true, ..req });
        assert_eq!(exact.f, sym.f, "the force does not depend on the tangent asked for");
        let mut d = [[0.0; 24]; 24];
        for i in 0..24 {
            for j in 0..24 {
                assert_eq!(sym.h[i][j], sym.h[j][i], "symmetric as computed");
                d[i][j] = sym.h[i][j] - 0.5 * (exact.h[i][j] + exact.h[j][i]);
            }
        }
        (d, exact.h.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs())))
    };
    let (d0, size) = difference(0.0);
    assert!(d0.iter().flatten().all(|v| v.abs() <= 1e-12 * size), "at rest both are the same");
    let (d1, _) = difference(1.0);
    let (d2, _) = difference(2.0);
    let n1 = d1.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(n1 > 1e-6 * size, "the left-out term is there: {n1:e} of {size:e}");
    for (a, b) in d1.iter().flatten().zip(d2.iter().flatten()) {
        assert!((b - 2.0 * a).abs() <= 1e-9 * n1, "linear in the velocities: {b:e} against 2 x {a:e}");
    }
}

fn perturb(q: &[V3; 8], col: usize, h: f64) -> [V3; 8] {
    let mut p = *q;
    p[col / 3][col % 3] += h;
    p
}

/// The tangents' largest differences from central differences of the force, relative to the
/// largest tangent entry (stiffness, damping), and the stiffness tangent's largest difference
/// entry by entry relative to `sqrt(|K|_i |K|_j)` with the rows' largest entries `|K|_i`, so that
/// the small blocks of the gradient coordinates (of order thickness^2 against the positions')
/// are checked as closely as the large ones.
fn fd_check(remedies: Remedies, damping: f64) -> (f64, f64) {
    let (ek, ed, _) = fd_errors(remedies, damping);
    (ek, ed)
}

fn fd_errors(remedies: Remedies, damping: f64) -> (f64, f64, [f64; 2]) {
    let q0 = curved_element();
    let er = ElementRef::new(&q0, &two_layer_section(damping), Quadrature::default(), remedies).unwrap();
    let q = deformed(&q0);
    let qd = velocity();
    let base = eval(&er, &q, &qd, 1.0, 0.0);
    let based = eval(&er, &q, &qd, 0.0, 1.0);
    let h = 1e-6;
    let (mut num, mut den, mut numd, mut dend) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let (mut fdk, mut fdd_all) = ([[0.0; 24]; 24], [[0.0; 24]; 24]);
    for col in 0..24 {
        let fp = eval(&er, &perturb(&q, col, h), &qd, 1.0, 0.0).f;
        let fm = eval(&er, &perturb(&q, col, -h), &qd, 1.0, 0.0).f;
        let fpd = eval(&er, &q, &perturb(&qd, col, h), 1.0, 0.0).f;
        let fmd = eval(&er, &q, &perturb(&qd, col, -h), 1.0, 0.0).f;
        for row in 0..24 {
            let fd = (fp[row] - fm[row]) / (2.0 * h);
            fdk[row][col] = fd;
            num = num.max((fd - base.h[row][col]).abs());
            den = den.max(base.h[row][col].abs());
            let fdd = (fpd[row] - fmd[row]) / (2.0 * h);
            fdd_all[row][col] = fdd;
            numd = numd.max((fdd - based.h[row][col]).abs());
            dend = dend.max(based.h[row][col].abs());
        }
    }
    let scaled = |fd: &[[f64; 24]; 24], h: &[[f64; 24]; 24]| {
        let row_max: [f64; 24] = std::array::from_fn(|i| h[i].iter().fold(0.0f64, |m, v| m.max(v.abs())));
        let mut e = 0.0f64;
        for i in 0..24 {
            for j in 0..24 {
                e = e.max((fd[i][j] - h[i][j]).abs() / (row_max[i] * row_max[j]).sqrt());
            }
        }
        e
    };
    let scaled_d = if dend > 0.0 { scaled(&fdd_all, &based.h) } else { 0.0 };
    (num / den, if dend > 0.0 { numd / dend } else { 0.0 }, [scaled(&fdk, &base.h), scaled_d])
}

/// The tangents entry by entry on the scale of their rows (see [`fd_errors`]): the gradient
/// blocks, where the geometric stiffness of the bending stresses lies, as closely as the membrane
/// ones (a 1 % error in the gradient-gradient block of the geometric stiffness is 2e-7 here, and
/// invisible at 1e-6 of the largest entry).
#[test]
fn tangent_matches_finite_differences_in_every_block() {
    for ans in [true, false] {
        for eas in [true, false] {
            for damping in [0.0, 0.05] {
                let remedies = Remedies { ans, eas };
                let (_, _, [sk, sd]) = fd_errors(remedies, damping);
                eprintln!("{remedies:?}, damping {damping}: entry-scaled errors {sk:.3e} {sd:.3e}");
                assert!(sk < 1e-9, "{remedies:?}, damping {damping}: stiffness tangent {sk:e}");
                // (the damping tangent's central differences carry the roundoff of the much larger
                // elastic force: about 1e-9 of its entries)
                assert!(sd < 1e-8, "{remedies:?}, damping {damping}: damping tangent {sd:e}");
            }
        }
    }
}

#[test]
fn tangent_matches_finite_differences_ans_eas_damped() {
    let (ek, ed) = fd_check(Remedies::default(), 0.05);
    eprintln!("relative max error: stiffness {ek:.3e}, damping {ed:.3e}");
    assert!(ek < 1e-6, "stiffness tangent error {ek}");
    assert!(ed < 1e-6, "damping tangent error {ed}");
}

#[test]
fn tangent_matches_finite_differences_plain() {
    let (ek, _) = fd_check(Remedies { ans: false, eas: false }, 0.0);
    assert!(ek < 1e-6, "{ek}");
    let (ek, _) = fd_check(Remedies { ans: true, eas: false }, 0.0);
    assert!(ek < 1e-6, "{ek}");
    let (ek, _) = fd_check(Remedies { ans: false, eas: true }, 0.0);
    assert!(ek < 1e-6, "{ek}");
    // the exact damped tangent with compatible transverse strains
    let (ek, ed) = fd_check(Remedies { ans: false, eas: true }, 0.05);
    assert!(ek < 1e-6 && ed < 1e-6, "{ek} {ed}");
}

#[test]
fn force_is_gradient_of_energy() {
    let q0 = curved_element();
    let er = ElementRef::new(&q0, &two_layer_section(0.0), Quadrature::default(), Remedies::default()).unwrap();
    let q = deformed(&q0);
    let z = [[0.0; 3]; 8];
    let base = eval(&er, &q, &z, 1.0, 0.0);
    let h = 1e-7;
    let mut err = 0.0f64;
    let fmax = base.f.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    for col in 0..24 {
        let ep = eval(&er, &perturb(&q, col, h), &z, 1.0, 0.0).energy;
        let em = eval(&er, &perturb(&q, col, -h), &z, 1.0, 0.0).energy;
        err = err.max(((ep - em) / (2.0 * h) - base.f[col]).abs());
    }
    assert!(err / fmax < 1e-6, "{}", err / fmax);
}

#[test]
fn rigid_motion_gives_zero_force() {
    let q0 = curved_element();
    let er = ElementRef::new(&q0, &two_layer_section(0.1), Quadrature::default(), Remedies::default()).unwrap();
    let rot = rotation_axis_angle(&[-0.2, 0.9, 0.4], 2.1);
    let mut q = q0;
    for j in 0..8 {
        q[j] = matvec(&rot, &q0[j]);
        if j % 2 == 0 {
            q[j] = add(&q[j], &[1.0, -2.0, 0.5]);
        }
    }
    // rigid velocity: v = omega x (r - 0) + v0 for positions, omega x D for gradients
    let om = [0.4, -0.3, 1.1];
    let mut qd = [[0.0; 3]; 8];
    for j in 0..8 {
        let arm = if j % 2 == 0 { sub(&q[j], &[1.0, -2.0, 0.5]) } else { q[j] };
        qd[j] = cross(&om, &arm);
        if j % 2 == 0 {
            qd[j] = add(&qd[j], &[0.2, 0.1, -0.3]);
        }
    }
    let out = eval(&er, &q, &qd, 1.0, 0.0);
    let fmax = out.f.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    // force scale: E * volume / length ~ 2e8 * 8e-4 / 0.3
    assert!(fmax < 1e-6, "rigid-body force {fmax}");
    assert!(out.energy.abs() < 1e-12);
}

#[test]
fn plate_mass_is_five_kg() {
    let mut q0 = [[0.0; 3]; 8];
    let xy = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    for k in 0..4 {
        q0[2 * k] = [xy[k][0], xy[k][1], 0.0];
        q0[2 * k + 1] = [0.0, 0.0, 1.0];
    }
    let s = Section {
        layers: vec![Layer { material: Material::isotropic(2.1e8, 0.3, 500.0), thickness: 0.01, angle: 0.0 }],
        damping: 0.0,
    };
    let er = ElementRef::new(&q0, &s, Quadrature::default(), Remedies::default()).unwrap();
    assert!((er.mass - 5.0).abs() < 1e-12);
    // translational mass: sum over position blocks of the Kronecker mass
    let mut mt = 0.0;
    for a in 0..4 {
        for b in 0..4 {
            mt += er.mass8[2 * a][2 * b];
        }
    }
    assert!((mt - 5.0).abs() < 1e-12, "{mt}");
}

#[test]
fn inverted_element_is_refused() {
    let mut q0 = curved_element();
    q0.swap(2, 6); // swap r_B and r_D: clockwise
    let e = ElementRef::new(&q0, &two_layer_section(0.0), Quadrature::default(), Remedies::default());
    assert!(matches!(e, Err(GeometryError::NonPositiveJacobian { .. })));
}

#[test]
fn tangent_symmetric_undamped_and_linear_in_weights() {
    let q0 = curved_element();
    let q = deformed(&q0);
    let qd = velocity();
    // undamped: the material, EAS and geometric parts are symmetric (mirrored exactly)
    let er = ElementRef::new(&q0, &two_layer_section(0.0), Quadrature::default(), Remedies::default()).unwrap();
    let h = eval(&er, &q, &qd, 0.8, 0.3).h;
    for i in 0..24 {
        for j in 0..24 {
            assert_eq!(h[i][j], h[j][i], "({i}, {j})");
        }
    }
    // damped: one product B(q)^T C B(qbar) stands for ck df/dq + cd df/dqd
    let er = ElementRef::new(&q0, &two_layer_section(0.05), Quadrature::default(), Remedies::default()).unwrap();
    let (hk, hd, h) = (eval(&er, &q, &qd, 1.0, 0.0).h, eval(&er, &q, &qd, 0.0, 1.0).h, eval(&er, &q, &qd, 0.7, 0.4).h);
    let scale = hk.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
    for i in 0..24 {
        for j in 0..24 {
            let e = (h[i][j] - (0.7 * hk[i][j] + 0.4 * hd[i][j])).abs();
            assert!(e < 1e-12 * scale, "({i}, {j}): {e}");
        }
    }
}

/// One copy of the kernel, as `evaluate` calls it.
type KernelCopy =
    fn(&ElementRef, &EvalRequest, &mut Workspace, &mut [[f64; 5]], &mut ElementOutput) -> Result<(), KernelError>;

/// The portable, AVX2 and AVX-512 copies of the kernel (different tilings of the tangent,
/// fused or separate multiply-adds) agree to rounding, damped and undamped, 1 and 2 layers,
/// with ANS and with compatible transverse strains; each copy is run here whatever the CPU has.
#[test]
fn kernel_copies_agree() {
    use super::kernel::evaluate_impl;
    let q0 = curved_element();
    let (q, qd) = (deformed(&q0), velocity());
    for (damping, ans) in [(0.0, true), (0.05, true), (0.0, false), (0.05, false)] {
        for section in [
            two_layer_section(damping),
            Section { layers: vec![two_layer_section(damping).layers[0].clone()], damping },
        ] {
            let er = ElementRef::new(&q0, &section, Quadrature::default(), Remedies { ans, eas: true }).unwrap();
            for symmetric in [false, true] {
                let req = EvalRequest { q: &q, qd: &qd, ck: 1.0, cd: 0.3, want_tangent: true, symmetric, next: None };
                let run = |f: KernelCopy| {
                    let (mut ws, mut alpha, mut out) =
                        (Workspace::new(er.points.len()), vec![[0.0; 5]; er.layers], ElementOutput::default());
                    f(&er, &req, &mut ws, &mut alpha, &mut out).unwrap();
                    out
                };
                let portable = run(evaluate_impl::<false, 4>);
                let scale = portable.h.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
                for other in [run(evaluate_impl::<true, 4>), run(evaluate_impl::<true, 8>)] {
                    let dh = portable
                        .h
                        .iter()
                        .flatten()
                        .zip(other.h.iter().flatten())
                        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                    assert!(
                    dh <= 1e-12 * scale,
                    "tangent copies differ by {dh:e} of {scale:e} (damping {damping}, {} layers, symmetric {symmetric})",
                    er.layers
                );
                    for (a, b) in portable.f.iter().zip(&other.f) {
                        assert!((a - b).abs() <= 1e-12 * portable.f.iter().fold(0.0f64, |m, v| m.max(v.abs())));
                    }
                }
            }
        }
    }
}

/// The tangent's product stores every entry instead of adding to a zeroed matrix: what the
/// output held before (here NaN) must not show in any kernel copy, damped or not, exact or
/// symmetric tangent, with ANS or without.
#[test]
fn tangent_does_not_depend_on_what_the_output_held() {
    use super::kernel::evaluate_impl;
    let q0 = curved_element();
    let (q, qd) = (deformed(&q0), velocity());
    for (damping, ans) in [(0.0, true), (0.05, true), (0.0, false), (0.05, false)] {
        let remedies = Remedies { ans, eas: true };
        let er = ElementRef::new(&q0, &two_layer_section(damping), Quadrature::default(), remedies).unwrap();
        for symmetric in [false, true] {
            let req = EvalRequest { q: &q, qd: &qd, ck: 1.0, cd: 0.3, want_tangent: true, symmetric, next: None };
            for copy in [evaluate_impl::<false, 4> as KernelCopy, evaluate_impl::<true, 4>, evaluate_impl::<true, 8>] {
                let run = |fill: f64| {
                    let (mut ws, mut alpha) = (Workspace::new(er.points.len()), vec![[0.0; 5]; er.layers]);
                    let mut out = ElementOutput { h: [[fill; 24]; 24], ..Default::default() };
                    copy(&er, &req, &mut ws, &mut alpha, &mut out).unwrap();
                    out.h
                };
                let (fresh, stale) = (run(0.0), run(f64::NAN));
                assert!(
                    fresh.iter().flatten().zip(stale.iter().flatten()).all(|(a, b)| a.to_bits() == b.to_bits()),
                    "stale output entries leak into the tangent (damping {damping}, symmetric {symmetric})"
                );
            }
        }
    }
}

/// With `Workspace::upper_only` a symmetric tangent is returned as its upper triangle (it is not
/// mirrored: below the diagonal and outside the product's tiles the output keeps what it held),
/// and `ElementOutput::tangent` reads the full matrix from it, bit for bit the mirrored one, in
/// every kernel copy; the damped exact tangent is not symmetric and comes in full either way.
#[test]
fn upper_only_tangent_reads_as_the_full_one() {
    use super::kernel::evaluate_impl;
    let q0 = curved_element();
    let (q, qd) = (deformed(&q0), velocity());
    for (damping, ans) in [(0.0, true), (0.05, true), (0.0, false)] {
        let remedies = Remedies { ans, eas: true };
        let er = ElementRef::new(&q0, &two_layer_section(damping), Quadrature::default(), remedies).unwrap();
        for symmetric in [false, true] {
            let req = EvalRequest { q: &q, qd: &qd, ck: 1.0, cd: 0.3, want_tangent: true, symmetric, next: None };
            let expect_upper = symmetric || damping == 0.0;
            for copy in [evaluate_impl::<false, 4> as KernelCopy, evaluate_impl::<true, 4>, evaluate_impl::<true, 8>] {
                let run = |upper_only: bool| {
                    let (mut ws, mut alpha) = (Workspace::new(er.points.len()), vec![[0.0; 5]; er.layers]);
                    ws.upper_only = upper_only;
                    let mut out = ElementOutput { h: [[f64::NAN; 24]; 24], ..Default::default() };
                    copy(&er, &req, &mut ws, &mut alpha, &mut out).unwrap();
                    out
                };
                let (full, mut upper) = (run(false), run(true));
                assert!(!full.upper);
                assert_eq!(upper.upper, expect_upper, "damping {damping}, symmetric {symmetric}");
                for a in 0..24 {
                    for b in 0..24 {
                        assert_eq!(upper.tangent(a, b).to_bits(), full.h[a][b].to_bits(), "entry ({a}, {b})");
                    }
                }
                // not mirrored: the corner far below the diagonal keeps what the output held
                assert_eq!(upper.h[23][0].is_nan(), expect_upper);
                upper.fill_lower();
                assert!(!upper.upper);
                assert!(upper.h.iter().flatten().zip(full.h.iter().flatten()).all(|(x, y)| x.to_bits() == y.to_bits()));
            }
        }
    }
}

// The factored material tangent (`factors`): an algebraic identity on random rows.

use super::factors::ans_map;

/// A deterministic pseudo-random row of 24 entries in [-1, 1).
fn row(seed: &mut u64) -> [f64; 24] {
    std::array::from_fn(|_| {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    })
}

/// `sum_k x[k][i] y[k][j]` over the rows of `x` and `y`.
fn xt_y(x: &[[f64; 24]], y: &[[f64; 24]]) -> [[f64; 24]; 24] {
    let mut h = [[0.0; 24]; 24];
    for (xk, yk) in x.iter().zip(y) {
        for i in 0..24 {
            for j in 0..24 {
                h[i][j] += xk[i] * yk[j];
            }
        }
    }
    h
}

fn max_abs(a: &[[f64; 24]], b: &[[f64; 24]]) -> (f64, f64) {
    let diff = a.iter().zip(b).flat_map(|(p, q)| p.iter().zip(q).map(|(u, v)| (u - v).abs())).fold(0.0, f64::max);
    let size = a.iter().flatten().map(|v| v.abs()).fold(0.0, f64::max);
    (diff, size)
}

/// For B rows of the ANS form (every point's transverse rows W A from eight shared rows A),
/// the factored material part and EAS coupling of a two-ply curved element equal
/// `sum_p w B^T C B` and `sum_p w (C G)^T B`, to rounding.
#[test]
fn factored_rows_reproduce_the_material_tangent_and_eas_coupling() {
    let er = ElementRef::new(&curved_element(), &two_layer_section(0.0), Quadrature::default(), Remedies::default())
        .unwrap();
    let fac = &er.factors;
    let mut seed = 7;
    let a: Vec<[f64; 24]> = (0..8).map(|_| row(&mut seed)).collect();
    let (mut x, mut y) = (Vec::new(), Vec::new());
    let mut direct = [[0.0; 24]; 24];
    let npl = er.points_per_layer;
    let mut g_direct = vec![[[0.0; 24]; 5]; er.layers];
    let mut g_factored = vec![[[0.0; 24]; 5]; er.layers];
    for (i, (pt, pf)) in er.points.iter().zip(&fac.points).enumerate() {
        let wm = ans_map(&pt.stiffness());
        let bi: [[f64; 24]; 3] = std::array::from_fn(|_| row(&mut seed));
        let bt: [[f64; 24]; 3] =
            std::array::from_fn(|r| std::array::from_fn(|j| (0..8).map(|m| wm[r][m] * a[m][j]).sum()));
        let b: Vec<[f64; 24]> = bi.iter().chain(&bt).copied().collect();
        let cb: Vec<[f64; 24]> = (0..6)
            .map(|r| std::array::from_fn(|j| pt.w * (0..6).map(|k| pt.c_par[r][k] * b[k][j]).sum::<f64>()))
            .collect();
        let h = xt_y(&b, &cb);
        for (d, hr) in direct.iter_mut().zip(&h) {
            for (dv, hv) in d.iter_mut().zip(hr) {
                *dv += hv;
            }
        }
        let z: [[f64; 24]; 3] = std::array::from_fn(|r| {
            std::array::from_fn(|j| {
                (r..3).map(|m| pf.lt[r][m] * (bi[m][j] + (0..3).map(|k| pf.e[m][k] * bt[k][j]).sum::<f64>())).sum()
            })
        });
        x.extend_from_slice(&z);
        y.extend_from_slice(&z);
        let (l, g) = (i / npl, &fac.row_weights[3 * i..3 * i + 3]);
        for m in 0..5 {
            for j in 0..24 {
                g_direct[l][m][j] += pt.w * (0..6).map(|k| pt.cg_par[k][m] * b[k][j]).sum::<f64>();
                g_factored[l][m][j] += (0..3).map(|r| g[r][m] * z[r][j]).sum::<f64>();
            }
        }
    }
    let da: Vec<[f64; 24]> =
        (0..8).map(|k| std::array::from_fn(|j| (0..8).map(|m| fac.d[k][m] * a[m][j]).sum())).collect();
    x.extend_from_slice(&a);
    y.extend_from_slice(&da);
    let (diff, size) = max_abs(&xt_y(&x, &y), &direct);
    assert!(size > 1e3 && diff < 1e-12 * size, "material part: {diff:e} of {size:e}");
    for l in 0..er.layers {
        for m in 0..5 {
            for j in 0..24 {
                g_factored[l][m][j] += (0..8).map(|k| fac.a_weights[l][k][m] * a[k][j]).sum::<f64>();
            }
        }
        // the weights give M^T G1 (M M^T the inverse EAS block)
        let mt = &fac.eas_mt[l];
        let g_direct: [[f64; 24]; 5] =
            std::array::from_fn(|a| std::array::from_fn(|j| (0..5).map(|b| mt[a][b] * g_direct[l][b][j]).sum()));
        let (diff, size) = max_abs(&g_factored[l], &g_direct);
        assert!(size > 1e3 && diff < 1e-12 * size, "EAS coupling of layer {l}: {diff:e} of {size:e}");
    }
}

/// The in-plane positions' five derivative parts, combined with each point's zeta, give the
/// derivatives of the point's own coefficient vectors, and spreading parts over the nodes is
/// their transpose (`<spread(t), x> = sum_m <t_m, parts_m(x)>`), for a 3x3 in-plane rule with
/// three points per ply through the thickness.
#[test]
fn plane_positions_reproduce_the_points_derivatives() {
    use super::reference::{combine, point_derivatives};
    let q0 = curved_element();
    let quad = Quadrature { in_plane: 3, thickness: 3 };
    let er = ElementRef::new(&q0, &two_layer_section(0.0), quad, Remedies::default()).unwrap();
    assert_eq!(er.plane.len(), 9);
    let x = deformed(&q0);
    let mut err = 0.0f64;
    for (i, pt) in er.points.iter().enumerate() {
        let parts = er.plane[i % er.points_in_plane].parts(&x);
        let r = point_derivatives(&parts, pt.zeta);
        for m in 0..3 {
            let expected = combine(&pt.s[m], &x);
            err = err.max(norm(&sub(&r[m], &expected)) / norm(&expected));
        }
    }
    assert!(err < 1e-14, "derivatives from the parts: relative error {err:.2e}");
    let mut seed = 7u64;
    for plane in &er.plane {
        let t: [V3; 5] = std::array::from_fn(|_| {
            let v = row(&mut seed);
            [v[0], v[1], v[2]]
        });
        let mut f = [0.0; 24];
        plane.add_transposed(&t, &mut f);
        let lhs: f64 = (0..24).map(|c| f[c] * x[c / 3][c % 3]).sum();
        let parts = plane.parts(&x);
        let rhs: f64 = (0..5).map(|m| dot(&t[m], &parts[m])).sum();
        assert!((lhs - rhs).abs() <= 1e-13 * rhs.abs().max(1.0), "{lhs} against {rhs}");
    }
}

/// The hint of the element evaluated next changes nothing, bit for bit, in the forces, the
/// energy, the tangent and the EAS parameters, with or without the tangent, also when the next
/// element has fewer points than this one (the points it lacks are not fetched).
#[test]
fn the_next_elements_prefetch_changes_no_value() {
    let q0 = curved_element();
    let two = ElementRef::new(&q0, &two_layer_section(0.05), Quadrature::default(), Remedies::default()).unwrap();
    let mut one_layer = two_layer_section(0.05);
    one_layer.layers.truncate(1);
    let one = ElementRef::new(&q0, &one_layer, Quadrature::default(), Remedies::default()).unwrap();
    assert!(one.points.len() < two.points.len());
    let (q, qd) = (deformed(&q0), velocity());
    for want_tangent in [true, false] {
        let run = |next| {
            let req = EvalRequest { q: &q, qd: &qd, ck: 1.0, cd: 0.3, want_tangent, symmetric: false, next };
            let mut ws = Workspace::new(two.points.len());
            ws.want_energy = true;
            let mut alpha = vec![[0.0; 5]; two.layers];
            let mut out = ElementOutput::default();
            evaluate(&two, &req, &mut ws, &mut alpha, &mut out).unwrap();
            (out.f, out.energy.to_bits(), out.h, alpha)
        };
        let plain = run(None);
        assert_eq!(plain, run(Some(&two)));
        assert_eq!(plain, run(Some(&one)));
    }
}
