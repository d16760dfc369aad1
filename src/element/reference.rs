//! Reference configuration data of one element, computed once at set-up: quadrature points with
//! their volume weights, the parametric-to-fiber strain transformation folded into the
//! constitutive matrix, the EAS interpolation, ANS sampling data, the consistent mass and the
//! gravity weights.

use super::factors::{NotPositiveDefinite, PointStiffness, TangentFactors};
use super::shape::{coefficient_vectors, derivatives, gauss, position_vector, values};
use crate::math::*;
use crate::section::Section;

/// Quadrature orders: Gauss points per in-plane direction and per layer through the thickness.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quadrature {
    pub in_plane: usize,
    pub thickness: usize,
}

impl Default for Quadrature {
    fn default() -> Self {
        Quadrature { in_plane: 2, thickness: 2 }
    }
}

/// Switches for the locking remedies (both on for the element as designed; off only to study
/// locking).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Remedies {
    pub ans: bool,
    pub eas: bool,
}

impl Default for Remedies {
    fn default() -> Self {
        Remedies { ans: true, eas: true }
    }
}

/// Data of one quadrature point.
#[derive(Clone, Debug)]
pub struct PointRef {
    /// Coefficient vectors s_xi, s_eta, s_zeta (see `shape::coefficient_vectors`).
    pub s: [[f64; 8]; 3],
    /// Gauss weight times det J0 (m^3).
    pub w: f64,
    /// Constitutive matrix acting on parametric engineering strains: T^T C T (Pa).
    pub c_par: [[f64; 6]; 6],
    /// EAS coupling T^T C G (6x5).
    pub cg_par: [[f64; 5]; 6],
    /// EAS block G^T C G (5x5).
    pub gcg: [[f64; 5]; 5],
    /// Reference derivatives X_xi, X_eta, X_zeta at the point.
    pub r0: [V3; 3],
    /// Shape values S_k(xi, eta): the weights of the corner thickness strains (ANS).
    pub sv: [f64; 4],
    /// ANS shear interpolation weights `ans_weights(xi, eta)`.
    pub aw: [f64; 4],
    /// Thickness coordinate zeta of the point in the whole laminate (-1 to 1): the weight of
    /// the gradient parts of its in-plane position's derivatives (`PlanePosition`).
    pub zeta: f64,
}

impl PointRef {
    /// The point's data that the tangent's factors are made of.
    pub(crate) fn stiffness(&self) -> PointStiffness<'_> {
        PointStiffness { w: self.w, c: &self.c_par, cg: &self.cg_par, sv: &self.sv, aw: &self.aw }
    }
}

/// The in-plane shape data of one in-plane quadrature position, shared by the points of every
/// ply there. The derivatives of a nodal field `x` at (xi, eta, zeta) are
/// `x_xi = sum_k dS_k/dxi (x_2k + zeta h x_2k+1)`, `x_eta` likewise and
/// `x_zeta = sum_k S_k h x_2k+1` (h = c/2): five parts per position ([`PlanePosition::parts`]),
/// each point combining them with its zeta ([`point_derivatives`]), where the coefficient vectors
/// of the point cost 72 multiply-adds. The internal force is the transpose: each point adds its
/// stress terms to the five parts, spread over the nodes once per position
/// ([`PlanePosition::add_transposed`]).
#[derive(Clone, Debug, PartialEq)]
pub struct PlanePosition {
    /// Over the corners k: dS_k/dxi, h dS_k/dxi, dS_k/deta, h dS_k/deta, h S_k (h in m).
    pub rows: [[f64; 4]; 5],
}

/// Which nodal vector of corner k row `m` of [`PlanePosition::rows`] multiplies: the position
/// `2k` (0) or the gradient `2k + 1` (1).
const PART_NODE: [usize; 5] = [0, 1, 0, 1, 1];

impl PlanePosition {
    /// The position (xi, eta) of an element of total thickness `c` (m).
    pub fn new(xi: f64, eta: f64, c: f64) -> Self {
        let (s, (dx, de)) = (values(xi, eta), derivatives(xi, eta));
        let h = 0.5 * c;
        PlanePosition { rows: [dx, array_of(|k| h * dx[k]), de, array_of(|k| h * de[k]), array_of(|k| h * s[k])] }
    }

    /// The five parts of the derivatives of `x` here: `x_xi = p[0] + zeta p[1]`,
    /// `x_eta = p[2] + zeta p[3]`, `x_zeta = p[4]`.
    #[inline(always)]
    pub fn parts(&self, x: &[V3; 8]) -> [V3; 5] {
        array_of(|m| {
            let (row, node) = (&self.rows[m], PART_NODE[m]);
            array_of(|d| {
                (row[0] * x[node][d] + row[1] * x[2 + node][d]) + (row[2] * x[4 + node][d] + row[3] * x[6 + node][d])
            })
        })
    }

    /// `f += sum_m rows[m] (x) t[m]` over the nodal vectors: the transpose of [`Self::parts`].
    #[inline(always)]
    pub fn add_transposed(&self, t: &[V3; 5], f: &mut [f64; 24]) {
        for k in 0..4 {
            for d in 0..3 {
                let r = &self.rows;
                f[6 * k + d] += r[0][k] * t[0][d] + r[2][k] * t[2][d];
                f[6 * k + 3 + d] += r[1][k] * t[1][d] + r[3][k] * t[3][d] + r[4][k] * t[4][d];
            }
        }
    }
}

/// A point's derivatives x_xi, x_eta, x_zeta from its in-plane position's parts and its `zeta`.
#[inline(always)]
pub fn point_derivatives(p: &[V3; 5], zeta: f64) -> [V3; 3] {
    [array_of(|d| p[0][d] + zeta * p[1][d]), array_of(|d| p[2][d] + zeta * p[3][d]), p[4]]
}

/// Reference data of one element.
#[derive(Clone, Debug)]
pub struct ElementRef {
    /// Total thickness c (m).
    pub thickness: f64,
    /// Quadrature points, layer after layer.
    pub points: Vec<PointRef>,
    /// Number of points per layer.
    pub points_per_layer: usize,
    /// Number of in-plane points (`in_plane^2`); a layer's points are ordered thickness
    /// position first, so point `i` lies at in-plane position `i % points_in_plane`.
    pub points_in_plane: usize,
    /// The in-plane positions' shape data (`points_in_plane` of them, in the points' order).
    pub plane: Vec<PlanePosition>,
    /// Number of layers (each has its own 5 EAS parameters).
    pub layers: usize,
    /// Kelvin-Voigt coefficient (s).
    pub damping: f64,
    /// ANS shear sampling points: coefficient vectors at (0,-1), (0,1) for gamma_xz and
    /// (-1,0), (1,0) for gamma_yz (mid-surface).
    pub ans_s: [[[f64; 8]; 3]; 4],
    /// The coefficients of `ans_s` that are not zero, transposed ([`transpose_ans`], for
    /// [`Frames::new`]).
    pub ans_t: [[f64; 8]; 4],
    pub remedies: Remedies,
    /// Reference nodal vectors.
    pub q0: [V3; 8],
    /// Reference derivatives at the ANS sampling points.
    pub frames0: Frames,
    /// Inverse of each layer's EAS block sum_p w G^T C G (constant: reference quantities only).
    pub eas_inv: Vec<[[f64; 5]; 5]>,
    /// The material part of the tangent in factored form (see [`super::factors`]).
    pub factors: TangentFactors,
    /// Consistent mass in Kronecker form: M = mass8 (x) I3 (kg).
    pub mass8: [[f64; 8]; 8],
    /// Generalized weight: gravity force = weight8[j] * g on nodal vector j (kg).
    pub weight8: [f64; 8],
    /// Reference mass (kg).
    pub mass: f64,
}

/// Why an element's reference geometry is unusable.
#[derive(Clone, Debug, PartialEq)]
pub enum GeometryError {
    /// det J0 <= 0 somewhere (inverted, degenerate or zero-area element).
    NonPositiveJacobian { xi: f64, eta: f64, zeta: f64, det: f64 },
    /// The EAS block is not positive definite (degenerate geometry or material).
    EasSingular,
    /// The in-plane block of a ply's stiffness is not positive definite at a point
    /// (degenerate geometry or material).
    StiffnessNotPositiveDefinite,
}

impl std::fmt::Display for GeometryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GeometryError::NonPositiveJacobian { xi, eta, zeta, det } => write!(
                f,
                "det J0 = {det:.3e} <= 0 at (xi, eta, zeta) = ({xi:.3}, {eta:.3}, {zeta:.3}): the \
                 element is inverted, degenerate or its nodes are not counter-clockwise about D"
            ),
            GeometryError::EasSingular => write!(f, "the EAS block of the element is singular (degenerate element)"),
            GeometryError::StiffnessNotPositiveDefinite => write!(
                f,
                "the in-plane stiffness of a ply is not positive definite at a quadrature point \
                 (degenerate element or material)"
            ),
        }
    }
}

/// Index pairs (m, n) of the strain components [xx, yy, xy, zz, xz, yz].
pub const PAIRS: [(usize, usize); 6] = [(0, 0), (1, 1), (0, 1), (2, 2), (0, 2), (1, 2)];

/// Raw parametric strain measures of a nodal field (before subtracting the reference):
/// compatible in-plane terms at the point, ANS terms from the sampling points and corners.
#[derive(Clone, Debug)]
pub struct Frames {
    /// At the 4 ANS shear sampling points p: the derivative along the sample's direction
    /// (r_xi at p = 0, 1; r_eta at p = 2, 3) and r_zeta, the two the ANS shear strain uses.
    pub rs: [[V3; 2]; 4],
}

/// `ans_t[k][p] = ans_s[p][m_p][2k]` (m_p: xi at samples 0, 1, eta at 2, 3) and
/// `ans_t[k][4 + p] = ans_s[p][2][2k + 1]`: the coefficients of the sampling points that are not
/// zero (on the mid-surface, r_xi and r_eta take only the positions, r_zeta only the gradients).
pub fn transpose_ans(ans_s: &[[[f64; 8]; 3]; 4]) -> [[f64; 8]; 4] {
    array_of(|k| array_of(|i| if i < 4 { ans_s[i][i / 2][2 * k] } else { ans_s[i - 4][2][2 * k + 1] }))
}

impl Frames {
    /// The sampling-point derivatives of the field `q` from the transposed coefficients
    /// (`ElementRef::ans_t`): per component, the 8 derivatives as 4-long columns times the 8
    /// nodal values; inlined so that it is compiled with the caller's SIMD features.
    #[inline(always)]
    pub fn new(q: &[V3; 8], ans_t: &[[f64; 8]; 4]) -> Self {
        let mut o = [[0.0; 8]; 3];
        for (k, t) in ans_t.iter().enumerate() {
            for c in 0..3 {
                let (a, b) = (q[2 * k][c], q[2 * k + 1][c]);
                for i in 0..4 {
                    o[c][i] += t[i] * a;
                    o[c][4 + i] += t[4 + i] * b;
                }
            }
        }
        Frames { rs: array_of(|p| [array_of(|c| o[c][p]), array_of(|c| o[c][4 + p])]) }
    }

    /// The derivatives of the sum of the two fields (the derivatives are linear in the field).
    #[inline(always)]
    pub fn plus(&self, other: &Frames) -> Frames {
        Frames { rs: array_of(|p| array_of(|m| add(&self.rs[p][m], &other.rs[p][m]))) }
    }
}

/// `sum_j s[j] q_j`.
#[inline]
pub fn combine(s: &[f64; 8], q: &[V3; 8]) -> V3 {
    let mut r = [0.0; 3];
    for j in 0..8 {
        r[0] += s[j] * q[j][0];
        r[1] += s[j] * q[j][1];
        r[2] += s[j] * q[j][2];
    }
    r
}

/// ANS interpolation weights at (xi, eta): for gamma_xz the two samples (0,-1), (0,1) linear in
/// eta; for gamma_yz the samples (-1,0), (1,0) linear in xi.
#[inline]
pub fn ans_weights(xi: f64, eta: f64) -> [f64; 4] {
    [0.5 * (1.0 - eta), 0.5 * (1.0 + eta), 0.5 * (1.0 - xi), 0.5 * (1.0 + xi)]
}

/// `a.b + b.a`-style symmetric difference `r_m.r_n - R_m.R_n` from reference vectors and
/// displacement derivatives, without cancellation: `R_m.u_n + u_m.R_n + u_m.u_n`.
#[inline]
fn dprod(rm: &V3, um: &V3, rn: &V3, un: &V3) -> f64 {
    dot(rm, un) + dot(um, rn) + dot(um, un)
}

/// The ANS strain samples of an element: the parametric thickness strain at the 4 corners and
/// the transverse shears at the 4 sampling points, reference subtracted without cancellation.
/// Every point's ANS strains interpolate these (`strain`), so they are computed once per
/// element and field, not once per point.
#[derive(Clone, Copy, Debug)]
pub(crate) struct AnsSamples {
    /// `c^2/8 (D_k.D_k - D0_k.D0_k)` at corner k (weights `PointRef::sv`).
    pub zz: [f64; 4],
    /// `r_xi.r_zeta - R_xi.R_zeta` at samples 0, 1 and `r_eta.r_zeta - ..` at 2, 3
    /// (weights `PointRef::aw`).
    pub shear: [f64; 4],
}

impl AnsSamples {
    /// From the reference nodal vectors `q0`, the displacements `u` and the derivatives of both
    /// at the sampling points (`f0`, `fu`); `c` is the total thickness.
    pub fn new(q0: &[V3; 8], u: &[V3; 8], f0: &Frames, fu: &Frames, c: f64) -> Self {
        let h2 = 0.125 * c * c;
        let mut zz = [0.0; 4];
        for k in 0..4 {
            zz[k] = h2 * dprod(&q0[2 * k + 1], &u[2 * k + 1], &q0[2 * k + 1], &u[2 * k + 1]);
        }
        let g = |p: usize| dprod(&f0.rs[p][0], &fu.rs[p][0], &f0.rs[p][1], &fu.rs[p][1]);
        AnsSamples { zz, shear: array_of(g) }
    }
}

/// Parametric engineering strains at point `pt` (reference subtracted analytically):
/// [xx, yy, xy, zz, xz, yz], compatible in-plane terms at the point, the ANS terms interpolated
/// from the element's samples `ans` (compatible when `None`). `u` are the nodal displacement
/// vectors. Returns the current derivatives r_xi, r_eta, r_zeta at the point too.
#[inline(always)]
pub(crate) fn strain(u: &[V3; 8], pt: &PointRef, ans: Option<&AnsSamples>) -> ([V3; 3], [f64; 6]) {
    let s = &pt.s;
    strain_of(&[combine(&s[0], u), combine(&s[1], u), combine(&s[2], u)], pt, ans)
}

/// [`strain`] from the displacement derivatives `du` at the point (u_xi, u_eta, u_zeta).
#[inline(always)]
pub(crate) fn strain_of(du: &[V3; 3], pt: &PointRef, ans: Option<&AnsSamples>) -> ([V3; 3], [f64; 6]) {
    let r0 = &pt.r0;
    let r = [add(&r0[0], &du[0]), add(&r0[1], &du[1]), add(&r0[2], &du[2])];
    let mut e = [
        0.5 * dprod(&r0[0], &du[0], &r0[0], &du[0]),
        0.5 * dprod(&r0[1], &du[1], &r0[1], &du[1]),
        dprod(&r0[0], &du[0], &r0[1], &du[1]),
        0.0,
        0.0,
        0.0,
    ];
    if let Some(a) = ans {
        let (sv, w) = (&pt.sv, &pt.aw);
        e[3] = sv[0] * a.zz[0] + sv[1] * a.zz[1] + sv[2] * a.zz[2] + sv[3] * a.zz[3];
        e[4] = w[0] * a.shear[0] + w[1] * a.shear[1];
        e[5] = w[2] * a.shear[2] + w[3] * a.shear[3];
    } else {
        e[3] = 0.5 * dprod(&r0[2], &du[2], &r0[2], &du[2]);
        e[4] = dprod(&r0[0], &du[0], &r0[2], &du[2]);
        e[5] = dprod(&r0[1], &du[1], &r0[2], &du[2]);
    }
    (r, e)
}

/// 6x6 transformation of parametric engineering strains to engineering strains in the
/// orthonormal frame `qf` (columns), given the contravariant basis `gc` (rows of J0^-1).
fn strain_transform(gc: &M3, qf: &[V3; 3]) -> [[f64; 6]; 6] {
    let mut beta = [[0.0; 3]; 3];
    for m in 0..3 {
        for a in 0..3 {
            beta[m][a] = dot(&gc[m], &qf[a]);
        }
    }
    let mut t = [[0.0; 6]; 6];
    for (a, &(p, q)) in PAIRS.iter().enumerate() {
        let fa = if p == q { 1.0 } else { 2.0 };
        for (cidx, &(m, n)) in PAIRS.iter().enumerate() {
            t[a][cidx] = fa
                * if m == n {
                    beta[m][p] * beta[m][q]
                } else {
                    0.5 * (beta[m][p] * beta[n][q] + beta[n][p] * beta[m][q])
                };
        }
    }
    t
}

/// Reference Jacobian columns [X_xi, X_eta, X_zeta] at a point.
fn jacobian(q0: &[V3; 8], xi: f64, eta: f64, zeta: f64, c: f64) -> (M3, [[f64; 8]; 3]) {
    let s = coefficient_vectors(xi, eta, zeta, c);
    ([combine(&s[0], q0), combine(&s[1], q0), combine(&s[2], q0)], s)
}

/// Fiber frame of a ply with angle `theta` at a point with Jacobian columns `j`.
fn fiber_frame(j: &M3, theta: f64) -> [V3; 3] {
    let a1 = normalize(&j[0]);
    let a3 = normalize(&cross(&j[0], &j[1]));
    let a2 = cross(&a3, &a1);
    let (s, c) = theta.sin_cos();
    [add(&scale(&a1, c), &scale(&a2, s)), add(&scale(&a1, -s), &scale(&a2, c)), a3]
}

/// What the quadrature points of one ply share: its stiffness (fibre frame), the EAS
/// transformation at the element centre and the centre's Jacobian determinant.
pub(crate) struct PlyFrame {
    pub cmat: [[f64; 6]; 6],
    t0: [[f64; 6]; 6],
    detc: f64,
    angle: f64,
}

/// The reference transformations at one point of a ply: what turns the parametric strains and
/// the EAS parameters into engineering strains in the ply's fibre frame.
pub(crate) struct PointTransforms {
    /// Jacobian columns X_xi, X_eta, X_zeta.
    pub j: M3,
    /// Coefficient vectors s_xi, s_eta, s_zeta.
    pub s: [[f64; 8]; 3],
    /// det J0.
    pub det: f64,
    /// Parametric to fibre-frame engineering strains (6x6).
    pub t: [[f64; 6]; 6],
    /// EAS modes in the fibre frame (6x5).
    pub g: [[f64; 5]; 6],
}

impl PlyFrame {
    pub(crate) fn new(q0: &[V3; 8], c: f64, layer: &crate::section::Layer) -> Result<PlyFrame, GeometryError> {
        // Element-centre transformation for EAS, at the laminate's mid-surface (zeta = 0) with
        // this layer's ply angle.
        let (jc, _) = jacobian(q0, 0.0, 0.0, 0.0, c);
        let detc = det3_cols(&jc);
        let gcc =
            inv3_cols(&jc).ok_or(GeometryError::NonPositiveJacobian { xi: 0.0, eta: 0.0, zeta: 0.0, det: detc })?;
        let t0 = strain_transform(&gcc, &fiber_frame(&jc, layer.angle));
        Ok(PlyFrame { cmat: layer.material.stiffness_matrix(), t0, detc, angle: layer.angle })
    }

    /// The data of the quadrature point (xi, eta, zeta) with quadrature weight `wq` (without
    /// the Jacobian determinant).
    fn point(
        &self,
        q0: &[V3; 8],
        c: f64,
        (xi, eta, zeta): (f64, f64, f64),
        wq: f64,
    ) -> Result<PointRef, GeometryError> {
        let PointTransforms { j, s, det, t, g } = self.transforms(q0, c, (xi, eta, zeta))?;
        let cmat = &self.cmat;
        // c_par = T^T C T
        let mut ct = [[0.0; 6]; 6];
        for a in 0..6 {
            for b in 0..6 {
                ct[a][b] = (0..6).map(|k| cmat[a][k] * t[k][b]).sum();
            }
        }
        let mut c_par = [[0.0; 6]; 6];
        for a in 0..6 {
            for b in 0..6 {
                c_par[a][b] = (0..6).map(|k| t[k][a] * ct[k][b]).sum();
            }
        }
        let mut cg = [[0.0; 5]; 6];
        for a in 0..6 {
            for b in 0..5 {
                cg[a][b] = (0..6).map(|k| cmat[a][k] * g[k][b]).sum();
            }
        }
        let mut cg_par = [[0.0; 5]; 6];
        for a in 0..6 {
            for b in 0..5 {
                cg_par[a][b] = (0..6).map(|k| t[k][a] * cg[k][b]).sum();
            }
        }
        let mut gcg = [[0.0; 5]; 5];
        for a in 0..5 {
            for b in 0..5 {
                gcg[a][b] = (0..6).map(|k| g[k][a] * cg[k][b]).sum();
            }
        }
        Ok(PointRef { s, w: wq * det, c_par, cg_par, gcg, r0: j, sv: values(xi, eta), aw: ans_weights(xi, eta), zeta })
    }

    /// The Jacobian, the strain transformation and the EAS modes at (xi, eta, zeta).
    pub(crate) fn transforms(
        &self,
        q0: &[V3; 8],
        c: f64,
        (xi, eta, zeta): (f64, f64, f64),
    ) -> Result<PointTransforms, GeometryError> {
        let (j, s) = jacobian(q0, xi, eta, zeta, c);
        let det = det3_cols(&j);
        if det.is_nan() || det <= 0.0 || !det.is_finite() {
            return Err(GeometryError::NonPositiveJacobian { xi, eta, zeta, det });
        }
        let gc = inv3_cols(&j).ok_or(GeometryError::NonPositiveJacobian { xi, eta, zeta, det })?;
        let t = strain_transform(&gc, &fiber_frame(&j, self.angle));
        let g = self.eas_modes(xi, eta, zeta, det);
        Ok(PointTransforms { j, s, det, t, g })
    }

    /// EAS: G = detJc/detJ * T0 * M(xi, eta, zeta). zeta is the laminate's thickness
    /// coordinate, so the thickness modes of the layers together represent the linear
    /// through-thickness strain of bending (a layer-local zeta would lock a multi-ply laminate
    /// in bending).
    fn eas_modes(&self, xi: f64, eta: f64, zeta: f64, det: f64) -> [[f64; 5]; 6] {
        let mut mm = [[0.0; 5]; 6];
        mm[0][0] = xi;
        mm[1][1] = eta;
        mm[2][2] = xi;
        mm[2][3] = eta;
        mm[3][4] = zeta;
        let f = self.detc / det;
        let mut g = [[0.0; 5]; 6];
        for a in 0..6 {
            for b in 0..5 {
                g[a][b] = f * (0..6).map(|k| self.t0[a][k] * mm[k][b]).sum::<f64>();
            }
        }
        g
    }
}

/// The inverse EAS block of each layer (`npl` points per layer).
fn eas_inverses(points: &[PointRef], npl: usize, layers: usize) -> Result<Vec<[[f64; 5]; 5]>, GeometryError> {
    let mut eas_inv = Vec::with_capacity(layers);
    for l in 0..layers {
        let mut kaa = [[0.0; 5]; 5];
        for pt in &points[l * npl..(l + 1) * npl] {
            for a in 0..5 {
                for b in 0..5 {
                    kaa[a][b] += pt.w * pt.gcg[a][b];
                }
            }
        }
        let mut inv = [[0.0; 5]; 5];
        for col in 0..5 {
            let mut e = [0.0; 5];
            e[col] = 1.0;
            if !cholesky_solve(&kaa, &mut e) {
                return Err(GeometryError::EasSingular);
            }
            for row in 0..5 {
                inv[row][col] = e[row];
            }
        }
        eas_inv.push(inv);
    }
    Ok(eas_inv)
}

/// Consistent mass (8x8 per coordinate direction), gravity weights and total mass, with a
/// rule exact for the polynomial degree.
fn mass_data(q0: &[V3; 8], section: &Section, c: f64) -> ([[f64; 8]; 8], [f64; 8], f64) {
    let zr = section.zeta_ranges();
    let (mp, mw) = gauss(3);
    let mut mass8 = [[0.0; 8]; 8];
    let mut weight8 = [0.0; 8];
    let mut mass = 0.0;
    for (li, layer) in section.layers.iter().enumerate() {
        let (z0, z1) = zr[li];
        let (zmid, zhalf) = (0.5 * (z0 + z1), 0.5 * (z1 - z0));
        for (iz, zl) in mp.iter().enumerate() {
            let zeta = zmid + zhalf * zl;
            for (ie, eta) in mp.iter().enumerate() {
                for (ix, xi) in mp.iter().enumerate() {
                    let (j, _) = jacobian(q0, *xi, *eta, zeta, c);
                    let dv = mw[ix] * mw[ie] * mw[iz] * zhalf * det3_cols(&j);
                    let n = position_vector(*xi, *eta, zeta, c);
                    let rho = layer.material.rho;
                    mass += rho * dv;
                    for a in 0..8 {
                        weight8[a] += rho * dv * n[a];
                        for b in 0..8 {
                            mass8[a][b] += rho * dv * n[a] * n[b];
                        }
                    }
                }
            }
        }
    }
    (mass8, weight8, mass)
}

impl ElementRef {
    /// Builds the reference data from the nodal vectors `q0` (positions and gradients).
    pub fn new(q0: &[V3; 8], section: &Section, quad: Quadrature, remedies: Remedies) -> Result<Self, GeometryError> {
        let c = section.thickness();
        let zr = section.zeta_ranges();
        let (gp, gw) = gauss(quad.in_plane.clamp(1, 5));
        let (tp, tw) = gauss(quad.thickness.clamp(1, 5));
        let samples = [[0.0, -1.0], [0.0, 1.0], [-1.0, 0.0], [1.0, 0.0]];
        let mut ans_s = [[[0.0; 8]; 3]; 4];
        for (p, xe) in samples.iter().enumerate() {
            ans_s[p] = coefficient_vectors(xe[0], xe[1], 0.0, c);
        }
        let ans_t = transpose_ans(&ans_s);
        let frames0 = Frames::new(q0, &ans_t);
        let mut points = Vec::new();
        for (li, layer) in section.layers.iter().enumerate() {
            let (z0, z1) = zr[li];
            let zmid = 0.5 * (z0 + z1);
            let zhalf = 0.5 * (z1 - z0);
            let ply = PlyFrame::new(q0, c, layer)?;
            for (iz, zl) in tp.iter().enumerate() {
                let zeta = zmid + zhalf * zl;
                for (ie, eta) in gp.iter().enumerate() {
                    for (ix, xi) in gp.iter().enumerate() {
                        points.push(ply.point(q0, c, (*xi, *eta, zeta), gw[ix] * gw[ie] * tw[iz] * zhalf)?);
                    }
                }
            }
        }
        let npl = gp.len() * gp.len() * tp.len();
        let plane = gp.iter().flat_map(|eta| gp.iter().map(move |xi| PlanePosition::new(*xi, *eta, c))).collect();
        let eas_inv = eas_inverses(&points, npl, section.layers.len())?;
        let stiffness: Vec<_> = points.iter().map(PointRef::stiffness).collect();
        let factors = TangentFactors::new(&stiffness, npl, remedies.ans, &eas_inv).map_err(|e| match e {
            NotPositiveDefinite::InPlaneStiffness => GeometryError::StiffnessNotPositiveDefinite,
            NotPositiveDefinite::EasBlock => GeometryError::EasSingular,
        })?;
        let (mass8, weight8, mass) = mass_data(q0, section, c);
        Ok(ElementRef {
            thickness: c,
            points_per_layer: npl,
            points_in_plane: gp.len() * gp.len(),
            plane,
            layers: section.layers.len(),
            points,
            damping: section.damping,
            ans_s,
            ans_t,
            remedies,
            eas_inv,
            factors,
            q0: *q0,
            frames0,
            mass8,
            weight8,
            mass,
        })
    }
}

impl ElementRef {
    /// Bytes of the element's data: the element itself and the arrays it holds (what an
    /// element loop reads of it).
    pub fn data_bytes(&self) -> usize {
        let f = &self.factors;
        std::mem::size_of_val(self)
            + std::mem::size_of_val(&self.points[..])
            + std::mem::size_of_val(&self.plane[..])
            + std::mem::size_of_val(&self.eas_inv[..])
            + std::mem::size_of_val(&f.points[..])
            + std::mem::size_of_val(&f.row_weights[..])
            + std::mem::size_of_val(&f.a_weights[..])
            + std::mem::size_of_val(&f.eas_mt[..])
    }

    /// Asks the CPU to bring into its caches the element's data that every point reads: the
    /// element itself, its in-plane positions, EAS blocks and EAS weights of the tangent's rows.
    /// With [`ElementRef::prefetch_point`], so that an element loop over a mesh whose data
    /// exceeds the caches (about 12 KB per layer and 3 KB per element) has the next element's data
    /// arriving while it evaluates the current one, instead of waiting for each array in turn.
    /// A hint: it changes no value.
    #[inline(always)]
    pub(crate) fn prefetch_shared(&self) {
        crate::memory::prefetch(std::slice::from_ref(self));
        crate::memory::prefetch(&self.plane);
        crate::memory::prefetch(&self.eas_inv);
        crate::memory::prefetch(&self.factors.row_weights);
        crate::memory::prefetch(&self.factors.a_weights);
        crate::memory::prefetch(&self.factors.eas_mt);
    }

    /// The same for the data of quadrature point `i` (nothing when there is no such point).
    #[inline(always)]
    pub(crate) fn prefetch_point(&self, i: usize) {
        if let (Some(p), Some(f)) = (self.points.get(i), self.factors.points.get(i)) {
            crate::memory::prefetch(std::slice::from_ref(p));
            crate::memory::prefetch(std::slice::from_ref(f));
        }
    }
}
