//! Restarted GMRES with right preconditioning: solves `A x = b` for an unsymmetric `A` given
//! `y = A x` and an approximate inverse `P^-1`. The residual it reports is that of `A x = b`
//! itself (right preconditioning does not change it), so its tolerance is the accuracy of the
//! solution in the residual sense. Modified Gram-Schmidt, Givens rotations on the Hessenberg
//! matrix; the preconditioned basis vectors are kept, so that the update needs no further
//! preconditioner solve (one per iteration in all). The workspace is allocated once
//! ([`GmresWork::new`]) and a solve allocates nothing.

use crate::memory::{try_vec, AllocError};

/// What GMRES needs of the system: the product with the matrix and the preconditioner.
pub(crate) trait Operator {
    /// `y = A x`.
    fn apply(&self, x: &[f64], y: &mut [f64]);
    /// `v <- P^-1 v`.
    fn precondition(&mut self, v: &mut [f64]);
}

/// The Krylov basis and the small least-squares problem of one restart cycle.
pub(crate) struct GmresWork {
    n: usize,
    restart: usize,
    /// Basis vectors, `restart + 1` of length `n`, one after the other.
    basis: Vec<f64>,
    /// The preconditioned basis vectors `P^-1 v_j`, `restart` of them.
    zbasis: Vec<f64>,
    /// Hessenberg matrix, column-major `(restart + 1) x restart`.
    h: Vec<f64>,
    cs: Vec<f64>,
    sn: Vec<f64>,
    g: Vec<f64>,
    /// The product with the matrix (length `n`).
    w: Vec<f64>,
}

/// The end of a solve: iterations (products with `A`) and the final residual norm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct GmresOutcome {
    pub iterations: usize,
    pub residual: f64,
    pub converged: bool,
}

impl GmresWork {
    /// Workspace for systems of `n` unknowns, restarting every `restart` iterations.
    pub fn new(n: usize, restart: usize) -> Result<GmresWork, AllocError> {
        let what = "Krylov solver's basis";
        let m = restart.max(1);
        Ok(GmresWork {
            n,
            restart: m,
            basis: try_vec((m + 1) * n, 0.0, what)?,
            zbasis: try_vec(m * n, 0.0, what)?,
            h: try_vec((m + 1) * m, 0.0, what)?,
            cs: try_vec(m, 0.0, what)?,
            sn: try_vec(m, 0.0, what)?,
            g: try_vec(m + 1, 0.0, what)?,
            w: try_vec(n, 0.0, what)?,
        })
    }

    /// Bytes of a workspace for `n` unknowns.
    pub fn bytes(n: usize, restart: usize) -> u64 {
        let m = restart.max(1) as u64;
        8 * ((2 * m + 2) * n as u64 + (m + 1) * (m + 4))
    }

    /// Solves `A x = b` from the initial guess in `x` until `|b - A x| <= tol` or
    /// `max_iterations` products with `A`. The residual is recomputed after each restart
    /// cycle that did not converge; a converged cycle's estimate (exact in exact arithmetic)
    /// is taken as it is.
    pub fn solve(
        &mut self,
        op: &mut impl Operator,
        b: &[f64],
        x: &mut [f64],
        (tol, max_iterations): (f64, usize),
    ) -> GmresOutcome {
        let n = self.n;
        let mut iterations = 0;
        let mut beta = self.residual(op, b, x);
        loop {
            if beta <= tol || iterations >= max_iterations || !beta.is_finite() {
                return GmresOutcome { iterations, residual: beta, converged: beta <= tol };
            }
            // the first basis vector: the residual (left in w), normalized
            for (v, r) in self.basis[..n].iter_mut().zip(&self.w) {
                *v = r / beta;
            }
            self.g.fill(0.0);
            self.g[0] = beta;
            let mut k = 0;
            while k < self.restart && iterations < max_iterations {
                iterations += 1;
                let done = self.arnoldi_step(op, k, tol);
                k += 1;
                if done {
                    break;
                }
            }
            self.update(x, k);
            let estimate = self.g[k].abs();
            if estimate <= tol {
                return GmresOutcome { iterations, residual: estimate, converged: true };
            }
            beta = self.residual(op, b, x);
        }
    }

    /// `w = b - A x`; returns its norm.
    fn residual(&mut self, op: &mut impl Operator, b: &[f64], x: &[f64]) -> f64 {
        if x.iter().all(|&v| v == 0.0) {
            self.w.copy_from_slice(b);
            return norm(&self.w);
        }
        op.apply(x, &mut self.w);
        for (w, b) in self.w.iter_mut().zip(b) {
            *w = b - *w;
        }
        norm(&self.w)
    }

    /// Column `k` of the Arnoldi process on `A P^-1`, its Givens rotation and the new residual
    /// estimate `|g[k + 1]|`; true when it meets `tol` or the basis broke down (an exact
    /// solution).
    fn arnoldi_step(&mut self, op: &mut impl Operator, k: usize, tol: f64) -> bool {
        let (n, ld) = (self.n, self.restart + 1);
        let z = &mut self.zbasis[k * n..(k + 1) * n];
        z.copy_from_slice(&self.basis[k * n..(k + 1) * n]);
        op.precondition(z);
        op.apply(z, &mut self.w);
        for i in 0..=k {
            let hik = dot(&self.w, &self.basis[i * n..(i + 1) * n]);
            self.h[k * ld + i] = hik;
            for (w, v) in self.w.iter_mut().zip(&self.basis[i * n..(i + 1) * n]) {
                *w -= hik * v;
            }
        }
        let hnext = norm(&self.w);
        self.h[k * ld + k + 1] = hnext;
        if hnext > 0.0 {
            for (v, w) in self.basis[(k + 1) * n..(k + 2) * n].iter_mut().zip(&self.w) {
                *v = w / hnext;
            }
        }
        // the earlier rotations on the new column, then its own
        let col = &mut self.h[k * ld..(k + 1) * ld];
        for i in 0..k {
            let (a, b) = (col[i], col[i + 1]);
            col[i] = self.cs[i] * a + self.sn[i] * b;
            col[i + 1] = -self.sn[i] * a + self.cs[i] * b;
        }
        let (a, b) = (col[k], col[k + 1]);
        let r = a.hypot(b);
        let (c, s) = if r == 0.0 { (1.0, 0.0) } else { (a / r, b / r) };
        self.cs[k] = c;
        self.sn[k] = s;
        col[k] = r;
        col[k + 1] = 0.0;
        self.g[k + 1] = -s * self.g[k];
        self.g[k] *= c;
        hnext == 0.0 || self.g[k + 1].abs() <= tol
    }

    /// `x += Z y` (`Z = P^-1 V`) with `H y = g` over the first `k` columns (back
    /// substitution).
    fn update(&mut self, x: &mut [f64], k: usize) {
        let (n, ld) = (self.n, self.restart + 1);
        for i in (0..k).rev() {
            let mut s = self.g[i];
            for j in i + 1..k {
                s -= self.h[j * ld + i] * self.g[j];
            }
            let d = self.h[i * ld + i];
            self.g[i] = if d != 0.0 { s / d } else { 0.0 };
        }
        for j in 0..k {
            let y = self.g[j];
            for (x, z) in x.iter_mut().zip(&self.zbasis[j * n..(j + 1) * n]) {
                *x += y * z;
            }
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dense test operator with a diagonal (Jacobi) preconditioner.
    struct Dense {
        n: usize,
        a: Vec<f64>,
        diag_inv: Vec<f64>,
    }

    impl Operator for Dense {
        fn apply(&self, x: &[f64], y: &mut [f64]) {
            for (i, yi) in y.iter_mut().enumerate() {
                *yi = (0..self.n).map(|j| self.a[i * self.n + j] * x[j]).sum();
            }
        }
        fn precondition(&mut self, v: &mut [f64]) {
            for (v, d) in v.iter_mut().zip(&self.diag_inv) {
                *v *= d;
            }
        }
    }

    fn system(n: usize, skew: f64) -> Dense {
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                let d = i as f64 - j as f64;
                a[i * n + j] = if i == j { 4.0 + i as f64 } else { 1.0 / (1.0 + d * d) + skew * d / (1.0 + d.abs()) };
            }
        }
        let diag_inv = (0..n).map(|i| 1.0 / a[i * n + i]).collect();
        Dense { n, a, diag_inv }
    }

    /// The solution satisfies the system to the tolerance, with and without restarts, and
    /// an exact preconditioner converges in one iteration.
    #[test]
    fn solves_unsymmetric_systems_to_the_tolerance() {
        let n = 60;
        for (skew, restart) in [(0.0, 30), (0.5, 30), (0.5, 5), (2.0, 10)] {
            let mut op = system(n, skew);
            let b: Vec<f64> = (0..n).map(|i| (0.3 * i as f64).sin() + 0.1).collect();
            let mut x = vec![0.0; n];
            let mut ws = GmresWork::new(n, restart).unwrap();
            let out = ws.solve(&mut op, &b, &mut x, (1e-12, 500));
            let mut ax = vec![0.0; n];
            op.apply(&x, &mut ax);
            let r = ax.iter().zip(&b).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
            assert!(out.converged && r <= 1.01e-12, "skew {skew} restart {restart}: {out:?}, true residual {r:e}");
        }
        // a diagonal matrix with its own inverse as preconditioner: one iteration
        let mut op =
            Dense { n: 3, a: vec![2.0, 0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0, 5.0], diag_inv: vec![0.5, 1.0 / 3.0, 0.2] };
        let mut x = vec![0.0; 3];
        let out = GmresWork::new(3, 10).unwrap().solve(&mut op, &[1.0, 1.0, 1.0], &mut x, (1e-14, 10));
        assert_eq!(out.iterations, 1, "{out:?}");
        assert!((x[2] - 0.2).abs() < 1e-15);
    }

    /// Out of iterations: not converged, the residual reported is the true one.
    #[test]
    fn reports_what_it_did_not_reach() {
        let n = 40;
        let mut op = system(n, 3.0);
        let b = vec![1.0; n];
        let mut x = vec![0.0; n];
        let out = GmresWork::new(n, 2).unwrap().solve(&mut op, &b, &mut x, (1e-14, 3));
        assert!(!out.converged && out.iterations == 3 && out.residual > 1e-14, "{out:?}");
    }
}
