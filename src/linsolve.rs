//! Sparse direct solver on faer: the symbolic factorization is computed once per sparsity
//! pattern, the numeric factorization per matrix update into reused buffers. Symmetric
//! matrices use supernodal Cholesky (LLT); unsymmetric matrices, or symmetric ones that turn
//! out indefinite, use LU with partial pivoting.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuRef, LuSymbolicParams, NumericLu, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

/// A failed factorization.
#[derive(Clone, Debug, PartialEq)]
pub enum LinearError {
    /// The matrix is singular (e.g. rigid-body freedom left in a static problem).
    Singular,
    /// faer could not build the symbolic structure.
    Symbolic(String),
}

impl std::fmt::Display for LinearError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LinearError::Singular => write!(f, "the system matrix is singular or not finite"),
            LinearError::Symbolic(s) => write!(f, "symbolic factorization failed: {s}"),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Factored {
    None,
    Llt,
    Lu,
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
    pub stats: LinearStats,
}

impl LinearSolver {
    pub fn new(n: usize, col_ptr: &[usize], row_idx: &[usize]) -> Self {
        LinearSolver {
            n,
            col_ptr: col_ptr.to_vec(),
            row_idx: row_idx.to_vec(),
            chol: None,
            l_vals: Vec::new(),
            lu: None,
            lu_num: NumericLu::new(),
            mem: MemBuffer::new(StackReq::EMPTY),
            state: Factored::None,
            stats: LinearStats::default(),
        }
    }

    fn symbolic(&self) -> SymbolicSparseColMatRef<'_, usize> {
        SymbolicSparseColMatRef::new_checked(self.n, self.n, &self.col_ptr, None, &self.row_idx)
    }

    fn ensure_mem(&mut self, req: StackReq) {
        if self.mem.len() < req.unaligned_bytes_required() + 4096 {
            self.mem = MemBuffer::new(req);
        }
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
        let par = Par::Seq;
        if symmetric {
            if self.chol.is_none() {
                let sym = factorize_symbolic_cholesky(
                    self.symbolic(),
                    Side::Lower,
                    SymmetricOrdering::Amd,
                    CholeskySymbolicParams::default(),
                )
                .map_err(|e| LinearError::Symbolic(format!("{e:?}")))?;
                self.l_vals = vec![0.0; sym.len_val()];
                let req = StackReq::any_of(&[
                    sym.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
                    sym.solve_in_place_scratch::<f64>(1, par),
                ]);
                self.chol = Some(sym);
                self.ensure_mem(req);
            }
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
            if ok {
                self.state = Factored::Llt;
                self.stats.llt += 1;
                return Ok(());
            }
            self.stats.llt_failures += 1;
        }
        if self.lu.is_none() {
            let slu = factorize_symbolic_lu(self.symbolic(), LuSymbolicParams::default())
                .map_err(|e| LinearError::Symbolic(format!("{e:?}")))?;
            let req = StackReq::any_of(&[
                slu.factorize_numeric_lu_scratch::<f64>(par, Default::default()),
                slu.solve_in_place_scratch::<f64>(1, par),
            ]);
            self.lu = Some(slu);
            self.ensure_mem(req);
        }
        let a = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(self.n, self.n, &self.col_ptr, None, &self.row_idx),
            vals,
        );
        let slu = self.lu.as_ref().unwrap();
        slu.factorize_numeric_lu::<f64>(&mut self.lu_num, a, par, MemStack::new(&mut self.mem), Default::default())
            .map_err(|_| LinearError::Singular)?;
        self.state = Factored::Lu;
        self.stats.lu += 1;
        Ok(())
    }

    /// Solves `A x = rhs` in place with the last factorization. Returns false if the solution
    /// is not finite (singular matrix).
    pub fn solve(&mut self, rhs: &mut [f64]) -> bool {
        if self.n == 0 {
            return true;
        }
        let par = Par::Seq;
        let mat = MatMut::from_column_major_slice_mut(rhs, self.n, 1);
        match self.state {
            Factored::None => return false,
            Factored::Llt => {
                let llt = LltRef::new(self.chol.as_ref().unwrap(), &self.l_vals);
                llt.solve_in_place_with_conj(Conj::No, mat, par, MemStack::new(&mut self.mem));
            }
            Factored::Lu => {
                let lu = LuRef::new_unchecked(self.lu.as_ref().unwrap(), &self.lu_num);
                lu.solve_in_place_with_conj(Conj::No, mat, par, MemStack::new(&mut self.mem));
            }
        }
        rhs.iter().all(|v| v.is_finite())
    }
}
