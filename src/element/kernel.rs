//! The element kernel: internal force, consistent tangent and strain energy of one element, with
//! ANS strains and per-layer EAS condensed exactly.
//!
//! Every parametric strain measure is a quadratic form of the nodal vectors,
//! `eps_c = q^T (A_c (x) I3) q / 2 - const`, so its derivative row is `(A_c q)` and its second
//! derivative `A_c (x) I3` is an 8x8 scalar matrix: the geometric stiffness costs 8x8 work.
//! With Saint-Venant-Kirchhoff and EAS interpolations fixed in the reference configuration the
//! EAS residual is linear in the 5 parameters of each layer, so they are solved exactly in every
//! evaluation (no inner iteration, no tolerance) and the condensed tangent is exact.
//!
//! The tangent's cost is the material part `sum_p w B^T C B` (24x24 per point). Its structure:
//! - It is factored in the reference configuration ([`super::factors`]): per point
//!   `w B^T C B = Z^T Z + B_t^T (w S) B_t` with the three rows `Z = L^T (B_i + E B_t)`, and with
//!   ANS every point's transverse rows are combinations of eight per-element rows `A`, so the
//!   transverse part of the element is `A^T D A` with a fixed 8x8 `D`. The EAS coupling
//!   `G1 = sum_p w (T^T C G)^T B` is a product over the same rows with fixed weights.
//! - `B(x)` is linear in the nodal field `x` it is evaluated at (B(q) is the strain rate
//!   operator, `B(qd)` the derivative of the strain rate with respect to q), so the damped
//!   tangent `ck df/dq + cd df/dqd` needs one product per point, `B(q)^T C B(qbar)` with
//!   `qbar = (ck + cd ad) q + ck ad qd`, instead of two: X holds the rows of q, Y those of qbar.
//! - All points' products and the EAS condensations `-G1^T K^-1 Gbar` of the layers are one
//!   product `X^T Y` per element (X: the rows `Z`, `A` and `G1`; Y: `Z`, `D A` and
//!   `-K^-1 Gbar`), in register tiles, so each tangent entry is stored once per element (no
//!   zeroing first). The four corner thickness rows of `A` have three entries each and are
//!   added apart.
//! - Undamped, or with the symmetric tangent, the result is symmetric: only the vector-width
//!   column chunks on and above the diagonal are accumulated, and mirrored once per element
//!   unless the caller reads the upper triangle only (the assembly). With ANS it is also a Gram
//!   form there: `Y = fsym X` on the points' rows and `-fsym X` on the EAS rows, so those rows
//!   of Y are not stored, and the product takes `fsym (Z^T Z - G1^T G1)` from X alone, scaled
//!   once per entry ([`gram_tile`]).
//! - The ANS rows of B at every point combine 8 per-element vectors (4 corner thickness vectors,
//!   4 shear-sampling rows); they are built once per element (`AnsRows`) and each point only
//!   weighs them by its in-plane position, once per position. Each extra ply therefore costs
//!   three rows of X per point and five EAS rows, against six per point without ANS. The shape
//!   values and ANS weights of each point are stored in `PointRef`, and the ANS strain samples
//!   are computed once per element (`AnsSamples`).
//! - The points' derivatives of u (and of the rates) are five parts per in-plane position
//!   (`PlanePosition`) combined with the point's zeta, and the compatible internal force is
//!   summed in the same parts and spread over the nodes once per position: the in-plane shape
//!   data is worked once per position, not once per point of every ply.

use super::factors::PointFactors;
use super::reference::{point_derivatives, strain_of, AnsSamples, ElementRef, Frames, PointRef};
use crate::math::*;

/// Per-element scratch owned by the model, reused across calls (no allocation in the hot loop).
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    points: PointStates,
    parts: PositionParts,
    rows: TangentRows,
    /// With ANS: the ANS rows of B(q), and of B(qbar) for the damped exact tangent.
    rows_q: AnsRows,
    rows_bar: AnsRows,
    /// Compute the strain energy (only when an output needs it).
    pub want_energy: bool,
    /// The caller reads a symmetric tangent from its upper triangle only
    /// ([`ElementOutput::tangent`]), so the kernel need not copy it onto the lower one. The
    /// assembly sets it; `false` by default.
    pub upper_only: bool,
}

/// What the first pass over a layer's points leaves for the second, per point.
#[derive(Clone, Debug, Default)]
struct PointStates {
    /// Parametric strains, and the stresses `C (eps + alpha_d eps_dot)` without EAS (Pa).
    eps: Vec<[f64; 6]>,
    stress0: Vec<[f64; 6]>,
    /// Current derivatives r_xi, r_eta, r_zeta.
    r: Vec<[V3; 3]>,
}

/// Per in-plane position: the derivative parts of u and of the rates (`PlanePosition::parts`)
/// and the force's parts (`add_force_parts`).
#[derive(Clone, Debug, Default)]
struct PositionParts {
    u: Vec<[V3; 5]>,
    qd: Vec<[V3; 5]>,
    f: Vec<[V3; 5]>,
}

/// The tangent as `X^T Y`, built per element.
#[derive(Clone, Debug, Default)]
struct TangentRows {
    /// The factored rows of the points, the ANS rows and the layers' EAS coupling rows (`xs`),
    /// and their material products (`ys`; for the symmetric tangent with ANS only those of the
    /// ANS rows: the product takes the others from `xs`, see [`gram_tile`]).
    xs: Vec<[f64; 24]>,
    ys: Vec<[f64; 24]>,
    /// With ANS: the transverse B rows of each in-plane position, of q and of qbar.
    bt: Vec<[f64; 24]>,
    /// Without ANS, for the damped exact tangent: a layer's EAS coupling of B(qbar), summed
    /// over its points.
    gbar: [[f64; 24]; 5],
}

impl Workspace {
    /// Scratch for elements of up to `max_points` quadrature points (and so at most as many
    /// layers: 6 rows per point, 5 per layer and 8 per element at most).
    pub fn new(max_points: usize) -> Self {
        let rows = 11 * max_points + 8;
        let parts = || vec![[[0.0; 3]; 5]; max_points];
        Workspace {
            points: PointStates {
                eps: vec![[0.0; 6]; max_points],
                stress0: vec![[0.0; 6]; max_points],
                r: vec![[[0.0; 3]; 3]; max_points],
            },
            parts: PositionParts { u: parts(), qd: parts(), f: parts() },
            rows: TangentRows {
                xs: vec![[0.0; 24]; rows],
                ys: vec![[0.0; 24]; rows],
                bt: vec![[0.0; 24]; 6 * max_points],
                gbar: [[0.0; 24]; 5],
            },
            rows_q: AnsRows::default(),
            rows_bar: AnsRows::default(),
            want_energy: true,
            upper_only: false,
        }
    }

    /// Grows the scratch for an element of `points` points and `rows` rows of X and Y.
    fn fit(&mut self, points: usize, rows: usize) {
        if self.points.eps.len() < points || self.rows.xs.len() < rows {
            let (want_energy, upper_only) = (self.want_energy, self.upper_only);
            *self = Workspace::new(points);
            self.want_energy = want_energy;
            self.upper_only = upper_only;
        }
    }
}

/// What one evaluation produces.
#[derive(Clone, Debug)]
pub struct ElementOutput {
    /// Internal generalized force (N, N m for gradient coordinates), ordered as the element vector.
    pub f: [f64; 24],
    /// `ck * df/dq + cd * df/dqdot` when requested (read through [`ElementOutput::tangent`]
    /// when `upper`).
    pub h: [[f64; 24]; 24],
    /// Whether `h` is a symmetric tangent of which only the upper triangle is meant to be read
    /// (asked for by [`Workspace::upper_only`]): it is not mirrored, so entries below the
    /// diagonal may hold anything.
    pub upper: bool,
    /// Elastic strain energy (J).
    pub energy: f64,
}

impl Default for ElementOutput {
    fn default() -> Self {
        ElementOutput { f: [0.0; 24], h: [[0.0; 24]; 24], upper: false, energy: 0.0 }
    }
}

impl ElementOutput {
    /// Entry `(a, b)` of the tangent, read from the upper triangle when only that is set.
    #[inline]
    pub fn tangent(&self, a: usize, b: usize) -> f64 {
        if self.upper && b < a {
            self.h[b][a]
        } else {
            self.h[a][b]
        }
    }

    /// Sets the lower triangle of an upper-only tangent, so that all of `h` holds it.
    pub fn fill_lower(&mut self) {
        if self.upper {
            mirror_upper(&mut self.h);
            self.upper = false;
        }
    }
}

/// The kernel failed: a non-finite force or energy appeared (the state diverged). A singular
/// EAS block cannot occur here: it is inverted once at set-up (`GeometryError::EasSingular`).
#[derive(Clone, Debug, PartialEq)]
pub enum KernelError {
    NonFinite,
}

/// The ANS rows of the B-matrix of a nodal field `x`, as the per-element vectors every point
/// combines: row 3 (thickness) is `sum_k S_k t_k` placed at the gradient block `2k+1`, row 4
/// (`gamma_xz`) is `aw0 e_0 + aw1 e_1`, row 5 (`gamma_yz`) `aw2 e_2 + aw3 e_3`. Kept in the
/// workspace and overwritten per element (not moved about by value: 1 KB per field).
#[derive(Clone, Debug, Default)]
struct AnsRows {
    /// d(corner thickness strain k)/dx, `t_k = c^2/4 x_{2k+1}` at the columns of block 2k+1, for
    /// the four corners in one row of 24 columns (their columns do not overlap; the even blocks
    /// hold zeros from the workspace's construction). Every vector chunk of four columns
    /// belongs to one corner ([`CHUNK_CORNER`]), so that a combination `sum_k a_k t_k` is one
    /// vector product per chunk.
    t: [f64; 24],
    /// d(r_m . r_zeta)/dx at sampling point p (m = xi for p = 0, 1, eta for p = 2, 3), all
    /// 24 columns.
    e: [[f64; 24]; 4],
}

/// The corner whose thickness row has nonzero entries in columns `4c..4c + 4` of chunk `c`
/// (blocks 1, 3, 5 and 7 are columns 3-5, 9-11, 15-17 and 21-23).
const CHUNK_CORNER: [usize; 6] = [0, 0, 1, 2, 2, 3];

/// `sum_k a[k] t_k` on the combined thickness row `t` of [`AnsRows`] (exact: one product per
/// entry, the other corners' terms are zeros).
#[inline(always)]
fn corner_combination(a: &[f64; 4], t: &[f64; 24]) -> [f64; 24] {
    array_of(|col| a[CHUNK_CORNER[col / 4]] * t[col])
}

impl AnsRows {
    /// Set from the field's nodal vectors `x` and its derivatives `fx` at the sampling points.
    #[inline(always)]
    fn set(&mut self, x: &[V3; 8], fx: &Frames, er: &ElementRef) {
        let c2 = 0.25 * er.thickness * er.thickness;
        for k in 0..4 {
            self.t[6 * k + 3..6 * k + 6].copy_from_slice(&scale(&x[2 * k + 1], c2));
        }
        // (on the mid-surface r_xi, r_eta take only the positions, r_zeta only the gradients)
        for (p, ep) in self.e.iter_mut().enumerate() {
            let [rm, rz] = &fx.rs[p];
            for (k, a) in er.ans_t.iter().enumerate() {
                for d in 0..3 {
                    ep[6 * k + d] = a[p] * rz[d];
                    ep[6 * k + 3 + d] = a[4 + p] * rm[d];
                }
            }
        }
    }

    /// The shear-sampling rows of `A`, written to `a[4..8]` for the tangent's product (the
    /// corner thickness rows, three entries each, are added apart: `add_thickness_rows`).
    #[inline(always)]
    fn store(&self, a: &mut [[f64; 24]]) {
        a[4..8].copy_from_slice(&self.e);
    }

    /// The corner thickness rows' part of the tangent's product `X^T Y`: row `k` of `A` holds
    /// `t_k` at the columns of nodal vector `2k + 1`, so it adds `t_k[d] y[k]` to three rows
    /// of `h` (from the diagonal on when only the upper triangle is kept).
    #[inline(always)]
    fn add_thickness_rows<const F: bool>(&self, h: &mut [[f64; 24]; 24], y: &[[f64; 24]], upper: bool) {
        for k in 0..4 {
            for d in 0..3 {
                let i = 6 * k + 3 + d;
                let c = self.t[i];
                for j in if upper { i } else { 0 }..24 {
                    h[i][j] = madd::<F>(c, y[k][j], h[i][j]);
                }
            }
        }
    }

    /// `y[..8] = f d A` for the 8x8 `d`, on whole rows (the thickness rows' part as one
    /// product per entry: [`corner_combination`]).
    #[inline(always)]
    fn d_times<const F: bool>(&self, d: &[[f64; 8]; 8], f: f64, y: &mut [[f64; 24]]) {
        let e = &self.e;
        for (k, yk) in y[..8].iter_mut().enumerate() {
            let dk: [f64; 8] = array_of(|m| f * d[k][m]);
            let a = corner_combination(&[dk[0], dk[1], dk[2], dk[3]], &self.t);
            for col in 0..24 {
                let b = madd::<F>(
                    dk[7],
                    e[3][col],
                    madd::<F>(dk[6], e[2][col], madd::<F>(dk[5], e[1][col], dk[4] * e[0][col])),
                );
                yk[col] = a[col] + b;
            }
        }
    }

    /// The thickness rows' EAS weights `w[..4]` times those rows, and the shear-sampling rows
    /// with their weights `w[4..]` as a segment of whole rows (see [`weighted_rows`]).
    #[inline(always)]
    fn weighted<'a>(&'a self, w: &'a [[f64; 5]]) -> (Option<Thickness<'a>>, WeightedSegment<'a>) {
        match w.split_first_chunk::<4>() {
            Some((wt, we)) => (Some((wt, &self.t)), (we, &self.e)),
            None => (None, (w, &self.e)),
        }
    }
}

/// Rows 0-2 (in-plane) of the parametric B-matrix of a nodal field at point `pt`: row c holds
/// d eps_c / d q evaluated with the field's derivatives `r` at the point. Kept as the factors
/// of its entries, spread over the 24 columns, so that a product over the rows forms each
/// chunk of them in registers ([`Self::chunk`]) instead of storing and loading the rows.
struct InPlane {
    /// The shape derivatives `s_xi`, `s_eta` per node ([`per_node`]).
    s: [[f64; 24]; 2],
    /// The field's derivatives `r_xi`, `r_eta` per component ([`per_component`]).
    r: [[f64; 24]; 2],
}

impl InPlane {
    #[inline(always)]
    fn new(pt: &PointRef, r: &[V3; 3]) -> Self {
        InPlane { s: [per_node(&pt.s[0]), per_node(&pt.s[1])], r: [per_component(&r[0]), per_component(&r[1])] }
    }

    /// The three rows at columns `j0..j0 + W`.
    #[inline(always)]
    fn chunk<const W: usize>(&self, j0: usize) -> [[f64; W]; 3] {
        let ([s0, s1], [r0, r1]) = (&self.s, &self.r);
        [
            array_of(|m| s0[j0 + m] * r0[j0 + m]),
            array_of(|m| s1[j0 + m] * r1[j0 + m]),
            array_of(|m| s0[j0 + m] * r1[j0 + m] + s1[j0 + m] * r0[j0 + m]),
        ]
    }

    /// The three rows in full.
    #[inline(always)]
    fn rows(&self) -> Rows3 {
        let mut b = [[0.0; 24]; 3];
        for j0 in (0..24).step_by(4) {
            let c = self.chunk::<4>(j0);
            for a in 0..3 {
                b[a][j0..j0 + 4].copy_from_slice(&c[a]);
            }
        }
        b
    }
}

/// `x` spread over the 24 element columns (`x[j]` at columns `3j..3j + 3`), so that the
/// column loops vectorize.
#[inline(always)]
fn per_node(x: &[f64; 8]) -> [f64; 24] {
    array_of(|col| x[col / 3])
}

/// `v` repeated for the 8 nodal vectors (`v[d]` at columns `3j + d`).
#[inline(always)]
fn per_component(v: &V3) -> [f64; 24] {
    array_of(|col| v[col % 3])
}

/// Rows 3-5 (thickness and transverse shear) of the parametric B-matrix: from the field's ANS
/// rows `ans` (the same at every point of one in-plane position), or the compatible rows from
/// the derivatives `r` when `None`.
#[inline(always)]
fn b_transverse(pt: &PointRef, r: &[V3; 3], ans: Option<&AnsRows>, b: &mut [[f64; 24]; 3]) {
    if let Some(ar) = ans {
        let (sv, w) = (&pt.sv, &pt.aw);
        let e = &ar.e;
        b[0] = corner_combination(sv, &ar.t);
        for col in 0..24 {
            b[1][col] = w[0] * e[0][col] + w[1] * e[1][col];
            b[2][col] = w[2] * e[2][col] + w[3] * e[3][col];
        }
    } else {
        let s = &pt.s;
        for j in 0..8 {
            for d in 0..3 {
                let col = 3 * j + d;
                b[0][col] = s[2][j] * r[2][d];
                b[1][col] = s[0][j] * r[2][d] + s[2][j] * r[0][d];
                b[2][col] = s[1][j] * r[2][d] + s[2][j] * r[1][d];
            }
        }
    }
}

/// `k += w (a b^T + b a^T)` on the 8x8 scalar matrix, skipping zero rows (from the diagonal
/// on when `upper`).
#[inline]
fn add_sym_outer(k: &mut [[f64; 8]; 8], (a, b): (&[f64; 8], &[f64; 8]), w: f64, upper: bool) {
    for i in 0..8 {
        if a[i] == 0.0 && b[i] == 0.0 {
            continue;
        }
        for j in if upper { i } else { 0 }..8 {
            k[i][j] += w * (a[i] * b[j] + b[i] * a[j]);
        }
    }
}

/// `k += sum_m a[m] b[m]^T` on the 8x8 scalar matrix (`M` rank-one terms); when `upper`, only
/// the 4-column chunks that hold entries on or above the diagonal.
#[inline(always)]
fn add_outer<const F: bool, const M: usize>(k: &mut [[f64; 8]; 8], a: &[[f64; 8]; M], b: &[[f64; 8]; M], upper: bool) {
    for i in 0..8 {
        for j in if upper { i / 4 * 4 } else { 0 }..8 {
            let mut v = k[i][j];
            for m in 0..M {
                v = madd::<F>(a[m][i], b[m][j], v);
            }
            k[i][j] = v;
        }
    }
}

/// What one element evaluation is asked for.
#[derive(Clone, Copy, Debug)]
pub struct EvalRequest<'a> {
    /// Nodal vectors: positions (m) and gradients (1), node-major.
    pub q: &'a [V3; 8],
    /// Their rates (m/s, 1/s).
    pub qd: &'a [V3; 8],
    /// Weight of the stiffness tangent in `out.h`.
    pub ck: f64,
    /// Weight of the damping tangent in `out.h`.
    pub cd: f64,
    /// Whether `out.h = ck K + cd D` is computed (else only forces).
    pub want_tangent: bool,
    /// With damping: the symmetric tangent, without the term `ck alpha_d B^T C B(qd)` (the
    /// damping stress's dependence on q through the strain rate), so that `out.h` is symmetric.
    pub symmetric: bool,
    /// The element evaluated after this one, whose data the kernel asks the CPU to fetch while
    /// it works (element loops over meshes larger than the caches); None: no hint.
    pub next: Option<&'a ElementRef>,
}

/// Evaluates the element as `req` asks (forces always, the weighted tangent on request).
///
/// `alpha` receives the converged EAS parameters of each layer. Dispatches at run time to a
/// copy compiled for AVX-512 or AVX2 + FMA when the CPU has them (same arithmetic up to the
/// rounding of fused multiply-adds, wider vectors).
pub fn evaluate(
    er: &ElementRef,
    req: &EvalRequest,
    ws: &mut Workspace,
    alpha: &mut [[f64; 5]],
    out: &mut ElementOutput,
) -> Result<(), KernelError> {
    #[cfg(target_arch = "x86_64")]
    {
        match simd_level().min(SIMD_CAP.load(std::sync::atomic::Ordering::Relaxed)) {
            // SAFETY: the CPU supports the features the functions were compiled for.
            2 => return unsafe { evaluate_avx512(er, req, ws, alpha, out) },
            1 => return unsafe { evaluate_avx2(er, req, ws, alpha, out) },
            _ => {}
        }
    }
    evaluate_impl::<false, 4>(er, req, ws, alpha, out)
}

/// The widest kernel copy the CPU supports: 2: AVX-512F (+ AVX2, FMA), 1: AVX2 + FMA, 0:
/// neither (portable copy).
#[cfg(target_arch = "x86_64")]
fn simd_level() -> u8 {
    static LEVEL: std::sync::OnceLock<u8> = std::sync::OnceLock::new();
    *LEVEL.get_or_init(|| {
        let avx2 = is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma");
        if avx2 && is_x86_feature_detected!("avx512f") {
            2
        } else {
            u8::from(avx2)
        }
    })
}

/// A cap on the kernel copy used (see [`simd_level`]); 2 (no cap) unless a benchmark lowers it
/// with [`cap_simd`]. Process-wide, and never set by the library itself.
static SIMD_CAP: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(2);

/// Caps the kernel copy: 0 portable, 1 AVX2 + FMA, 2 the widest the CPU has. For benchmarks
/// and profiles of one copy on a machine that has a wider one.
#[cfg(feature = "internals")]
pub fn cap_simd(level: u8) {
    SIMD_CAP.store(level.min(2), std::sync::atomic::Ordering::Relaxed);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn evaluate_avx2(
    er: &ElementRef,
    req: &EvalRequest,
    ws: &mut Workspace,
    alpha: &mut [[f64; 5]],
    out: &mut ElementOutput,
) -> Result<(), KernelError> {
    evaluate_impl::<true, 4>(er, req, ws, alpha, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn evaluate_avx512(
    er: &ElementRef,
    req: &EvalRequest,
    ws: &mut Workspace,
    alpha: &mut [[f64; 5]],
    out: &mut ElementOutput,
) -> Result<(), KernelError> {
    evaluate_impl::<true, 8>(er, req, ws, alpha, out)
}

/// `h[i0 + r][j0 + c] = sum_k x[k][i0 + r] y[k][j0 + c]` on one `R x C` tile, accumulated in
/// registers over all rows `k` and stored to `h` once.
#[inline(always)]
fn gemm_tile<const F: bool, const R: usize, const C: usize>(
    h: &mut [[f64; 24]; 24],
    x: &[[f64; 24]],
    y: &[[f64; 24]],
    (i0, j0): (usize, usize),
) {
    assert!(i0 + R <= 24 && j0 + C <= 24);
    let mut acc = [[0.0; C]; R];
    for (xk, yk) in x.iter().zip(y) {
        for r in 0..R {
            let xv = xk[i0 + r];
            for c in 0..C {
                acc[r][c] = madd::<F>(xv, yk[j0 + c], acc[r][c]);
            }
        }
    }
    for r in 0..R {
        h[i0 + r][j0..j0 + C].copy_from_slice(&acc[r]);
    }
}

/// Stores a product to the 24x24 `h` in 4-row tiles of up to two vector widths `W` with AVX2 (8
/// accumulators, so none spill from the 16 registers) and three with AVX-512 (12 of 32):
/// `$tile::<F, 4, C>(h, args.., (i0, j0))` for each tile of `C` columns at row `i0` and column
/// `j0`. Every entry is stored, so `h` needs no zeroing first. With `upper`: only the
/// `W`-column chunks that hold entries on or above the diagonal (a symmetric result; the
/// entries below them are left as they were, for `mirror_upper` to set once per element or for
/// a caller that reads the upper triangle only). A macro, so that each tile's call is one with
/// constant widths in the caller's copy (a shared walk over a tile trait measured 1.04x slower).
macro_rules! store_tiles {
    ($w:expr, $upper:expr, $tile:ident($h:expr $(, $arg:expr)*)) => {
        for ib in 0..6 {
            let i0 = 4 * ib;
            let mut j0 = if $upper { i0 / $w * $w } else { 0 };
            while j0 < 24 {
                let width = (24 - j0).min(if $w == 4 { 8 } else { 3 * $w });
                let at = (i0, j0);
                match width {
                    24 => $tile::<F, 4, 24>($h $(, $arg)*, at),
                    16 => $tile::<F, 4, 16>($h $(, $arg)*, at),
                    12 => $tile::<F, 4, 12>($h $(, $arg)*, at),
                    8 => $tile::<F, 4, 8>($h $(, $arg)*, at),
                    _ => $tile::<F, 4, 4>($h $(, $arg)*, at),
                }
                j0 += width;
            }
        }
    };
}

/// The layers' rows of X in the Gram form of the symmetric ANS tangent, layer after layer:
/// each layer's `points` rows (added) and then its `eas` rows (subtracted), both with `Y = fsym
/// X`.
#[derive(Clone, Copy)]
struct LayerRows<'a> {
    rows: Rows<'a>,
    points: usize,
    eas: usize,
}

/// `acc += s x^T y` on one `R x C` tile over the rows of `x` and `y` (`s` = 1 or -1).
#[inline(always)]
fn tile_add<const F: bool, const R: usize, const C: usize>(
    acc: &mut [[f64; C]; R],
    (x, y): (Rows, Rows),
    s: f64,
    (i0, j0): (usize, usize),
) {
    for (xk, yk) in x.iter().zip(y) {
        let xv: [f64; R] = array_of(|r| s * xk[i0 + r]);
        let yv: &[f64; C] = yk[j0..].first_chunk().expect("tile inside the row");
        for r in 0..R {
            for c in 0..C {
                acc[r][c] = madd::<F>(xv[r], yv[c], acc[r][c]);
            }
        }
    }
}

/// The symmetric ANS tangent's product on one `R x C` tile: `xa^T ya + f sum_l (P_l^T P_l -
/// E_l^T E_l)` over the shear-sampling rows `xa` of A with their rows `ya = fsym D A` (`a`),
/// and each layer's points' rows `P_l` and EAS rows `E_l` of X (`layers`), with `f = fsym`
/// (the thickness rows of A are added apart, `AnsRows::add_thickness_rows`).
#[inline(always)]
fn gram_tile<const F: bool, const R: usize, const C: usize>(
    h: &mut [[f64; 24]; 24],
    a: (Rows, Rows),
    layers: LayerRows,
    f: f64,
    at: (usize, usize),
) {
    assert!(at.0 + R <= 24 && at.1 + C <= 24);
    let mut acc = [[0.0; C]; R];
    for layer in layers.rows.chunks_exact(layers.points + layers.eas) {
        let (points, eas) = layer.split_at(layers.points);
        tile_add::<F, R, C>(&mut acc, (points, points), 1.0, at);
        tile_add::<F, R, C>(&mut acc, (eas, eas), -1.0, at);
    }
    for row in &mut acc {
        for v in row.iter_mut() {
            *v *= f;
        }
    }
    tile_add::<F, R, C>(&mut acc, a, 1.0, at);
    for r in 0..R {
        h[at.0 + r][at.1..at.1 + C].copy_from_slice(&acc[r]);
    }
}

/// Copies the strict upper triangle onto the lower one.
#[inline(always)]
fn mirror_upper(h: &mut [[f64; 24]; 24]) {
    for i in 1..24 {
        for j in 0..i {
            h[i][j] = h[j][i];
        }
    }
}

/// Three rows of the stacked X from row `k`, to read.
#[inline(always)]
fn rows3_ref(m: &[[f64; 24]], k: usize) -> &[[f64; 24]; 3] {
    m[k..].first_chunk::<3>().expect("workspace sized for the element's rows")
}

/// Three rows of the stacked X or Y from row `k`.
#[inline(always)]
fn rows3(m: &mut [[f64; 24]], k: usize) -> &mut [[f64; 24]; 3] {
    m[k..].first_chunk_mut::<3>().expect("workspace sized for the element's rows")
}

/// The factored rows of one point (see [`super::factors`]): `x = L^T (bi + E bt)` from its
/// in-plane rows `bi` and transverse rows `bt`, and `y = f x` when asked. In column chunks of
/// the vector width `W`, so that the six B chunks stay in registers.
#[inline(always)]
fn z_rows<const F: bool, const W: usize>(
    pf: &PointFactors,
    (bi, bt): (&InPlane, &[[f64; 24]; 3]),
    x: &mut [[f64; 24]; 3],
    mut y: Option<(&mut [[f64; 24]; 3], f64)>,
) {
    let (lt, e) = (&pf.lt, &pf.e);
    for j0 in (0..24).step_by(W) {
        let mut t = [[0.0; W]; 3];
        let mut v = bi.chunk::<W>(j0);
        for k in 0..3 {
            t[k].copy_from_slice(&bt[k][j0..j0 + W]);
        }
        for a in 0..3 {
            for k in 0..3 {
                for m in 0..W {
                    v[a][m] = madd::<F>(e[a][k], t[k][m], v[a][m]);
                }
            }
        }
        for a in 0..3 {
            let z: [f64; W] = array_of(|m| {
                let mut z = lt[a][a] * v[a][m];
                for k in a + 1..3 {
                    z = madd::<F>(lt[a][k], v[k][m], z);
                }
                z
            });
            x[a][j0..j0 + W].copy_from_slice(&z);
            if let Some((y, f)) = &mut y {
                for m in 0..W {
                    y[a][j0 + m] = *f * z[m];
                }
            }
        }
    }
}

/// `y = f m b` for a 3x3 `m` and three rows `b`.
#[inline(always)]
fn mat3_rows<const F: bool>(m: &[[f64; 3]; 3], f: f64, b: &[[f64; 24]; 3], y: &mut [[f64; 24]; 3]) {
    for a in 0..3 {
        let ma: [f64; 3] = array_of(|k| f * m[a][k]);
        for col in 0..24 {
            y[a][col] = madd::<F>(ma[2], b[2][col], madd::<F>(ma[1], b[1][col], ma[0] * b[0][col]));
        }
    }
}

/// Three rows of B or of X, and a layer's five EAS rows.
type Rows3 = [[f64; 24]; 3];
type G5 = [[f64; 24]; 5];

/// Rows of X or Y, and rows with their EAS weights (one segment of [`weighted_rows`]).
type Rows<'a> = &'a [[f64; 24]];
type WeightedSegment<'a> = (&'a [[f64; 5]], Rows<'a>);
/// The four ANS thickness rows' weights and their combined row (`AnsRows::t`).
type Thickness<'a> = (&'a [[f64; 5]; 4], &'a [f64; 24]);

/// Where [`weighted_rows`] puts its sum `g`: `g` itself, `f g`, or both.
struct WeightedOut<'a> {
    g: Option<&'a mut [[f64; 24]; 5]>,
    scaled: Option<(&'a mut [[f64; 24]; 5], f64)>,
}

/// `g = sum_k wg[k]^T x[k]` (5x24) over the rows `x` of the segments and their weights `wg`
/// (a segment's weights are read in order with its rows), and over the ANS thickness rows
/// `thick` first when given; stored as `out` asks (no zeroing first); in column chunks of two
/// vector widths (10 accumulators).
#[inline(always)]
fn weighted_rows<const F: bool, const W: usize, const S: usize>(
    thick: Option<Thickness>,
    segments: [WeightedSegment; S],
    out: &mut WeightedOut,
) {
    let step = if W == 4 { 8 } else { W };
    let mut j0 = 0;
    while j0 < 24 {
        if step == 8 {
            weighted_rows_chunk::<F, 8, S>(thick, &segments, out, j0);
        } else {
            weighted_rows_chunk::<F, W, S>(thick, &segments, out, j0);
        }
        j0 += step;
    }
}

/// One `C`-column chunk of [`weighted_rows`], accumulated in registers.
#[inline(always)]
fn weighted_rows_chunk<const F: bool, const C: usize, const S: usize>(
    thick: Option<Thickness>,
    segments: &[WeightedSegment; S],
    out: &mut WeightedOut,
    j0: usize,
) {
    assert!(j0 + C <= 24);
    let mut acc = [[0.0; C]; 5];
    if let Some((wt, t)) = thick {
        // each column's entry belongs to the corner of its chunk of four
        for m in 0..C {
            let wk = &wt[CHUNK_CORNER[(j0 + m) / 4]];
            for b in 0..5 {
                acc[b][m] = wk[b] * t[j0 + m];
            }
        }
    }
    for (wg, x) in segments {
        for (wk, xk) in wg.iter().zip(x.iter()) {
            for b in 0..5 {
                for m in 0..C {
                    acc[b][m] = madd::<F>(wk[b], xk[j0 + m], acc[b][m]);
                }
            }
        }
    }
    if let Some(g) = &mut out.g {
        for b in 0..5 {
            g[b][j0..j0 + C].copy_from_slice(&acc[b]);
        }
    }
    if let Some((y, f)) = &mut out.scaled {
        for b in 0..5 {
            for m in 0..C {
                y[b][j0 + m] = *f * acc[b][m];
            }
        }
    }
}

/// `g[k][j] += w sum_a cg[a][k] b[a][j]` (5x24), `b` as its in-plane and transverse rows.
#[inline(always)]
fn add_cgt_b<const F: bool>(
    g: &mut [[f64; 24]; 5],
    cg: &[[f64; 5]; 6],
    (bi, bt): (&[[f64; 24]; 3], &[[f64; 24]; 3]),
    w: f64,
) {
    for k in 0..5 {
        let ck: [f64; 6] = array_of(|a| cg[a][k] * w);
        for j in 0..24 {
            let mut v = g[k][j];
            for a in 0..3 {
                v = madd::<F>(ck[a], bi[a][j], v);
            }
            for a in 0..3 {
                v = madd::<F>(ck[a + 3], bt[a][j], v);
            }
            g[k][j] = v;
        }
    }
}

/// `x = f m g` for a 5x5 `m` and the 5x24 `g`.
#[inline(always)]
fn mat5_times<const F: bool>(m: &[[f64; 5]; 5], g: &[[f64; 24]; 5], f: f64) -> [[f64; 24]; 5] {
    let mut x = [[0.0; 24]; 5];
    for a in 0..5 {
        let ka: [f64; 5] = array_of(|b| f * m[a][b]);
        for col in 0..24 {
            let mut v = ka[0] * g[0][col];
            for b in 1..5 {
                v = madd::<F>(ka[b], g[b][col], v);
            }
            x[a][col] = v;
        }
    }
    x
}

/// The compatible parts of the force at one point, `f_j += sum_c S_c d(eps_c)/dq_j` (`sw`: the
/// weighted stresses; with ANS the thickness and transverse shear parts are added per element),
/// added to the five parts `t` of its in-plane position (`PlanePosition::add_transposed`):
/// `f_j = s_xi[j] P + s_eta[j] Q + s_zeta[j] R` with the point's coefficient vectors.
#[inline(always)]
fn add_force_parts(t: &mut [V3; 5], sw: &[f64; 6], r: &[V3; 3], zeta: f64, ans: bool) {
    for d in 0..3 {
        let (mut p, mut q) = (sw[0] * r[0][d] + sw[2] * r[1][d], sw[2] * r[0][d] + sw[1] * r[1][d]);
        if !ans {
            p += sw[4] * r[2][d];
            q += sw[5] * r[2][d];
            t[4][d] += sw[4] * r[0][d] + sw[5] * r[1][d] + sw[3] * r[2][d];
        }
        t[0][d] += p;
        t[1][d] += zeta * p;
        t[2][d] += q;
        t[3][d] += zeta * q;
    }
}

/// ANS stress resultants for the force, summed over the points: corners (thickness) and shear
/// sampling points.
#[derive(Default)]
struct AnsResultants {
    fz: [f64; 4],
    fans: [f64; 4],
}

impl AnsResultants {
    #[inline(always)]
    fn add(&mut self, sw: &[f64; 6], pt: &PointRef) {
        for k in 0..4 {
            self.fz[k] += sw[3] * pt.sv[k];
        }
        self.fans[0] += sw[4] * pt.aw[0];
        self.fans[1] += sw[4] * pt.aw[1];
        self.fans[2] += sw[5] * pt.aw[2];
        self.fans[3] += sw[5] * pt.aw[3];
    }

    /// The ANS parts of the force, once per element: the ANS rows weighted by the resultants.
    #[inline(always)]
    fn add_force(&self, f: &mut [f64; 24], rq: &AnsRows) {
        let (fz, fans) = (&self.fz, &self.fans);
        for k in 0..4 {
            for d in 0..3 {
                f[6 * k + 3 + d] += fz[k] * rq.t[6 * k + 3 + d];
            }
        }
        for col in 0..24 {
            f[col] += fans[0] * rq.e[0][col] + fans[1] * rq.e[1][col] + fans[2] * rq.e[2][col] + fans[3] * rq.e[3][col];
        }
    }
}

/// The geometric (stress) stiffness, accumulated on the 8x8 scalar pattern (the same for the
/// three components) and in ANS resultants (of the stresses times weight and ck).
#[derive(Default)]
struct Geometric {
    k8: [[f64; 8]; 8],
    ans: AnsResultants,
}

impl Geometric {
    /// The compatible parts sum_c S_c A_c at one point as rank-one terms s_m (sum_n S_mn s_n)^T
    /// (`t`: the stresses times the point weight and ck); `upper`: the parts on and above the
    /// diagonal suffice (a symmetric tangent, see [`Self::finish`]).
    #[inline(always)]
    fn add<const F: bool>(&mut self, t: &[f64; 6], pt: &PointRef, ans: bool, upper: bool) {
        let s = &pt.s;
        if ans {
            let v: [[f64; 8]; 2] =
                [array_of(|j| t[0] * s[0][j] + t[2] * s[1][j]), array_of(|j| t[1] * s[1][j] + t[2] * s[0][j])];
            add_outer::<F, _>(&mut self.k8, &[s[0], s[1]], &v, upper);
            self.ans.add(t, pt);
        } else {
            let v: [[f64; 8]; 3] = [
                array_of(|j| t[0] * s[0][j] + t[2] * s[1][j] + t[4] * s[2][j]),
                array_of(|j| t[1] * s[1][j] + t[2] * s[0][j] + t[5] * s[2][j]),
                array_of(|j| t[3] * s[2][j] + t[4] * s[0][j] + t[5] * s[1][j]),
            ];
            add_outer::<F, _>(&mut self.k8, s, &v, upper);
        }
    }

    /// Adds the ANS parts and spreads the 8x8 pattern over the 24x24 tangent `h` (on and above
    /// the diagonal only when `upper`: the rest is mirrored after).
    #[inline(always)]
    fn finish(&mut self, h: &mut [[f64; 24]; 24], er: &ElementRef, ans: bool, upper: bool) {
        let k8 = &mut self.k8;
        if ans {
            let a = &er.ans_s;
            let c = er.thickness;
            let (kz, kans) = (&self.ans.fz, &self.ans.fans);
            for k in 0..4 {
                k8[2 * k + 1][2 * k + 1] += kz[k] * 0.25 * c * c;
            }
            add_sym_outer(k8, (&a[0][0], &a[0][2]), kans[0], upper);
            add_sym_outer(k8, (&a[1][0], &a[1][2]), kans[1], upper);
            add_sym_outer(k8, (&a[2][1], &a[2][2]), kans[2], upper);
            add_sym_outer(k8, (&a[3][1], &a[3][2]), kans[3], upper);
        }
        for i in 0..8 {
            for j in if upper { i } else { 0 }..8 {
                let v = k8[i][j];
                for d in 0..3 {
                    h[3 * i + d][3 * j + d] += v;
                }
            }
        }
    }
}

/// Strain rates d(eps)/dt = B(q) qd at one point from the derivatives `r` of q and `rd` of qd
/// there (returned too); with ANS, the thickness and shear rates interpolated from the per-element
/// samples (`rate_z`, `rate_s`).
#[inline(always)]
fn strain_rate(pt: &PointRef, r: &[V3; 3], rd: [V3; 3], ans: Option<(&[f64; 4], &[f64; 4])>) -> ([V3; 3], [f64; 6]) {
    let mut rate = [
        dot(&r[0], &rd[0]),
        dot(&r[1], &rd[1]),
        dot(&r[0], &rd[1]) + dot(&rd[0], &r[1]),
        dot(&r[2], &rd[2]),
        dot(&r[0], &rd[2]) + dot(&rd[0], &r[2]),
        dot(&r[1], &rd[2]) + dot(&rd[1], &r[2]),
    ];
    if let Some((rate_z, rate_s)) = ans {
        let (sv, aw) = (&pt.sv, &pt.aw);
        rate[3] = sv[0] * rate_z[0] + sv[1] * rate_z[1] + sv[2] * rate_z[2] + sv[3] * rate_z[3];
        rate[4] = aw[0] * rate_s[0] + aw[1] * rate_s[1];
        rate[5] = aw[2] * rate_s[2] + aw[3] * rate_s[3];
    }
    (rd, rate)
}

/// What an evaluation computes once per element before the quadrature loop.
struct ElementData {
    /// Nodal displacements q - q0.
    u: [V3; 8],
    /// ANS strain samples (with ANS), and whether the ANS rows of B(q) were set.
    samples: Option<AnsSamples>,
    rows_q: bool,
    /// ANS strain rates at the thickness and shear samples (damped, with ANS).
    rate_z: [f64; 4],
    rate_s: [f64; 4],
    /// Whether the ANS rows of B(qbar) were set (the damped exact tangent).
    rows_bar: bool,
    /// Weight of the symmetric material part B^T C B: stiffness plus the damping-rate part.
    fsym: f64,
    /// Weight of the velocities in qbar.
    kd: f64,
}

impl ElementData {
    /// Also sets the ANS rows of B(q) and B(qbar) in `rows` where they are used.
    #[inline(always)]
    fn new(er: &ElementRef, req: &EvalRequest, rows: (&mut AnsRows, &mut AnsRows)) -> ElementData {
        let EvalRequest { q, qd, ck, cd, want_tangent: want_h, symmetric, .. } = *req;
        let ad = er.damping;
        let damped = ad != 0.0;
        let ans = er.remedies.ans;
        let mut u = [[0.0; 3]; 8];
        for j in 0..8 {
            u[j] = sub(&q[j], &er.q0[j]);
        }
        // Per-element ANS data: strain samples, the sampling-point derivatives of q and the ANS
        // rows of B(q) (also the force's ANS part).
        // (the derivatives of q are those of q0 plus those of u: the product is linear)
        let (fr, samples, rows_q) = if ans {
            let fu = Frames::new(&u, &er.ans_t);
            let fr = er.frames0.plus(&fu);
            let samples = AnsSamples::new(&er.q0, &u, &er.frames0, &fu, er.thickness);
            rows.0.set(q, &fr, er);
            (Some(fr), Some(samples), true)
        } else {
            (None, None, false)
        };
        // ANS strain rates are bilinear in (q, qd) at the samples: per element too.
        let mut rate_z = [0.0; 4];
        let mut rate_s = [0.0; 4];
        let frd = if damped { Some(Frames::new(qd, &er.ans_t)) } else { None };
        if let (Some(fr), Some(frd)) = (&fr, &frd) {
            let c2 = 0.25 * er.thickness * er.thickness;
            for k in 0..4 {
                rate_z[k] = c2 * dot(&q[2 * k + 1], &qd[2 * k + 1]);
            }
            let g = |p: usize| dot(&fr.rs[p][0], &frd.rs[p][1]) + dot(&frd.rs[p][0], &fr.rs[p][1]);
            rate_s = array_of(g);
        }
        // weight of the symmetric material part B^T C B: stiffness plus the damping-rate part
        let fsym = ck + cd * ad;
        // The damped tangent is B(q)^T C B(qbar), qbar = fsym q + ck ad qd (B is linear in its field).
        let kd = ck * ad;
        let mut qbar = [[0.0; 3]; 8];
        let rows_bar = if want_h && damped && !symmetric {
            for j in 0..8 {
                for d in 0..3 {
                    qbar[j][d] = fsym * q[j][d] + kd * qd[j][d];
                }
            }
            if ans {
                rows.1.set(&qbar, &Frames::new(&qbar, &er.ans_t), er);
            }
            ans
        } else {
            false
        };
        ElementData { u, samples, rows_q, rate_z, rate_s, rows_bar, fsym, kd }
    }
}

/// The kernel, generic over fused multiply-adds `F` and the vector width `W` of the tangent's
/// tiles (4: AVX2, 8: AVX-512); every combination is correct on every CPU (slower without the
/// hardware), which the element tests use to check the copies against each other.
#[inline(always)]
pub(super) fn evaluate_impl<const F: bool, const W: usize>(
    er: &ElementRef,
    req: &EvalRequest,
    ws: &mut Workspace,
    alpha: &mut [[f64; 5]],
    out: &mut ElementOutput,
) -> Result<(), KernelError> {
    match (req.want_tangent, req.next.is_some()) {
        (true, false) => evaluate_with::<F, W, true, false>(er, req, ws, alpha, out),
        (true, true) => evaluate_with::<F, W, true, true>(er, req, ws, alpha, out),
        (false, false) => evaluate_with::<F, W, false, false>(er, req, ws, alpha, out),
        (false, true) => evaluate_with::<F, W, false, true>(er, req, ws, alpha, out),
    }
}

/// [`evaluate_impl`] with or without the tangent (`H`) and the next element's prefetch (`P`),
/// compiled apart so that the force-only path carries none of the tangent's code, and the
/// calls without a next element (small meshes, single elements) none of the prefetches.
///
/// Per layer, a first pass over its points computes their strains and the stresses without
/// EAS (and the tangent's rows of each point), the layer's EAS parameters follow from the sums
/// exactly, and a second pass adds the EAS stresses and forms force, energy and geometric
/// stiffness.
#[inline(always)]
fn evaluate_with<const F: bool, const W: usize, const H: bool, const P: bool>(
    er: &ElementRef,
    req: &EvalRequest,
    ws: &mut Workspace,
    alpha: &mut [[f64; 5]],
    out: &mut ElementOutput,
) -> Result<(), KernelError> {
    let next = if P { req.next } else { None };
    if let Some(n) = next {
        n.prefetch_shared();
    }
    let ans = er.remedies.ans;
    // Rows of X and Y (see `super::factors`): with ANS the eight per-element rows A (Y = D A;
    // X stored only for the four dense rows, 4..8); then each point's three factored rows Z
    // (Y = fsym Z, or the rows Z of qbar for the damped exact tangent) and, without ANS, its
    // three transverse rows (Y = w S B_t likewise); and 5 EAS rows per layer.
    let (nt, per_point) = if ans { (8, 3) } else { (0, 6) };
    ws.fit(er.points.len(), nt + er.layers * (per_point * er.points_per_layer + 5));
    let data = ElementData::new(er, req, (&mut ws.rows_q, &mut ws.rows_bar));
    let ans_rows = (data.rows_q.then_some(&ws.rows_q), data.rows_bar.then_some(&ws.rows_bar));
    let pass = Pass::new(er, req, data, per_point, ans_rows);
    ws.parts.start(er, &pass.data.u, req.qd, pass.damped);
    out.f = [0.0; 24];
    out.energy = 0.0;
    let mut geo = Geometric::default();
    let mut ansf = AnsResultants::default();
    if H {
        pass.start_rows::<F>(&mut ws.rows);
    }
    let mut row = nt;
    for l in 0..er.layers {
        let layer_rows = row;
        let h0 = pass.first_pass::<F, W, H>(l, next, (&mut ws.points, &ws.parts), &mut ws.rows, &mut row);
        if H && pass.eas {
            pass.eas_rows::<F, W>(l, &mut ws.rows, layer_rows..row);
            row += 5;
        }
        let al = pass.eas_parameters(l, &h0);
        if l < alpha.len() {
            alpha[l] = al;
        }
        let sums = Sums { parts_f: &mut ws.parts.f, ans: &mut ansf, geo: &mut geo };
        out.energy += pass.second_pass::<F, H>(l, &al, &ws.points, sums, ws.want_energy);
    }
    for (plane, t) in er.plane.iter().zip(&ws.parts.f) {
        plane.add_transposed(t, &mut out.f);
    }
    if let Some(rq) = pass.rows_q {
        ansf.add_force(&mut out.f, rq);
    }
    if H {
        let upper = pass.sym && ws.upper_only;
        pass.finish_tangent::<F, W>(&ws.rows, row, &mut geo, (&mut out.h, upper));
        out.upper = upper;
    }
    if !out.f.iter().all(|v| v.is_finite()) || !out.energy.is_finite() {
        return Err(KernelError::NonFinite);
    }
    Ok(())
}

impl PositionParts {
    /// The derivative parts of u and (damped) of the rates at every in-plane position, and the
    /// force's parts cleared.
    #[inline(always)]
    fn start(&mut self, er: &ElementRef, u: &[V3; 8], qd: &[V3; 8], damped: bool) {
        for (p, plane) in er.plane.iter().enumerate() {
            self.u[p] = plane.parts(u);
            if damped {
                self.qd[p] = plane.parts(qd);
            }
            self.f[p] = [[0.0; 3]; 5];
        }
    }
}

/// What stays fixed over one evaluation: the element, the request's weights, the paths it
/// takes and the per-element data, shared by the passes over the points.
struct Pass<'a> {
    er: &'a ElementRef,
    data: ElementData,
    /// Weight of the stiffness tangent (the geometric part).
    ck: f64,
    /// Damping coefficient alpha_d (s), and whether it is nonzero.
    ad: f64,
    damped: bool,
    ans: bool,
    eas: bool,
    /// Symmetric tangent (upper chunks and a mirror): undamped, or asked for.
    sym: bool,
    /// Rows of X per point (3 with ANS, 6 without), points per layer, in-plane positions.
    per_point: usize,
    npl: usize,
    nip: usize,
    /// The ANS rows of B(q) and of B(qbar), where they are set.
    rows_q: Option<&'a AnsRows>,
    rows_bar: Option<&'a AnsRows>,
}

/// One point's state after the first pass: derivatives of q and of the rates there, strains,
/// the stresses without EAS and `(C G)^T (eps + alpha_d eps_dot)`.
struct PointState {
    r: [V3; 3],
    rd: [V3; 3],
    eps: [f64; 6],
    s0: [f64; 6],
    hp: [f64; 5],
}

/// The sums the second pass adds to: the force's parts per in-plane position, the ANS
/// resultants of the force and the geometric stiffness.
struct Sums<'a> {
    parts_f: &'a mut [[V3; 5]],
    ans: &'a mut AnsResultants,
    geo: &'a mut Geometric,
}

impl<'a> Pass<'a> {
    #[inline(always)]
    fn new(
        er: &'a ElementRef,
        req: &EvalRequest,
        data: ElementData,
        per_point: usize,
        (rows_q, rows_bar): (Option<&'a AnsRows>, Option<&'a AnsRows>),
    ) -> Self {
        let damped = er.damping != 0.0;
        Pass {
            er,
            data,
            ck: req.ck,
            ad: er.damping,
            damped,
            ans: er.remedies.ans,
            eas: er.remedies.eas,
            sym: !damped || req.symmetric,
            per_point,
            npl: er.points_per_layer,
            nip: er.points_in_plane.max(1),
            rows_q,
            rows_bar,
        }
    }

    /// With ANS, the rows of `A` in X (the four dense ones) and `D A` in Y.
    #[inline(always)]
    fn start_rows<const F: bool>(&self, rows: &mut TangentRows) {
        if let Some(rq) = self.rows_q {
            rq.store(&mut rows.xs);
            let d = &self.er.factors.d;
            match (self.sym, self.rows_bar) {
                (true, _) => rq.d_times::<F>(d, self.data.fsym, &mut rows.ys[..8]),
                (false, Some(rb)) => rb.d_times::<F>(d, 1.0, &mut rows.ys[..8]),
                (false, None) => unreachable!("the damped exact tangent builds the ANS rows of qbar"),
            }
        }
    }

    /// The first pass over the points of layer `l`: their states stored, the tangent's rows
    /// from row `row` on (advanced past them); returns the layer's EAS residual without the
    /// parameters, `h0 = sum w (C G)^T (eps + alpha_d eps_dot)`.
    #[inline(always)]
    fn first_pass<const F: bool, const W: usize, const H: bool>(
        &self,
        l: usize,
        next: Option<&ElementRef>,
        (points, parts): (&mut PointStates, &PositionParts),
        rows: &mut TangentRows,
        row: &mut usize,
    ) -> [f64; 5] {
        let (npl, nip) = (self.npl, self.nip);
        let mut h0 = [0.0; 5];
        if H && self.eas && !self.sym && !self.ans {
            rows.gbar = [[0.0; 24]; 5];
        }
        for (ip, pt) in self.er.points[l * npl..(l + 1) * npl].iter().enumerate() {
            let gi = l * npl + ip;
            if let Some(n) = next {
                n.prefetch_point(gi);
            }
            let st = self.point_state::<F>(pt, &parts.u[ip % nip], &parts.qd[ip % nip]);
            for a in 0..5 {
                h0[a] = madd::<F>(pt.w, st.hp[a], h0[a]);
            }
            if H {
                self.point_rows::<F, W>((gi, ip), pt, &st, rows, *row);
                *row += self.per_point;
            }
            points.r[gi] = st.r;
            points.eps[gi] = st.eps;
            points.stress0[gi] = st.s0;
        }
        h0
    }

    /// Strains, strain rates and the stresses without EAS at one point, from its in-plane
    /// position's parts of u and of the rates.
    #[inline(always)]
    fn point_state<const F: bool>(&self, pt: &PointRef, parts_u: &[V3; 5], parts_qd: &[V3; 5]) -> PointState {
        let du = point_derivatives(parts_u, pt.zeta);
        let (r, eps) = strain_of(&du, pt, self.data.samples.as_ref());
        let mut eff = eps;
        let mut rd = [[0.0; 3]; 3];
        if self.damped {
            let rate;
            let rdp = point_derivatives(parts_qd, pt.zeta);
            let ans_rates = self.ans.then_some((&self.data.rate_z, &self.data.rate_s));
            (rd, rate) = strain_rate(pt, &r, rdp, ans_rates);
            for k in 0..6 {
                eff[k] += self.ad * rate[k];
            }
        }
        // s0 = C eff and hp = (C G)^T eff, as sums of rows (C is symmetric)
        // (the point's (C G)^T eff is summed apart, so that h0's chain of dependent additions
        // is one per point, not six)
        let mut s0 = [0.0; 6];
        let mut hp = [0.0; 5];
        for (b, (cb, gb)) in pt.c_par.iter().zip(&pt.cg_par).enumerate() {
            for a in 0..6 {
                s0[a] = madd::<F>(cb[a], eff[b], s0[a]);
            }
            if self.eas {
                for a in 0..5 {
                    hp[a] = madd::<F>(gb[a], eff[b], hp[a]);
                }
            }
        }
        PointState { r, rd, eps, s0, hp }
    }

    /// The tangent's rows of point `gi` (number `ip` in its layer) at row `row` of X and Y.
    #[inline(always)]
    fn point_rows<const F: bool, const W: usize>(
        &self,
        (gi, ip): (usize, usize),
        pt: &PointRef,
        st: &PointState,
        rows: &mut TangentRows,
        row: usize,
    ) {
        let (ans, nip) = (self.ans, self.nip);
        let TangentRows { xs, ys, bt: bts, gbar } = rows;
        let bi = InPlane::new(pt, &st.r);
        // the transverse rows: with ANS those of the point's in-plane position (of q at
        // 0..3 nip, of qbar after), set at the first layer's points; without, the point's
        let pos = 3 * (ip % nip);
        if ans && gi < nip {
            b_transverse(pt, &st.r, self.rows_q, rows3(bts, pos));
            if !self.sym {
                b_transverse(pt, &st.r, self.rows_bar, rows3(bts, 3 * nip + pos));
            }
        }
        let bt_point;
        let bt = if ans {
            rows3_ref(bts, pos)
        } else {
            let mut own = [[0.0; 24]; 3];
            b_transverse(pt, &st.r, None, &mut own);
            bt_point = own;
            &bt_point
        };
        let pf = &self.er.factors.points[gi];
        if self.sym {
            // X = Z, Y = fsym Z (and the transverse rows without ANS)
            // (with ANS the product takes Y from X: `gram_tile`)
            let fsym = self.data.fsym;
            let y = (!ans).then(|| (rows3(ys, row), fsym));
            z_rows::<F, W>(pf, (&bi, bt), rows3(xs, row), y);
            if !ans {
                *rows3(xs, row + 3) = *bt;
                mat3_rows::<F>(&pf.ws, fsym, bt, rows3(ys, row + 3));
            }
        } else {
            let bt_bar = ans.then(|| rows3_ref(bts, 3 * nip + pos));
            self.exact_rows::<F, W>((pt, pf), st, (&bi, bt, bt_bar), (xs, ys, gbar), row);
        }
    }

    /// The damped exact tangent's rows of a point: Y from B(qbar), the symmetric part and
    /// d(damping stress)/dq through B(q) qd in one product (`b`: the rows of B(q), and with ANS
    /// the transverse rows of B(qbar)).
    #[inline(always)]
    fn exact_rows<const F: bool, const W: usize>(
        &self,
        (pt, pf): (&PointRef, &PointFactors),
        st: &PointState,
        (bi, bt, bt_bar): (&InPlane, &Rows3, Option<&Rows3>),
        (xs, ys, gbar): (&mut [[f64; 24]], &mut [[f64; 24]], &mut G5),
        row: usize,
    ) {
        let (fsym, kd) = (self.data.fsym, self.data.kd);
        let (r, rd) = (&st.r, &st.rd);
        let rbar: [V3; 3] = array_of(|m| array_of(|d| fsym * r[m][d] + kd * rd[m][d]));
        let bi_bar = InPlane::new(pt, &rbar);
        let bt_own;
        let bt_bar = match bt_bar {
            Some(rows) => rows,
            None => {
                let mut own = [[0.0; 24]; 3];
                b_transverse(pt, &rbar, None, &mut own);
                bt_own = own;
                &bt_own
            }
        };
        let bbar_rows = (&bi_bar, bt_bar);
        z_rows::<F, W>(pf, (bi, bt), rows3(xs, row), None);
        z_rows::<F, W>(pf, bbar_rows, rows3(ys, row), None);
        if !self.ans {
            *rows3(xs, row + 3) = *bt;
            mat3_rows::<F>(&pf.ws, 1.0, bt_bar, rows3(ys, row + 3));
            if self.eas {
                // (with ANS Gbar follows from the rows of Y, as G1 from those of X)
                add_cgt_b::<F>(gbar, &pt.cg_par, (&bi_bar.rows(), bt_bar), pt.w);
            }
        }
    }

    /// The condensation `-G1^T kaa^-1 Gbar` of layer `l` as 5 more rows of X and Y after the
    /// layer's rows `layer` (see below).
    #[inline(always)]
    fn eas_rows<const F: bool, const W: usize>(&self, l: usize, rows: &mut TangentRows, layer: std::ops::Range<usize>) {
        // G1 = sum w (T^T C G)^T B(q) and Gbar the same with B(qbar) (fsym G1 when symmetric).
        // The rows' fixed weights give M^T G1 and M^T Gbar (kaa^-1 = M M^T): from the layer's
        // rows and the ANS rows it shares; Gbar of compatible transverse strains is the plain
        // sum, multiplied here.
        // (with ANS the eight rows of A first, then the layer's rows)
        let (fac, npl, per_point) = (&self.er.factors, self.npl, self.per_point);
        let weights = &fac.row_weights[l * npl * per_point..(l + 1) * npl * per_point];
        let aw: &[[f64; 5]] = if self.ans { &fac.a_weights[l] } else { &[] };
        let (xs_done, xs_rest) = rows.xs.split_at_mut(layer.end);
        let g1 = xs_rest.first_chunk_mut::<5>().expect("workspace sized for the element's rows");
        let (ys_done, ys_rest) = rows.ys.split_at_mut(layer.end);
        let y = ys_rest.first_chunk_mut::<5>().expect("workspace sized for the element's rows");
        let layer_x = &xs_done[layer.start..];
        let (thick, x_shear) = self.rows_q.map_or((None, (aw, &[][..])), |rq| rq.weighted(aw));
        // G1, and Y = -fsym G1 with it when symmetric without ANS (with ANS the product takes
        // these rows of Y from X)
        let scaled = (self.sym && !self.ans).then_some((&mut *y, -self.data.fsym));
        weighted_rows::<F, W, 2>(thick, [x_shear, (weights, layer_x)], &mut WeightedOut { g: Some(g1), scaled });
        match (self.sym, self.rows_bar) {
            (true, _) => {}
            (false, Some(rb)) => {
                let (thick_bar, y_shear) = rb.weighted(aw);
                let y_segments = [y_shear, (weights, &ys_done[layer.start..])];
                weighted_rows::<F, W, 2>(thick_bar, y_segments, &mut WeightedOut { g: None, scaled: Some((y, -1.0)) });
            }
            (false, None) => *y = mat5_times::<F>(&fac.eas_mt[l], &rows.gbar, -1.0),
        }
    }

    /// The exact EAS solve of layer `l`: `h0 + kaa alpha = 0` (zero without EAS).
    #[inline(always)]
    fn eas_parameters(&self, l: usize, h0: &[f64; 5]) -> [f64; 5] {
        let mut al = [0.0; 5];
        if self.eas {
            let kinv = &self.er.eas_inv[l];
            for a in 0..5 {
                al[a] = -(0..5).map(|b| kinv[a][b] * h0[b]).sum::<f64>();
            }
        }
        al
    }

    /// The second pass over the points of layer `l`: the stresses with the EAS parameters `al`,
    /// added to the force's and the geometric stiffness' sums (the latter with `H`); returns the
    /// layer's strain energy (J) when `want_energy`, else 0.
    #[inline(always)]
    fn second_pass<const F: bool, const H: bool>(
        &self,
        l: usize,
        al: &[f64; 5],
        points: &PointStates,
        sums: Sums,
        want_energy: bool,
    ) -> f64 {
        let (npl, nip, ans) = (self.npl, self.nip, self.ans);
        let mut energy = 0.0;
        for (ip, pt) in self.er.points[l * npl..(l + 1) * npl].iter().enumerate() {
            let gi = l * npl + ip;
            let (eps, s0) = (&points.eps[gi], &points.stress0[gi]);
            let mut st = *s0;
            let mut ga = [0.0; 6];
            for a in 0..6 {
                ga[a] = (0..5).map(|b| pt.cg_par[a][b] * al[b]).sum();
                st[a] += ga[a];
            }
            let w = pt.w;
            let sw = [st[0] * w, st[1] * w, st[2] * w, st[3] * w, st[4] * w, st[5] * w];
            add_force_parts(&mut sums.parts_f[ip % nip], &sw, &points.r[gi], pt.zeta, ans);
            if ans {
                sums.ans.add(&sw, pt);
            }
            if want_energy {
                energy += 0.5 * w * self.point_energy(pt, (eps, s0), &ga, al);
            }
            if H {
                let w = pt.w * self.ck;
                let t: [f64; 6] = array_of(|a| w * st[a]);
                sums.geo.add::<F>(&t, pt, ans, self.sym);
            }
        }
        energy
    }

    /// `eps^T (C eps + 2 ga) + al^T G^T C G al` at one point (twice its energy density, J/m^3),
    /// with `ga = C G al`.
    #[inline(always)]
    fn point_energy(&self, pt: &PointRef, (eps, s0): (&[f64; 6], &[f64; 6]), ga: &[f64; 6], al: &[f64; 5]) -> f64 {
        let mut e = 0.0;
        for a in 0..6 {
            // C eps: the stored C eff when there is no rate part
            let ce = if self.damped { (0..6).map(|b| pt.c_par[a][b] * eps[b]).sum::<f64>() } else { s0[a] };
            e += eps[a] * (ce + 2.0 * ga[a]);
        }
        for a in 0..5 {
            for b in 0..5 {
                e += al[a] * pt.gcg[a][b] * al[b];
            }
        }
        e
    }

    /// `h = X^T Y` over the rows `..end` (upper chunks when symmetric; the ANS thickness rows
    /// added apart), plus the geometric stiffness, mirrored when symmetric unless `upper`.
    #[inline(always)]
    fn finish_tangent<const F: bool, const W: usize>(
        &self,
        rows: &TangentRows,
        end: usize,
        geo: &mut Geometric,
        (h, upper): (&mut [[f64; 24]; 24], bool),
    ) {
        let g0 = if self.ans { 4 } else { 0 };
        let (x, y) = (&rows.xs[g0..end], &rows.ys[g0..end]);
        if self.sym && self.ans {
            let a = (&rows.xs[4..8], &rows.ys[4..8]);
            let eas = if self.eas { 5 } else { 0 };
            let layers = LayerRows { rows: &rows.xs[8..end], points: self.per_point * self.npl, eas };
            store_tiles!(W, true, gram_tile(h, a, layers, self.data.fsym));
        } else if self.sym {
            store_tiles!(W, true, gemm_tile(h, x, y));
        } else {
            store_tiles!(W, false, gemm_tile(h, x, y));
        }
        if let Some(rq) = self.rows_q {
            rq.add_thickness_rows::<F>(h, &rows.ys[..4], self.sym);
        }
        geo.finish(h, self.er, self.ans, self.sym);
        if self.sym && !upper {
            // exactly symmetric: the upper triangle is the one computed in full
            mirror_upper(h);
        }
    }
}
