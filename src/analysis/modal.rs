//! Modal analysis: the lowest natural frequencies and mode shapes of the constrained structure,
//! `K phi = omega^2 M phi` on the free coordinates, with K the tangent stiffness at a state
//! (the reference, or a converged static state: stress stiffening) and M the consistent mass.
//!
//! Shift-invert subspace iteration (Bathe): a block of `p = max(2N, N + 8)` vectors is
//! multiplied by `(K - sigma M)^-1 M` (one sparse factorization, `p` solves per iteration)
//! and projected onto the pencil (Rayleigh-Ritz), until the N lowest Ritz values change by
//! less than the tolerance. A block method finds repeated frequencies (the six rigid-body
//! modes of a free plate, the symmetric pairs of a square plate) that a single Krylov vector
//! would not. The Ritz vectors are M-orthonormal by construction.

use crate::assembly::{LoadPoint, TangentWeights};
use crate::linsolve::{LinearError, LinearSolver, Method};
use crate::model::settings::ModalSettings;
use crate::problem::Problem;
use nalgebra::{DMatrix, SymmetricEigen};

/// The modes found, lowest first.
#[derive(Clone, Debug, PartialEq)]
pub struct Modes {
    /// Eigenvalues omega^2 (rad^2/s^2); rigid-body modes are zero to round-off.
    pub omega2: Vec<f64>,
    /// Mode shapes on the free coordinates (reduced order), mass-normalised: `phi^T M phi = 1`.
    pub shapes: Vec<Vec<f64>>,
    /// Effective mass fractions in x, y, z: `(phi^T M r_d)^2 / (r_d^T M r_d)`, with `r_d` the
    /// unit translation of the free positions along d.
    pub mass_fractions: Vec<[f64; 3]>,
    /// Subspace iterations done.
    pub iterations: usize,
    /// The shift used (rad^2/s^2).
    pub shift: f64,
}

impl Modes {
    /// Natural frequency of mode `i` (Hz): `sqrt(omega^2) / 2 pi`, 0 for a (round-off) negative
    /// eigenvalue.
    pub fn frequency(&self, i: usize) -> f64 {
        self.omega2[i].max(0.0).sqrt() / (2.0 * std::f64::consts::PI)
    }
}

/// Why a modal analysis failed.
#[derive(Clone, Debug, PartialEq)]
pub enum ModalError {
    /// The stiffness could not be evaluated.
    Assembly(String),
    /// `K - sigma M` could not be factorized or solved.
    Linear(LinearError),
    /// The projected mass lost rank or the iteration did not converge.
    NoConvergence(String),
}

impl std::fmt::Display for ModalError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ModalError::Assembly(e) => write!(f, "modal analysis: the stiffness: {e}"),
            ModalError::Linear(e) => write!(f, "modal analysis: K - shift M: {e:?} (choose another `shift`)"),
            ModalError::NoConvergence(e) => write!(f, "modal analysis: {e}"),
        }
    }
}
impl std::error::Error for ModalError {}

/// `y = A x` for the matrix `vals` on the assembly's pattern (both triangles stored).
fn sparse_times(col_ptr: &[usize], row_idx: &[usize], vals: &[f64], x: &[f64], y: &mut [f64]) {
    y.fill(0.0);
    for c in 0..x.len() {
        let xc = x[c];
        for k in col_ptr[c]..col_ptr[c + 1] {
            y[row_idx[k]] += vals[k] * xc;
        }
    }
}

/// A deterministic pseudo-random number in [-1, 1) (the start block: reproducible runs).
fn lcg(state: &mut u64) -> f64 {
    *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

/// The problem's matrices on the reduced pattern: the tangent stiffness at `x` (symmetric
/// part) and the mass.
struct Pencil {
    k: Vec<f64>,
    m: Vec<f64>,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
}

impl Pencil {
    /// With `load_factor` the loads whose follower stiffness enters K (0 about the reference).
    fn new(problem: &mut Problem, x: &[f64], load_factor: f64, eas: &mut [[f64; 5]]) -> Result<Pencil, ModalError> {
        let ndof = x.len();
        let zero = vec![0.0; ndof];
        let mut f = vec![0.0; ndof];
        let w = Some(TangentWeights::STIFFNESS);
        problem.internal((x, &zero), w, eas, &mut f).map_err(|e| ModalError::Assembly(e.to_string()))?;
        let inputs = vec![0.0; problem.model.inputs.len()];
        let at = LoadPoint { t: 0.0, x, inputs: &inputs, load_factor };
        problem.external(&at, w, &mut f).map_err(|e| ModalError::Assembly(e.to_string()))?;
        problem.asm.symmetrize();
        Ok(Pencil {
            k: problem.asm.vals.clone(),
            m: problem.asm.mass_vals.clone(),
            col_ptr: problem.asm.col_ptr.clone(),
            row_idx: problem.asm.row_idx.clone(),
        })
    }

    #[cfg(feature = "internals")]
    fn k_times(&self, x: &[f64], y: &mut [f64]) {
        sparse_times(&self.col_ptr, &self.row_idx, &self.k, x, y);
    }

    fn m_times(&self, x: &[f64], y: &mut [f64]) {
        sparse_times(&self.col_ptr, &self.row_idx, &self.m, x, y);
    }

    /// A default shift below every eigenvalue: minus 1e-6 of the ratio of the stiffness and
    /// mass traces (the scale of the highest frequencies), so that `K - sigma M` is positive
    /// definite also for a free structure.
    fn default_shift(&self, diag: &[usize]) -> f64 {
        let tk: f64 = diag.iter().map(|&d| self.k[d].abs()).sum();
        let tm: f64 = diag.iter().map(|&d| self.m[d].abs()).sum();
        -1e-6 * tk / tm.max(f64::MIN_POSITIVE)
    }
}

/// Dot product.
fn dotv(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `X^T Y` of two blocks.
fn gram(x: &[Vec<f64>], y: &[Vec<f64>]) -> DMatrix<f64> {
    let p = x.len();
    let mut g = DMatrix::zeros(p, p);
    for i in 0..p {
        for j in i..p {
            let v = 0.5 * (dotv(&x[i], &y[j]) + dotv(&x[j], &y[i]));
            g[(i, j)] = v;
            g[(j, i)] = v;
        }
    }
    g
}

/// The Ritz pairs of `(a, b)` (b positive definite): eigenvalues by magnitude (nearest the
/// shift first) and the b-orthonormal coefficient vectors as columns.
fn ritz(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<(Vec<f64>, DMatrix<f64>), ModalError> {
    let chol = b
        .clone()
        .cholesky()
        .ok_or_else(|| ModalError::NoConvergence("the projected mass lost rank (vectors became dependent)".into()))?;
    let l = chol.l();
    let linv =
        l.clone().try_inverse().ok_or_else(|| ModalError::NoConvergence("the projected mass is singular".into()))?;
    let c = &linv * a * linv.transpose();
    let c = 0.5 * (&c + c.transpose());
    let eig = SymmetricEigen::new(c);
    let mut order: Vec<usize> = (0..eig.eigenvalues.len()).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].abs().total_cmp(&eig.eigenvalues[j].abs()));
    let q = linv.transpose() * &eig.eigenvectors;
    let vals = order.iter().map(|&i| eig.eigenvalues[i]).collect();
    let vecs = DMatrix::from_fn(q.nrows(), order.len(), |r, c| q[(r, order[c])]);
    Ok((vals, vecs))
}

/// The lowest `settings.modes` modes of the problem linearised at `x` (all coordinates);
/// `load_factor` weighs the follower-load stiffness (1 after a static pre-load, else 0).
pub(crate) fn solve(
    problem: &mut Problem,
    x: &[f64],
    load_factor: f64,
    settings: &ModalSettings,
    eas: &mut [[f64; 5]],
) -> Result<Modes, ModalError> {
    let n = problem.asm.n;
    let nmodes = settings.modes.min(n);
    let pencil = Pencil::new(problem, x, load_factor, eas)?;
    let sigma = settings.shift.unwrap_or_else(|| pencil.default_shift(&problem.asm.diag));
    let shifted: Vec<f64> = pencil.k.iter().zip(&pencil.m).map(|(k, m)| k - sigma * m).collect();
    let mut lin = LinearSolver::with_method(n, &pencil.col_ptr, &pencil.row_idx, Method::Auto)
        .map_err(|e| ModalError::NoConvergence(e.to_string()))?;
    crate::ordering::offer(problem.model, &mut lin);
    lin.factorize(&shifted, true).map_err(ModalError::Linear)?;
    let p = (2 * nmodes).max(nmodes + 8).min(n);
    // start block: the mass diagonal, then pseudo-random vectors
    let mut seed = 0x5eed_u64;
    let mut xs: Vec<Vec<f64>> = (0..p)
        .map(|j| (0..n).map(|i| if j == 0 { pencil.m[problem.asm.diag[i]] } else { lcg(&mut seed) }).collect())
        .collect();
    let mut y = vec![vec![0.0; n]; p];
    let mut previous: Vec<f64> = vec![f64::INFINITY; nmodes];
    let mut mu = Vec::new();
    let mut iterations = 0;
    while iterations < settings.max_iterations {
        iterations += 1;
        // Y = M X, Xbar = (K - sigma M)^-1 Y
        for j in 0..p {
            pencil.m_times(&xs[j], &mut y[j]);
            xs[j].copy_from_slice(&y[j]);
            lin.solve(&mut xs[j]).map_err(ModalError::Linear)?;
        }
        // projections: Xbar^T (K - sigma M) Xbar = Xbar^T Y, Xbar^T M Xbar
        let a = gram(&xs, &y);
        let mut mx = vec![vec![0.0; n]; p];
        for j in 0..p {
            pencil.m_times(&xs[j], &mut mx[j]);
        }
        let b = gram(&xs, &mx);
        let (vals, q) = ritz(&a, &b)?;
        xs = (0..p).map(|c| (0..n).map(|i| (0..p).map(|r| q[(r, c)] * xs[r][i]).sum()).collect()).collect();
        mu = vals;
        let converged = (0..nmodes).all(|i| (mu[i] - previous[i]).abs() <= settings.tolerance * mu[i].abs());
        previous.copy_from_slice(&mu[..nmodes]);
        if converged {
            break;
        }
    }
    if iterations >= settings.max_iterations {
        return Err(ModalError::NoConvergence(format!(
            "subspace iteration did not converge in {} iterations",
            settings.max_iterations
        )));
    }
    // the N nearest the shift, lowest first
    let mut order: Vec<usize> = (0..nmodes).collect();
    order.sort_by(|&i, &j| mu[i].total_cmp(&mu[j]));
    let omega2: Vec<f64> = order.iter().map(|&i| mu[i] + sigma).collect();
    let xs: Vec<Vec<f64>> = order.iter().map(|&i| std::mem::take(&mut xs[i])).collect();
    let mass_fractions = mass_fractions(problem, &pencil, &xs);
    Ok(Modes { omega2, shapes: xs, mass_fractions, iterations, shift: sigma })
}

/// Effective mass fractions of each mode in x, y, z.
fn mass_fractions(problem: &Problem, pencil: &Pencil, shapes: &[Vec<f64>]) -> Vec<[f64; 3]> {
    let n = problem.asm.n;
    let free = problem.free();
    let mut r = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    for (i, &g) in free.iter().enumerate() {
        if g % 6 < 3 {
            r[g % 6][i] = 1.0;
        }
    }
    let mut mr = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    let mut total = [0.0; 3];
    for d in 0..3 {
        pencil.m_times(&r[d], &mut mr[d]);
        total[d] = dotv(&r[d], &mr[d]);
    }
    shapes
        .iter()
        .map(|phi| std::array::from_fn(|d| if total[d] > 0.0 { dotv(phi, &mr[d]).powi(2) / total[d] } else { 0.0 }))
        .collect()
}

/// Residual norms `|K phi - omega^2 M phi| / |K phi|` of the modes (for checks), on the
/// problem linearised at `x`.
#[cfg(feature = "internals")]
pub(crate) fn residuals(
    problem: &mut Problem,
    x: &[f64],
    modes: &Modes,
    eas: &mut [[f64; 5]],
) -> Result<Vec<f64>, ModalError> {
    let pencil = Pencil::new(problem, x, 0.0, eas)?;
    let n = problem.asm.n;
    let (mut kp, mut mp) = (vec![0.0; n], vec![0.0; n]);
    Ok(modes
        .shapes
        .iter()
        .zip(&modes.omega2)
        .map(|(phi, w2)| {
            pencil.k_times(phi, &mut kp);
            pencil.m_times(phi, &mut mp);
            let r: f64 = kp.iter().zip(&mp).map(|(k, m)| (k - w2 * m).powi(2)).sum::<f64>().sqrt();
            r / dotv(&kp, &kp).sqrt().max(f64::MIN_POSITIVE)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assembly::Assembly;
    use crate::model::Model;
    use crate::scene::Scene;

    /// A plate scene: `nx` x `ny` elements over `lx` x `ly` x `h` (m), isotropic (E, nu, rho),
    /// clamped at x = 0 when `clamped`, and a modal analysis of `modes` modes.
    fn plate(
        dims: (f64, f64, f64),
        n: (usize, usize),
        (e, nu, rho): (f64, f64, f64),
        clamped: bool,
        modes: usize,
    ) -> Model {
        let (lx, ly, h) = dims;
        let constraints = if clamped {
            serde_json::json!([{ "fix": { "name": "clamp", "set": "clamp", "dofs": "all" } }])
        } else {
            serde_json::json!([])
        };
        let scene = serde_json::json!({
            "mesh": { "plate": { "length_x": lx, "length_y": ly, "nx": n.0, "ny": n.1 } },
            "materials": { "m": { "isotropic": { "E": e, "nu": nu, "rho": rho } } },
            "layers": [ { "material": "m", "thickness": h } ],
            "node_sets": { "clamp": { "box": { "min": [-1e-9, -1e9, -1e9], "max": [1e-9, 1e9, 1e9] } } },
            "constraints": constraints,
            "analysis": { "modal": { "modes": modes } }
        });
        Model::new(&Scene::from_value(scene).unwrap()).unwrap()
    }

    fn modes_of(model: &Model) -> (Modes, Assembly) {
        let mut asm = Assembly::new(model).unwrap();
        let crate::model::Analysis::Modal(settings) = &model.analysis else { panic!("a modal scene") };
        let mut eas = vec![[0.0; 5]; model.elements.len() * model.section.layers.len()];
        let x = model.reference_state();
        let mut problem = Problem { model, asm: &mut asm };
        let modes = solve(&mut problem, &x, 0.0, settings, &mut eas).unwrap();
        (modes, asm)
    }

    /// A free plate has six rigid-body modes, zero to round-off against the first elastic
    /// one, and the modes are M-orthonormal.
    #[test]
    fn free_plate_has_six_zero_modes_and_m_orthonormal_modes() {
        let model = plate((1.0, 0.8, 0.01), (6, 5), (2.1e8, 0.3, 500.0), false, 10);
        let (modes, asm) = modes_of(&model);
        let first_elastic = modes.omega2[6];
        assert!(first_elastic > 1.0, "{:?}", modes.omega2);
        for w2 in &modes.omega2[..6] {
            assert!(w2.abs() < 1e-8 * first_elastic, "rigid {w2} vs elastic {first_elastic}: {:?}", modes.omega2);
        }
        let n = asm.n;
        let mut mphi = vec![0.0; n];
        for (i, pi) in modes.shapes.iter().enumerate() {
            sparse_times(&asm.col_ptr, &asm.row_idx, &asm.mass_vals, pi, &mut mphi);
            for (j, pj) in modes.shapes.iter().enumerate() {
                let g = dotv(pj, &mphi);
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((g - want).abs() < 1e-9, "phi_{j}^T M phi_{i} = {g}");
            }
        }
        // the rigid translations carry the whole mass in each direction
        let total: [f64; 3] = std::array::from_fn(|d| modes.mass_fractions[..6].iter().map(|m| m[d]).sum());
        for t in total {
            assert!((t - 1.0).abs() < 1e-9, "{total:?}");
        }
    }

    /// A cantilever strip (nu = 0, L/h = 100) against Euler-Bernoulli: f_k = (beta_k L)^2 /
    /// (2 pi L^2) sqrt(E I / (rho A)).
    #[test]
    fn cantilever_strip_matches_beam_theory() {
        let (l, b, h, e, rho) = (1.0, 0.05, 0.01, 2.1e11, 7800.0);
        let model = plate((l, b, h), (32, 1), (e, 0.0, rho), true, 6);
        let (modes, _) = modes_of(&model);
        let i = b * h.powi(3) / 12.0;
        let c = (e * i / (rho * b * h)).sqrt() / (2.0 * std::f64::consts::PI * l * l);
        let bending: Vec<f64> = [1.875_104_07, 4.694_091_13, 7.854_757_44].iter().map(|bl: &f64| bl * bl * c).collect();
        // out-of-plane bending modes: the ones with mass in z
        let z: Vec<f64> = (0..modes.omega2.len())
            .filter(|&k| modes.mass_fractions[k][2] > 0.01)
            .map(|k| modes.frequency(k))
            .collect();
        for (k, want) in bending.iter().enumerate().take(2) {
            let got = z[k];
            assert!(((got - want) / want).abs() < 0.01, "bending mode {}: {got} Hz vs beam {want} Hz", k + 1);
        }
    }
}
