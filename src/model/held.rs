//! The rigid-body check of static analyses: every connected part of the mesh must be held
//! against all six rigid-body motions, or the tangent is singular.

use super::{HeldRow, Spring};
use crate::math::*;
use crate::mesh::Mesh;
use crate::scene::SceneError;
use std::collections::BTreeMap;

/// A static analysis needs every connected part of the mesh held against all six rigid-body
/// motions, or its tangent is singular. For each part, the six infinitesimal rigid motions of
/// the reference configuration (translations; rotations about the part's centroid, scaled by its
/// size, moving positions by w x (X - c) and gradients by w x D) are restricted to the held
/// constraint equations (fixed or prescribed coordinates, symmetry planes' normal components,
/// and springs with positive stiffness); a motion that none of them sees is an eigenvector of the 6x6 Gram matrix with a zero eigenvalue. The error says
/// which motion is free.
pub(super) fn check_held(mesh: &Mesh, rows: &[HeldRow], springs: &[Spring]) -> Result<(), SceneError> {
    let nn = mesh.num_nodes();
    // connected parts (union-find over the elements)
    let mut parent: Vec<usize> = (0..nn).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for e in &mesh.elements {
        for k in 1..4 {
            let (a, b) = (root(&mut parent, e[0]), root(&mut parent, e[k]));
            parent[a] = b;
        }
    }
    let mut parts: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
    for n in 0..nn {
        let r = root(&mut parent, n);
        parts.entry(r).or_default().push(n);
    }
    // the equations of every node: constraints, then springs along their stiff axes
    let mut by_node: Vec<Vec<HeldRow>> = vec![Vec::new(); nn];
    for r in rows {
        by_node[r.node].push(*r);
    }
    for sp in springs {
        for d in 0..3 {
            if sp.k[d] > 0.0 {
                let mut a = [0.0; 3];
                a[d] = 1.0;
                by_node[sp.node].push(HeldRow { node: sp.node, kind: 0, a });
            }
        }
    }
    for nodes in parts.values() {
        let mut c = [0.0; 3];
        for &n in nodes {
            c = add(&c, &mesh.positions[n]);
        }
        let c = scale(&c, 1.0 / nodes.len() as f64);
        let size = nodes.iter().map(|&n| norm(&sub(&mesh.positions[n], &c))).fold(0.0, f64::max).max(1e-300);
        let mut g = nalgebra::Matrix6::<f64>::zeros();
        let mut add_row = |m: &[f64; 6]| {
            for i in 0..6 {
                for j in 0..6 {
                    g[(i, j)] += m[i] * m[j];
                }
            }
        };
        for &n in nodes {
            let x = scale(&sub(&mesh.positions[n], &c), 1.0 / size);
            let dvec = mesh.gradients[n];
            for r in &by_node[n] {
                // row: the equation a . dv of the triple under each of the six unit motions
                let mut m = [0.0; 6];
                for w in 0..3 {
                    let mut axis = [0.0; 3];
                    axis[w] = 1.0;
                    if r.kind == 0 {
                        m[w] = r.a[w];
                        m[3 + w] = dot(&r.a, &cross(&axis, &x));
                    } else {
                        m[3 + w] = dot(&r.a, &cross(&axis, &dvec));
                    }
                }
                add_row(&m);
            }
        }
        let eig = nalgebra::SymmetricEigen::new(g);
        let (mut kmin, mut kmax) = (0, 0);
        for k in 0..6 {
            if eig.eigenvalues[k] < eig.eigenvalues[kmin] {
                kmin = k;
            }
            if eig.eigenvalues[k] > eig.eigenvalues[kmax] {
                kmax = k;
            }
        }
        let (lmin, lmax) = (eig.eigenvalues[kmin], eig.eigenvalues[kmax]);
        if lmax > 0.0 && lmin > 1e-9 * lmax {
            continue;
        }
        let v = eig.eigenvectors.column(kmin);
        let t = [v[0], v[1], v[2]];
        let w = [v[3] / size, v[4] / size, v[5] / size];
        let fmt = |a: &[f64; 3]| {
            let n = norm(a);
            let u = scale(a, 1.0 / n);
            let r = |x: f64| if x.abs() < 5e-7 { 0.0 } else { (x * 1e6).round() / 1e6 };
            format!("[{}, {}, {}]", r(u[0]), r(u[1]), r(u[2]))
        };
        let motion = if norm(&w) * size < 1e-6 {
            format!("the translation along {}", fmt(&t))
        } else {
            // velocity t + w x (X - c) = w x (X - p) with p = c + (w x t) / |w|^2 (plus a slide
            // along the axis)
            let p = add(&c, &scale(&cross(&w, &t), 1.0 / dot(&w, &w)));
            let r = |x: f64| (x * 1e6).round() / 1e6 + 0.0;
            format!("the rotation about the axis {} through [{}, {}, {}] m", fmt(&w), r(p[0]), r(p[1]), r(p[2]))
        };
        let part = if parts.len() > 1 {
            format!(" of the mesh part with nodes {}..{} ({} nodes)", nodes[0], nodes[nodes.len() - 1], nodes.len())
        } else {
            String::new()
        };
        return Err(SceneError::new(
            "constraints",
            format!(
                "the static analysis leaves a rigid-body motion free: {motion}{part} is held by no constraint or \
                 spring, so the stiffness is singular; fix more nodes or coordinates, add springs, or run a \
                 dynamic analysis"
            ),
        ));
    }
    Ok(())
}
