//! Meshes: nodes with reference position and transverse gradient, quads by node index, and the
//! generators `plate` and `cylinder_panel`.

use crate::math::*;
use crate::memory::{try_with_capacity, AllocError};

/// A shell mesh in its reference configuration.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Node positions X (m), on the laminate's mid-surface.
    pub positions: Vec<V3>,
    /// Node transverse gradients D (unit shell normals at set-up).
    pub gradients: Vec<V3>,
    /// Quads: node indices A, B, C, D counter-clockwise about D.
    pub elements: Vec<[usize; 4]>,
}

impl Mesh {
    /// A flat rectangular plate of `nx` x `ny` elements spanning `lx` along `ex` and `ly` along
    /// `ey` from `origin`. Node (i, j) has index `j (nx + 1) + i`; D = ex x ey (normalised).
    pub fn plate(origin: V3, ex: V3, ey: V3, lx: f64, ly: f64, nx: usize, ny: usize) -> Result<Mesh, AllocError> {
        let ux = normalize(&ex);
        // make the second axis orthogonal to the first
        let ey_o = sub(&ey, &scale(&ux, dot(&ey, &ux)));
        let uy = normalize(&ey_o);
        let n = normalize(&cross(&ux, &uy));
        let mut m = Mesh::grid(nx, ny)?;
        for j in 0..=ny {
            for i in 0..=nx {
                let x = lx * i as f64 / nx as f64;
                let y = ly * j as f64 / ny as f64;
                m.positions.push(add(&origin, &add(&scale(&ux, x), &scale(&uy, y))));
                m.gradients.push(n);
            }
        }
        Ok(m)
    }

    /// A cylindrical panel: radius `r`, opening angle `phi` (rad), length `l` along +y; node
    /// (k, j) at (r sin phi_k, l j/ny, r (1 - cos phi_k)) with phi_k = k phi / nx and
    /// D = (-sin phi_k, 0, cos phi_k). Node (k, j) has index `j (nx + 1) + k`.
    pub fn cylinder_panel(r: f64, phi: f64, l: f64, nx: usize, ny: usize) -> Result<Mesh, AllocError> {
        let mut m = Mesh::grid(nx, ny)?;
        for j in 0..=ny {
            for k in 0..=nx {
                let p = phi * k as f64 / nx as f64;
                let y = l * j as f64 / ny as f64;
                m.positions.push([r * p.sin(), y, r * (1.0 - p.cos())]);
                m.gradients.push([-p.sin(), 0.0, p.cos()]);
            }
        }
        Ok(m)
    }

    /// The elements of an `nx` x `ny` grid, with room for its nodes.
    fn grid(nx: usize, ny: usize) -> Result<Mesh, AllocError> {
        let nodes = (nx + 1) * (ny + 1);
        Ok(Mesh {
            positions: try_with_capacity(nodes, "node positions")?,
            gradients: try_with_capacity(nodes, "node gradients")?,
            elements: grid_quads(nx, ny)?,
        })
    }

    pub fn num_nodes(&self) -> usize {
        self.positions.len()
    }

    /// The element's reference nodal vectors `[r_A, D_A, ..., r_D, D_D]`.
    pub fn element_vectors(&self, e: usize) -> [V3; 8] {
        let mut q = [[0.0; 3]; 8];
        for (k, &n) in self.elements[e].iter().enumerate() {
            q[2 * k] = self.positions[n];
            q[2 * k + 1] = self.gradients[n];
        }
        q
    }

    /// The reference bounding box of the nodes: lowest and highest coordinates (m).
    pub fn bounding_box(&self) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &self.positions {
            for d in 0..3 {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
        }
        (lo, hi)
    }

    /// Largest bounding-box extent (m): the length scale of the mesh.
    pub fn extent(&self) -> f64 {
        let (lo, hi) = self.bounding_box();
        (0..3).map(|d| hi[d] - lo[d]).fold(0.0, f64::max)
    }
}

fn grid_quads(nx: usize, ny: usize) -> Result<Vec<[usize; 4]>, AllocError> {
    let mut el = try_with_capacity(nx * ny, "element nodes")?;
    for j in 0..ny {
        for i in 0..nx {
            let a = j * (nx + 1) + i;
            el.push([a, a + 1, a + nx + 2, a + nx + 1]);
        }
    }
    Ok(el)
}

/// Each node's neighbours: the nodes of the elements it belongs to, itself included, sorted
/// (empty for a node of no element). `num_nodes` nodes, quads `elements` by node index.
pub(crate) fn node_neighbours(num_nodes: usize, elements: &[[usize; 4]]) -> Result<Vec<Vec<usize>>, AllocError> {
    let mut adj: Vec<Vec<usize>> = try_with_capacity(num_nodes, "node adjacency")?;
    adj.resize_with(num_nodes, Vec::new);
    for el in elements {
        for &a in el {
            adj[a].extend_from_slice(el);
        }
    }
    for a in &mut adj {
        a.sort_unstable();
        a.dedup();
    }
    Ok(adj)
}
