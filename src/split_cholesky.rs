//! A sparse Cholesky factorization split at the top separator of a nested dissection, so that
//! two threads factorize its two halves at once.
//!
//! With the unknowns ordered `[A, B, S]` (two halves and the separator between them; no entry
//! joins A and B) the factor is `L = [L_A 0 0; 0 L_B 0; L_SA L_SB L_S]` with
//! `L_S L_S^T = K_SS - L_SA L_SA^T - L_SB L_SB^T`. Each half is factorized with the separator
//! appended, `chol([K_AA K_AS; K_SA K_SS]) = [L_A 0; L_SA T_A]` with
//! `T_A T_A^T = K_SS - L_SA L_SA^T`, so `L_S L_S^T = T_A T_A^T + T_B T_B^T - K_SS`, a dense
//! matrix of the separator's size. A solve runs the halves' triangular solves with the separator
//! rows: `[L_A 0; L_SA T_A] [y_A; w_A] = [b_A; 0]` gives `L_SA y_A = -T_A w_A`, and
//! `[L_A 0; L_SA T_A]^T [x_A; x_S] = [y_A; T_A^T x_S]` gives `x_A`.
//!
//! The price of the split: each half also factorizes the separator block (`T_A`) and forms
//! `T_A T_A^T`, about `s^3 / 3` multiply-adds each for a separator of `s` unknowns, on the half's
//! own thread.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch, LltRegularization};
use faer::linalg::matmul::triangular::{matmul, BlockStructure};
use faer::sparse::linalg::cholesky::supernodal::{SupernodalLltRef, SymbolicSupernodalCholesky};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Accum, Conj, Mat, MatMut, Par, Side};

use crate::memory::try_vec;

/// One half with the separator appended: its lower-triangle pattern in its own numbering (the
/// half's unknowns, then the separator's), the factor, and the separator block of the factor.
struct Half {
    /// The half's unknowns in the full system's new order: `start..start + len`.
    start: usize,
    len: usize,
    /// The lower-triangle pattern, checked once.
    pattern: SymbolicSparseColMat<usize>,
    /// Values on that pattern, and the position of each in the full matrix's values.
    vals: Vec<f64>,
    from: Vec<usize>,
    sym: SymbolicCholesky<usize>,
    l_vals: Vec<f64>,
    mem: MemBuffer,
    /// `T T^T` of the separator block `T` of the factor (lower triangle), and `T` itself.
    tt: Mat<f64>,
    t: Mat<f64>,
    /// The half's right-hand side in its own numbering.
    x: Vec<f64>,
}

/// Where the unknowns of the new order lie: the halves `[0, na)` and `[na, na + nb)`, the
/// separator `[na + nb, n)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Split {
    pub first: usize,
    pub second: usize,
    pub separator: usize,
}

/// The pattern of the full matrix (CSC, both triangles, old numbering) and its new order
/// (`inverse[old] = new`).
struct Pattern<'a> {
    col_ptr: &'a [usize],
    row_idx: &'a [usize],
    inverse: &'a [usize],
}

impl Half {
    /// The half `start..start + len` with the separator from `sep` (`ns` unknowns); None when an
    /// entry joins it to the other half (the order is not split there).
    fn new(p: &Pattern, start: usize, len: usize, sep: usize, ns: usize) -> Option<Half> {
        let local = |i: usize| {
            if (start..start + len).contains(&i) {
                Some(i - start)
            } else if i >= sep {
                Some(len + i - sep)
            } else {
                None
            }
        };
        let mut entries = Vec::new();
        for c in 0..p.col_ptr.len() - 1 {
            let cn = p.inverse[c];
            for k in p.col_ptr[c]..p.col_ptr[c + 1] {
                let rn = p.inverse[p.row_idx[k]];
                if rn < cn {
                    continue;
                }
                match (local(cn), local(rn)) {
                    (Some(lc), Some(lr)) => entries.push((lc, lr, k)),
                    // one end in this half, the other in the other half
                    (Some(lc), None) if lc < len => return None,
                    (None, Some(lr)) if lr < len => return None,
                    _ => {}
                }
            }
        }
        entries.sort_unstable();
        let m = len + ns;
        let from: Vec<usize> = entries.iter().map(|e| e.2).collect();
        let (col_ptr, row_idx) = csc(m, entries.iter().map(|&(c, r, _)| (c, r)).collect());
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
            ..Default::default()
        };
        // without an ordering faer reads the upper triangle whatever the side it is told
        let (upper_ptr, upper_idx) = csc(m, entries.iter().map(|&(c, r, _)| (r, c)).collect());
        let pattern = SymbolicSparseColMatRef::new_checked(m, m, &upper_ptr, None, &upper_idx);
        let sym = factorize_symbolic_cholesky(pattern, Side::Upper, SymmetricOrdering::Identity, params).ok()?;
        // the separator must stay last: no permutation of faer's own
        if sym.perm().is_some_and(|p| p.arrays().0.iter().enumerate().any(|(i, &j)| i != j)) {
            return None;
        }
        let SymbolicCholeskyRaw::Supernodal(s) = sym.raw() else {
            return None;
        };
        let req = StackReq::any_of(&[
            sym.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            s.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        Some(Half {
            start,
            len,
            vals: try_vec(row_idx.len(), 0.0, "split Cholesky values").ok()?,
            pattern: SymbolicSparseColMat::new_checked(m, m, col_ptr, None, row_idx),
            from,
            l_vals: try_vec(sym.len_val(), 0.0, "split Cholesky factor").ok()?,
            sym,
            mem: MemBuffer::try_new(req).ok()?,
            tt: Mat::zeros(ns, ns),
            t: Mat::zeros(ns, ns),
            x: vec![0.0; m],
        })
    }

    /// Factorizes the half from the full matrix's values and forms `T T^T`; false when it is not
    /// positive definite.
    fn factorize(&mut self, full: &[f64]) -> bool {
        for (v, &k) in self.vals.iter_mut().zip(&self.from) {
            *v = full[k];
        }
        let a = SparseColMatRef::new(self.pattern.as_ref(), &self.vals[..]);
        let ok = self
            .sym
            .factorize_numeric_llt::<f64>(
                &mut self.l_vals,
                a,
                Side::Lower,
                LltRegularization::default(),
                Par::Seq,
                MemStack::new(&mut self.mem),
                Default::default(),
            )
            .is_ok();
        if ok {
            self.separator_block();
            let t = self.t.as_ref();
            matmul(
                self.tt.as_mut(),
                BlockStructure::TriangularLower,
                Accum::Replace,
                t,
                BlockStructure::TriangularLower,
                t.transpose(),
                BlockStructure::TriangularUpper,
                1.0,
                Par::Seq,
            );
        }
        ok
    }

    /// Copies the separator block `T` (rows and columns from `len` on) out of the factor.
    fn separator_block(&mut self) {
        let s = supernodal(&self.sym);
        let llt = SupernodalLltRef::new(s, &self.l_vals);
        let len = self.len;
        self.t.fill(0.0);
        for k in 0..s.n_supernodes() {
            let node = llt.supernode(k);
            let v = node.val();
            let (begin, ncols) = (node.start(), v.ncols());
            if begin + ncols <= len {
                continue;
            }
            for j in begin.max(len)..begin + ncols {
                let jc = j - begin;
                for i in j..begin + ncols {
                    self.t[(i - len, j - len)] = v[(i - begin, jc)];
                }
                for (r, &i) in node.pattern().iter().enumerate() {
                    self.t[(i - len, j - len)] = v[(ncols + r, jc)];
                }
            }
        }
    }

    /// `[L_A 0; L_SA T] [y; w] = [b; 0]` on the half's part `b` of the new-order vector `xs`.
    fn forward(&mut self, xs: &[f64]) {
        self.x[..self.len].copy_from_slice(&xs[self.start..self.start + self.len]);
        self.x[self.len..].fill(0.0);
        let llt = SupernodalLltRef::new(supernodal(&self.sym), &self.l_vals);
        let m = self.x.len();
        let rhs = MatMut::from_column_major_slice_mut(&mut self.x, m, 1);
        llt.l_solve_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut self.mem));
    }

    /// `[L_A 0; L_SA T]^T [x; x_S] = [y; T^T x_S]`, after [`Half::forward`] left `y` in place.
    fn backward(&mut self, x_s: &[f64]) {
        let len = self.len;
        for (j, out) in self.x[len..].iter_mut().enumerate() {
            // (T^T x_S)_j = sum over i >= j of T_ij x_S,i
            *out = (j..x_s.len()).map(|i| self.t[(i, j)] * x_s[i]).sum();
        }
        let llt = SupernodalLltRef::new(supernodal(&self.sym), &self.l_vals);
        let m = self.x.len();
        let rhs = MatMut::from_column_major_slice_mut(&mut self.x, m, 1);
        llt.l_transpose_solve_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut self.mem));
    }
}

/// The CSC pattern (column pointers, row indices) of the `m` x `m` entries `(column, row)`.
fn csc(m: usize, mut entries: Vec<(usize, usize)>) -> (Vec<usize>, Vec<usize>) {
    entries.sort_unstable();
    let mut col_ptr = vec![0; m + 1];
    for &(c, _) in &entries {
        col_ptr[c + 1] += 1;
    }
    for c in 0..m {
        col_ptr[c + 1] += col_ptr[c];
    }
    (col_ptr, entries.into_iter().map(|e| e.1).collect())
}

/// The supernodal structure of a half's factor (checked supernodal when the half was built).
fn supernodal(sym: &SymbolicCholesky<usize>) -> &SymbolicSupernodalCholesky<usize> {
    match sym.raw() {
        SymbolicCholeskyRaw::Supernodal(s) => s,
        SymbolicCholeskyRaw::Simplicial(_) => unreachable!("checked supernodal when built"),
    }
}

/// The split factorization: the two halves, the separator's dense factor `L_S`, the order.
pub struct SplitCholesky {
    /// `perm[new] = old`.
    perm: Vec<usize>,
    halves: [Half; 2],
    /// The lower entries of `K_SS`: separator row, column, position in the full values.
    kss: Vec<(usize, usize, usize)>,
    /// `L_S` (lower triangle) and the scratch of its factorization.
    ls: Mat<f64>,
    mem: MemBuffer,
    /// A vector in the new order, and the separator's part of a solve.
    xs: Vec<f64>,
    r: Vec<f64>,
}

impl SplitCholesky {
    /// The split of the `n` x `n` pattern (CSC, both triangles) in the order `perm`
    /// (`perm[new] = old`) at `split`; None when the order is not split there (an entry joins
    /// the halves, no separator), faer would reorder a half, or the factors cannot be
    /// allocated (the solver then factorizes the whole matrix).
    pub fn new(col_ptr: &[usize], row_idx: &[usize], perm: &[usize], split: Split) -> Option<SplitCholesky> {
        let n = perm.len();
        if col_ptr.len() != n + 1 || split.first + split.second + split.separator != n || split.separator == 0 {
            return None;
        }
        let mut inverse = vec![0; n];
        for (new, &old) in perm.iter().enumerate() {
            inverse[old] = new;
        }
        let p = Pattern { col_ptr, row_idx, inverse: &inverse };
        let (sep, ns) = (split.first + split.second, split.separator);
        let a = Half::new(&p, 0, split.first, sep, ns)?;
        let b = Half::new(&p, split.first, split.second, sep, ns)?;
        let mut kss = Vec::new();
        for c in 0..n {
            for k in col_ptr[c]..col_ptr[c + 1] {
                let (rn, cn) = (inverse[row_idx[k]], inverse[c]);
                if rn >= cn && cn >= sep {
                    kss.push((rn - sep, cn - sep, k));
                }
            }
        }
        let req = cholesky_in_place_scratch::<f64>(ns, Par::Seq, Default::default());
        Some(SplitCholesky {
            perm: perm.to_vec(),
            halves: [a, b],
            kss,
            ls: Mat::zeros(ns, ns),
            mem: MemBuffer::try_new(req).ok()?,
            xs: vec![0.0; n],
            r: vec![0.0; ns],
        })
    }

    /// Factorizes the matrix with values `vals` (on the pattern it was built for), the halves
    /// at once on `pool` (one after the other without); false when it is not positive definite.
    pub fn factorize(&mut self, vals: &[f64], pool: Option<&rayon::ThreadPool>) -> bool {
        let [a, b] = &mut self.halves;
        let (ok_a, ok_b) = both(pool, || a.factorize(vals), || b.factorize(vals));
        if !(ok_a && ok_b) {
            return false;
        }
        // L_S L_S^T = T_A T_A^T + T_B T_B^T - K_SS (lower triangle)
        let ns = self.ls.nrows();
        let (ta, tb) = (&self.halves[0].tt, &self.halves[1].tt);
        for j in 0..ns {
            for i in j..ns {
                self.ls[(i, j)] = ta[(i, j)] + tb[(i, j)];
            }
        }
        for &(i, j, k) in &self.kss {
            self.ls[(i, j)] -= vals[k];
        }
        cholesky_in_place(
            self.ls.as_mut(),
            LltRegularization::default(),
            Par::Seq,
            MemStack::new(&mut self.mem),
            Default::default(),
        )
        .is_ok()
    }

    /// Solves `K x = rhs` in place (old numbering), the halves at once on `pool`.
    pub fn solve(&mut self, rhs: &mut [f64], pool: Option<&rayon::ThreadPool>) {
        for (x, &old) in self.xs.iter_mut().zip(&self.perm) {
            *x = rhs[old];
        }
        let xs = &self.xs;
        let [a, b] = &mut self.halves;
        both(pool, || a.forward(xs), || b.forward(xs));
        // r_S = b_S + T_A w_A + T_B w_B, then x_S = L_S^-T L_S^-1 r_S
        let ns = self.ls.nrows();
        let sep = self.xs.len() - ns;
        let r = &mut self.r;
        r.copy_from_slice(&self.xs[sep..]);
        for h in &self.halves {
            let w = &h.x[h.len..];
            for (i, ri) in r.iter_mut().enumerate() {
                *ri += (0..=i).map(|j| h.t[(i, j)] * w[j]).sum::<f64>();
            }
        }
        let mut rm = MatMut::from_column_major_slice_mut(r, ns, 1);
        let l = self.ls.as_ref();
        faer::linalg::triangular_solve::solve_lower_triangular_in_place(l, rm.as_mut(), Par::Seq);
        faer::linalg::triangular_solve::solve_upper_triangular_in_place(l.transpose(), rm.as_mut(), Par::Seq);
        let r: &[f64] = r;
        let [a, b] = &mut self.halves;
        both(pool, || a.backward(r), || b.backward(r));
        for h in &self.halves {
            for (k, &x) in h.x[..h.len].iter().enumerate() {
                rhs[self.perm[h.start + k]] = x;
            }
        }
        for (k, &x) in r.iter().enumerate() {
            rhs[self.perm[sep + k]] = x;
        }
    }
}

/// `f` and `g` at once on `pool`'s threads, or one after the other without a pool.
fn both<A: Send, B: Send>(
    pool: Option<&rayon::ThreadPool>,
    f: impl FnOnce() -> A + Send,
    g: impl FnOnce() -> B + Send,
) -> (A, B) {
    match pool {
        Some(p) => p.install(|| rayon::join(f, g)),
        None => (f(), g()),
    }
}
