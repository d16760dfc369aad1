//! What a model will need (bytes), part by part: first from counts known before anything is
//! built (the mesh size; the factorization as its lower bound), then from the pattern and the
//! symbolic factorization, which tell the fill. The sizes follow the solver's buffers: the
//! element data, the DOF map, the CSC pattern with its transpose map and the scatter map (576
//! u32 per element), the matrix and mass values, the factor and its workspace, and the state
//! vectors of the simulation, the integrator's rollback copies and an FMU's step backup.

use super::{bytes_text, Limit, MemoryError};

/// Bytes of a usize / f64 / u32.
const WORD: u64 = 8;
/// Scatter map: a u32 per entry of the 24 x 24 element matrix.
const SCATTER_PER_ELEMENT: u64 = 576 * 4;
/// Element global coordinates: 24 usize.
const DOFS_PER_ELEMENT: u64 = 24 * WORD;
/// The node adjacency lists built with the pattern (transient; per node, with the allocator's
/// bookkeeping).
const ADJACENCY_PER_NODE: u64 = 256;
/// Coordinate vectors of the simulation (all `6 n` coordinates): the state's x, v, a, force
/// term, reactions and two past accelerations; two rollback copies of it in the integrator;
/// forces, iterates and buffers of the analysis; an FMU's step backup.
const VECTORS_PER_COORDINATE: u64 = 36;
/// State copies holding the EAS parameters (5 f64 per slot).
const EAS_COPIES: u64 = 4;
/// Buffers of fixed size: the element workspaces and outputs, the dense work of small systems,
/// the small vectors of the model and the allocator's arenas (measured about 1 MiB over the
/// other parts on a 16x16 plate).
const FIXED: u64 = 2 << 20;
/// The LU factorization (unsymmetric tangents, and the fallback for indefinite ones: COLAMD
/// ordering, partial pivoting) against the Cholesky factorization of the same matrix: its peak
/// memory was measured at 5, 10, 10 and 18 times the Cholesky factor's values and workspace on
/// clamped plates of 16x16, 32x32, 64x64 and 128x128 elements, growing with the mesh.
pub const LU_PER_CHOLESKY: u64 = 32;
/// The name of the LU factorization's part of an estimate.
pub const LU_PART: &str = "LU factorization";

/// Counts of a model known before it is built (from the scene).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    pub nodes: u64,
    pub elements: u64,
    /// Bytes per node of the mesh and the DOF map (positions, gradients, coordinate kinds, free
    /// indices, point masses).
    pub node_bytes: u64,
    /// Bytes per element of its reference data, its quadrature points included.
    pub element_bytes: u64,
    /// EAS parameter slots: elements x layers.
    pub eas_slots: u64,
    /// Ordered pairs of nodes that share an element, each node with itself: the matrix has at
    /// most 36 entries per pair.
    pub node_pairs: u64,
}

/// Sizes of the numeric factorization, from the symbolic one.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FactorSizes {
    /// Values of the factor (f64).
    pub values: u64,
    /// Workspace of the numeric factorization and solve (bytes).
    pub scratch: u64,
    /// The symbolic structure itself (bytes).
    pub symbolic: u64,
    /// Estimate of an LU factorization of the same matrix (bytes).
    pub lu: u64,
}

/// Sizes known once the pattern and the symbolic factorization exist.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Sizes {
    /// Unknowns (free coordinates) and stored entries of the matrix (both triangles).
    pub unknowns: u64,
    pub nonzeros: u64,
    pub factor: FactorSizes,
    /// The tangent is unsymmetric by construction: the LU factorization will be needed.
    pub lu: bool,
    /// The Krylov solver of unsymmetric tangents: its copies of the matrix and its basis
    /// (bytes; 0 without).
    pub krylov: u64,
}

/// An estimate by part (bytes).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Estimate {
    pub parts: Vec<(&'static str, u64)>,
}

impl Estimate {
    /// The sum of the parts (bytes).
    pub fn total(&self) -> u64 {
        self.parts.iter().fold(0u64, |s, p| s.saturating_add(p.1))
    }

    /// The bytes of part `name` (0 when it has none).
    pub fn part(&self, name: &str) -> u64 {
        self.parts.iter().filter(|p| p.0 == name).map(|p| p.1).sum()
    }

    /// "element data 1.2 GiB, matrix pattern ..." (parts of at least 1 KiB).
    pub fn parts_text(&self) -> String {
        let shown: Vec<String> =
            self.parts.iter().filter(|p| p.1 >= 1024).map(|(n, b)| format!("{n} {}", bytes_text(*b))).collect();
        shown.join(", ")
    }

    /// The estimate, or the error when it exceeds `limit`.
    pub fn check(self, limit: &Limit) -> Result<Estimate, MemoryError> {
        if self.total() > limit.bytes {
            Err(MemoryError::TooLarge { estimate: self, limit: *limit })
        } else {
            Ok(self)
        }
    }

    /// Before the model is built: the factor by its lower bound (the matrix's lower triangle)
    /// or the workspace of the symbolic factorization, whichever is larger.
    pub fn before_build(c: &Counts) -> Estimate {
        let n = 6 * c.nodes;
        let nnz = 36u64.saturating_mul(c.node_pairs);
        let factor = symbolic_workspace(n, nnz).max(((nnz + n) / 2).saturating_mul(WORD));
        Estimate {
            parts: vec![
                ("element data", model_bytes(c)),
                ("matrix pattern and scatter map", pattern_bytes(c, n, nnz)),
                ("matrix values", values_bytes(nnz)),
                ("factorization (at least)", factor),
                ("state and integrator vectors", state_bytes(c)),
                ("workspaces", FIXED),
            ],
        }
    }

    /// After the pattern and the symbolic factorization: the actual sizes.
    pub fn after_analysis(c: &Counts, s: &Sizes) -> Estimate {
        let (n, nnz, f) = (s.unknowns, s.nonzeros, &s.factor);
        let factor = f.symbolic.saturating_add(f.values.saturating_mul(WORD)).saturating_add(f.scratch);
        let mut parts = vec![
            ("element data", model_bytes(c)),
            ("matrix pattern and scatter map", pattern_bytes(c, n, nnz)),
            ("matrix values", values_bytes(nnz)),
            ("factorization", factor),
            ("state and integrator vectors", state_bytes(c)),
            ("workspaces", FIXED),
        ];
        if s.lu {
            parts.push((LU_PART, f.lu));
        }
        if s.krylov > 0 {
            parts.push(("Krylov solver", s.krylov));
        }
        Estimate { parts }
    }
}

/// The mesh, the DOF map and the elements' reference data.
fn model_bytes(c: &Counts) -> u64 {
    c.nodes.saturating_mul(c.node_bytes).saturating_add(c.elements.saturating_mul(c.element_bytes))
}

/// The CSC pattern (in the assembly and the linear solver's copy), transpose and diagonal maps,
/// scatter map, element coordinates, and the adjacency lists built with them.
fn pattern_bytes(c: &Counts, n: u64, nnz: u64) -> u64 {
    let csc = (n + 1 + nnz).saturating_mul(WORD);
    let maps = (nnz + n).saturating_mul(WORD);
    let elements = c.elements.saturating_mul(SCATTER_PER_ELEMENT + DOFS_PER_ELEMENT);
    (2 * csc).saturating_add(maps).saturating_add(elements).saturating_add(c.nodes * ADJACENCY_PER_NODE)
}

/// The matrix and mass values (the element loop's threads add into the one matrix).
fn values_bytes(nnz: u64) -> u64 {
    (2 * nnz).saturating_mul(WORD)
}

/// The coordinate vectors and EAS copies of the simulation.
fn state_bytes(c: &Counts) -> u64 {
    let coords = (6 * c.nodes).saturating_mul(VECTORS_PER_COORDINATE * WORD);
    coords.saturating_add(c.eas_slots.saturating_mul(EAS_COPIES * 5 * WORD))
}

/// Workspace of the symbolic Cholesky factorization of an `n` x `n` pattern with `nnz`
/// entries: faer's AMD ordering, a copy of the pattern, the elimination tree (bytes).
fn symbolic_workspace(n: u64, nnz: u64) -> u64 {
    let amd = faer::sparse::linalg::amd::order_maybe_unsorted_scratch::<usize>(
        usize::try_from(n).unwrap_or(usize::MAX / 64),
        usize::try_from(nnz).unwrap_or(usize::MAX / 64),
    );
    let amd = amd.unaligned_bytes_required() as u64;
    amd.saturating_add((6 * n + 1 + nnz).saturating_mul(WORD))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plate(n: u64) -> Counts {
        let nodes = (n + 1) * (n + 1);
        Counts {
            nodes,
            elements: n * n,
            node_bytes: 160,
            element_bytes: 11_000,
            eas_slots: n * n,
            node_pairs: nodes + 2 * (2 * n * (n + 1) + 2 * n * n),
        }
    }

    #[test]
    fn the_estimate_grows_with_the_mesh_and_names_its_parts() {
        let small = Estimate::before_build(&plate(4));
        let big = Estimate::before_build(&plate(4096));
        assert!(big.total() > 100 * (1 << 30), "{}", bytes_text(big.total()));
        assert!(small.total() < 4 << 20, "{}", bytes_text(small.total()));
        assert!(big.parts_text().starts_with("element data "), "{}", big.parts_text());
        let limit = Limit { bytes: 1 << 30, source: super::super::LimitSource::Scene };
        let e = big.check(&limit).unwrap_err().to_string();
        assert!(e.contains("needs an estimated") && e.contains("memory_limit of 1.0 GiB"), "{e}");
    }

    #[test]
    fn the_refined_estimate_counts_the_fill() {
        let c = plate(64);
        let f = FactorSizes { values: 5_000_000, scratch: 20 << 20, symbolic: 4 << 20, lu: 1 << 30 };
        let s = Sizes { unknowns: 24_960, nonzeros: 1_320_120, factor: f, lu: false, krylov: 0 };
        let e = Estimate::after_analysis(&c, &s);
        assert_eq!(e.part("factorization"), 40_000_000 + (24 << 20));
        assert_eq!(e.part("LU factorization"), 0);
        assert_eq!(Estimate::after_analysis(&c, &Sizes { lu: true, ..s }).part("LU factorization"), 1 << 30);
    }
}
