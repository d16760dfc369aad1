//! The `ancf-shell bench` tables (BENCHMARKS.md): one function per benchmark, printing a
//! Markdown table.

use crate::bench::*;
use ancf_shell::{Scene, Simulation};
use std::path::PathBuf;

/// The bundled scenes.
fn scenes() -> PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fmu/scenes")
}

/// Argument `i` of a benchmark parsed as `T`, or `default` when it is not given; an argument
/// that does not parse is refused with its name and value.
fn arg<T: std::str::FromStr>(args: &[String], i: usize, default: T, what: &str) -> Result<T, String> {
    match args.get(i) {
        None => Ok(default),
        Some(s) => s.parse().map_err(|_| format!("bench {}: {what} must be a number, not '{s}'", args[0])),
    }
}

/// Argument `i` as a comma-separated list of sizes, or `default`; a list item that does not
/// parse is refused with its value.
fn sizes_arg(args: &[String], i: usize, default: &[usize]) -> Result<Vec<usize>, String> {
    match args.get(i) {
        None => Ok(default.to_vec()),
        Some(s) => s
            .split(',')
            .map(|v| {
                v.parse().map_err(|_| format!("bench {}: sizes must be whole numbers, not '{v}' in '{s}'", args[0]))
            })
            .collect(),
    }
}

/// Runs benchmark `args[0]` (default `kernels`) with its arguments.
pub fn cli(args: &[String]) -> Result<(), String> {
    let what = args.first().map(String::as_str).unwrap_or("kernels");
    println!("cpu: {}", cpu_name());
    match what {
        "kernels" => kernels(args),
        "strip" => strip(),
        "scaling" => scaling(args),
        "linear" => linear(args),
        "fmu-steps" => fmu_steps(args),
        "fmu" => fmu(),
        "accuracy" => accuracy(),
        "cases" => cases(),
        "memory" => memory(args),
        "memory-one" => memory_one(args),
        "threads" => threads(args),
        "ordering" => ordering(args),
        other => Err(format!(
            "unknown benchmark '{other}' (kernels, strip, scaling [sizes], linear [sizes], threads [sizes] [iteration sizes], ordering [sizes], cases, accuracy, fmu, memory [sizes] [damping])"
        )),
    }
}

/// The element kernel: force and force + tangent per element call.
/// `args[1]`, `args[2]`: calls per repeat (default 20,000) and timed repeats (default 7); one
/// untimed warm-up repeat first (small counts for instruction counts under callgrind); `args[3]`:
/// only the undamped element of that many layers (for profiles of one case).
pub fn kernels(args: &[String]) -> Result<(), String> {
    let calls: usize = arg(args, 1, 20000, "calls")?;
    let repeats: usize = arg(args, 2, 7, "repeats")?;
    let only: Option<usize> = match args.get(3) {
        Some(s) => Some(
            s.parse()
                .ok()
                .filter(|l| [1, 2].contains(l))
                .ok_or(format!("bench kernels: layers must be 1 or 2, not '{s}'"))?,
        ),
        None => None,
    };
    println!("| layers | damping | force (us/element) | force + tangent (us/element) | force + symmetric tangent (us/element) |");
    println!("|---|---|---|---|---|");
    let cell = |t: (f64, f64, f64)| format!("{:.2} (min {:.2}, max {:.2})", t.0, t.1, t.2);
    for layers in [1, 2] {
        for damping in [0.0, 0.05] {
            if only.is_some_and(|o| o != layers || damping != 0.0) {
                continue;
            }
            let [f, k, ks] = kernel_timing(layers, damping, calls, repeats);
            let sym = if damping == 0.0 { "(the same)".to_string() } else { cell(ks) };
            println!("| {layers} | {damping} | {} | {} | {sym} |", cell(f), cell(k));
        }
    }
    Ok(())
}

/// The cantilever strip: milliseconds per step with full Newton and with Jacobian reuse.
pub fn strip() -> Result<(), String> {
    println!("| elements | Jacobian | ms per step (median, min, max of 5) | Newton iterations per step |");
    println!("|---|---|---|---|");
    for n in [7, 15, 31, 63] {
        for jac in ["every_iteration", "reuse"] {
            let ((m, lo, hi), its) = strip_timing(n, jac, 5);
            println!("| {n} | {jac} | {m:.3} ({lo:.3}, {hi:.3}) | {its:.2} |");
        }
    }
    Ok(())
}

/// One Newton iteration of square plates split into parts, with fitted growth exponents.
pub fn scaling(args: &[String]) -> Result<(), String> {
    let sizes = sizes_arg(args, 1, &[8, 16, 32, 64, 128])?;
    let threads: usize = arg(args, 2, 1, "threads")?;
    println!("threads for element evaluation: {threads}");
    println!("| mesh | unknowns | elements + assembly (s) | factorization (s) | solve (s) | iteration total (s) | set-up incl. symbolic (s) | peak memory (MiB) |");
    println!("|---|---|---|---|---|---|---|---|");
    let mut rows = Vec::new();
    for &n in &sizes {
        let repeats = if n >= 64 { 3 } else { 7 };
        let (dofs, te, tf, ts, setup, mem) = plate_iteration(n, threads, repeats);
        println!("| {n}x{n} | {dofs} | {te:.4} | {tf:.4} | {ts:.4} | {:.4} | {setup:.3} | {mem:.0} |", te + tf + ts);
        rows.push((dofs as f64, te, tf, ts));
    }
    if rows.len() >= 3 {
        let x: Vec<f64> = rows.iter().map(|r| r.0).collect();
        let e = growth_exponent(&x, &rows.iter().map(|r| r.1).collect::<Vec<_>>());
        let f = growth_exponent(&x, &rows.iter().map(|r| r.2).collect::<Vec<_>>());
        let s = growth_exponent(&x, &rows.iter().map(|r| r.3).collect::<Vec<_>>());
        println!("\nfitted growth exponents (time ~ unknowns^p): elements + assembly {e:.2}, factorization {f:.2}, solve {s:.2}");
    }
    Ok(())
}

/// Factorization + solve by each linear-solver method.
pub fn linear(args: &[String]) -> Result<(), String> {
    let sizes = sizes_arg(args, 1, &[2, 4, 6, 8, 10, 12, 16, 24, 32])?;
    println!("| plate | unknowns | dense (us) | sparse supernodal (us) | sparse simplicial (us) | profile (us) | auto picks |");
    println!("|---|---|---|---|---|---|---|");
    for &n in &sizes {
        let (dofs, t) = linear_timing(n, 9);
        let pick = format!("{:?}", ancf_shell::linsolve::Method::Auto.resolve(dofs)).to_lowercase();
        println!("| {n}x{n} | {dofs} | {:.1} | {:.1} | {:.1} | {:.1} | {pick} |", t[0], t[1], t[2], t[3]);
    }
    Ok(())
}

/// One timed run for instruction counting (scripts/fmu_overhead_instructions.sh).
pub fn fmu_steps(args: &[String]) -> Result<(), String> {
    // one run for instruction counting (scripts/fmu_overhead_instructions.sh):
    // bench fmu-steps adapter|bare SCENE DT STEPS
    let (Some(mode), Some(scene), Some(dt), Some(steps)) = (
        args.get(1),
        args.get(2),
        args.get(3).and_then(|v| v.parse::<f64>().ok()),
        args.get(4).and_then(|v| v.parse::<usize>().ok()),
    ) else {
        return Err("usage: bench fmu-steps adapter|bare SCENE DT STEPS".into());
    };
    let t = fmu_steps_once(std::path::Path::new(scene), mode == "adapter", dt, steps);
    println!("{mode}: {steps} steps, {t:.4} s CPU");
    Ok(())
}

/// The FMU adapter's overhead per step against bare `Simulation::advance`.
pub fn fmu() -> Result<(), String> {
    let root = scenes();
    println!("| scene | steps | bare Simulation::advance (s CPU) | through the FMU adapter, do_step (s CPU) | overhead per step (us) | overhead |");
    println!("|---|---|---|---|---|---|");
    for (name, dt) in [("iso_plate", 1e-3), ("ort_cylinder", 2e-3)] {
        let (fa, bare) = fmu_adapter_timing(&root.join(format!("{name}.json")), dt, 500, 7);
        println!(
            "| {name} | 500 | {bare:.4} | {fa:.4} | {:.1} | {:+.2} % |",
            1e6 * (fa - bare) / 500.0,
            100.0 * (fa - bare) / bare
        );
    }
    Ok(())
}

/// The report cases at the same accuracy (error against a time-converged reference).
pub fn accuracy() -> Result<(), String> {
    // the report cases at the same accuracy: error of the tip z history against a
    // time-converged reference of the same mesh (default HHT, dt/4, reltol 1e-8), rows
    // every 40 ms; Chrono-compatible settings against our default HHT at longer steps
    let root = scenes();
    println!("| scene | settings | dt (s) | steps (cut-backs) | Newton it/step | thread CPU (s, median of 3) | max tip z error vs time-converged (% of peak) |");
    println!("|---|---|---|---|---|---|---|");
    for (name, dt0, dts) in [("iso_plate", 1e-3, [1e-3, 5e-3, 1e-2]), ("ort_cylinder", 2e-3, [2e-3, 5e-3, 1e-2])] {
        // (rows, median CPU s, steps, cut-backs, Newton iterations)
        type Case = (Vec<(f64, Vec<f64>)>, f64, usize, usize, usize);
        let case = |sets: Vec<String>, reps: usize| -> Result<Case, String> {
            let mut sets = sets;
            sets.push("analysis.dynamic.output_interval=0.04".into());
            let scene = Scene::load(&root.join(format!("{name}.json")), &sets).map_err(|e| format!("{e}"))?;
            let mut cpus = Vec::new();
            let mut out = (Vec::new(), 0, 0, 0);
            for _ in 0..reps {
                let c0 = thread_cpu_seconds();
                let mut sim = Simulation::new(&scene).map_err(|e| format!("{e}"))?;
                let r = ancf_shell::run::run(&mut sim, |_| {}).map_err(|e| format!("{e}"))?;
                cpus.push(thread_cpu_seconds() - c0);
                out = (r.rows, sim.stats.steps, sim.stats.cutbacks, sim.stats.newton_iterations);
            }
            Ok((out.0, stats(cpus).0, out.1, out.2, out.3))
        };
        let def = |dt: f64, reltol: f64| {
            vec![
                "analysis.dynamic.integrator={}".to_string(),
                format!("analysis.dynamic.dt={dt}"),
                format!("analysis.dynamic.integrator.reltol={reltol}"),
            ]
        };
        let reference = match case(def(dt0 / 4.0, 1e-8), 1) {
            Ok(r) => r.0,
            Err(e) => return Err(e),
        };
        let z = |rows: &[(f64, Vec<f64>)]| rows.iter().map(|r| r.1[2]).collect::<Vec<f64>>();
        let zr = z(&reference);
        let peak = zr.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut runs = vec![("Chrono-compatible (bundled)".to_string(), dt0, vec![])];
        for dt in dts {
            runs.push(("default HHT".to_string(), dt, def(dt, 1e-4)));
        }
        for (label, dt, sets) in runs {
            match case(sets, 3) {
                Ok((rows, cpu, steps, cuts, its)) => {
                    let zs = z(&rows);
                    let err = if zs.len() == zr.len() {
                        zs.iter().zip(&zr).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / peak
                    } else {
                        f64::NAN
                    };
                    println!(
                        "| {name} | {label} | {dt} | {steps} ({cuts}) | {:.2} | {cpu:.3} | {:.3} |",
                        its as f64 / steps.max(1) as f64,
                        100.0 * err
                    );
                }
                Err(e) => println!("| {name} | {label} | {dt} | failed: {e} | | | |"),
            }
        }
    }
    Ok(())
}

/// The report cases with Chrono-compatible settings, with and without Jacobian reuse.
pub fn cases() -> Result<(), String> {
    let root = scenes();
    println!("| scene | settings | simulated (s) | wall (s, median of 3) | thread CPU (s, median of 3) | real-time factor (CPU) | ms per step (CPU) | Newton it/step | tip z end |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for name in ["iso_plate", "ort_cylinder"] {
        for (label, sets) in [
            ("Chrono-compatible (bundled)", vec![]),
            ("same, Jacobian reuse", vec!["analysis.dynamic.integrator.jacobian=reuse".to_string()]),
        ] {
            let scene = match Scene::load(&root.join(format!("{name}.json")), &sets) {
                Ok(s) => s,
                Err(e) => return Err(format!("{e}")),
            };
            let mut walls = Vec::new();
            let mut cpus = Vec::new();
            let mut last = (0.0, 0usize, 0usize);
            for _ in 0..3 {
                let c0 = thread_cpu_seconds();
                let mut sim = Simulation::new(&scene).expect("model");
                let r = ancf_shell::run::run(&mut sim, |_| {}).expect("run");
                cpus.push(thread_cpu_seconds() - c0);
                walls.push(r.wall_seconds);
                last =
                    (r.rows.last().map(|r| r.1[2]).unwrap_or(f64::NAN), sim.stats.steps, sim.stats.newton_iterations);
            }
            let (w, _, _) = stats(walls);
            let (c, _, _) = stats(cpus);
            let t_end = match &scene.analysis {
                ancf_shell::scene::AnalysisSpec::Dynamic(d) => d.t_end,
                _ => 1.0,
            };
            println!(
                "| {name} | {label} | {t_end} | {w:.3} | {c:.3} | {:.2} | {:.3} | {:.2} | {:.6} |",
                t_end / c,
                1e3 * c / last.1 as f64,
                last.2 as f64 / last.1 as f64,
                last.0
            );
        }
    }
    Ok(())
}

/// The memory estimates against the measured peak, the clamped square plate solved statically
/// (one load step), each size in its own process: `bench memory [sizes] [damping]`.
pub fn memory(args: &[String]) -> Result<(), String> {
    let sizes = args.get(1).cloned().unwrap_or_else(|| "16,32,64,128,256".into());
    let damping = args.get(2).cloned().unwrap_or_else(|| "0".into());
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this executable: {e}"))?;
    println!("structural damping {damping} (0: Cholesky; > 0: LU)");
    println!("| plate | unknowns | estimate before build (MiB) | estimate with the fill (MiB) | peak (MiB) | peak above the process's start (MiB) | solved |");
    println!("|---|---|---|---|---|---|---|");
    for n in sizes.split(',') {
        let out = std::process::Command::new(&exe)
            .args(["bench", "memory-one", n, &damping])
            .output()
            .map_err(|e| format!("cannot run {}: {e}", exe.display()))?;
        let text = String::from_utf8_lossy(&out.stdout);
        let row = text.lines().find(|l| l.starts_with('|')).map(str::to_string);
        let err = String::from_utf8_lossy(&out.stderr).trim().to_string();
        println!("{}", row.unwrap_or_else(|| format!("| {n}x{n} | {err} |")));
    }
    Ok(())
}

/// One row of `bench memory` (run by it in a child process).
fn memory_one(args: &[String]) -> Result<(), String> {
    let n: usize = args.get(1).and_then(|v| v.parse().ok()).ok_or("usage: bench memory-one N [damping]")?;
    let damping: f64 = arg(args, 2, 0.0, "damping")?;
    let (dofs, before, after, start, peak, ok) = memory_once(n, damping)?;
    let mib = |b: u64| b as f64 / 1048576.0;
    println!("| {n}x{n} | {dofs} | {:.1} | {:.1} | {peak:.1} | {:.1} | {ok} |", mib(before), mib(after), peak - start);
    Ok(())
}

/// The element loop (internal forces + tangent assembly) on 1 and 2 threads by plate size, then
/// one Newton iteration (assembly + factorization + solve) on 1 and 2 threads.
pub fn threads(args: &[String]) -> Result<(), String> {
    let sizes = |i: usize, default: &[usize]| sizes_arg(args, i, default);
    println!("element loop with tangent, wall time, median of 15 alternating samples");
    println!("| plate | elements | 1 thread (ms) | 2 threads (ms) | 1 thread / 2 threads |");
    println!("|---|---|---|---|---|");
    for n in sizes(1, &[2, 4, 6, 8, 10, 12, 16, 24, 32, 64])? {
        let (nel, t1, t2) = threads_timing(n, 15);
        println!("| {n}x{n} | {nel} | {:.4} | {:.4} | {:.2} |", t1 * 1e3, t2 * 1e3, t1 / t2);
    }
    println!("\none Newton iteration (assembly + factorization + solve), wall time, median of alternating runs");
    println!("| plate | unknowns | 1 thread (s) | 2 threads (s) | 1 thread / 2 threads |");
    println!("|---|---|---|---|---|");
    for n in sizes(2, &[16, 32, 64, 128])? {
        let repeats = if n >= 128 { 5 } else { 9 };
        let (dofs, t1, t2) = iteration_threads(n, repeats);
        println!("| {n}x{n} | {dofs} | {t1:.4} | {t2:.4} | {:.2} |", t1 / t2);
    }
    Ok(())
}

/// `bench ordering [sizes]`: fill and factorization time under AMD and nested dissection.
pub fn ordering(args: &[String]) -> Result<(), String> {
    let sizes = sizes_arg(args, 1, &[16, 32, 64, 128])?;
    println!("numeric Cholesky of the clamped plate, wall time, median of alternating runs");
    println!("| plate | unknowns | factor values AMD / ND (M) | AMD 1 thread (s) | AMD 2 threads (s) | ND 1 thread (s) | ND 2 threads (s) | AMD 1 / ND 2 |");
    println!("|---|---|---|---|---|---|---|---|");
    for n in sizes {
        let repeats = if n >= 128 { 5 } else { 11 };
        let (dofs, v, [[a1, a2], [n1, n2]]) = ordering_timing(n, repeats);
        println!(
            "| {n}x{n} | {dofs} | {:.2} / {:.2} | {a1:.4} | {a2:.4} | {n1:.4} | {n2:.4} | {:.2} |",
            v[0] as f64 / 1e6,
            v[1] as f64 / 1e6,
            a1 / n2
        );
    }
    Ok(())
}
