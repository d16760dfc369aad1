//! The material part of the tangent in factored form, fixed in the reference configuration.
//!
//! At a quadrature point split the strain rows of `B` into the in-plane rows `B_i`
//! (xx, yy, xy) and the transverse rows `B_t` (zz, xz, yz), and the parametric ply stiffness
//! `C` into the matching blocks. Eliminating the in-plane block gives
//!
//! `w B^T C B = Z^T Z + B_t^T (w S) B_t`,  `Z = L^T (B_i + E B_t)`,
//!
//! with `L L^T = w C_ii` (Cholesky), `E = C_ii^-1 C_it` and the Schur complement
//! `S = C_tt - C_ti E`. `Z` takes 15 row operations per point where `C B` takes 36, and the
//! tangent's product `Z^T Z` is symmetric by construction.
//!
//! With ANS the transverse rows of every point are combinations `B_t = W A` of eight rows `A`
//! per element (the four corner thickness rows and the four shear-sampling rows; `W` holds the
//! point's shape values and ANS weights), so the transverse part of the whole element is
//! `A^T D A` with the 8x8 `D = sum_p W_p^T (w S)_p W_p`, summed here once.
//!
//! The EAS coupling of a point, `w (C G)^T B`, is in the same rows `Omega^T Z + w (S G_t)^T B_t`
//! with `Omega = w L^-1 (C G)_i`: fixed weights of the rows the tangent stores anyway. The
//! weights are stored times `M` (`M M^T = K^-1`, the layer's inverse EAS block), so that the
//! rows they give are the condensation's own factor.

use crate::math::{back_substitute_transposed, cholesky_lower, forward_substitute};

/// What the factors of one quadrature point are made of (the point's reference data).
#[derive(Clone, Copy, Debug)]
pub(crate) struct PointStiffness<'a> {
    /// Gauss weight times det J0 (m^3).
    pub w: f64,
    /// The parametric ply stiffness `T^T C T` (Pa).
    pub c: &'a [[f64; 6]; 6],
    /// The EAS coupling `T^T C G`.
    pub cg: &'a [[f64; 5]; 6],
    /// Shape values (the corner thickness weights) and ANS shear weights at the point.
    pub sv: &'a [f64; 4],
    pub aw: &'a [f64; 4],
}

/// Which block the factors could not be made of: it is not positive definite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum NotPositiveDefinite {
    /// The in-plane block of a point's stiffness.
    InPlaneStiffness,
    /// A layer's inverse EAS block.
    EasBlock,
}

/// The factored stiffness of one quadrature point.
#[derive(Clone, Debug)]
pub struct PointFactors {
    /// `L^T` (upper triangular), `L L^T = w C_ii` (N m).
    pub lt: [[f64; 3]; 3],
    /// `E = C_ii^-1 C_it` (dimensionless).
    pub e: [[f64; 3]; 3],
    /// `w S`, the weighted Schur complement of the in-plane block (N m).
    pub ws: [[f64; 3]; 3],
}

/// The factored stiffness of one element.
#[derive(Clone, Debug)]
pub struct TangentFactors {
    /// One per quadrature point, in the order of `ElementRef::points`.
    pub points: Vec<PointFactors>,
    /// The EAS coupling weights (one 5-vector per row) of each point's rows, point after
    /// point: its 3 `Z` rows, and with compatible transverse strains its 3 `B_t` rows.
    pub row_weights: Vec<[f64; 5]>,
    /// With ANS: `D`, the transverse stiffness on the eight per-element rows `A` (N m).
    pub d: [[f64; 8]; 8],
    /// With ANS, per layer: the EAS coupling weights of the eight rows `A`.
    pub a_weights: Vec<[[f64; 5]; 8]>,
    /// Per layer `M^T`, with `M M^T` the inverse EAS block (Cholesky). The weights above give
    /// `M^T G1` instead of `G1`, so that the condensation `-G1^T K^-1 Gbar` is the product of
    /// the rows they give, `-(M^T G1)^T (M^T Gbar)`.
    pub eas_mt: Vec<[[f64; 5]; 5]>,
}

/// The map `W` (3x8) from the eight per-element ANS rows to a point's transverse rows.
pub(crate) fn ans_map(pt: &PointStiffness) -> [[f64; 8]; 3] {
    let (sv, aw) = (&pt.sv, &pt.aw);
    [
        [sv[0], sv[1], sv[2], sv[3], 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, aw[0], aw[1], 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, aw[2], aw[3]],
    ]
}

/// The EAS coupling weights of three rows (one 5-vector per row).
type RowWeights = [[f64; 5]; 3];

/// A point's factors and the EAS weights of its `Z` rows (`omega`) and `B_t` rows (`omega_t`).
fn point_factors(pt: &PointStiffness) -> Option<(PointFactors, RowWeights, RowWeights)> {
    let (c, w) = (pt.c, pt.w);
    let cii: [[f64; 3]; 3] = std::array::from_fn(|a| std::array::from_fn(|b| w * c[a][b]));
    let l = cholesky_lower(&cii)?;
    // E = C_ii^-1 C_it = w (L L^T)^-1 C_it, column by column
    let mut e = [[0.0; 3]; 3];
    for col in 0..3 {
        let mut x: [f64; 3] = std::array::from_fn(|a| w * c[a][3 + col]);
        forward_substitute(&l, &mut x);
        back_substitute_transposed(&l, &mut x);
        for a in 0..3 {
            e[a][col] = x[a];
        }
    }
    let ws: [[f64; 3]; 3] = std::array::from_fn(|a| {
        std::array::from_fn(|b| w * (c[3 + a][3 + b] - (0..3).map(|k| c[k][3 + a] * e[k][b]).sum::<f64>()))
    });
    let cg = pt.cg;
    let mut omega = [[0.0; 5]; 3];
    for m in 0..5 {
        let mut x: [f64; 3] = std::array::from_fn(|a| w * cg[a][m]);
        forward_substitute(&l, &mut x);
        for a in 0..3 {
            omega[a][m] = x[a];
        }
    }
    let omega_t: RowWeights = std::array::from_fn(|a| {
        std::array::from_fn(|m| w * (cg[3 + a][m] - (0..3).map(|k| e[k][a] * cg[k][m]).sum::<f64>()))
    });
    let lt = std::array::from_fn(|a| std::array::from_fn(|b| l[b][a]));
    Some((PointFactors { lt, e, ws }, omega, omega_t))
}

impl TangentFactors {
    /// From the element's points (`npl` per layer) and the layers' inverse EAS blocks; `ans`:
    /// the transverse rows are the ANS combinations of the eight per-element rows.
    pub(crate) fn new(
        points: &[PointStiffness],
        npl: usize,
        ans: bool,
        eas_inv: &[[[f64; 5]; 5]],
    ) -> Result<Self, NotPositiveDefinite> {
        let layers = points.len() / npl.max(1);
        let m: Vec<[[f64; 5]; 5]> =
            eas_inv.iter().map(cholesky_lower).collect::<Option<_>>().ok_or(NotPositiveDefinite::EasBlock)?;
        let times_m =
            |l: usize, w: &[f64; 5]| -> [f64; 5] { std::array::from_fn(|b| (0..5).map(|a| w[a] * m[l][a][b]).sum()) };
        let mut out = TangentFactors {
            points: Vec::with_capacity(points.len()),
            row_weights: Vec::with_capacity(6 * points.len()),
            d: [[0.0; 8]; 8],
            a_weights: vec![[[0.0; 5]; 8]; if ans { layers } else { 0 }],
            eas_mt: m.iter().map(|ml| std::array::from_fn(|a| std::array::from_fn(|b| ml[b][a]))).collect(),
        };
        for (i, pt) in points.iter().enumerate() {
            let (pf, omega, omega_t) = point_factors(pt).ok_or(NotPositiveDefinite::InPlaneStiffness)?;
            let l = i / npl;
            let (omega, omega_t) = (omega.map(|w| times_m(l, &w)), omega_t.map(|w| times_m(l, &w)));
            out.row_weights.extend_from_slice(&omega);
            if ans {
                let wm = ans_map(pt);
                let aw = &mut out.a_weights[l];
                for m in 0..8 {
                    for a in 0..3 {
                        for n in 0..8 {
                            out.d[m][n] += wm[a][m] * (0..3).map(|b| pf.ws[a][b] * wm[b][n]).sum::<f64>();
                        }
                        for k in 0..5 {
                            aw[m][k] += wm[a][m] * omega_t[a][k];
                        }
                    }
                }
            } else {
                out.row_weights.extend_from_slice(&omega_t);
            }
            out.points.push(pf);
        }
        Ok(out)
    }
}
