//! The element kernel: internal force, consistent tangent and strain energy of one element, with
//! ANS strains and per-layer EAS condensed exactly.
//!
//! Every parametric strain measure is a quadratic form of the nodal vectors,
//! `eps_c = q^T (A_c (x) I3) q / 2 - const`, so its derivative row is `(A_c q)` and its second
//! derivative `A_c (x) I3` is an 8x8 scalar matrix: the geometric stiffness costs 8x8 work.
//! With Saint-Venant-Kirchhoff and EAS interpolations fixed in the reference configuration the
//! EAS residual is linear in the 5 parameters of each layer, so they are solved exactly in every
//! evaluation (no inner iteration, no tolerance) and the condensed tangent is exact.

use super::reference::{ans_weights, strain, ElementRef, Frames, PointRef};
use super::shape::values;
use crate::math::*;

/// Per-element scratch owned by the model, reused across calls (no allocation in the hot loop).
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    eps: Vec<[f64; 6]>,
    stress0: Vec<[f64; 6]>,
    /// B-matrix of each point (kept between the two passes).
    b: Vec<[[f64; 24]; 6]>,
    /// Current derivatives r_xi, r_eta, r_zeta of each point (matrix-free force path).
    r: Vec<[V3; 3]>,
    /// Compute the strain energy (only when an output needs it).
    pub want_energy: bool,
}

impl Workspace {
    pub fn new(max_points: usize) -> Self {
        Workspace {
            eps: vec![[0.0; 6]; max_points],
            stress0: vec![[0.0; 6]; max_points],
            b: vec![[[0.0; 24]; 6]; max_points],
            r: vec![[[0.0; 3]; 3]; max_points],
            want_energy: true,
        }
    }
}

/// What one evaluation produces.
#[derive(Clone, Debug)]
pub struct ElementOutput {
    /// Internal generalized force (N, N m for gradient coordinates), ordered as the element vector.
    pub f: [f64; 24],
    /// `ck * df/dq + cd * df/dqdot` when requested.
    pub h: [[f64; 24]; 24],
    /// Elastic strain energy (J).
    pub energy: f64,
}

impl Default for ElementOutput {
    fn default() -> Self {
        ElementOutput { f: [0.0; 24], h: [[0.0; 24]; 24], energy: 0.0 }
    }
}

/// The kernel failed: a non-finite force or energy appeared (the state diverged). A singular
/// EAS block cannot occur here: it is inverted once at set-up (`GeometryError::EasSingular`).
#[derive(Clone, Debug, PartialEq)]
pub enum KernelError {
    NonFinite,
}

/// Parametric B-matrix (6 x 24) of field `q` at a point: row c holds d eps_c / d q.
fn b_matrix(q: &[V3; 8], pt: &PointRef, r: &[V3; 3], fr: &Frames, er: &ElementRef, b: &mut [[f64; 24]; 6]) {
    let s = &pt.s;
    for j in 0..8 {
        for d in 0..3 {
            let col = 3 * j + d;
            b[0][col] = s[0][j] * r[0][d];
            b[1][col] = s[1][j] * r[1][d];
            b[2][col] = s[0][j] * r[1][d] + s[1][j] * r[0][d];
        }
    }
    if er.remedies.ans {
        let c = er.thickness;
        let sv = values(pt.xi, pt.eta);
        let w = ans_weights(pt.xi, pt.eta);
        let a = &er.ans_s;
        for j in 0..8 {
            for d in 0..3 {
                let col = 3 * j + d;
                b[3][col] = if j % 2 == 1 { sv[j / 2] * 0.25 * c * c * q[j][d] } else { 0.0 };
                b[4][col] = w[0] * (a[0][0][j] * fr.rs[0][2][d] + a[0][2][j] * fr.rs[0][0][d])
                    + w[1] * (a[1][0][j] * fr.rs[1][2][d] + a[1][2][j] * fr.rs[1][0][d]);
                b[5][col] = w[2] * (a[2][1][j] * fr.rs[2][2][d] + a[2][2][j] * fr.rs[2][1][d])
                    + w[3] * (a[3][1][j] * fr.rs[3][2][d] + a[3][2][j] * fr.rs[3][1][d]);
            }
        }
    } else {
        for j in 0..8 {
            for d in 0..3 {
                let col = 3 * j + d;
                b[3][col] = s[2][j] * r[2][d];
                b[4][col] = s[0][j] * r[2][d] + s[2][j] * r[0][d];
                b[5][col] = s[1][j] * r[2][d] + s[2][j] * r[1][d];
            }
        }
    }
}

#[inline]
fn add_sym_outer(k: &mut [[f64; 8]; 8], a: &[f64; 8], b: &[f64; 8], w: f64) {
    for i in 0..8 {
        if a[i] == 0.0 && b[i] == 0.0 {
            continue;
        }
        for j in 0..8 {
            k[i][j] += w * (a[i] * b[j] + b[i] * a[j]);
        }
    }
}

/// Evaluates the element at nodal vectors `q` and velocities `qd`.
///
/// `ck`, `cd` weigh the stiffness and damping parts of `out.h` (only filled when `want_h`).
/// `alpha` receives the converged EAS parameters of each layer. Dispatches at run time to a
/// copy compiled for AVX2 + FMA when the CPU has them (same arithmetic, wider vectors).
#[allow(clippy::too_many_arguments)]
pub fn evaluate(
    er: &ElementRef,
    q: &[V3; 8],
    qd: &[V3; 8],
    ck: f64,
    cd: f64,
    want_h: bool,
    ws: &mut Workspace,
    alpha: &mut [[f64; 5]],
    out: &mut ElementOutput,
) -> Result<(), KernelError> {
    #[cfg(target_arch = "x86_64")]
    {
        if has_avx2_fma() {
            // SAFETY: the CPU supports the features the function was compiled for.
            return unsafe { evaluate_avx2(er, q, qd, ck, cd, want_h, ws, alpha, out) };
        }
    }
    evaluate_impl(er, q, qd, ck, cd, want_h, ws, alpha, out)
}

#[cfg(target_arch = "x86_64")]
fn has_avx2_fma() -> bool {
    static FEATURES: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *FEATURES.get_or_init(|| is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"))
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn evaluate_avx2(
    er: &ElementRef,
    q: &[V3; 8],
    qd: &[V3; 8],
    ck: f64,
    cd: f64,
    want_h: bool,
    ws: &mut Workspace,
    alpha: &mut [[f64; 5]],
    out: &mut ElementOutput,
) -> Result<(), KernelError> {
    evaluate_impl(er, q, qd, ck, cd, want_h, ws, alpha, out)
}

/// `h[i][j] += f * sum_a x[a][i] y[a][j]` (the 24x24 product of two 6x24 matrices).
#[inline(always)]
fn add_at_b(h: &mut [[f64; 24]; 24], x: &[[f64; 24]; 6], y: &[[f64; 24]; 6], f: f64) {
    for i in 0..24 {
        let xi = [x[0][i] * f, x[1][i] * f, x[2][i] * f, x[3][i] * f, x[4][i] * f, x[5][i] * f];
        let hi = &mut h[i];
        for j in 0..24 {
            hi[j] += xi[0] * y[0][j]
                + xi[1] * y[1][j]
                + xi[2] * y[2][j]
                + xi[3] * y[3][j]
                + xi[4] * y[4][j]
                + xi[5] * y[5][j];
        }
    }
}

/// `out = w c b` for a 6x6 `c` and a 6x24 `b`.
#[inline(always)]
fn c_times_b(c: &[[f64; 6]; 6], b: &[[f64; 24]; 6], w: f64, out: &mut [[f64; 24]; 6]) {
    for a in 0..6 {
        let ca = [c[a][0] * w, c[a][1] * w, c[a][2] * w, c[a][3] * w, c[a][4] * w, c[a][5] * w];
        for j in 0..24 {
            out[a][j] = ca[0] * b[0][j]
                + ca[1] * b[1][j]
                + ca[2] * b[2][j]
                + ca[3] * b[3][j]
                + ca[4] * b[4][j]
                + ca[5] * b[5][j];
        }
    }
}

/// `g[k][j] += w sum_a cg[a][k] b[a][j]` (5x24).
#[inline(always)]
fn add_cgt_b(g: &mut [[f64; 24]; 5], cg: &[[f64; 5]; 6], b: &[[f64; 24]; 6], w: f64) {
    for k in 0..5 {
        let ck = [cg[0][k] * w, cg[1][k] * w, cg[2][k] * w, cg[3][k] * w, cg[4][k] * w, cg[5][k] * w];
        for j in 0..24 {
            g[k][j] += ck[0] * b[0][j]
                + ck[1] * b[1][j]
                + ck[2] * b[2][j]
                + ck[3] * b[3][j]
                + ck[4] * b[4][j]
                + ck[5] * b[5][j];
        }
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn evaluate_impl(
    er: &ElementRef,
    q: &[V3; 8],
    qd: &[V3; 8],
    ck: f64,
    cd: f64,
    want_h: bool,
    ws: &mut Workspace,
    alpha: &mut [[f64; 5]],
    out: &mut ElementOutput,
) -> Result<(), KernelError> {
    let c = er.thickness;
    let ad = er.damping;
    let damped = ad != 0.0;
    let fr = Frames::new(q, &er.ans_s);
    let mut u = [[0.0; 3]; 8];
    for j in 0..8 {
        u[j] = sub(&q[j], &er.q0[j]);
    }
    let fu = Frames::new(&u, &er.ans_s);
    let frd = if damped { Some(Frames::new(qd, &er.ans_s)) } else { None };
    let ans = er.remedies.ans;
    out.f = [0.0; 24];
    out.energy = 0.0;
    if want_h {
        for row in out.h.iter_mut() {
            *row = [0.0; 24];
        }
    }
    if ws.eps.len() < er.points.len() {
        let we = ws.want_energy;
        *ws = Workspace::new(er.points.len());
        ws.want_energy = we;
    }
    let want_energy = ws.want_energy;
    let mut k8 = [[0.0; 8]; 8];
    let mut kz = [0.0; 4];
    let mut kans = [0.0; 4];
    // ANS stress resultants for the force: corners (thickness) and shear sampling points
    let mut fz = [0.0; 4];
    let mut fans = [0.0; 4];
    let mut bd = [[0.0; 24]; 6];
    let mut cbt = [[0.0; 24]; 6];
    // weight of the symmetric material part B^T C B: stiffness plus the damping-rate part
    let fsym = ck + cd * ad;
    let npl = er.points_per_layer;
    let eas = er.remedies.eas;
    for l in 0..er.layers {
        let pts = &er.points[l * npl..(l + 1) * npl];
        let kinv = &er.eas_inv[l];
        let mut h0 = [0.0; 5];
        // G1 = sum w (T^T C G)^T B, G2 = the same with the velocity B (damped tangent)
        let mut g1 = [[0.0; 24]; 5];
        let mut g2 = [[0.0; 24]; 5];
        for (ip, pt) in pts.iter().enumerate() {
            let gi = l * npl + ip;
            let (r, eps) = strain(&er.q0, &u, &pt.s, &pt.r0, pt.xi, pt.eta, &er.frames0, &fu, c, ans);
            if want_h {
                b_matrix(q, pt, &r, &fr, er, &mut ws.b[gi]);
            }
            ws.r[gi] = r;
            let mut eff = eps;
            if let Some(frd) = &frd {
                // strain rates d(eps)/dt = B(q) qd, written out
                let rd = [
                    super::reference::combine(&pt.s[0], qd),
                    super::reference::combine(&pt.s[1], qd),
                    super::reference::combine(&pt.s[2], qd),
                ];
                let mut rate = [
                    dot(&r[0], &rd[0]),
                    dot(&r[1], &rd[1]),
                    dot(&r[0], &rd[1]) + dot(&rd[0], &r[1]),
                    dot(&r[2], &rd[2]),
                    dot(&r[0], &rd[2]) + dot(&rd[0], &r[2]),
                    dot(&r[1], &rd[2]) + dot(&rd[1], &r[2]),
                ];
                if ans {
                    let sv = values(pt.xi, pt.eta);
                    let aw = ans_weights(pt.xi, pt.eta);
                    rate[3] = (0..4).map(|k| sv[k] * 0.25 * c * c * dot(&q[2 * k + 1], &qd[2 * k + 1])).sum();
                    let g = |p: usize, m: usize| dot(&fr.rs[p][m], &frd.rs[p][2]) + dot(&frd.rs[p][m], &fr.rs[p][2]);
                    rate[4] = aw[0] * g(0, 0) + aw[1] * g(1, 0);
                    rate[5] = aw[2] * g(2, 1) + aw[3] * g(3, 1);
                }
                for k in 0..6 {
                    eff[k] += ad * rate[k];
                }
            }
            let w = pt.w;
            let mut s0 = [0.0; 6];
            for a in 0..6 {
                s0[a] = (0..6).map(|b| pt.c_par[a][b] * eff[b]).sum();
            }
            if eas {
                for a in 0..5 {
                    h0[a] += w * (0..6).map(|k| pt.cg_par[k][a] * eff[k]).sum::<f64>();
                }
            }
            if want_h {
                let bt = &ws.b[gi];
                c_times_b(&pt.c_par, bt, w, &mut cbt);
                add_at_b(&mut out.h, bt, &cbt, fsym);
                if eas {
                    add_cgt_b(&mut g1, &pt.cg_par, bt, w);
                }
                if let (true, Some(frd)) = (damped, &frd) {
                    let rd = [
                        super::reference::combine(&pt.s[0], qd),
                        super::reference::combine(&pt.s[1], qd),
                        super::reference::combine(&pt.s[2], qd),
                    ];
                    b_matrix(qd, pt, &rd, frd, er, &mut bd);
                    // d(damping stress)/dq through B(q) qd: B^T C B(qd)
                    add_at_b(&mut out.h, &cbt, &bd, ck * ad);
                    if eas {
                        add_cgt_b(&mut g2, &pt.cg_par, &bd, w);
                    }
                }
            }
            ws.eps[gi] = eps;
            ws.stress0[gi] = s0;
        }
        // Exact EAS solve: h0 + kaa alpha = 0.
        let mut al = [0.0; 5];
        if eas {
            for a in 0..5 {
                al[a] = -(0..5).map(|b| kinv[a][b] * h0[b]).sum::<f64>();
            }
            if want_h {
                // H -= G1^T kaa^-1 (fsym G1 + ck ad G2)
                let mut x = [[0.0; 24]; 5];
                for col in 0..24 {
                    let mut v = [0.0; 5];
                    for a in 0..5 {
                        v[a] = fsym * g1[a][col] + if damped { ck * ad * g2[a][col] } else { 0.0 };
                    }
                    for a in 0..5 {
                        x[a][col] = (0..5).map(|b| kinv[a][b] * v[b]).sum();
                    }
                }
                for i in 0..24 {
                    let gi = [g1[0][i], g1[1][i], g1[2][i], g1[3][i], g1[4][i]];
                    let hi = &mut out.h[i];
                    for j in 0..24 {
                        hi[j] -=
                            gi[0] * x[0][j] + gi[1] * x[1][j] + gi[2] * x[2][j] + gi[3] * x[3][j] + gi[4] * x[4][j];
                    }
                }
            }
        }
        if l < alpha.len() {
            alpha[l] = al;
        }
        // Second pass: stresses with EAS, force, energy and geometric stiffness.
        for (ip, pt) in pts.iter().enumerate() {
            let gi = l * npl + ip;
            let eps = &ws.eps[gi];
            let mut st = ws.stress0[gi];
            let mut ga = [0.0; 6];
            for a in 0..6 {
                ga[a] = (0..5).map(|b| pt.cg_par[a][b] * al[b]).sum();
                st[a] += ga[a];
            }
            let w = pt.w;
            let r = &ws.r[gi];
            let sw = [st[0] * w, st[1] * w, st[2] * w, st[3] * w, st[4] * w, st[5] * w];
            // f_j = sum_c S_c d(eps_c)/dq_j, the compatible parts per point
            {
                let s = &pt.s;
                for j in 0..8 {
                    let (ax, ae, az) = (s[0][j], s[1][j], s[2][j]);
                    let mut cx = sw[0] * ax + sw[2] * ae;
                    let mut ce = sw[1] * ae + sw[2] * ax;
                    let mut cz = 0.0;
                    if !ans {
                        cx += sw[4] * az;
                        ce += sw[5] * az;
                        cz = sw[3] * az + sw[4] * ax + sw[5] * ae;
                    }
                    for d in 0..3 {
                        out.f[3 * j + d] += cx * r[0][d] + ce * r[1][d] + cz * r[2][d];
                    }
                }
            }
            if ans {
                let sv = values(pt.xi, pt.eta);
                let aw = ans_weights(pt.xi, pt.eta);
                for k in 0..4 {
                    fz[k] += sw[3] * sv[k];
                }
                fans[0] += sw[4] * aw[0];
                fans[1] += sw[4] * aw[1];
                fans[2] += sw[5] * aw[2];
                fans[3] += sw[5] * aw[3];
            }
            if want_energy {
                let mut e = 0.0;
                for a in 0..6 {
                    let se = (0..6).map(|b| pt.c_par[a][b] * eps[b]).sum::<f64>() + 2.0 * ga[a];
                    e += eps[a] * se;
                }
                for a in 0..5 {
                    for b in 0..5 {
                        e += al[a] * pt.gcg[a][b] * al[b];
                    }
                }
                out.energy += 0.5 * w * e;
            }
            if want_h {
                let w = pt.w * ck;
                let s = &pt.s;
                // compatible in-plane parts: A0 = s_xi s_xi^T, A1 = s_eta s_eta^T, A2 = sym
                add_sym_outer(&mut k8, &s[0], &s[0], 0.5 * w * st[0]);
                add_sym_outer(&mut k8, &s[1], &s[1], 0.5 * w * st[1]);
                add_sym_outer(&mut k8, &s[0], &s[1], w * st[2]);
                if er.remedies.ans {
                    let sv = values(pt.xi, pt.eta);
                    let aw = ans_weights(pt.xi, pt.eta);
                    for k in 0..4 {
                        kz[k] += w * st[3] * sv[k];
                    }
                    kans[0] += w * st[4] * aw[0];
                    kans[1] += w * st[4] * aw[1];
                    kans[2] += w * st[5] * aw[2];
                    kans[3] += w * st[5] * aw[3];
                } else {
                    add_sym_outer(&mut k8, &s[2], &s[2], 0.5 * w * st[3]);
                    add_sym_outer(&mut k8, &s[0], &s[2], w * st[4]);
                    add_sym_outer(&mut k8, &s[1], &s[2], w * st[5]);
                }
            }
        }
    }
    if ans {
        // ANS parts of the force, once per element
        let a = &er.ans_s;
        for k in 0..4 {
            let f = fz[k] * 0.25 * c * c;
            for d in 0..3 {
                out.f[3 * (2 * k + 1) + d] += f * q[2 * k + 1][d];
            }
        }
        for (p, m) in [(0usize, 0usize), (1, 0), (2, 1), (3, 1)] {
            let f = fans[p];
            for j in 0..8 {
                let (am, az) = (a[p][m][j], a[p][2][j]);
                if am == 0.0 && az == 0.0 {
                    continue;
                }
                for d in 0..3 {
                    out.f[3 * j + d] += f * (am * fr.rs[p][2][d] + az * fr.rs[p][m][d]);
                }
            }
        }
    }
    if want_h {
        if er.remedies.ans {
            let a = &er.ans_s;
            for k in 0..4 {
                k8[2 * k + 1][2 * k + 1] += kz[k] * 0.25 * c * c;
            }
            add_sym_outer(&mut k8, &a[0][0], &a[0][2], kans[0]);
            add_sym_outer(&mut k8, &a[1][0], &a[1][2], kans[1]);
            add_sym_outer(&mut k8, &a[2][1], &a[2][2], kans[2]);
            add_sym_outer(&mut k8, &a[3][1], &a[3][2], kans[3]);
        }
        for i in 0..8 {
            for j in 0..8 {
                let v = k8[i][j];
                for d in 0..3 {
                    out.h[3 * i + d][3 * j + d] += v;
                }
            }
        }
    }
    if !out.f.iter().all(|v| v.is_finite()) || !out.energy.is_finite() {
        return Err(KernelError::NonFinite);
    }
    Ok(())
}
