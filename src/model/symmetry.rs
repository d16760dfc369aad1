//! Symmetry planes by exact elimination. A plane with unit normal n holds n . (x - X) = 0 and
//! n . D = n . D0 on its nodes: one linear equation on a node's position triple and one on its
//! gradient triple. Per triple, the equations of every plane through the node are reduced
//! (Gauss-Jordan with the largest remaining coefficient as pivot) against the coordinates
//! other constraints already hold; each pivot coordinate becomes fixed (an equation along a
//! global axis) or linked to the triple's free coordinates (an oblique plane), so the reduced
//! system has the free coordinates only and no penalty.

use super::{Dof, HeldRow, Link};
use crate::math::*;
use crate::scene::SceneError;

/// The equations on one triple (node, kind) and the triple's reference values.
pub(super) struct Triple<'a> {
    pub node: usize,
    /// 0: position, 1: gradient.
    pub kind: usize,
    /// The reference position (m) or gradient of the node.
    pub reference: V3,
    /// The unit normals of the planes through the node, with the constraint index of each.
    pub normals: &'a [(usize, V3)],
}

/// A pivot of the elimination: `u_p = sum c_f u_f` over the triple's other coordinates.
#[derive(Clone, Copy)]
struct Pivot {
    p: usize,
    c: V3,
}

/// Below this relative size an equation is a combination of the others (redundant).
const REDUNDANT: f64 = 1e-10;

/// Eliminates the symmetry equations of one triple: marks its pivot coordinates in `dofs`
/// (Fixed, or Linked with a new entry in `links`) and returns the triple's constraint rows for
/// the rigid-body check. `path(k)` names the field of constraint `k` in errors.
pub(super) fn eliminate(
    t: &Triple,
    dofs: &mut [Dof],
    links: &mut Vec<Link>,
    path: impl Fn(usize) -> String,
) -> Result<Vec<(usize, V3)>, SceneError> {
    let base = 6 * t.node + 3 * t.kind;
    let held = |d: usize, dofs: &[Dof]| !matches!(dofs[base + d], Dof::Free(_));
    let mut pivots: Vec<Pivot> = Vec::new();
    let mut rows = Vec::new();
    for &(k, n) in t.normals {
        let mut r = n;
        for d in 0..3 {
            if r[d] != 0.0 {
                if let Dof::Prescribed(_) = dofs[base + d] {
                    return Err(SceneError::new(
                        &path(k),
                        format!(
                            "node {} has a prescribed coordinate {} that the plane's equation involves: a \
                             symmetry plane combines with `fix` only",
                            t.node,
                            crate::scene::COORDINATE_NAMES[3 * t.kind + d]
                        ),
                    ));
                }
            }
        }
        for d in 0..3 {
            if held(d, dofs) && !pivots.iter().any(|q| q.p == d) {
                r[d] = 0.0;
            }
        }
        for q in &pivots {
            let rp = r[q.p];
            if rp != 0.0 {
                r[q.p] = 0.0;
                for f in 0..3 {
                    r[f] += rp * q.c[f];
                }
            }
        }
        let p = (0..3).max_by(|&a, &b| r[a].abs().total_cmp(&r[b].abs())).unwrap_or(0);
        if r[p].abs() <= REDUNDANT {
            continue;
        }
        // u_p = -sum_{f != p} (r_f / r_p) u_f
        let mut c = [0.0; 3];
        for f in 0..3 {
            if f != p {
                c[f] = -r[f] / r[p];
            }
        }
        for q in &mut pivots {
            let cp = q.c[p];
            if cp != 0.0 {
                q.c[p] = 0.0;
                for f in 0..3 {
                    q.c[f] += cp * c[f];
                }
            }
        }
        pivots.push(Pivot { p, c });
        rows.push((k, n));
    }
    for q in &pivots {
        let g = base + q.p;
        let mut link = Link { coord: g, offset: t.reference[q.p], masters: [(0, 0.0); 2], count: 0 };
        for f in 0..3 {
            if q.c[f] != 0.0 {
                link.masters[link.count] = (base + f, q.c[f]);
                link.count += 1;
                link.offset -= q.c[f] * t.reference[f];
            }
        }
        dofs[g] = if link.count == 0 {
            Dof::Fixed
        } else {
            links.push(link);
            Dof::Linked(links.len() - 1)
        };
    }
    Ok(rows)
}

/// How the reaction of a triple splits between its constraints: with the rows `a_i` of the
/// coordinates `held` before the planes (global axes) and of the planes' independent normals,
/// r = sum lambda_i a_i; each plane's multiplier is `w . r`. Returns `(plane, w)`.
pub(super) fn shares(held: &[usize], planes: &[(usize, V3)]) -> Vec<(usize, V3)> {
    let mut a: Vec<V3> = held
        .iter()
        .map(|&d| {
            let mut e = [0.0; 3];
            e[d] = 1.0;
            e
        })
        .collect();
    a.extend(planes.iter().map(|p| p.1));
    let m = a.len();
    let g = nalgebra::DMatrix::from_fn(m, m, |i, j| dot(&a[i], &a[j]));
    let Some(gi) = g.try_inverse() else { return Vec::new() };
    planes
        .iter()
        .enumerate()
        .map(|(j, &(k, _))| {
            let row = held.len() + j;
            let mut w = [0.0; 3];
            for (i, ai) in a.iter().enumerate() {
                w = add(&w, &scale(ai, gi[(row, i)]));
            }
            (k, w)
        })
        .collect()
}

/// The rigid-body check's rows of the coordinates held one by one (fixed or prescribed; the
/// linked ones come with their plane's row).
pub(super) fn axis_rows(dofs: &[Dof], out: &mut Vec<HeldRow>) {
    for (g, d) in dofs.iter().enumerate() {
        if matches!(d, Dof::Fixed | Dof::Prescribed(_)) {
            let mut a = [0.0; 3];
            a[g % 3] = 1.0;
            out.push(HeldRow { node: g / 6, kind: (g % 6) / 3, a });
        }
    }
}
