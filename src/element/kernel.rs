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
}

impl Workspace {
    pub fn new(max_points: usize) -> Self {
        Workspace { eps: vec![[0.0; 6]; max_points], stress0: vec![[0.0; 6]; max_points] }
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

/// The kernel failed: a non-finite value appeared or the EAS block is not positive definite.
#[derive(Clone, Debug, PartialEq)]
pub enum KernelError {
    NonFinite,
    EasSingular,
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
/// `alpha` receives the converged EAS parameters of each layer.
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
    out.f = [0.0; 24];
    out.energy = 0.0;
    if want_h {
        for row in out.h.iter_mut() {
            *row = [0.0; 24];
        }
    }
    if ws.eps.len() < er.points.len() {
        *ws = Workspace::new(er.points.len());
    }
    let mut k8 = [[0.0; 8]; 8];
    let mut kz = [0.0; 4];
    let mut kans = [0.0; 4];
    let mut bt = [[0.0; 24]; 6];
    let mut bd = [[0.0; 24]; 6];
    let mut bc = [[0.0; 24]; 6];
    let mut cb = [[0.0; 24]; 6];
    let npl = er.points_per_layer;
    for l in 0..er.layers {
        let pts = &er.points[l * npl..(l + 1) * npl];
        let mut kaa = [[0.0; 5]; 5];
        let mut h0 = [0.0; 5];
        let mut kqa = [[0.0; 5]; 24];
        let mut haq = [[0.0; 24]; 5];
        for (ip, pt) in pts.iter().enumerate() {
            let gi = l * npl + ip;
            let (r, eps) = strain(&er.q0, &u, &pt.s, &pt.r0, pt.xi, pt.eta, &er.frames0, &fu, c, er.remedies.ans);
            b_matrix(q, pt, &r, &fr, er, &mut bt);
            let mut eff = eps;
            if let Some(frd) = &frd {
                let rd = [
                    super::reference::combine(&pt.s[0], qd),
                    super::reference::combine(&pt.s[1], qd),
                    super::reference::combine(&pt.s[2], qd),
                ];
                b_matrix(qd, pt, &rd, frd, er, &mut bd);
                for k in 0..6 {
                    let mut rate = 0.0;
                    for j in 0..8 {
                        rate += bt[k][3 * j] * qd[j][0] + bt[k][3 * j + 1] * qd[j][1] + bt[k][3 * j + 2] * qd[j][2];
                    }
                    eff[k] += ad * rate;
                }
            }
            let w = pt.w;
            let mut s0 = [0.0; 6];
            for a in 0..6 {
                s0[a] = (0..6).map(|b| pt.c_par[a][b] * eff[b]).sum();
            }
            for col in 0..24 {
                let mut v = 0.0;
                for a in 0..6 {
                    v += bt[a][col] * s0[a];
                }
                out.f[col] += w * v;
            }
            if er.remedies.eas {
                for a in 0..5 {
                    h0[a] += w * (0..6).map(|k| pt.cg_par[k][a] * eff[k]).sum::<f64>();
                    for b in 0..5 {
                        kaa[a][b] += w * pt.gcg[a][b];
                    }
                }
                for col in 0..24 {
                    for a in 0..5 {
                        let mut v = 0.0;
                        for k in 0..6 {
                            v += bt[k][col] * pt.cg_par[k][a];
                        }
                        kqa[col][a] += w * v;
                    }
                }
            }
            if want_h {
                for k in 0..6 {
                    for col in 0..24 {
                        bc[k][col] = if damped {
                            ck * bt[k][col] + ad * (ck * bd[k][col] + cd * bt[k][col])
                        } else {
                            ck * bt[k][col]
                        };
                    }
                }
                for a in 0..6 {
                    for col in 0..24 {
                        let mut v = 0.0;
                        for k in 0..6 {
                            v += pt.c_par[a][k] * bc[k][col];
                        }
                        cb[a][col] = w * v;
                    }
                }
                for i in 0..24 {
                    let hi = &mut out.h[i];
                    for a in 0..6 {
                        let bai = bt[a][i];
                        if bai == 0.0 {
                            continue;
                        }
                        let cba = &cb[a];
                        for j in 0..24 {
                            hi[j] += bai * cba[j];
                        }
                    }
                }
                if er.remedies.eas {
                    for a in 0..5 {
                        for col in 0..24 {
                            let mut v = 0.0;
                            for k in 0..6 {
                                v += pt.cg_par[k][a] * bc[k][col];
                            }
                            haq[a][col] += w * v;
                        }
                    }
                }
            }
            ws.eps[gi] = eps;
            ws.stress0[gi] = s0;
        }
        // Exact EAS solve: h0 + kaa alpha = 0.
        let mut al = [0.0; 5];
        if er.remedies.eas {
            let mut rhs = h0.map(|v| -v);
            if !cholesky_solve(&kaa, &mut rhs) {
                return Err(KernelError::EasSingular);
            }
            al = rhs;
            for col in 0..24 {
                out.f[col] += (0..5).map(|a| kqa[col][a] * al[a]).sum::<f64>();
            }
            if want_h {
                // H -= kqa kaa^-1 haq
                let mut x = [[0.0; 24]; 5];
                for col in 0..24 {
                    let mut v = [0.0; 5];
                    for a in 0..5 {
                        v[a] = haq[a][col];
                    }
                    cholesky_solve(&kaa, &mut v);
                    for a in 0..5 {
                        x[a][col] = v[a];
                    }
                }
                for i in 0..24 {
                    for a in 0..5 {
                        let kia = kqa[i][a];
                        if kia == 0.0 {
                            continue;
                        }
                        for j in 0..24 {
                            out.h[i][j] -= kia * x[a][j];
                        }
                    }
                }
            }
        }
        if l < alpha.len() {
            alpha[l] = al;
        }
        // Second pass: stresses with EAS, energy and geometric stiffness.
        for (ip, pt) in pts.iter().enumerate() {
            let gi = l * npl + ip;
            let eps = &ws.eps[gi];
            let mut st = ws.stress0[gi];
            let mut se = [0.0; 6];
            for a in 0..6 {
                let ga: f64 = (0..5).map(|b| pt.cg_par[a][b] * al[b]).sum();
                st[a] += ga;
                se[a] = (0..6).map(|b| pt.c_par[a][b] * eps[b]).sum::<f64>() + 2.0 * ga;
            }
            let mut e = 0.0;
            for a in 0..6 {
                e += eps[a] * se[a];
            }
            for a in 0..5 {
                for b in 0..5 {
                    e += al[a] * pt.gcg[a][b] * al[b];
                }
            }
            out.energy += 0.5 * pt.w * e;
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
