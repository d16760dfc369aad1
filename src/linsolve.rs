//! Direct solver on faer: the symbolic factorization is computed once per sparsity pattern,
//! the numeric factorization per matrix update into reused buffers. Symmetric matrices use
//! Cholesky (LLT); unsymmetric matrices, or symmetric ones that turn out indefinite, use LU with
//! partial pivoting.
//!
//! Sparse Cholesky is supernodal: on the 6x6 node blocks of a shell's pattern it is 1.7-5x faster
//! than the simplicial variant that faer's flop heuristic picks for these matrices
//! (BENCHMARKS.md, "Linear solver"). Tiny systems (up to [`DENSE_LIMIT`] unknowns) are
//! factorized as dense matrices.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuRef, LuSymbolicParams, NumericLu, SymbolicLu};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use crate::memory::{bytes_text, try_copy, try_vec, AllocError, FactorSizes, LU_PER_CHOLESKY};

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
}

/// Up to this many unknowns the system is factorized as a dense matrix (measured crossover on
/// the clamped plate, BENCHMARKS.md "Linear solver": dense wins at 36 unknowns, ties at 120).
pub const DENSE_LIMIT: usize = 100;

/// How the linear systems are factorized.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Dense up to [`DENSE_LIMIT`] unknowns, sparse supernodal above.
    Auto,
    /// Always dense (n x n storage).
    Dense,
    /// Always sparse supernodal.
    Supernodal,
    /// Always sparse simplicial.
    Simplicial,
}

impl Method {
    /// The method used for `n` unknowns: Auto is dense up to [`DENSE_LIMIT`], supernodal above.
    pub fn resolve(self, n: usize) -> Method {
        match self {
            Method::Auto if n <= DENSE_LIMIT => Method::Dense,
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

/// Which factorization the last `factorize` call used.
#[derive(Clone, Copy, Debug, Default)]
pub struct LinearStats {
    pub llt: usize,
    pub lu: usize,
    pub llt_failures: usize,
}

pub struct LinearSolver {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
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
}

impl LinearSolver {
    /// A solver for `n` x `n` matrices on the CSC pattern (`col_ptr`, `row_idx`; both
    /// triangles) by `method`; it keeps a copy of the pattern.
    pub fn with_method(n: usize, col_ptr: &[usize], row_idx: &[usize], method: Method) -> Result<Self, AllocError> {
        let method = method.resolve(n);
        Ok(LinearSolver {
            n,
            col_ptr: try_copy(col_ptr, "linear solver's pattern")?,
            row_idx: try_copy(row_idx, "linear solver's pattern")?,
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
        })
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
        let dim = self.n;
        let sym = self.cholesky_symbolic()?;
        let values = sym.len_val() as u64;
        let scratch = Self::llt_scratch(sym).unaligned_bytes_required() as u64;
        let structure = match sym.raw() {
            faer::sparse::linalg::cholesky::SymbolicCholeskyRaw::Supernodal(s) => {
                2 * s.row_idx().len() + 4 * s.n_supernodes() + 2 * dim
            }
            faer::sparse::linalg::cholesky::SymbolicCholeskyRaw::Simplicial(s) => s.row_idx().len() + 4 * dim,
        } as u64;
        let lu = LU_PER_CHOLESKY.saturating_mul(values.saturating_mul(8).saturating_add(scratch));
        Ok(FactorSizes { values, scratch, symbolic: 8 * structure, lu })
    }

    /// The workspace of the numeric Cholesky factorization and of a solve.
    fn llt_scratch(sym: &SymbolicCholesky<usize>) -> StackReq {
        let par = Par::Seq;
        StackReq::any_of(&[
            sym.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
            sym.solve_in_place_scratch::<f64>(1, par),
        ])
    }

    /// The symbolic Cholesky factorization (AMD ordering), computed on first use.
    fn cholesky_symbolic(&mut self) -> Result<&SymbolicCholesky<usize>, LinearError> {
        if self.chol.is_none() {
            let params = CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: self.supernodal_threshold(),
                ..Default::default()
            };
            let sym = factorize_symbolic_cholesky(self.symbolic(), Side::Lower, SymmetricOrdering::Amd, params)
                .map_err(|e| symbolic_error(e, "symbolic Cholesky factorization", self.row_idx.len()))?;
            self.chol = Some(sym);
        }
        Ok(self.chol.as_ref().expect("computed above"))
    }

    /// The Cholesky factor's values and the workspace, allocated on first use.
    fn cholesky_buffers(&mut self) -> Result<(), LinearError> {
        let (len, req) = {
            let sym = self.cholesky_symbolic()?;
            (sym.len_val(), Self::llt_scratch(sym))
        };
        if self.l_vals.len() != len {
            self.l_vals = try_vec(len, 0.0, "Cholesky factor")?;
            self.ensure_mem(req)?;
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
            for k in self.col_ptr[j]..self.col_ptr[j + 1] {
                col[self.row_idx[k]] = vals[k];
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

    fn symbolic(&self) -> SymbolicSparseColMatRef<'_, usize> {
        SymbolicSparseColMatRef::new_checked(self.n, self.n, &self.col_ptr, None, &self.row_idx)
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
        let par = Par::Seq;
        if symmetric {
            self.cholesky_buffers()?;
            let a = SparseColMatRef::new(
                SymbolicSparseColMatRef::new_checked(self.n, self.n, &self.col_ptr, None, &self.row_idx),
                vals,
            );
            let sym = self.chol.as_ref().unwrap();
            let ok = sym
                .factorize_numeric_llt::<f64>(
                    &mut self.l_vals,
                    a,
                    Side::Lower,
                    LltRegularization::default(),
                    par,
                    MemStack::new(&mut self.mem),
                    Default::default(),
                )
                .is_ok();
            if self.record_llt(ok, Factored::Llt) {
                return Ok(());
            }
        }
        self.lu_buffers()?;
        let a = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(self.n, self.n, &self.col_ptr, None, &self.row_idx),
            vals,
        );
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
            .map_err(|e| symbolic_error(e, "symbolic LU factorization", self.row_idx.len()))?;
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
                for m in [Method::Auto, Method::Dense, Method::Supernodal, Method::Simplicial] {
                    let mut s = LinearSolver::with_method(n, &cp, &ri, m).unwrap();
                    s.factorize(&v, symmetric).unwrap_or_else(|e| panic!("{m:?} n {n} shift {shift} skew {skew}: {e}"));
                    let mut x = b.clone();
                    s.solve(&mut x).unwrap();
                    let res = residual(n, &cp, &ri, &v, &x, &b);
                    assert!(res < 1e-10, "{m:?} n {n} shift {shift} skew {skew}: residual {res:e}");
                    assert_eq!(s.stats.lu > 0, want_lu, "{m:?} n {n}: {:?}", s.stats);
                }
            }
        }
        let (cp, ri, mut v) = matrix(20, 0.0, 0.0);
        v.iter_mut().for_each(|e| *e = 0.0);
        for m in [Method::Dense, Method::Supernodal, Method::Simplicial] {
            // refused by the factorization (dense) or by the solve (sparse LU gives non-finite values)
            let mut s = LinearSolver::with_method(20, &cp, &ri, m).unwrap();
            let mut x = vec![1.0; 20];
            assert!(s.factorize(&v, true).is_err() || s.solve(&mut x).is_err(), "{m:?}");
        }
    }

    /// An LU factorization whose estimate exceeds the allowance is refused before anything is
    /// allocated; the Cholesky factorization needs none.
    #[test]
    fn lu_beyond_its_allowance_is_refused() {
        let (cp, ri, v) = matrix(150, 0.0, 0.3);
        let mut s = LinearSolver::with_method(150, &cp, &ri, Method::Supernodal).unwrap();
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
