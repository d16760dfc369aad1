//! Direct solver on faer: the symbolic factorization is computed once per sparsity pattern,
//! the numeric factorization per matrix update into reused buffers. Symmetric matrices use
//! Cholesky (LLT); symmetric ones that turn out indefinite use LU with partial pivoting.
//! Unsymmetric matrices (damping, follower loads) are solved by GMRES preconditioned by the
//! Cholesky factorization of their symmetric part, by the method symmetric matrices of that size
//! use (profile or supernodal) ([`Unsymmetric::Krylov`], the default: faer's
//! sparse LU bounds its fill by that of `A^T A` and costs about ten times the Cholesky
//! factorization on a shell's pattern), or by LU ([`Unsymmetric::Lu`]); GMRES falls back to LU
//! when the symmetric part is indefinite or it does not converge.
//!
//! Sparse Cholesky is supernodal: on the 6x6 node blocks of a shell's pattern it is 1.7-5x faster
//! than the simplicial variant that faer's flop heuristic picks for these matrices
//! (BENCHMARKS.md, "Linear solver"). Small symmetric systems (up to [`PROFILE_LIMIT`] unknowns,
//! the report cases' meshes and square plates up to 14x14 elements) are factorized in a profile
//! ([`crate::profile_cholesky`]), 1.2-2.3x faster there than supernodal or dense; small
//! unsymmetric or indefinite ones (up to [`DENSE_LIMIT`]) by dense LU.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuRef, LuSymbolicParams, NumericLu, SymbolicLu};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use crate::gmres::{GmresWork, Operator};
use crate::memory::{bytes_text, try_copy, try_vec, AllocError, FactorSizes, LU_PER_CHOLESKY};
use crate::profile_cholesky::ProfileCholesky;
use crate::split_cholesky::{Split, SplitCholesky};

/// A failed factorization or solve.
#[derive(Clone, Debug, PartialEq)]
pub enum LinearError {
    /// The matrix is singular or has non-finite entries (e.g. rigid-body freedom left in a
    /// static problem).
    Singular,
    /// faer could not build the symbolic structure.
    Symbolic(String),
    /// The solution has non-finite entries (a numerically singular factorization).
    NonFiniteSolution,
    /// `solve` was called without a successful factorization.
    NotFactorized,
    /// A factorization's buffers do not fit: beyond what is `left` of the memory limit (the
    /// estimate, bytes), or their allocation failed (`left` None).
    Memory { what: &'static str, bytes: u64, left: Option<u64> },
}

impl From<AllocError> for LinearError {
    fn from(e: AllocError) -> Self {
        LinearError::Memory { what: e.what, bytes: e.bytes, left: None }
    }
}

impl std::fmt::Display for LinearError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LinearError::Singular => write!(f, "the system matrix is singular or not finite"),
            LinearError::Symbolic(s) => write!(f, "symbolic factorization failed: {s}"),
            LinearError::NonFiniteSolution => write!(f, "the linear solve gave non-finite values"),
            LinearError::NotFactorized => write!(f, "no factorization to solve with"),
            LinearError::Memory { what, bytes, left: Some(left) } => write!(
                f,
                "the {what} would need about {} of memory, more than the {} left of the memory limit",
                bytes_text(*bytes),
                bytes_text(*left)
            ),
            LinearError::Memory { what, bytes, left: None } => {
                write!(f, "cannot allocate {} for the {what}: out of memory", bytes_text(*bytes))
            }
        }
    }
}
impl std::error::Error for LinearError {}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Factored {
    None,
    Llt,
    Lu,
    DenseLlt,
    DenseLu,
    /// The Cholesky factor of the symmetric part, for GMRES on the kept unsymmetric matrix.
    Krylov,
    /// The split Cholesky factorization (two halves on two threads).
    SplitLlt,
    /// The profile Cholesky factorization.
    ProfileLlt,
}

/// How unsymmetric matrices are solved (sparse methods; dense systems always use LU).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Unsymmetric {
    /// LU below [`KRYLOV_MIN_UNKNOWNS`] unknowns, GMRES from there on.
    #[default]
    Auto,
    /// GMRES preconditioned by the Cholesky factorization of the symmetric part, to a relative
    /// residual of [`KRYLOV_TOLERANCE`]; LU when the symmetric part is indefinite or GMRES
    /// does not converge within [`KRYLOV_MAX_ITERATIONS`] (then the next 1, 2, 4, ... up to
    /// [`KRYLOV_MAX_SKIP`] matrices go to LU directly while GMRES keeps failing).
    Krylov,
    /// Sparse LU with partial pivoting (COLAMD ordering).
    Lu,
}

/// From this many unknowns on, [`Unsymmetric::Auto`] uses GMRES: the measured crossover on
/// damped laminates (BENCHMARKS.md, "Damped models": LU 1.2x faster at 432 unknowns, equal at
/// 936, GMRES 1.2x faster at 1632 and 2.1x at 6336).
pub const KRYLOV_MIN_UNKNOWNS: usize = 1000;

/// GMRES stops at `|b - A x| <= KRYLOV_TOLERANCE |b|`: the accuracy of a direct solve.
pub const KRYLOV_TOLERANCE: f64 = 1e-12;
/// GMRES gives up (and LU takes over) after this many products with the matrix.
pub const KRYLOV_MAX_ITERATIONS: usize = 60;
/// GMRES restarts after this many iterations.
pub const KRYLOV_RESTART: usize = 20;
/// After repeated GMRES failures, at most this many matrices in a row go to LU directly.
pub const KRYLOV_MAX_SKIP: usize = 64;

/// The kept unsymmetric matrix and the GMRES workspace.
struct Krylov {
    /// The matrix's values and, for the preconditioner, its symmetric part.
    a_vals: Vec<f64>,
    sym_vals: Vec<f64>,
    /// Position of entry (j, i) for entry (i, j) of the (structurally symmetric) pattern.
    transpose: Vec<usize>,
    /// The right-hand side of the solve in progress.
    b: Vec<f64>,
    work: GmresWork,
}

impl Krylov {
    fn new(n: usize, col_ptr: &[usize], row_idx: &[usize]) -> Result<Krylov, LinearError> {
        let nnz = row_idx.len();
        let mut transpose = try_vec(nnz, usize::MAX, "Krylov solver's transpose map")?;
        for j in 0..n {
            for k in col_ptr[j]..col_ptr[j + 1] {
                let i = row_idx[k];
                let col = &row_idx[col_ptr[i]..col_ptr[i + 1]];
                transpose[k] = match col.binary_search(&j) {
                    Ok(p) => col_ptr[i] + p,
                    // not structurally symmetric: GMRES is not used (LU instead)
                    Err(_) => return Err(LinearError::Symbolic("the pattern is not structurally symmetric".into())),
                };
            }
        }
        Ok(Krylov {
            a_vals: try_vec(nnz, 0.0, "Krylov solver's matrix")?,
            sym_vals: try_vec(nnz, 0.0, "Krylov solver's matrix")?,
            transpose,
            b: try_vec(n, 0.0, "Krylov solver's vectors")?,
            work: GmresWork::new(n, KRYLOV_RESTART)?,
        })
    }
}

/// Bytes of the Krylov solver for `n` unknowns and `nnz` stored entries: two copies of the
/// matrix values, the transpose map, and the GMRES basis.
pub fn krylov_bytes(n: u64, nnz: u64) -> u64 {
    8 * (3 * nnz + n) + GmresWork::bytes(n as usize, KRYLOV_RESTART)
}

/// The operator GMRES iterates: the kept matrix and the Cholesky factor of its symmetric part.
struct KrylovOp<'a> {
    col_ptr: &'a [usize],
    row_idx: &'a [usize],
    vals: &'a [f64],
    pre: Preconditioner<'a>,
}

/// The Cholesky factor of the symmetric part, as the solver's method keeps it.
enum Preconditioner<'a> {
    /// faer's sparse factor and its solve workspace.
    Sparse(LltRef<'a, usize, f64>, &'a mut MemBuffer),
    /// The profile factor (small systems, [`Method::Profile`]).
    Profile(&'a mut ProfileCholesky),
}

impl Operator for KrylovOp<'_> {
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        y.fill(0.0);
        for (j, &xj) in x.iter().enumerate() {
            for k in self.col_ptr[j]..self.col_ptr[j + 1] {
                y[self.row_idx[k]] += self.vals[k] * xj;
            }
        }
    }

    fn precondition(&mut self, v: &mut [f64]) {
        match &mut self.pre {
            Preconditioner::Sparse(llt, mem) => {
                let n = v.len();
                let mat = MatMut::from_column_major_slice_mut(v, n, 1);
                llt.solve_in_place_with_conj(Conj::No, mat, Par::Seq, MemStack::new(mem));
            }
            Preconditioner::Profile(p) => p.solve(v),
        }
    }
}

/// Up to this many unknowns an unsymmetric or indefinite system is factorized as a dense
/// matrix by LU (BENCHMARKS.md "Linear solver": dense wins at 36 unknowns, ties at 120).
pub const DENSE_LIMIT: usize = 100;

/// Up to this many unknowns symmetric systems are factorized in a profile
/// ([`crate::profile_cholesky`]; measured crossover with the supernodal factorization on the
/// clamped square plate at 1632 unknowns, 16x16 elements, where both take the same time;
/// 0.8x at 1260, BENCHMARKS.md "Linear solver").
pub const PROFILE_LIMIT: usize = 1500;

/// How the linear systems are factorized.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Profile up to [`PROFILE_LIMIT`] unknowns, sparse supernodal above.
    Auto,
    /// Always dense (n x n storage).
    Dense,
    /// Always sparse supernodal.
    Supernodal,
    /// Always sparse simplicial.
    Simplicial,
    /// Cholesky in the variable band of a reverse Cuthill-McKee ordering
    /// ([`crate::profile_cholesky`]); unsymmetric and indefinite matrices by dense LU up to
    /// [`DENSE_LIMIT`] unknowns, sparse LU above.
    Profile,
}

impl Method {
    /// The method used for `n` unknowns: Auto is profile up to [`PROFILE_LIMIT`], supernodal
    /// above.
    pub fn resolve(self, n: usize) -> Method {
        match self {
            Method::Auto if n <= PROFILE_LIMIT => Method::Profile,
            Method::Auto => Method::Supernodal,
            m => m,
        }
    }

    /// The method named `auto`, `dense`, `supernodal` or `simplicial`.
    #[cfg(feature = "internals")]
    pub fn from_name(name: &str) -> Option<Method> {
        match name {
            "auto" => Some(Method::Auto),
            "dense" => Some(Method::Dense),
            "supernodal" => Some(Method::Supernodal),
            "simplicial" => Some(Method::Simplicial),
            "profile" => Some(Method::Profile),
            _ => None,
        }
    }
}

/// Dense factorization storage (allocated once, reused per update).
struct Dense {
    a: faer::Mat<f64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
}

/// Counts of the linear solver's work: Cholesky factorizations (of symmetric matrices and of
/// the symmetric parts GMRES is preconditioned with), LU factorizations, failed Cholesky
/// attempts (indefinite matrices), GMRES solves.
#[derive(Clone, Copy, Debug, Default)]
pub struct LinearStats {
    pub llt: usize,
    pub lu: usize,
    pub llt_failures: usize,
    /// GMRES solves, their products with the matrix, and the solves that fell back to LU.
    pub krylov_solves: usize,
    pub krylov_iterations: usize,
    pub krylov_fallbacks: usize,
    /// Cholesky factorizations split at the ordering's first cut (two halves at once).
    pub split_llt: usize,
}

pub struct LinearSolver {
    n: usize,
    /// The matrix pattern (CSC, both triangles), checked once: each factorization takes a
    /// view of it without checking it again.
    pattern: SymbolicSparseColMat<usize>,
    chol: Option<SymbolicCholesky<usize>>,
    l_vals: Vec<f64>,
    lu: Option<SymbolicLu<usize>>,
    lu_num: NumericLu<usize, f64>,
    mem: MemBuffer,
    state: Factored,
    method: Method,
    dense: Option<Dense>,
    pub stats: LinearStats,
    /// The bytes an LU factorization may take (what the memory limit leaves); None: no check.
    pub lu_allowance: Option<u64>,
    /// How unsymmetric matrices are solved.
    pub unsymmetric: Unsymmetric,
    krylov: Option<Box<Krylov>>,
    /// GMRES backs off after failures: the matrices left to send to LU directly, and how many
    /// the next failure skips.
    krylov_skip: usize,
    krylov_backoff: usize,
    /// The pattern is not structurally symmetric: GMRES is not used.
    krylov_unusable: bool,
    /// Threads of the numeric Cholesky factorization (1: sequential), and their pool, built on
    /// the first parallel factorization.
    threads: usize,
    pool: Option<JoinedPool>,
    /// What the Cholesky workspace was sized for (`None`: not yet).
    mem_par: Option<Par>,
    /// A fill-reducing ordering for the Cholesky factorization given by the caller
    /// (`perm[new] = old`, and its inverse); None: approximate minimum degree.
    ordering: Option<Given>,
    /// Whether the symbolic analysis took that ordering (it fills less than the minimum degree).
    ordering_kept: bool,
    /// The Cholesky factorization split at the ordering's first cut, built on the first
    /// parallel factorization (None: not yet, or `split_unusable`).
    split: Option<Box<SplitCholesky>>,
    split_unusable: bool,
    /// The profile factorization ([`Method::Profile`]), built on the first one.
    profile: Option<Box<ProfileCholesky>>,
}

/// An ordering given to the solver: `perm[new] = old`, its inverse, and where its first cut
/// splits the unknowns.
struct Given {
    perm: Vec<usize>,
    inverse: Vec<usize>,
    split: Option<Split>,
}

/// A thread pool whose threads are joined when it is dropped, so that none runs on after its
/// owner is gone (an FMU may be unloaded right after the instance is freed).
struct JoinedPool {
    pool: Option<rayon::ThreadPool>,
    handles: Vec<std::thread::JoinHandle<()>>,
}

impl JoinedPool {
    /// `threads` threads, or None when they cannot be started.
    fn new(threads: usize) -> Option<JoinedPool> {
        let mut handles = Vec::new();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .spawn_handler(|worker| {
                let thread = std::thread::Builder::new().name(crate::WORKER_THREAD_NAME.into());
                handles.push(thread.spawn(move || worker.run())?);
                Ok(())
            })
            .build()
            .ok();
        let joined = JoinedPool { pool, handles };
        joined.pool.is_some().then_some(joined)
    }
}

impl Drop for JoinedPool {
    fn drop(&mut self) {
        // dropping the pool tells its threads to stop; they end once idle
        drop(self.pool.take());
        for h in self.handles.drain(..) {
            let _ = h.join();
        }
    }
}

/// The smallest system whose Cholesky factorization runs on faer's parallel supernodal code
/// where it is not split ([`SPLIT_MIN_UNKNOWNS`]; GMRES's preconditioner, a mesh whose nested
/// dissection is not kept): below it the supernodes are too small to share (BENCHMARKS.md,
/// "Threads").
pub const PARALLEL_MIN_UNKNOWNS: usize = 10_000;

/// The smallest system whose Cholesky factorization is split at the nested dissection's first
/// cut on two threads ([`crate::split_cholesky`]; BENCHMARKS.md, "Threads").
pub const SPLIT_MIN_UNKNOWNS: usize = 5_000;

impl LinearSolver {
    /// A solver for `n` x `n` matrices on the CSC pattern (`col_ptr`, `row_idx`; both
    /// triangles) by `method`; it keeps a copy of the pattern.
    pub fn with_method(n: usize, col_ptr: &[usize], row_idx: &[usize], method: Method) -> Result<Self, AllocError> {
        let method = method.resolve(n);
        Ok(LinearSolver {
            n,
            pattern: SymbolicSparseColMat::new_checked(
                n,
                n,
                try_copy(col_ptr, "linear solver's pattern")?,
                None,
                try_copy(row_idx, "linear solver's pattern")?,
            ),
            chol: None,
            l_vals: Vec::new(),
            lu: None,
            lu_num: NumericLu::new(),
            mem: MemBuffer::new(StackReq::EMPTY),
            state: Factored::None,
            method,
            dense: None,
            stats: LinearStats::default(),
            lu_allowance: None,
            unsymmetric: Unsymmetric::default(),
            krylov: None,
            krylov_skip: 0,
            krylov_backoff: 1,
            krylov_unusable: false,
            threads: 1,
            pool: None,
            mem_par: None,
            ordering: None,
            ordering_kept: false,
            split: None,
            split_unusable: false,
            profile: None,
        })
    }

    /// Offers `perm` (`perm[new] = old`, a permutation of the unknowns, for example
    /// [`crate::ordering::nested_dissection`]) as the Cholesky factorization's ordering: the
    /// symbolic analysis takes it where its factor has fewer entries than under the approximate
    /// minimum degree (it then analyses both). A permutation of the wrong length or with repeats
    /// is ignored. Takes effect at the next symbolic analysis. Where `split` tells the halves
    /// and separator of its first cut, factorizations on more than one thread run the halves at
    /// once ([`crate::split_cholesky`]).
    pub fn set_ordering(&mut self, perm: Vec<usize>, split: Option<Split>) {
        let mut inverse = vec![usize::MAX; self.n];
        let valid = perm.len() == self.n
            && perm
                .iter()
                .enumerate()
                .all(|(new, &old)| old < self.n && std::mem::replace(&mut inverse[old], new) == usize::MAX);
        if valid {
            self.ordering = Some(Given { perm, inverse, split });
            self.chol = None;
            self.mem_par = None;
            self.split = None;
            self.split_unusable = false;
        }
    }

    /// Whether the next Cholesky factorization is the split one: more than one thread, a large
    /// system, the given ordering kept and split; builds the split on first use.
    fn split_ready(&mut self) -> Result<bool, LinearError> {
        if !self.split_wanted() || self.split_unusable {
            return Ok(false);
        }
        self.cholesky_symbolic()?;
        if self.split.is_none() {
            let built = match (&self.ordering, self.ordering_kept) {
                (Some(Given { perm, split: Some(split), .. }), true) => {
                    SplitCholesky::new(self.pattern.col_ptr(), self.pattern.row_idx(), perm, *split)
                }
                _ => None,
            };
            self.split_unusable = built.is_none();
            self.split = built.map(Box::new);
        }
        Ok(self.split.is_some())
    }

    /// Whether the split factorization is worth it: more than one thread, a system of at least
    /// [`SPLIT_MIN_UNKNOWNS`] unknowns.
    fn split_wanted(&self) -> bool {
        self.threads > 1 && self.n >= SPLIT_MIN_UNKNOWNS
    }

    /// The split Cholesky factorization of `vals`, its halves on the solver's pool.
    fn split_numeric(&mut self, vals: &[f64]) -> bool {
        if self.pool.is_none() {
            self.pool = JoinedPool::new(self.threads);
        }
        let pool = self.pool.as_ref().and_then(|p| p.pool.as_ref());
        self.split.as_mut().is_some_and(|s| s.factorize(vals, pool))
    }

    /// Factorizes symmetric systems of at least [`PARALLEL_MIN_UNKNOWNS`] unknowns on
    /// `threads` threads (faer's parallel supernodal Cholesky on a pool of this solver's own).
    pub fn set_threads(&mut self, threads: usize) {
        let threads = threads.max(1);
        if threads != self.threads {
            self.threads = threads;
            self.pool = None;
        }
    }

    /// How the Cholesky factorization runs: on the solver's threads for large systems.
    fn cholesky_par(&self) -> Par {
        if self.threads > 1 && self.n >= PARALLEL_MIN_UNKNOWNS {
            Par::rayon(self.threads)
        } else {
            Par::Seq
        }
    }

    /// The thread pool of a parallel factorization, built on first use; None when the
    /// factorization is sequential or the pool cannot be built (it then runs sequentially).
    fn cholesky_pool(&mut self) -> Option<&rayon::ThreadPool> {
        if self.cholesky_par() == Par::Seq {
            return None;
        }
        if self.pool.is_none() {
            self.pool = JoinedPool::new(self.threads);
        }
        self.pool.as_ref().and_then(|p| p.pool.as_ref())
    }

    /// The numeric Cholesky factorization of the matrix with values `vals` (on the solver's
    /// pattern) into the kept factor, on the solver's threads for large systems; false when the
    /// matrix is not positive definite.
    fn llt_numeric(&mut self, vals: &[f64]) -> bool {
        let par = if self.cholesky_pool().is_some() { self.cholesky_par() } else { Par::Seq };
        let a = SparseColMatRef::new(self.pattern.as_ref(), vals);
        let sym = self.chol.as_ref().expect("analysed by cholesky_buffers");
        let (l_vals, mem) = (&mut self.l_vals, &mut self.mem);
        let mut run = move || {
            sym.factorize_numeric_llt::<f64>(
                l_vals,
                a,
                Side::Lower,
                LltRegularization::default(),
                par,
                MemStack::new(mem),
                Default::default(),
            )
            .is_ok()
        };
        match (self.pool.as_ref().and_then(|p| p.pool.as_ref()), par) {
            (Some(pool), Par::Rayon(_)) => pool.install(run),
            _ => run(),
        }
    }

    /// Whether the Cholesky factorization runs in the ordering given by
    /// [`LinearSolver::set_ordering`] (known once analysed).
    #[cfg_attr(not(feature = "internals"), allow(dead_code))]
    pub fn ordering_kept(&self) -> bool {
        self.ordering_kept
    }

    /// Whether unsymmetric matrices will be solved by GMRES (a sparse method and
    /// [`Unsymmetric::Krylov`]).
    pub fn uses_krylov(&self) -> bool {
        let wanted = match self.unsymmetric {
            Unsymmetric::Auto => self.n >= KRYLOV_MIN_UNKNOWNS,
            Unsymmetric::Krylov => true,
            Unsymmetric::Lu => false,
        };
        wanted && self.method != Method::Dense && self.n > 0
    }

    /// Computes the symbolic Cholesky factorization (sparse methods; once) and returns the
    /// sizes of the numeric factorizations to come: Cholesky values and workspace, the
    /// symbolic structure, and an estimate of an LU factorization of the same matrix.
    pub fn analyze(&mut self) -> Result<FactorSizes, LinearError> {
        let n = self.n as u64;
        if self.method == Method::Dense || n == 0 {
            let dense = n * n;
            return Ok(FactorSizes { values: dense, scratch: 64 * n * 8, symbolic: 2 * n * 8, lu: 0 });
        }
        if self.method == Method::Profile {
            let p = self.profile()?;
            let values = p.len_values() as u64;
            // (the LU of an unsymmetric or indefinite matrix: dense, or sparse with the fill of
            // about LU_PER_CHOLESKY times a Cholesky factor, which the profile bounds)
            let lu = if n as usize <= DENSE_LIMIT { n * n } else { LU_PER_CHOLESKY.saturating_mul(values) };
            return Ok(FactorSizes { values, scratch: 8 * n, symbolic: p.index_bytes(), lu: 8 * lu });
        }
        let dim = self.n;
        let par = self.cholesky_par();
        let sym = self.cholesky_symbolic()?;
        let mut values = sym.len_val() as u64;
        let scratch = Self::llt_scratch(sym, par).unaligned_bytes_required() as u64;
        let structure = match sym.raw() {
            faer::sparse::linalg::cholesky::SymbolicCholeskyRaw::Supernodal(s) => {
                2 * s.row_idx().len() + 4 * s.n_supernodes() + 2 * dim
            }
            faer::sparse::linalg::cholesky::SymbolicCholeskyRaw::Simplicial(s) => s.row_idx().len() + 4 * dim,
        } as u64;
        let lu = LU_PER_CHOLESKY.saturating_mul(values.saturating_mul(8).saturating_add(scratch));
        values = values.saturating_add(self.split_extra_values());
        Ok(FactorSizes { values, scratch, symbolic: 8 * structure, lu })
    }

    /// The values the split factorization holds beyond the whole factor's, when it will run:
    /// the separator block twice in the halves' factors, their copies `T` and `T T^T`, the
    /// separator's dense factor (at most six separator-squared matrices in all), and the
    /// halves' copies of the matrix's lower triangle.
    fn split_extra_values(&self) -> u64 {
        match &self.ordering {
            Some(Given { split: Some(split), .. })
                if self.ordering_kept && self.split_wanted() && !self.split_unusable =>
            {
                let ns = split.separator as u64;
                6 * ns * ns + (self.pattern.row_idx().len() + self.n) as u64 / 2
            }
            _ => 0,
        }
    }

    /// The workspace of the numeric Cholesky factorization (sequential and by `par`) and of a
    /// solve.
    fn llt_scratch(sym: &SymbolicCholesky<usize>, par: Par) -> StackReq {
        StackReq::any_of(&[
            sym.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            sym.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
            sym.solve_in_place_scratch::<f64>(1, Par::Seq),
        ])
    }

    /// The symbolic Cholesky factorization (AMD ordering), computed on first use.
    fn cholesky_symbolic(&mut self) -> Result<&SymbolicCholesky<usize>, LinearError> {
        if self.chol.is_none() {
            let params = CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: self.supernodal_threshold(),
                ..Default::default()
            };
            let analyse = |ordering| {
                factorize_symbolic_cholesky(self.symbolic(), Side::Lower, ordering, params)
                    .map_err(|e| symbolic_error(e, "symbolic Cholesky factorization", self.pattern.row_idx().len()))
            };
            let mut sym = analyse(SymmetricOrdering::Amd)?;
            // the given ordering where it fills less than the minimum degree
            if let Some(Given { perm, inverse, .. }) = &self.ordering {
                let given = analyse(SymmetricOrdering::Custom(PermRef::new_checked(perm, inverse, self.n)))?;
                self.ordering_kept = given.len_val() < sym.len_val();
                if self.ordering_kept {
                    sym = given;
                }
            }
            self.chol = Some(sym);
        }
        Ok(self.chol.as_ref().expect("computed above"))
    }

    /// The Cholesky factor's values and the workspace, allocated on first use.
    fn cholesky_buffers(&mut self) -> Result<(), LinearError> {
        let par = self.cholesky_par();
        let (len, req) = {
            let sym = self.cholesky_symbolic()?;
            (sym.len_val(), Self::llt_scratch(sym, par))
        };
        if self.l_vals.len() != len {
            self.l_vals = try_vec(len, 0.0, "Cholesky factor")?;
        }
        if self.mem_par != Some(par) {
            self.ensure_mem(req)?;
            self.mem_par = Some(par);
        }
        Ok(())
    }

    /// Refuses an LU factorization whose estimate exceeds [`LinearSolver::lu_allowance`].
    fn check_lu_allowance(&mut self) -> Result<(), LinearError> {
        let Some(left) = self.lu_allowance else { return Ok(()) };
        let need = self.analyze()?.lu;
        if need > left {
            return Err(LinearError::Memory { what: "LU factorization", bytes: need, left: Some(left) });
        }
        Ok(())
    }

    /// Supernodal unless the simplicial variant is asked for (faer's own heuristic picks
    /// simplicial for shell patterns, which is slower there).
    fn supernodal_threshold(&self) -> SupernodalThreshold {
        if self.method == Method::Simplicial {
            SupernodalThreshold::FORCE_SIMPLICIAL
        } else {
            SupernodalThreshold::FORCE_SUPERNODAL
        }
    }

    /// Books a Cholesky attempt; true when it succeeded (then `kind` is the current factorization).
    fn record_llt(&mut self, ok: bool, kind: Factored) -> bool {
        if ok {
            self.state = kind;
            self.stats.llt += 1;
        } else {
            self.stats.llt_failures += 1;
        }
        ok
    }

    /// Copies the CSC values into the dense matrix.
    fn scatter(&mut self, vals: &[f64]) {
        let n = self.n;
        let d = self.dense.get_or_insert_with(|| Dense {
            a: faer::Mat::zeros(n, n),
            perm: vec![0; n],
            perm_inv: vec![0; n],
        });
        for j in 0..n {
            let col = d.a.col_mut(j).try_as_col_major_mut().expect("contiguous column").as_slice_mut();
            col.fill(0.0);
            for k in self.pattern.col_ptr()[j]..self.pattern.col_ptr()[j + 1] {
                col[self.pattern.row_idx()[k]] = vals[k];
            }
        }
    }

    fn factorize_dense(&mut self, vals: &[f64], symmetric: bool) -> Result<(), LinearError> {
        use faer::linalg::cholesky::llt::factor as llt;
        use faer::linalg::lu::partial_pivoting::factor as lu;
        let n = self.n;
        let par = Par::Seq;
        let req = StackReq::any_of(&[
            llt::cholesky_in_place_scratch::<f64>(n, par, Default::default()),
            lu::lu_in_place_scratch::<usize, f64>(n, n, par, Default::default()),
            faer::linalg::lu::partial_pivoting::solve::solve_in_place_scratch::<usize, f64>(n, 1, par),
        ]);
        self.ensure_mem(req)?;
        self.scatter(vals);
        if symmetric {
            let d = self.dense.as_mut().unwrap();
            let ok = llt::cholesky_in_place(
                d.a.as_mut(),
                LltRegularization::default(),
                par,
                MemStack::new(&mut self.mem),
                Default::default(),
            )
            .is_ok();
            if self.record_llt(ok, Factored::DenseLlt) {
                return Ok(());
            }
            self.scatter(vals);
        }
        let d = self.dense.as_mut().unwrap();
        lu::lu_in_place(
            d.a.as_mut(),
            &mut d.perm,
            &mut d.perm_inv,
            par,
            MemStack::new(&mut self.mem),
            Default::default(),
        );
        if (0..n).any(|i| {
            let u = d.a[(i, i)];
            u == 0.0 || !u.is_finite()
        }) {
            return Err(LinearError::Singular);
        }
        self.state = Factored::DenseLu;
        self.stats.lu += 1;
        Ok(())
    }

    /// The profile factorization's ordering and storage, built once.
    fn profile(&mut self) -> Result<&mut ProfileCholesky, LinearError> {
        if self.profile.is_none() {
            let p = ProfileCholesky::new(self.n, self.pattern.col_ptr(), self.pattern.row_idx())?;
            self.profile = Some(Box::new(p));
        }
        Ok(self.profile.as_mut().expect("built above"))
    }

    fn symbolic(&self) -> SymbolicSparseColMatRef<'_, usize> {
        self.pattern.as_ref()
    }

    fn ensure_mem(&mut self, req: StackReq) -> Result<(), LinearError> {
        if self.mem.len() < req.unaligned_bytes_required() + 4096 {
            let bytes = req.unaligned_bytes_required() as u64;
            self.mem = MemBuffer::try_new(req).map_err(|_| LinearError::Memory {
                what: "factorization workspace",
                bytes,
                left: None,
            })?;
        }
        Ok(())
    }

    /// Factorizes the matrix with values `vals` on the solver's pattern.
    pub fn factorize(&mut self, vals: &[f64], symmetric: bool) -> Result<(), LinearError> {
        self.state = Factored::None;
        if self.n == 0 {
            return Ok(());
        }
        if !vals.iter().all(|v| v.is_finite()) {
            return Err(LinearError::Singular);
        }
        if self.method == Method::Dense {
            return self.factorize_dense(vals, symmetric);
        }
        if symmetric && self.method == Method::Profile {
            let ok = self.profile()?.factorize(vals);
            if self.record_llt(ok, Factored::ProfileLlt) {
                return Ok(());
            }
        } else if symmetric {
            let (ok, kind) = if self.split_ready()? {
                (self.split_numeric(vals), Factored::SplitLlt)
            } else {
                self.cholesky_buffers()?;
                (self.llt_numeric(vals), Factored::Llt)
            };
            if self.record_llt(ok, kind) {
                self.stats.split_llt += usize::from(kind == Factored::SplitLlt);
                return Ok(());
            }
        } else if self.uses_krylov() && !self.krylov_unusable {
            if self.krylov_skip > 0 {
                self.krylov_skip -= 1;
            } else if self.factorize_krylov(vals)? {
                return Ok(());
            }
        }
        if self.method == Method::Profile && self.n <= DENSE_LIMIT {
            // (small unsymmetric or indefinite systems: dense LU)
            return self.factorize_dense(vals, false);
        }
        self.factorize_lu(vals)
    }

    /// Keeps `vals` and factorizes its symmetric part for GMRES; false when that part is
    /// indefinite or the pattern is not structurally symmetric (LU then).
    fn factorize_krylov(&mut self, vals: &[f64]) -> Result<bool, LinearError> {
        if self.krylov.is_none() {
            match Krylov::new(self.n, self.pattern.col_ptr(), self.pattern.row_idx()) {
                Ok(k) => self.krylov = Some(Box::new(k)),
                Err(LinearError::Symbolic(_)) => {
                    self.krylov_unusable = true;
                    return Ok(false);
                }
                Err(e) => return Err(e),
            }
        }
        if self.method != Method::Profile {
            self.cholesky_buffers()?;
        }
        let k = self.krylov.as_mut().expect("created above");
        k.a_vals.copy_from_slice(vals);
        for (i, s) in k.sym_vals.iter_mut().enumerate() {
            *s = 0.5 * (vals[i] + vals[k.transpose[i]]);
        }
        // the factorization borrows the solver: the Krylov data are set aside meanwhile
        let k = self.krylov.take().expect("created above");
        let ok = if self.method == Method::Profile {
            self.profile().map(|p| p.factorize(&k.sym_vals))
        } else {
            Ok(self.llt_numeric(&k.sym_vals))
        };
        self.krylov = Some(k);
        let ok = ok?;
        Ok(self.record_llt(ok, Factored::Krylov))
    }

    /// The sparse LU factorization of `vals`.
    fn factorize_lu(&mut self, vals: &[f64]) -> Result<(), LinearError> {
        let par = Par::Seq;
        self.lu_buffers()?;
        let a = SparseColMatRef::new(self.pattern.as_ref(), vals);
        let slu = self.lu.as_ref().unwrap();
        let numeric =
            slu.factorize_numeric_lu::<f64>(&mut self.lu_num, a, par, MemStack::new(&mut self.mem), Default::default());
        if let Err(e) = numeric {
            return Err(self.lu_failure(e));
        }
        self.state = Factored::Lu;
        self.stats.lu += 1;
        Ok(())
    }

    /// The symbolic LU factorization (COLAMD) and its workspace, once, within the LU allowance.
    fn lu_buffers(&mut self) -> Result<(), LinearError> {
        if self.lu.is_some() {
            return Ok(());
        }
        self.check_lu_allowance()?;
        let params =
            LuSymbolicParams { supernodal_flop_ratio_threshold: self.supernodal_threshold(), ..Default::default() };
        let slu = factorize_symbolic_lu(self.symbolic(), params)
            .map_err(|e| symbolic_error(e, "symbolic LU factorization", self.pattern.row_idx().len()))?;
        let par = Par::Seq;
        let req = StackReq::any_of(&[
            slu.factorize_numeric_lu_scratch::<f64>(par, Default::default()),
            slu.solve_in_place_scratch::<f64>(1, par),
        ]);
        self.lu = Some(slu);
        self.ensure_mem(req)
    }

    /// The error of a failed numeric LU factorization: out of memory (its buffers are freed),
    /// or a singular matrix.
    fn lu_failure(&mut self, e: faer::sparse::linalg::LuError) -> LinearError {
        match e {
            faer::sparse::linalg::LuError::Generic(faer::sparse::FaerError::OutOfMemory) => {
                self.lu_num = NumericLu::new();
                // the estimate when the symbolic Cholesky factorization is at hand
                let values = self.chol.as_ref().map_or(0, |c| c.len_val() as u64);
                let bytes = LU_PER_CHOLESKY.saturating_mul(8 * values);
                LinearError::Memory { what: "LU factorization", bytes, left: None }
            }
            _ => LinearError::Singular,
        }
    }

    /// Solves `A x = rhs` in place with the last factorization; refuses a solution that is
    /// not finite (a numerically singular matrix).
    pub fn solve(&mut self, rhs: &mut [f64]) -> Result<(), LinearError> {
        if self.n == 0 {
            return Ok(());
        }
        let par = Par::Seq;
        let mat = MatMut::from_column_major_slice_mut(rhs, self.n, 1);
        match self.state {
            Factored::None => return Err(LinearError::NotFactorized),
            Factored::Llt => {
                let llt = LltRef::new(self.chol.as_ref().unwrap(), &self.l_vals);
                llt.solve_in_place_with_conj(Conj::No, mat, par, MemStack::new(&mut self.mem));
            }
            Factored::Lu => {
                let lu = LuRef::new_unchecked(self.lu.as_ref().unwrap(), &self.lu_num);
                lu.solve_in_place_with_conj(Conj::No, mat, par, MemStack::new(&mut self.mem));
            }
            Factored::Krylov => return self.solve_krylov(rhs),
            Factored::ProfileLlt => self.profile.as_mut().expect("factorized").solve(rhs),
            Factored::SplitLlt => {
                let pool = self.pool.as_ref().and_then(|p| p.pool.as_ref());
                self.split.as_mut().expect("factorized").solve(rhs, pool);
            }
            Factored::DenseLlt => {
                let d = self.dense.as_ref().unwrap();
                faer::linalg::cholesky::llt::solve::solve_in_place_with_conj(
                    d.a.as_ref(),
                    Conj::No,
                    mat,
                    par,
                    MemStack::new(&mut self.mem),
                );
            }
            Factored::DenseLu => {
                let d = self.dense.as_ref().unwrap();
                let perm = faer::perm::PermRef::new_checked(&d.perm, &d.perm_inv, self.n);
                faer::linalg::lu::partial_pivoting::solve::solve_in_place_with_conj(
                    d.a.as_ref(),
                    d.a.as_ref(),
                    perm,
                    Conj::No,
                    mat,
                    par,
                    MemStack::new(&mut self.mem),
                );
            }
        }
        if rhs.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(LinearError::NonFiniteSolution)
        }
    }
}

impl LinearSolver {
    /// GMRES on the kept matrix from a zero initial guess; on failure the matrix is
    /// factorized by LU and solved directly, and the next matrices go to LU (backing off).
    fn solve_krylov(&mut self, rhs: &mut [f64]) -> Result<(), LinearError> {
        let k = self.krylov.as_mut().expect("kept by factorize_krylov");
        k.b.copy_from_slice(rhs);
        let pre = match self.profile.as_deref_mut() {
            Some(p) if self.method == Method::Profile => Preconditioner::Profile(p),
            _ => {
                Preconditioner::Sparse(LltRef::new(self.chol.as_ref().expect("analysed"), &self.l_vals), &mut self.mem)
            }
        };
        let mut op =
            KrylovOp { col_ptr: self.pattern.col_ptr(), row_idx: self.pattern.row_idx(), vals: &k.a_vals, pre };
        rhs.fill(0.0);
        let tol = KRYLOV_TOLERANCE * k.b.iter().map(|v| v * v).sum::<f64>().sqrt();
        let out = k.work.solve(&mut op, &k.b, rhs, (tol, KRYLOV_MAX_ITERATIONS));
        self.stats.krylov_solves += 1;
        self.stats.krylov_iterations += out.iterations;
        if out.converged && rhs.iter().all(|v| v.is_finite()) {
            self.krylov_backoff = 1;
            return Ok(());
        }
        self.stats.krylov_fallbacks += 1;
        self.krylov_skip = self.krylov_backoff;
        self.krylov_backoff = (2 * self.krylov_backoff).min(KRYLOV_MAX_SKIP);
        let k = self.krylov.take().expect("kept");
        rhs.copy_from_slice(&k.b);
        let lu = self.factorize_lu(&k.a_vals);
        self.krylov = Some(k);
        lu?;
        self.solve(rhs)
    }
}

/// The error of a failed symbolic factorization (`nnz` entries in the pattern).
fn symbolic_error(e: faer::sparse::FaerError, what: &'static str, nnz: usize) -> LinearError {
    match e {
        faer::sparse::FaerError::OutOfMemory => LinearError::Memory { what, bytes: 8 * nnz as u64, left: None },
        e => LinearError::Symbolic(format!("{e:?}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A block-banded n x n matrix in CSC (both triangles): SPD when `shift` is large, indefinite
    /// when negative, unsymmetric with `skew` != 0.
    fn matrix(n: usize, shift: f64, skew: f64) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let (mut cp, mut ri, mut v) = (vec![0], Vec::new(), Vec::new());
        for j in 0..n {
            for i in j.saturating_sub(7)..(j + 8).min(n) {
                ri.push(i);
                let d = i as f64 - j as f64;
                let sym = if i == j { 16.0 + shift } else { 1.0 / (1.0 + d.abs()) + 0.01 * ((i * j) % 5) as f64 };
                v.push(sym + skew * d);
            }
            cp.push(ri.len());
        }
        (cp, ri, v)
    }

    fn residual(n: usize, cp: &[usize], ri: &[usize], v: &[f64], x: &[f64], b: &[f64]) -> f64 {
        let mut r = b.to_vec();
        for j in 0..n {
            for k in cp[j]..cp[j + 1] {
                r[ri[k]] -= v[k] * x[j];
            }
        }
        r.iter().map(|e| e.abs()).fold(0.0, f64::max)
    }

    /// Every method solves SPD, indefinite (LLT fails, LU takes over) and unsymmetric systems,
    /// and reports a singular matrix.
    #[test]
    fn methods_agree() {
        for n in [1, 30, 150] {
            for (shift, skew, symmetric, want_lu) in
                [(0.0, 0.0, true, false), (-16.5, 0.0, true, true), (0.0, 0.3, false, true)]
            {
                let (cp, ri, v) = matrix(n, shift, skew);
                let b: Vec<f64> = (0..n).map(|i| (i as f64).sin() + 1.0).collect();
                let methods = [Method::Auto, Method::Dense, Method::Supernodal, Method::Simplicial, Method::Profile];
                for (m, unsym) in methods.into_iter().flat_map(|m| [(m, Unsymmetric::Krylov), (m, Unsymmetric::Lu)]) {
                    let mut s = LinearSolver::with_method(n, &cp, &ri, m).unwrap();
                    s.unsymmetric = unsym;
                    s.factorize(&v, symmetric).unwrap_or_else(|e| panic!("{m:?} n {n} shift {shift} skew {skew}: {e}"));
                    let mut x = b.clone();
                    s.solve(&mut x).unwrap();
                    let res = residual(n, &cp, &ri, &v, &x, &b);
                    assert!(res < 1e-10, "{m:?} n {n} shift {shift} skew {skew}: residual {res:e}");
                    // unsymmetric sparse systems go to GMRES unless LU is asked for
                    let krylov = !symmetric && s.uses_krylov();
                    assert_eq!(s.stats.lu > 0, want_lu && !krylov, "{m:?} {unsym:?} n {n}: {:?}", s.stats);
                    assert_eq!(s.stats.krylov_solves > 0, krylov && unsym == Unsymmetric::Krylov, "{:?}", s.stats);
                    assert_eq!(s.stats.krylov_fallbacks, 0);
                }
            }
        }
        let (cp, ri, mut v) = matrix(20, 0.0, 0.0);
        v.iter_mut().for_each(|e| *e = 0.0);
        for m in [Method::Dense, Method::Supernodal, Method::Simplicial, Method::Profile] {
            // refused by the factorization (dense) or by the solve (sparse LU gives non-finite values)
            let mut s = LinearSolver::with_method(20, &cp, &ri, m).unwrap();
            let mut x = vec![1.0; 20];
            assert!(s.factorize(&v, true).is_err() || s.solve(&mut x).is_err(), "{m:?}");
        }
    }

    /// On two threads the Cholesky factorization of a large system (and the one GMRES is
    /// preconditioned with) gives the one-thread solution; small systems stay sequential.
    #[test]
    fn parallel_cholesky_agrees_with_sequential() {
        let n = PARALLEL_MIN_UNKNOWNS;
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin() + 1.0).collect();
        for (skew, symmetric) in [(0.0, true), (0.02, false)] {
            let (cp, ri, v) = matrix(n, 0.0, skew);
            let solve = |threads: usize| {
                let mut s = LinearSolver::with_method(n, &cp, &ri, Method::Supernodal).unwrap();
                s.unsymmetric = Unsymmetric::Krylov;
                s.set_threads(threads);
                assert_eq!(s.cholesky_par() == Par::Seq, threads == 1);
                s.factorize(&v, symmetric).unwrap();
                let mut x = b.clone();
                s.solve(&mut x).unwrap();
                assert!(residual(n, &cp, &ri, &v, &x, &b) < 1e-9);
                x
            };
            let (x1, x2) = (solve(1), solve(2));
            let dx = x1.iter().zip(&x2).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(dx < 1e-12, "skew {skew}: one and two threads differ by {dx:e}");
        }
        let (cp, ri, _) = matrix(n - 1, 0.0, 0.0);
        let mut s = LinearSolver::with_method(n - 1, &cp, &ri, Method::Supernodal).unwrap();
        s.set_threads(2);
        assert_eq!(s.cholesky_par(), Par::Seq);
    }

    /// A sparse solver with GMRES asked for, having factorized `v`.
    fn krylov_solver(cp: &[usize], ri: &[usize], v: &[f64]) -> LinearSolver {
        let mut s = LinearSolver::with_method(cp.len() - 1, cp, ri, Method::Supernodal).unwrap();
        s.unsymmetric = Unsymmetric::Krylov;
        s.factorize(v, false).unwrap();
        s
    }

    /// GMRES on the symmetric part's Cholesky factor solves a mildly unsymmetric system to
    /// its relative tolerance in a few iterations; a strongly unsymmetric one whose symmetric
    /// part is indefinite goes to LU at the factorization, and one where GMRES runs out of
    /// iterations falls back to LU for the solve, and the next matrix goes to LU directly.
    #[test]
    fn krylov_solves_and_falls_back_to_lu() {
        let n = 150;
        let b: Vec<f64> = (0..n).map(|i| (i as f64).cos() + 0.5).collect();
        let bn = b.iter().map(|v| v * v).sum::<f64>().sqrt();
        let (cp, ri, v) = matrix(n, 0.0, 0.05);
        let mut s = krylov_solver(&cp, &ri, &v);
        let mut x = b.clone();
        s.solve(&mut x).unwrap();
        let res = residual(n, &cp, &ri, &v, &x, &b);
        assert!(res <= 2.0 * KRYLOV_TOLERANCE * bn, "{res:e}");
        assert!(s.stats.krylov_iterations <= 10 && s.stats.lu == 0, "{:?}", s.stats);
        // the symmetric part indefinite: LU at once
        let (_, _, v) = matrix(n, -16.5, 0.3);
        let s = krylov_solver(&cp, &ri, &v);
        assert!(s.stats.lu == 1 && s.stats.llt_failures == 1, "{:?}", s.stats);
        // a skew part that dwarfs the symmetric one: GMRES gives up, LU solves
        let (_, _, v) = matrix(n, 0.0, 40.0);
        let mut s = krylov_solver(&cp, &ri, &v);
        let mut x = b.clone();
        s.solve(&mut x).unwrap();
        let res = residual(n, &cp, &ri, &v, &x, &b);
        assert!(res < 1e-9 * bn && s.stats.krylov_fallbacks == 1 && s.stats.lu == 1, "{res:e} {:?}", s.stats);
        s.factorize(&v, false).unwrap();
        assert_eq!(s.stats.lu, 2, "the next matrix goes to LU");
        // then GMRES is tried again (and fails again: two matrices skipped)
        s.factorize(&v, false).unwrap();
        s.solve(&mut x).unwrap();
        assert!(s.stats.krylov_fallbacks == 2 && s.stats.lu == 3, "{:?}", s.stats);
        for _ in 0..2 {
            s.factorize(&v, false).unwrap();
        }
        assert_eq!(s.stats.lu, 5, "{:?}", s.stats);
    }

    /// An LU factorization whose estimate exceeds the allowance is refused before anything is
    /// allocated; the Cholesky factorization needs none.
    #[test]
    fn lu_beyond_its_allowance_is_refused() {
        let (cp, ri, v) = matrix(150, 0.0, 0.3);
        let mut s = LinearSolver::with_method(150, &cp, &ri, Method::Supernodal).unwrap();
        s.unsymmetric = Unsymmetric::Lu;
        let sizes = s.analyze().unwrap();
        assert!(sizes.values > 0 && sizes.lu > 8 * sizes.values, "{sizes:?}");
        s.lu_allowance = Some(1000);
        let e = s.factorize(&v, false).unwrap_err();
        assert!(matches!(e, LinearError::Memory { left: Some(1000), .. }), "{e}");
        assert!(e.to_string().contains("LU factorization would need about"), "{e}");
        let (cp2, ri2, spd) = matrix(150, 0.0, 0.0);
        assert_eq!((&cp, &ri), (&cp2, &ri2));
        s.factorize(&spd, true).unwrap();
        s.lu_allowance = None;
        s.factorize(&v, false).unwrap();
    }
}
