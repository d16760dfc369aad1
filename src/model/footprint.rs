//! The counts of a scene's model that the memory estimate needs, known before the model is
//! built: nodes, elements, the bytes of each, the node pairs of the matrix pattern.

use super::Dof;
use crate::element::factors::PointFactors;
use crate::element::reference::{ElementRef, PlanePosition, PointRef};
use crate::math::V3;
use crate::memory::Counts;
use crate::scene::{LoadSpec, MeshSpec, Scene};
use std::mem::size_of;

/// Bytes per node of the mesh and the DOF map: position and gradient, six coordinate kinds and
/// free indices, the point mass; and, transient, the rigid-body check of statics (union-find
/// parents, parts, spring stiffness per node).
const NODE_BYTES: usize =
    2 * size_of::<V3>() + 6 * (size_of::<Dof>() + size_of::<usize>()) + size_of::<f64>() + 5 * size_of::<usize>();
/// Heap blocks per element besides the `ElementRef` itself (its points, EAS inverses and the
/// four of the tangent's factors), with the allocator's bookkeeping.
const BLOCK_OVERHEAD: usize = 6 * 32;
/// Per element and edge load: the edge map built to find boundary edges (transient).
const EDGE_MAP_PER_ELEMENT: usize = 128;

/// The counts of the model of `scene` (validated).
pub(super) fn counts(scene: &Scene) -> Counts {
    let (nodes, elements, node_pairs) = mesh_counts(&scene.mesh);
    let layers = scene.layers.len();
    let points = scene.element.in_plane_points.pow(2) * scene.element.thickness_points * layers;
    // the tangent's factors: per point its factors and the EAS weights of its 3 rows (6
    // without ANS); per layer the weights of the 8 ANS rows and the EAS block's factor
    let rows_per_point = if scene.element.ans { 3 } else { 6 };
    let factors = points * (size_of::<PointFactors>() + rows_per_point * size_of::<[f64; 5]>())
        + layers * (size_of::<[[f64; 5]; 8]>() + size_of::<[[f64; 5]; 5]>());
    let element = size_of::<ElementRef>()
        + points * size_of::<PointRef>()
        + scene.element.in_plane_points.pow(2) * size_of::<PlanePosition>()
        + layers * size_of::<[[f64; 5]; 5]>()
        + factors
        + size_of::<[usize; 4]>()
        + BLOCK_OVERHEAD;
    let edge_loads = scene.loads.iter().filter(|l| matches!(l, LoadSpec::EdgeLoad { .. })).count();
    let pressures = scene.loads.iter().filter(|l| matches!(l, LoadSpec::Pressure { elements: None, .. })).count();
    let element_bytes = element + edge_loads * EDGE_MAP_PER_ELEMENT + pressures * size_of::<usize>();
    // every node set may hold every node
    let node_bytes = NODE_BYTES + scene.node_sets.len() * size_of::<usize>();
    Counts {
        nodes,
        elements,
        node_bytes: node_bytes as u64,
        element_bytes: element_bytes as u64,
        eas_slots: elements.saturating_mul(layers as u64),
        node_pairs,
    }
}

/// Nodes, elements and ordered node pairs sharing an element (each node with itself) of a
/// mesh: exact for the generated grids; for explicit meshes every element's 12 ordered pairs
/// are counted as unshared (at most all pairs).
fn mesh_counts(mesh: &MeshSpec) -> (u64, u64, u64) {
    match mesh {
        MeshSpec::Plate(p) => grid_counts(p.nx as u64, p.ny as u64),
        MeshSpec::CylinderPanel(c) => grid_counts(c.nx as u64, c.ny as u64),
        MeshSpec::Explicit(m) => {
            let (n, e) = (m.nodes.len() as u64, m.elements.len() as u64);
            (n, e, n.saturating_add(12u64.saturating_mul(e)).min(n.saturating_mul(n)))
        }
        // resolved into an explicit mesh before the model is built
        MeshSpec::File(_) => (0, 0, 0),
    }
}

/// A grid of `nx` x `ny` quads: each node pairs with itself, its neighbours along the grid
/// lines and across the diagonals of its quads.
fn grid_counts(nx: u64, ny: u64) -> (u64, u64, u64) {
    let nodes = (nx + 1) * (ny + 1);
    let lines = nx * (ny + 1) + ny * (nx + 1);
    let diagonals = 2 * nx * ny;
    (nodes, nx * ny, nodes + 2 * (lines + diagonals))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_pairs_match_the_pattern_of_one_and_two_quads() {
        // one quad: all 4 x 4 node pairs
        assert_eq!(grid_counts(1, 1), (4, 1, 16));
        // two quads side by side: 6 nodes; the middle two see all 6, the outer four see 4
        assert_eq!(grid_counts(2, 1), (6, 2, 2 * 6 + 4 * 4));
    }

    /// The estimate's bytes per element are what the built elements hold (the data an element
    /// loop reads, `ElementRef::data_bytes`) and the allocator's bookkeeping and the element's
    /// node indices beside it: for two plies with ANS, for one without, and for a 3x3 in-plane
    /// rule with three points per ply.
    #[test]
    fn element_bytes_cover_the_built_elements() {
        let text = include_str!("../../fmu/scenes/ort_cylinder.json");
        for (ans, layers, in_plane, thickness) in [(true, 2, 2, 2), (false, 1, 2, 2), (true, 2, 3, 3)] {
            let mut scene = Scene::from_json(text).expect("bundled scene");
            scene.element.ans = ans;
            scene.layers.truncate(layers);
            scene.element.in_plane_points = in_plane;
            scene.element.thickness_points = thickness;
            let estimate = counts(&scene).element_bytes as usize;
            let model = crate::model::Model::new(&scene).expect("model");
            // the bookkeeping of the element's heap blocks and its four node indices; without
            // ANS also the weights of the eight ANS rows, counted but not built
            let beside = BLOCK_OVERHEAD + size_of::<[usize; 4]>();
            let unbuilt = if ans { 0 } else { layers * size_of::<[[f64; 5]; 8]>() };
            for e in &model.elements {
                let held = e.data_bytes();
                assert_eq!(estimate, held + beside + unbuilt, "bytes estimated against held");
            }
        }
    }
}
