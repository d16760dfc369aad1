//! Global assembly: the sparsity pattern of the reduced (free-coordinate) system and the
//! element scatter map are built once; each evaluation adds element forces into global vectors
//! and element matrices straight into the matrix values through the map (no allocation).

use crate::element::{evaluate, ElementOutput, ElementRef, EvalRequest, KernelError, Workspace};
use crate::math::*;
use crate::memory::{try_vec, try_with_capacity, AllocError};
use crate::model::{Dof, Load, Model, Quantity};

/// Marks a matrix entry that belongs to a constrained coordinate.
const SKIP: u32 = u32::MAX;

/// Fewest elements each thread of the element loop gets: a mesh of fewer than twice this many
/// elements is evaluated on one thread. Measured (BENCHMARKS.md, "Threads for the element
/// loop", 2026-12-21): with the second core free, two threads paid from about 64 elements
/// (1.29x at 8x8, 1.57x at 10x10); below that, starting a thread, and the chunk borders'
/// elements that run on one thread, cost more than its share of the elements saves.
pub const MIN_ELEMENTS_PER_THREAD: usize = 64;

/// Bytes of element data (all elements, [`ElementRef::data_bytes`]) above which each element's
/// evaluation prefetches the next element's data: about half the last-level cache of the
/// 2 vCPU AMD EPYC VM (16 MB). Measured (BENCHMARKS.md, "Element loop: the next element
/// prefetched", 2026-12-25): the two-ply 16x16 plate (7 MB) ran the same with and without,
/// the 32x32 (28 MB) and larger ones in 0.73-0.79x the time; below, the prefetches only cost.
pub const PREFETCH_ABOVE: usize = 8 << 20;

/// Most threads of the element loop (the scene's `threads` range).
pub const MAX_THREADS: usize = 64;

/// Weights of the tangents an assembly writes into the matrix values: `ck K + cd D` (K the
/// stiffness, D the damping tangent; follower loads add to K).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TangentWeights {
    pub ck: f64,
    pub cd: f64,
    /// The symmetric tangent of a damped model: the elements leave out the one unsymmetric term,
    /// the damping stress's dependence on the positions through the strain rate `B(q) qd`
    /// (`ck alpha_d B^T C B(qd)`, about `h |qd'| / 2` of the damping part in an HHT step, qd' the
    /// velocity gradients in 1/s), so that their matrices are symmetric as computed.
    pub symmetric: bool,
}

impl TangentWeights {
    /// The stiffness tangent K alone (statics, modal analysis).
    pub const STIFFNESS: TangentWeights = TangentWeights { ck: 1.0, cd: 0.0, symmetric: false };
}

/// Where external forces are evaluated.
#[derive(Clone, Copy, Debug)]
pub struct LoadPoint<'a> {
    /// Time (s) of the load profiles.
    pub t: f64,
    /// All coordinates (follower loads depend on them).
    pub x: &'a [f64],
    /// Input values (N, N m) added to the loads that name them.
    pub inputs: &'a [f64],
    /// Factor on every load and gravity (the static load factor; 1 in dynamics).
    pub load_factor: f64,
}

/// Per-thread buffers of the parallel element loop (kept between calls).
struct ThreadBuffers {
    ws: Workspace,
    out: Box<ElementOutput>,
}

impl ThreadBuffers {
    fn new(max_points: usize, want_energy: bool) -> Self {
        let mut ws = Workspace::new(max_points);
        ws.want_energy = want_energy;
        ws.upper_only = true;
        ThreadBuffers { ws, out: Box::default() }
    }
}

/// How the parallel element loop shares the elements: contiguous chunks of `per` elements, one
/// per thread; each thread evaluates the elements of its chunk whose nodes no other chunk's
/// elements touch (`interior`), so that the threads add into disjoint force and matrix entries;
/// the elements on the chunks' borders (`border`) follow on one thread.
struct Partition {
    threads: usize,
    per: usize,
    interior: Vec<Vec<usize>>,
    border: Vec<usize>,
}

impl Partition {
    fn new(model: &Model, threads: usize) -> Partition {
        let elements = &model.mesh.elements;
        let per = elements.len().div_ceil(threads).max(1);
        // the chunk whose elements alone touch each node (MIXED: several chunks')
        const NONE: usize = usize::MAX;
        const MIXED: usize = usize::MAX - 1;
        let mut owner = vec![NONE; model.mesh.positions.len()];
        for (e, nodes) in elements.iter().enumerate() {
            for &n in nodes {
                owner[n] = match owner[n] {
                    NONE => e / per,
                    o if o == e / per => o,
                    _ => MIXED,
                };
            }
        }
        let mut interior = vec![Vec::new(); threads];
        let mut border = Vec::new();
        for (e, nodes) in elements.iter().enumerate() {
            if nodes.iter().any(|&n| owner[n] == MIXED) {
                border.push(e);
            } else {
                interior[e / per].push(e);
            }
        }
        Partition { threads, per, interior, border }
    }
}

/// Where the element loop adds its forces and matrix values: a slice of its own, or one that
/// the element loop's threads share.
trait Accumulate {
    fn add(&mut self, i: usize, v: f64);
}

impl Accumulate for &mut [f64] {
    #[inline(always)]
    fn add(&mut self, i: usize, v: f64) {
        self[i] += v;
    }
}

/// A slice the threads of the element loop add into at once, each at entries no other thread
/// adds to: an entry (a node's force coordinate, the matrix entry of two nodes' coordinates)
/// is added to only by elements holding those nodes, and the interior elements of two chunks
/// share no node ([`Partition`]). Plain loads and stores (relaxed atomics measured 1.7x slower
/// per element on large meshes).
#[derive(Clone, Copy)]
struct Shared<'a> {
    ptr: *mut f64,
    len: usize,
    _borrow: std::marker::PhantomData<&'a mut [f64]>,
}

// SAFETY: the threads holding copies of one `Shared` write disjoint entries (see above), and
// the exclusive borrow it was made from outlives them (they are joined inside the borrow).
unsafe impl Send for Shared<'_> {}

impl<'a> Shared<'a> {
    fn new(values: &'a mut [f64]) -> Shared<'a> {
        Shared { ptr: values.as_mut_ptr(), len: values.len(), _borrow: std::marker::PhantomData }
    }
}

impl Accumulate for Shared<'_> {
    #[inline(always)]
    fn add(&mut self, i: usize, v: f64) {
        assert!(i < self.len, "entry {i} outside the shared slice of {}", self.len);
        // SAFETY: in bounds (checked); no other thread writes or reads entry i meanwhile.
        unsafe { *self.ptr.add(i) += v };
    }
}

/// A linked coordinate of an element (an oblique symmetry plane): element-local index of the
/// coordinate and of its masters, with their weights.
#[derive(Clone, Copy, Debug)]
struct ElemLink {
    slave: usize,
    masters: [(usize, f64); 2],
    count: usize,
}

/// The linked coordinates of each element: `links[ptr[e]..ptr[e + 1]]` (`ptr` empty when the
/// model has none).
#[derive(Debug, Default)]
struct ElemLinks {
    ptr: Vec<u32>,
    links: Vec<ElemLink>,
}

impl ElemLinks {
    fn new(model: &Model, elem_dofs: &[[usize; 24]]) -> Result<ElemLinks, AllocError> {
        if model.links.is_empty() {
            return Ok(ElemLinks::default());
        }
        let mut ptr = try_with_capacity(elem_dofs.len() + 1, "element links")?;
        let mut links = Vec::new();
        ptr.push(0);
        for g in elem_dofs {
            for (a, &ga) in g.iter().enumerate() {
                let Dof::Linked(k) = model.dofs[ga] else { continue };
                let l = &model.links[k];
                let mut el = ElemLink { slave: a, masters: [(0, 0.0); 2], count: l.count };
                for (j, &(m, w)) in l.masters().iter().enumerate() {
                    // masters are coordinates of the same node, so of the same element
                    let b = g.iter().position(|&gb| gb == m).unwrap_or(a);
                    el.masters[j] = (b, w);
                }
                links.push(el);
            }
            ptr.push(links.len() as u32);
        }
        Ok(ElemLinks { ptr, links })
    }

    fn of(&self, e: usize) -> &[ElemLink] {
        if self.ptr.is_empty() {
            return &[];
        }
        &self.links[self.ptr[e] as usize..self.ptr[e + 1] as usize]
    }
}

/// The element matrix in the element's free coordinates, `T^T h T` (T the elimination of its
/// linked coordinates): rows and columns of each linked coordinate added onto its masters'.
fn condense(h: &mut [[f64; 24]; 24], links: &[ElemLink]) {
    for l in links {
        for &(m, w) in &l.masters[..l.count] {
            for b in 0..24 {
                h[m][b] += w * h[l.slave][b];
            }
        }
    }
    for l in links {
        for row in h.iter_mut() {
            for &(m, w) in &l.masters[..l.count] {
                row[m] += w * row[l.slave];
            }
        }
    }
}

/// The element loop over a range: evaluate, add forces into `f`, matrices into `vals`.
struct ElementJob<'a> {
    model: &'a Model,
    elem_dofs: &'a [[usize; 24]],
    elem_links: &'a ElemLinks,
    scatter: &'a [u32],
    x: &'a [f64],
    v: &'a [f64],
    tangent: Option<TangentWeights>,
    /// Whether each element's evaluation prefetches the next one's data ([`PREFETCH_ABOVE`]).
    prefetch: bool,
}

impl ElementJob<'_> {
    /// Evaluates `elements`, whose EAS parameters `eas` holds from element `start` on.
    fn run(
        &self,
        (elements, start): (impl IntoIterator<Item = usize>, usize),
        eas: &mut [[f64; 5]],
        (ws, out): (&mut Workspace, &mut ElementOutput),
        mut f: impl Accumulate,
        mut vals: impl Accumulate,
    ) -> Result<f64, AssemblyError> {
        let nl = self.model.section.layers.len();
        let (ck, cd, symmetric) = self.tangent.map_or((0.0, 0.0, false), |w| (w.ck, w.cd, w.symmetric));
        let want_h = self.tangent.is_some();
        let mut energy = 0.0;
        let mut elements = elements.into_iter().peekable();
        while let Some(e) = elements.next() {
            let next = elements.peek().filter(|_| self.prefetch).map(|&n| &self.model.elements[n]);
            let g = &self.elem_dofs[e];
            let mut q = [[0.0; 3]; 8];
            let mut qd = [[0.0; 3]; 8];
            for j in 0..8 {
                for d in 0..3 {
                    q[j][d] = self.x[g[3 * j + d]];
                    qd[j][d] = self.v[g[3 * j + d]];
                }
            }
            let slot = (e - start) * nl;
            let req = EvalRequest { q: &q, qd: &qd, ck, cd, want_tangent: want_h, symmetric, next };
            evaluate(&self.model.elements[e], &req, ws, &mut eas[slot..slot + nl], out)
                .map_err(|error| AssemblyError::Element { element: e, error })?;
            energy += out.energy;
            for a in 0..24 {
                f.add(g[a], out.f[a]);
            }
            if want_h {
                let links = self.elem_links.of(e);
                if !links.is_empty() {
                    out.fill_lower();
                    condense(&mut out.h, links);
                }
                let map = &self.scatter[e * 576..(e + 1) * 576];
                for a in 0..24 {
                    let m = &map[a * 24..a * 24 + 24];
                    for b in 0..24 {
                        let k = m[b];
                        if k != SKIP {
                            vals.add(k as usize, out.tangent(a, b));
                        }
                    }
                }
            }
        }
        Ok(energy)
    }
}

/// The element loop on `part.threads` threads: the chunks' interior elements at once, each
/// thread adding straight into the shared `f` and `vals`, then the border elements on this
/// thread. The calling thread takes the first chunk with the workspaces `main`, the others the
/// `pool`'s. Returns the strain energy.
fn parallel(
    job: &ElementJob,
    part: &Partition,
    (main, pool): ((&mut Workspace, &mut ElementOutput), &mut [ThreadBuffers]),
    eas: &mut [[f64; 5]],
    (f, vals): (&mut [f64], &mut [f64]),
) -> Result<f64, AssemblyError> {
    let nl = job.model.section.layers.len();
    let per = part.per;
    let results: Vec<Result<f64, AssemblyError>> = {
        let (fs, vs) = (Shared::new(f), Shared::new(vals));
        let mut chunks = eas.chunks_mut(per * nl.max(1));
        let first = chunks.next().unwrap_or_default();
        std::thread::scope(|sc| {
            let mut handles = Vec::new();
            for ((t, buf), mine) in pool.iter_mut().take(part.threads - 1).enumerate().zip(chunks) {
                let elements = &part.interior[t + 1];
                let worker = std::thread::Builder::new().name(crate::WORKER_THREAD_NAME.into());
                let spawned = worker.spawn_scoped(sc, move || {
                    let ws = (&mut buf.ws, &mut *buf.out);
                    job.run((elements.iter().copied(), (t + 1) * per), mine, ws, fs, vs)
                });
                handles.push(spawned.expect("the element loop starts its threads"));
            }
            let mut all =
                vec![job.run((part.interior[0].iter().copied(), 0), first, (&mut *main.0, &mut *main.1), fs, vs)];
            for h in handles {
                all.push(h.join().unwrap_or(Err(AssemblyError::NonFinite)));
            }
            all
        })
    };
    let mut energy = 0.0;
    for r in results {
        energy += r?;
    }
    Ok(energy + job.run((part.border.iter().copied(), 0), eas, main, f, vals)?)
}

/// Assembly data and workspaces for one model.
pub struct Assembly {
    /// Number of free coordinates.
    pub n: usize,
    /// Compressed sparse columns (full pattern, both triangles, rows sorted).
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    /// Index of the transposed entry of each stored entry.
    pub transpose: Vec<usize>,
    /// Position of each diagonal entry in `vals`.
    pub diag: Vec<usize>,
    /// Element scatter map: `nel * 576` value positions (row-major 24x24), SKIP if constrained.
    scatter: Vec<u32>,
    /// The consistent mass matrix on the pattern (kg).
    pub mass_vals: Vec<f64>,
    /// The matrix being assembled.
    pub vals: Vec<f64>,
    ws: Workspace,
    out: Box<ElementOutput>,
    /// Element global coordinates (nel x 24).
    pub elem_dofs: Vec<[usize; 24]>,
    /// The elements' linked coordinates (oblique symmetry planes).
    elem_links: ElemLinks,
    /// True when the last assembled matrix is symmetric by construction.
    pub symmetric: bool,
    /// Threads for the element loop (1: serial). Used only on meshes large enough to pay.
    pub threads: usize,
    /// Fewest elements per thread ([`MIN_ELEMENTS_PER_THREAD`]; lowered by benchmarks only).
    pub min_per_thread: usize,
    /// The elements' data exceeds [`PREFETCH_ABOVE`]: the element loop prefetches.
    prefetch: bool,
    ws_points: usize,
    pool: Vec<ThreadBuffers>,
    /// The parallel element loop's partition, for the last thread count.
    partition: Option<Partition>,
}

/// Global coordinate of local column `col` of element nodes `nodes`.
#[inline]
fn global_dof(nodes: &[usize; 4], col: usize) -> usize {
    let j = col / 3;
    6 * nodes[j / 2] + 3 * (j % 2) + col % 3
}

/// The global coordinates of every element (24 each).
fn element_dofs(model: &Model) -> Result<Vec<[usize; 24]>, AllocError> {
    let mut elem_dofs = try_with_capacity(model.mesh.elements.len(), "element coordinates")?;
    for nodes in &model.mesh.elements {
        let mut g = [0usize; 24];
        for (col, gc) in g.iter_mut().enumerate() {
            *gc = global_dof(nodes, col);
        }
        elem_dofs.push(g);
    }
    Ok(elem_dofs)
}

/// The rows of column `c` (free coordinate `g`): the free coordinates of the nodes that share
/// an element with its node, ascending (the free numbering follows the global one); only the
/// diagonal for a node of no element.
fn column_rows<'a>(model: &'a Model, adj: &'a [Vec<usize>], c: usize) -> impl Iterator<Item = usize> + 'a {
    let node = model.free[c] / 6;
    let lone = adj[node].is_empty().then_some(c);
    let shared = adj[node].iter().flat_map(move |&q| {
        model.dofs[6 * q..6 * q + 6].iter().filter_map(|d| if let Dof::Free(i) = d { Some(*i) } else { None })
    });
    lone.into_iter().chain(shared)
}

/// The CSC pattern of the reduced matrix (both triangles, rows sorted), counted first and
/// then filled into exactly sized buffers.
fn pattern(model: &Model) -> Result<(Vec<usize>, Vec<usize>), AllocError> {
    let n = model.free.len();
    let adj = crate::mesh::node_neighbours(model.mesh.num_nodes(), &model.mesh.elements)?;
    let mut col_ptr = try_with_capacity(n + 1, "matrix pattern")?;
    col_ptr.push(0);
    for c in 0..n {
        let len = column_rows(model, &adj, c).count();
        col_ptr.push(col_ptr[c] + len);
    }
    let mut row_idx = try_with_capacity(col_ptr[n], "matrix pattern")?;
    for c in 0..n {
        row_idx.extend(column_rows(model, &adj, c));
    }
    Ok((col_ptr, row_idx))
}

/// Position of entry (r, c) in the CSC values.
fn position(col_ptr: &[usize], row_idx: &[usize], r: usize, c: usize) -> usize {
    let s = &row_idx[col_ptr[c]..col_ptr[c + 1]];
    col_ptr[c] + s.binary_search(&r).expect("entry in pattern")
}

/// The position of each entry's transpose, and of each diagonal entry.
fn transpose_map(n: usize, col_ptr: &[usize], row_idx: &[usize]) -> Result<(Vec<usize>, Vec<usize>), AllocError> {
    let mut transpose = try_vec(row_idx.len(), 0, "matrix transpose map")?;
    let mut diag = try_vec(n, 0, "matrix diagonal map")?;
    for c in 0..n {
        for k in col_ptr[c]..col_ptr[c + 1] {
            let r = row_idx[k];
            transpose[k] = position(col_ptr, row_idx, c, r);
            if r == c {
                diag[c] = k;
            }
        }
    }
    Ok((transpose, diag))
}

/// Element scatter map: for each element the value position of its 24 x 24 entries, SKIP
/// where a coordinate is constrained.
fn scatter_map(
    model: &Model,
    elem_dofs: &[[usize; 24]],
    col_ptr: &[usize],
    row_idx: &[usize],
) -> Result<Vec<u32>, AllocError> {
    let mut scatter = try_vec(elem_dofs.len() * 576, SKIP, "element scatter map")?;
    for (e, g) in elem_dofs.iter().enumerate() {
        for a in 0..24 {
            let Dof::Free(ra) = model.dofs[g[a]] else { continue };
            for b in 0..24 {
                let Dof::Free(cb) = model.dofs[g[b]] else { continue };
                scatter[e * 576 + a * 24 + b] = position(col_ptr, row_idx, ra, cb) as u32;
            }
        }
    }
    Ok(scatter)
}

/// The consistent mass matrix (elements and point masses) on the pattern (kg).
fn mass_values(model: &Model, scatter: &[u32], diag: &[usize], nnz: usize) -> Result<Vec<f64>, AllocError> {
    let mut mass_vals = try_vec(nnz, 0.0, "mass matrix values")?;
    for (e, el) in model.elements.iter().enumerate() {
        let m8 = &el.mass8;
        for a in 0..24 {
            for b in 0..24 {
                if a % 3 != b % 3 {
                    continue;
                }
                let k = scatter[e * 576 + a * 24 + b];
                if k != SKIP {
                    mass_vals[k as usize] += m8[a / 3][b / 3];
                }
            }
        }
    }
    for (node, &m) in model.point_mass.iter().enumerate() {
        for d in 0..3 {
            if let Dof::Free(i) = model.dofs[6 * node + d] {
                mass_vals[diag[i]] += m;
            }
        }
    }
    Ok(mass_vals)
}

/// Errors of an evaluation.
#[derive(Clone, Debug, PartialEq)]
pub enum AssemblyError {
    /// The kernel of an element failed (non-finite values, EAS block singular).
    Element { element: usize, error: KernelError },
    /// An external load or spring produced a non-finite value.
    NonFinite,
}

impl std::fmt::Display for AssemblyError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AssemblyError::Element { element, error } => {
                write!(
                    f,
                    "element {element}: {}",
                    match error {
                        KernelError::NonFinite => "non-finite internal force (the state diverged)",
                    }
                )
            }
            AssemblyError::NonFinite => write!(f, "non-finite external force"),
        }
    }
}

impl Assembly {
    /// Builds the pattern, transpose map, scatter map and mass values for `model`; the large
    /// buffers are allocated fallibly (the model's memory estimate is checked before).
    pub fn new(model: &Model) -> Result<Assembly, AllocError> {
        let n = model.free.len();
        let elem_dofs = element_dofs(model)?;
        let (col_ptr, row_idx) = pattern(model)?;
        let (transpose, diag) = transpose_map(n, &col_ptr, &row_idx)?;
        let scatter = scatter_map(model, &elem_dofs, &col_ptr, &row_idx)?;
        let mass_vals = mass_values(model, &scatter, &diag, row_idx.len())?;
        let max_pts = model.elements.iter().map(|e| e.points.len()).max().unwrap_or(0);
        let mut ws = Workspace::new(max_pts);
        ws.want_energy = model.outputs.iter().any(|o| o.quantity == Quantity::StrainEnergy);
        // the scatter below reads a symmetric tangent's upper triangle
        ws.upper_only = true;
        let vals = try_vec(row_idx.len(), 0.0, "matrix values")?;
        Ok(Assembly {
            n,
            col_ptr,
            row_idx,
            transpose,
            diag,
            scatter,
            mass_vals,
            vals,
            ws,
            out: Box::default(),
            elem_links: ElemLinks::new(model, &elem_dofs)?,
            elem_dofs,
            symmetric: true,
            threads: model.threads,
            min_per_thread: MIN_ELEMENTS_PER_THREAD,
            prefetch: model.elements.iter().map(ElementRef::data_bytes).sum::<usize>() > PREFETCH_ABOVE,
            ws_points: max_pts,
            pool: Vec::new(),
            partition: None,
        })
    }

    /// Threads the element loop uses on `nel` elements: the requested ones (1 to
    /// [`MAX_THREADS`]), as many as give each thread `min_per_thread` elements at least.
    pub fn threads_for(&self, nel: usize) -> usize {
        let affordable = (nel / self.min_per_thread.max(1)).max(1);
        self.threads.clamp(1, MAX_THREADS).min(affordable)
    }

    /// Internal forces of elements and springs at (x, v) into `f` (all coordinates, zeroed
    /// first). With `tangent`, sets `vals` to `ck K + cd D` of the same. Stores the EAS
    /// parameters in `eas` (element-major, per layer). Returns the elastic strain energy (J).
    pub fn internal(
        &mut self,
        model: &Model,
        (x, v): (&[f64], &[f64]),
        tangent: Option<TangentWeights>,
        eas: &mut [[f64; 5]],
        f: &mut [f64],
    ) -> Result<f64, AssemblyError> {
        let want_h = tangent.is_some();
        let (ck, cd) = tangent.map_or((0.0, 0.0), |w| (w.ck, w.cd));
        f.fill(0.0);
        if let Some(w) = tangent {
            self.vals.fill(0.0);
            self.symmetric = model.section.damping == 0.0 || w.symmetric;
        }
        let nel = model.elements.len();
        let threads = self.threads_for(nel);
        let job = ElementJob {
            model,
            elem_dofs: &self.elem_dofs,
            elem_links: &self.elem_links,
            scatter: &self.scatter,
            x,
            v,
            tangent,
            prefetch: self.prefetch,
        };
        let mut energy = if threads <= 1 {
            job.run((0..nel, 0), eas, (&mut self.ws, &mut self.out), &mut *f, &mut self.vals[..])?
        } else {
            if self.partition.as_ref().is_none_or(|p| p.threads != threads) {
                self.partition = Some(Partition::new(model, threads));
            }
            while self.pool.len() < threads - 1 {
                self.pool.push(ThreadBuffers::new(self.ws_points, self.ws.want_energy));
            }
            let part = self.partition.as_ref().expect("built above");
            let main = (&mut self.ws, &mut *self.out);
            parallel(&job, part, (main, &mut self.pool), eas, (f, &mut self.vals))?
        };
        for s in &model.springs {
            for d in 0..3 {
                let gi = 6 * s.node + d;
                f[gi] += s.k[d] * (x[gi] - s.anchor[d]) + s.c[d] * v[gi];
                energy += 0.5 * s.k[d] * (x[gi] - s.anchor[d]).powi(2);
                if want_h {
                    self.add_entry(model, gi, gi, ck * s.k[d] + cd * s.c[d]);
                }
            }
        }
        Ok(energy)
    }

    /// `out = K u` over all coordinates (zeroed first), K the stiffness tangent of elements and
    /// springs at `x` (linear statics: the internal force of the displacement `u`). `eas`
    /// holds the EAS parameters at `x`.
    pub fn stiffness_times(
        &mut self,
        model: &Model,
        x: &[f64],
        u: &[f64],
        eas: &mut [[f64; 5]],
        out: &mut [f64],
    ) -> Result<(), AssemblyError> {
        out.fill(0.0);
        let nl = model.section.layers.len();
        let zero = [[0.0; 3]; 8];
        for e in 0..model.elements.len() {
            let g = &self.elem_dofs[e];
            let mut q = [[0.0; 3]; 8];
            for j in 0..8 {
                for d in 0..3 {
                    q[j][d] = x[g[3 * j + d]];
                }
            }
            let req =
                EvalRequest { q: &q, qd: &zero, ck: 1.0, cd: 0.0, want_tangent: true, symmetric: false, next: None };
            evaluate(&model.elements[e], &req, &mut self.ws, &mut eas[e * nl..(e + 1) * nl], &mut self.out)
                .map_err(|error| AssemblyError::Element { element: e, error })?;
            for a in 0..24 {
                out[g[a]] += (0..24).map(|b| self.out.tangent(a, b) * u[g[b]]).sum::<f64>();
            }
        }
        for s in &model.springs {
            for d in 0..3 {
                out[6 * s.node + d] += s.k[d] * u[6 * s.node + d];
            }
        }
        Ok(())
    }

    /// External forces at `at` into `f` (zeroed first): loads and gravity times the load
    /// factor. With `tangent`, subtracts `ck dF/dx` of follower loads from `vals`.
    pub fn external(
        &mut self,
        model: &Model,
        at: &LoadPoint,
        tangent: Option<TangentWeights>,
        f: &mut [f64],
    ) -> Result<(), AssemblyError> {
        let LoadPoint { t, x, inputs, load_factor: scale_factor } = *at;
        let want_h = tangent.is_some();
        let ck = tangent.map_or(0.0, |w| w.ck);
        f.fill(0.0);
        let gvec = model.gravity;
        if gvec != [0.0; 3] {
            for (e, el) in model.elements.iter().enumerate() {
                let g = &self.elem_dofs[e];
                for j in 0..8 {
                    for d in 0..3 {
                        f[g[3 * j + d]] += scale_factor * el.weight8[j] * gvec[d];
                    }
                }
            }
            for (node, &m) in model.point_mass.iter().enumerate() {
                for d in 0..3 {
                    f[6 * node + d] += scale_factor * m * gvec[d];
                }
            }
        }
        for load in &model.loads {
            match load {
                Load::NodalForce { nodes, force, profile, inputs: ins } => {
                    let p = profile.value(t) * scale_factor;
                    for &nd in nodes {
                        for d in 0..3 {
                            let extra = ins[d].map(|i| inputs[i]).unwrap_or(0.0);
                            f[6 * nd + d] += p * force[d] + scale_factor * extra;
                        }
                    }
                }
                Load::Nodal { forces, profile } => {
                    let p = profile.value(t) * scale_factor;
                    for (nd, fv) in forces {
                        for d in 0..3 {
                            f[6 * nd + d] += p * fv[d];
                        }
                    }
                }
                Load::NodalMoment { nodes, moment, profile, inputs: ins } => {
                    let p = profile.value(t) * scale_factor;
                    let mut mv = [0.0; 3];
                    for d in 0..3 {
                        mv[d] = p * moment[d] + scale_factor * ins[d].map(|i| inputs[i]).unwrap_or(0.0);
                    }
                    for &nd in nodes {
                        let dv = [x[6 * nd + 3], x[6 * nd + 4], x[6 * nd + 5]];
                        let d2 = dot(&dv, &dv);
                        let fd = scale(&cross(&mv, &dv), 1.0 / d2);
                        for d in 0..3 {
                            f[6 * nd + 3 + d] += fd[d];
                        }
                        if want_h {
                            // dF/dD = ([M]x |D|^2 - (M x D) 2 D^T) / |D|^4
                            let mx = [[0.0, -mv[2], mv[1]], [mv[2], 0.0, -mv[0]], [-mv[1], mv[0], 0.0]];
                            let mxd = cross(&mv, &dv);
                            for a in 0..3 {
                                for b in 0..3 {
                                    let dfab = (mx[a][b] * d2 - 2.0 * mxd[a] * dv[b]) / (d2 * d2);
                                    self.add_entry(model, 6 * nd + 3 + a, 6 * nd + 3 + b, -ck * dfab);
                                }
                            }
                            self.symmetric = false;
                        }
                    }
                }
                Load::Pressure { elements, pressure, profile } => {
                    let p = pressure * profile.value(t) * scale_factor;
                    if p == 0.0 {
                        continue;
                    }
                    for &e in elements {
                        self.pressure_element(model, e, p, x, tangent.map(|w| w.ck), f);
                    }
                    if want_h {
                        self.symmetric = false;
                    }
                }
            }
        }
        if f.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(AssemblyError::NonFinite)
        }
    }

    fn find(&self, r: usize, c: usize) -> usize {
        position(&self.col_ptr, &self.row_idx, r, c)
    }

    /// Adds `value`, the entry (ga, gb) of a matrix over all coordinates, to the reduced matrix
    /// values: onto the free coordinates themselves, or through the weights of linked ones onto
    /// their masters (constrained coordinates drop out).
    fn add_entry(&mut self, model: &Model, ga: usize, gb: usize, value: f64) {
        let targets = |g: usize| -> ([(usize, f64); 2], usize) {
            match model.dofs[g] {
                Dof::Free(i) => ([(i, 1.0), (0, 0.0)], 1),
                Dof::Linked(k) => {
                    let l = &model.links[k];
                    let mut t = [(0, 0.0); 2];
                    for (j, &(m, w)) in l.masters().iter().enumerate() {
                        if let Dof::Free(i) = model.dofs[m] {
                            t[j] = (i, w);
                        }
                    }
                    (t, l.count)
                }
                Dof::Fixed | Dof::Prescribed(_) => ([(0, 0.0); 2], 0),
            }
        };
        let (ra, na) = targets(ga);
        let (cb, nb) = targets(gb);
        for &(r, wr) in &ra[..na] {
            for &(c, wc) in &cb[..nb] {
                let k = if r == c { self.diag[r] } else { self.find(r, c) };
                self.vals[k] += wr * wc * value;
            }
        }
    }

    /// Follower pressure on the mid-surface of element `e`: f_k = p int S_k (r_xi x r_eta).
    /// With `ck`, subtracts `ck dF/dx` from `vals`.
    fn pressure_element(&mut self, model: &Model, e: usize, p: f64, x: &[f64], ck: Option<f64>, f: &mut [f64]) {
        let (want_h, ck) = (ck.is_some(), ck.unwrap_or(0.0));
        use crate::element::shape::{derivatives, gauss, values};
        let nodes = model.mesh.elements[e];
        let r: Vec<V3> = nodes.iter().map(|&n| [x[6 * n], x[6 * n + 1], x[6 * n + 2]]).collect();
        let (gp, gw) = gauss(2);
        let mut kk = [[[[0.0; 3]; 3]; 4]; 4];
        for (ie, eta) in gp.iter().enumerate() {
            for (ix, xi) in gp.iter().enumerate() {
                let w = gw[ie] * gw[ix] * p;
                let s = values(*xi, *eta);
                let (dx, de) = derivatives(*xi, *eta);
                let mut rx = [0.0; 3];
                let mut re = [0.0; 3];
                for k in 0..4 {
                    rx = add(&rx, &scale(&r[k], dx[k]));
                    re = add(&re, &scale(&r[k], de[k]));
                }
                let n = cross(&rx, &re);
                for k in 0..4 {
                    for d in 0..3 {
                        f[6 * nodes[k] + d] += w * s[k] * n[d];
                    }
                }
                if want_h {
                    // d(rx x re)/dr_j = -S_j,xi [re]x + S_j,eta [rx]x
                    let skew = |v: &V3| [[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]];
                    let (sre, srx) = (skew(&re), skew(&rx));
                    for k in 0..4 {
                        for j in 0..4 {
                            for a in 0..3 {
                                for b in 0..3 {
                                    kk[k][j][a][b] += w * s[k] * (-dx[j] * sre[a][b] + de[j] * srx[a][b]);
                                }
                            }
                        }
                    }
                }
            }
        }
        if want_h {
            for k in 0..4 {
                for j in 0..4 {
                    for a in 0..3 {
                        for b in 0..3 {
                            self.add_entry(model, 6 * nodes[k] + a, 6 * nodes[j] + b, -ck * kk[k][j][a][b]);
                        }
                    }
                }
            }
        }
    }

    /// Calls `f(row, col, m)` for every entry of the mass matrix over all coordinates: the
    /// elements' consistent mass (8x8 per element, the same for the 3 components) and the
    /// point masses (diagonal).
    #[inline]
    fn for_each_mass(&self, model: &Model, mut f: impl FnMut(usize, usize, f64)) {
        for (e, el) in model.elements.iter().enumerate() {
            let g = &self.elem_dofs[e];
            for i in 0..8 {
                for j in 0..8 {
                    let m = el.mass8[i][j];
                    for d in 0..3 {
                        f(g[3 * i + d], g[3 * j + d], m);
                    }
                }
            }
        }
        for (node, &m) in model.point_mass.iter().enumerate() {
            for d in 0..3 {
                f(6 * node + d, 6 * node + d, m);
            }
        }
    }

    /// `out = M a` over all coordinates (elements' consistent mass plus point masses). Per
    /// element: the 24 accelerations gathered, the 8x8 scalar mass applied to the three
    /// components at once, 24 sums added back (instead of 192 scattered additions).
    pub fn mass_times(&self, model: &Model, a: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        for (el, g) in model.elements.iter().zip(&self.elem_dofs) {
            let ae: [f64; 24] = std::array::from_fn(|k| a[g[k]]);
            let mut oe = [0.0; 24];
            for i in 0..8 {
                for j in 0..8 {
                    let m = el.mass8[i][j];
                    for d in 0..3 {
                        oe[3 * i + d] += m * ae[3 * j + d];
                    }
                }
            }
            for k in 0..24 {
                out[g[k]] += oe[k];
            }
        }
        for (node, &m) in model.point_mass.iter().enumerate() {
            for d in 0..3 {
                out[6 * node + d] += m * a[6 * node + d];
            }
        }
    }

    /// `v^T M v / 2` (J) without a work vector.
    pub fn kinetic_energy(&self, model: &Model, v: &[f64]) -> f64 {
        let mut e2 = 0.0;
        self.for_each_mass(model, |r, c, m| e2 += m * v[r] * v[c]);
        0.5 * e2
    }

    /// Replaces `vals` by its symmetric part (used when a symmetric tangent is requested).
    pub fn symmetrize(&mut self) {
        for k in 0..self.vals.len() {
            let t = self.transpose[k];
            if t > k {
                let m = 0.5 * (self.vals[k] + self.vals[t]);
                self.vals[k] = m;
                self.vals[t] = m;
            }
        }
        self.symmetric = true;
    }
}
