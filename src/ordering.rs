//! A fill-reducing ordering of the unknowns from the mesh: geometric nested dissection.
//!
//! The nodes are split recursively at the median of their longest extent; the nodes of one half
//! that touch the other (through a shared element) form the separator, ordered after both
//! halves. On a shell mesh the separators are lines of nodes, so the Cholesky factor's elimination
//! tree is balanced and its top supernodes are large dense blocks: less fill than the minimum
//! degree ordering on large meshes, and blocks big enough for a second thread to share.

use crate::linsolve::LinearSolver;
use crate::math::V3;
use crate::memory::AllocError;
use crate::mesh::node_neighbours;
use crate::model::Model;
pub use crate::split_cholesky::Split;

/// The smallest system offered the nested-dissection ordering: below it the minimum degree
/// fills about as little, and the second symbolic analysis would not pay (BENCHMARKS.md,
/// "Threads", 2026-12-22: 5-8 % less fill from 3,600 unknowns).
pub const MIN_UNKNOWNS: usize = 5000;

/// The node sets at which the dissection stops (their nodes keep the order they are in).
const LEAF_NODES: usize = 2;

/// The dissection's working state: the mesh, and a tag per node naming the set it was last
/// put in.
struct Dissection<'a> {
    positions: &'a [V3],
    /// Each node's neighbours (itself included).
    adjacency: Vec<Vec<usize>>,
    tag: Vec<usize>,
    next_tag: usize,
    order: Vec<usize>,
    /// The node counts of the two halves of the first cut.
    top: Option<[usize; 2]>,
}

impl Dissection<'_> {
    /// Appends the nodes of `set` to the order: each half dissected, then the separator.
    fn dissect(&mut self, set: &mut [usize]) {
        if set.len() <= LEAF_NODES {
            self.order.extend_from_slice(set);
            return;
        }
        let mid = self.split(set);
        let (first, second) = set.split_at_mut(mid);
        let tag = self.next_tag;
        self.next_tag += 1;
        for &n in first.iter() {
            self.tag[n] = tag;
        }
        // the second half's nodes that touch the first half separate the two
        let touches = |d: &Self, n: usize| d.adjacency[n].iter().any(|&m| d.tag[m] == tag);
        let mut k = 0;
        for i in 0..second.len() {
            if !touches(self, second[i]) {
                second.swap(i, k);
                k += 1;
            }
        }
        let (rest, separator) = second.split_at_mut(k);
        if self.top.is_none() {
            self.top = Some([first.len(), rest.len()]);
        }
        self.dissect(first);
        self.dissect(rest);
        self.order.extend_from_slice(separator);
    }

    /// Reorders `set` into two halves along its longest extent and returns the first's length:
    /// the nodes below the median coordinate, so that nodes level with the median (a grid line)
    /// start the second half; split by count where they would leave a half empty.
    fn split(&self, set: &mut [usize]) -> usize {
        let axis = self.longest_axis(set);
        let mid = set.len() / 2;
        let p = self.positions;
        set.select_nth_unstable_by(mid, |&a, &b| p[a][axis].total_cmp(&p[b][axis]).then(a.cmp(&b)));
        let median = p[set[mid]][axis];
        let below = set[..mid].iter().filter(|&&n| p[n][axis] < median).count();
        if below == 0 {
            return mid;
        }
        // the nodes of the first part level with the median move to the second
        let mut k = 0;
        for i in 0..mid {
            if p[set[i]][axis] < median {
                set.swap(i, k);
                k += 1;
            }
        }
        k
    }

    /// The coordinate axis along which the nodes of `set` spread the most.
    fn longest_axis(&self, set: &[usize]) -> usize {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for &n in set {
            for d in 0..3 {
                lo[d] = lo[d].min(self.positions[n][d]);
                hi[d] = hi[d].max(self.positions[n][d]);
            }
        }
        (0..3).max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b]))).unwrap_or(0)
    }
}

/// A nested-dissection order of the unknowns.
pub struct Dissected {
    /// `perm[new] = old`.
    pub perm: Vec<usize>,
    /// The unknowns of the first cut's halves and separator, in that order (None when the
    /// mesh is too small to be cut).
    pub split: Option<Split>,
}

/// The unknowns in nested-dissection order, where unknown `k` is a coordinate of node
/// `node_of[k]` of a mesh with node `positions` (m) and quads `elements`. The unknowns of one
/// node stay together, in their given order.
pub fn nested_dissection(
    positions: &[V3],
    elements: &[[usize; 4]],
    node_of: &[usize],
) -> Result<Dissected, AllocError> {
    let num_nodes = positions.len();
    let mut d = Dissection {
        positions,
        adjacency: node_neighbours(num_nodes, elements)?,
        tag: vec![usize::MAX; num_nodes],
        next_tag: 0,
        order: Vec::with_capacity(num_nodes),
        top: None,
    };
    // only the nodes that carry unknowns take part
    let mut count = vec![0; num_nodes];
    for &n in node_of {
        count[n] += 1;
    }
    let mut set: Vec<usize> = (0..num_nodes).filter(|&n| count[n] > 0).collect();
    d.dissect(&mut set);
    let mut rank = vec![0; num_nodes];
    for (r, &n) in d.order.iter().enumerate() {
        rank[n] = r;
    }
    let mut perm: Vec<usize> = (0..node_of.len()).collect();
    perm.sort_by_key(|&k| (rank[node_of[k]], k));
    let unknowns = |nodes: &[usize]| nodes.iter().map(|&n| count[n]).sum::<usize>();
    let split = d.top.map(|[f, r]| Split {
        first: unknowns(&d.order[..f]),
        second: unknowns(&d.order[f..f + r]),
        separator: unknowns(&d.order[f + r..]),
    });
    Ok(Dissected { perm, split })
}

/// Offers the nested dissection of `model`'s mesh to `lin` (the solver of its free
/// coordinates) when the system has at least [`MIN_UNKNOWNS`] unknowns; the solver keeps it
/// where it fills less than the minimum degree. Without the memory for the dissection the
/// solver keeps the minimum degree.
pub fn offer(model: &Model, lin: &mut LinearSolver) {
    if model.free.len() >= MIN_UNKNOWNS {
        // coordinate g belongs to node g / 6 (positions, then gradients)
        let node_of: Vec<usize> = model.free.iter().map(|&g| g / 6).collect();
        if let Ok(d) = nested_dissection(&model.mesh.positions, &model.mesh.elements, &node_of) {
            lin.set_ordering(d.perm, d.split);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Mesh;

    #[test]
    fn the_order_is_a_permutation_keeping_each_nodes_unknowns_together() {
        let m = Mesh::plate([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1.0, 1.0, 7, 7).unwrap();
        // six unknowns per node, the first column's nodes without unknowns
        let node_of: Vec<usize> = (0..m.positions.len()).filter(|n| n % 8 != 0).flat_map(|n| [n; 6]).collect();
        let perm = nested_dissection(&m.positions, &m.elements, &node_of).unwrap().perm;
        let mut seen = perm.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..node_of.len()).collect::<Vec<_>>());
        for block in perm.chunks(6) {
            assert!(block.iter().all(|&k| node_of[k] == node_of[block[0]]));
            assert!(block.windows(2).all(|w| w[0] < w[1]));
        }
    }

    #[test]
    fn the_last_nodes_separate_the_plate_into_two_halves() {
        // 2 m x 1 m, 32 x 16 elements: the first cut is across the long side, the line of 17
        // nodes at x = 1, ordered last
        let m = Mesh::plate([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 2.0, 1.0, 32, 16).unwrap();
        let node_of: Vec<usize> = (0..m.positions.len()).collect();
        let perm = nested_dissection(&m.positions, &m.elements, &node_of).unwrap().perm;
        let last: Vec<usize> = perm[perm.len() - 17..].to_vec();
        assert!(last.iter().all(|&n| (m.positions[n][0] - 1.0).abs() < 1e-12), "the line x = 1");
        // removing it leaves no element joining nodes on both sides
        for e in &m.elements {
            let sides: Vec<f64> = e.iter().filter(|n| !last.contains(n)).map(|&n| m.positions[n][0] - 1.0).collect();
            assert!(sides.iter().all(|&s| s < 0.0) || sides.iter().all(|&s| s > 0.0));
        }
    }

    /// The solver keeps nested dissection on a 48 x 48 plate with six unknowns per node (it
    /// fills less than the minimum degree there) and refuses the natural order (a band: more
    /// fill); both give the minimum-degree solution.
    #[test]
    fn the_solver_keeps_the_ordering_that_fills_less() {
        use crate::linsolve::Method;
        let m = Mesh::plate([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1.0, 1.0, 48, 48).unwrap();
        let nodes = m.positions.len();
        let adj = node_neighbours(nodes, &m.elements).unwrap();
        // (graph Laplacian + identity) x (identity + 0.1 ones) on 6 x 6 blocks: symmetric
        // positive definite, both triangles stored
        let n = 6 * nodes;
        let (mut cp, mut ri, mut v) = (vec![0], Vec::new(), Vec::new());
        for c in 0..n {
            // the neighbours include the node itself; its degree is the others
            for &a in &adj[c / 6] {
                let l = if a == c / 6 { adj[a].len() as f64 } else { -1.0 };
                for r in 6 * a..6 * a + 6 {
                    ri.push(r);
                    v.push(l * (0.1 + if r % 6 == c % 6 { 1.0 } else { 0.0 }));
                }
            }
            cp.push(ri.len());
        }
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).cos()).collect();
        let solve = |given: Option<Dissected>, threads: usize| {
            let mut s = LinearSolver::with_method(n, &cp, &ri, Method::Supernodal).unwrap();
            if let Some(d) = given {
                s.set_ordering(d.perm, d.split);
            }
            s.set_threads(threads);
            // a second factorization of other values on the same analysis
            let twice: Vec<f64> = v.iter().map(|x| 2.0 * x).collect();
            s.factorize(&twice, true).unwrap();
            s.factorize(&v, true).unwrap();
            let mut x = b.clone();
            s.solve(&mut x).unwrap();
            (x, s.ordering_kept(), s.stats.split_llt)
        };
        let (amd, _, _) = solve(None, 1);
        let node_of: Vec<usize> = (0..n).map(|k| k / 6).collect();
        let nd = || nested_dissection(&m.positions, &m.elements, &node_of).unwrap();
        let (one, kept, split) = solve(Some(nd()), 1);
        assert!(kept && split == 0, "nested dissection fills less than the minimum degree");
        // 14,406 unknowns, above PARALLEL_MIN_UNKNOWNS: two threads factorize the halves at once
        let (two, kept, split) = solve(Some(nd()), 2);
        assert!(kept && split == 2);
        // not positive definite: the halves' factorization fails and LU solves it
        let mut s = LinearSolver::with_method(n, &cp, &ri, Method::Supernodal).unwrap();
        let d = nd();
        s.set_ordering(d.perm, d.split);
        s.set_threads(2);
        let negative: Vec<f64> = v.iter().map(|x| -x).collect();
        s.factorize(&negative, true).unwrap();
        let mut minus = b.clone();
        s.solve(&mut minus).unwrap();
        assert!(s.stats.llt_failures == 1 && s.stats.lu == 1 && s.stats.split_llt == 0, "{:?}", s.stats);
        let (natural, kept, _) = solve(Some(Dissected { perm: (0..n).collect(), split: None }), 1);
        assert!(!kept, "the natural order fills more");
        let scale = amd.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
        for (i, a) in amd.iter().enumerate() {
            for x in [one[i], two[i], natural[i], -minus[i]] {
                assert!((a - x).abs() < 1e-12 * scale, "{i}: {a} {x}");
            }
        }
    }
}
