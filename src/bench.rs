//! Benchmarks (`ancf-shell bench ...`): release build, warm-up, repeats, median and spread,
//! the CPU named. Results are written to BENCHMARKS.md by hand from this output, with the
//! command that regenerates them.

use crate::element::{evaluate, ElementOutput, ElementRef, Quadrature, Remedies, Workspace};
use crate::material::Material;
use crate::math::*;
use crate::section::{Layer, Section};
use std::time::Instant;

/// CPU model name from /proc/cpuinfo.
pub fn cpu_name() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}

/// Median and (min, max) of repeated timings.
pub fn stats(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    (v[v.len() / 2], v[0], v[v.len() - 1])
}

fn element(layers: usize, damping: f64) -> (ElementRef, [V3; 8], [V3; 8]) {
    let m = Material { e: [2e8, 1e8, 1e8], nu: [0.3; 3], g: [3.84615e7; 3], rho: 500.0 };
    let section = Section {
        layers: (0..layers)
            .map(|k| Layer {
                material: m.clone(),
                thickness: 0.01 / layers as f64,
                angle: if k % 2 == 0 { 0.35 } else { -0.35 },
            })
            .collect(),
        damping,
    };
    let xy = [[0.0, 0.0], [0.1, 0.0], [0.1, 0.1], [0.0, 0.1]];
    let mut q0 = [[0.0; 3]; 8];
    for k in 0..4 {
        q0[2 * k] = [xy[k][0], xy[k][1], 0.0];
        q0[2 * k + 1] = [0.0, 0.0, 1.0];
    }
    let er = ElementRef::new(&q0, &section, Quadrature::default(), Remedies::default()).unwrap();
    let rot = rotation_axis_angle(&[0.2, 1.0, 0.3], 0.4);
    let mut q = q0;
    let mut qd = [[0.0; 3]; 8];
    for j in 0..8 {
        q[j] = matvec(&rot, &add(&q0[j], &[0.002 * (j as f64).sin(), 0.001 * (j as f64).cos(), 0.003]));
        qd[j] = [0.1 * (j as f64).cos(), 0.05, -0.02 * j as f64];
    }
    (er, q, qd)
}

/// Microseconds per element call: (force only, force + tangent) for `layers` plies.
pub fn kernel_timing(layers: usize, damping: f64, calls: usize, repeats: usize) -> ((f64, f64, f64), (f64, f64, f64)) {
    let (er, q, qd) = element(layers, damping);
    let mut ws = Workspace::new(er.points.len());
    let mut alpha = vec![[0.0; 5]; layers];
    let mut out = Box::<ElementOutput>::default();
    let mut run = |want_h: bool| {
        let mut times = Vec::new();
        for r in 0..repeats + 1 {
            let t0 = Instant::now();
            for _ in 0..calls {
                evaluate(&er, &q, &qd, 1.0, 0.01, want_h, &mut ws, &mut alpha, &mut out).unwrap();
                std::hint::black_box(&out);
            }
            if r > 0 {
                times.push(t0.elapsed().as_secs_f64() * 1e6 / calls as f64);
            }
        }
        stats(times)
    };
    (run(false), run(true))
}
