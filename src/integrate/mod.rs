//! Time integration (HHT-alpha with step cut-back and rollback) and the static nonlinear
//! solver (Newton with load stepping and cut-back), both on the shared assembly and linear
//! solver of a `Simulation`.

mod hht;
mod statics;

pub use statics::StaticStep;

/// Weighted RMS norm of `dx` with weights 1 / (reltol |x| + abstol) over the free coordinates.
pub(crate) fn wrms(dx: &[f64], x: &[f64], free: &[usize], reltol: f64, abstol: f64) -> f64 {
    if free.is_empty() {
        return 0.0;
    }
    let mut s = 0.0;
    for (i, &g) in free.iter().enumerate() {
        let w = 1.0 / (reltol * x[g].abs() + abstol);
        s += (dx[i] * w).powi(2);
    }
    (s / free.len() as f64).sqrt()
}
