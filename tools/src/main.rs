//! Command line: `ancf-shell run SCENE [--out FILE.csv] [--set path=value ...] [--quiet]`.

use ancf_shell::linsolve::Method;
use ancf_shell::model::Model;
use ancf_shell::{csv, run, Scene, Simulation};
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::process::ExitCode;

const USAGE: &str = "usage:
  ancf-shell run SCENE.json [--out FILE.csv] [--set path.to.field=value ...] [--quiet]
      Runs the scene; writes a CSV (time,<outputs>) and prints a summary.
  ancf-shell package SCENE.json --out FILE.fmu [--lib libancf_shell.so]
      Packages the scene as an FMI 2.0 Co-Simulation FMU (docs/fmi.md).
  ancf-shell bench kernels|strip|scaling [sizes] [threads]|linear [sizes]|cases|accuracy|fmu
      Benchmarks (BENCHMARKS.md).
  ancf-shell extremes [--quick]
      Runs the extremes matrix and prints the tables of docs/extremes.md.";

/// Measurement overrides of the tools (never read by the library): `ANCF_KERNEL_SIMD=0|1|2`
/// caps the element kernel's SIMD copy (portable, AVX2, AVX-512).
fn apply_kernel_override() {
    if let Some(level) = std::env::var("ANCF_KERNEL_SIMD").ok().and_then(|v| v.parse::<u8>().ok()) {
        ancf_shell::element::cap_simd(level);
    }
}

/// `ANCF_LINEAR_SOLVER=auto|dense|supernodal|simplicial` selects the linear solver of `run`
/// (for measurements; the library's own choice is `auto`).
fn linear_method_override() -> Option<Method> {
    std::env::var("ANCF_LINEAR_SOLVER").ok().and_then(|v| Method::from_name(&v))
}

fn main() -> ExitCode {
    apply_kernel_override();
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("run") => cmd_run(&args[1..]),
        Some("package") => ancf_shell_tools::package::cli(&args[1..]),
        Some("bench") => cmd_bench(&args[1..]),
        Some("extremes") => {
            ancf_shell_tools::extremes::sweep(args.iter().any(|a| a == "--quick"));
            ExitCode::SUCCESS
        }
        Some("-h") | Some("--help") | Some("help") => {
            println!("{USAGE}");
            ExitCode::SUCCESS
        }
        _ => {
            eprintln!("{USAGE}");
            ExitCode::from(2)
        }
    }
}

fn cmd_run(args: &[String]) -> ExitCode {
    let mut scene_path: Option<PathBuf> = None;
    let mut out: Option<PathBuf> = None;
    let mut sets = Vec::new();
    let mut quiet = false;
    let mut i = 0;
    while i < args.len() {
        match args[i].as_str() {
            "--out" | "-o" => {
                i += 1;
                match args.get(i) {
                    Some(p) => out = Some(PathBuf::from(p)),
                    None => return fail("--out needs a file name"),
                }
            }
            "--set" => {
                i += 1;
                match args.get(i) {
                    Some(s) => sets.push(s.clone()),
                    None => return fail("--set needs path.to.field=value"),
                }
            }
            "--quiet" | "-q" => quiet = true,
            s if s.starts_with("--set=") => sets.push(s["--set=".len()..].to_string()),
            s if s.starts_with('-') => return fail(&format!("unknown option {s}\n{USAGE}")),
            s => {
                if scene_path.is_some() {
                    return fail(&format!("unexpected argument {s}\n{USAGE}"));
                }
                scene_path = Some(PathBuf::from(s));
            }
        }
        i += 1;
    }
    let Some(scene_path) = scene_path else { return fail(USAGE) };
    let scene = match Scene::load(&scene_path, &sets) {
        Ok(s) => s,
        Err(e) => return fail(&format!("{e}")),
    };
    let built = match linear_method_override() {
        Some(m) => Model::new(&scene).and_then(|model| Simulation::with_linear_method(model, m)),
        None => Simulation::new(&scene),
    };
    let mut sim = match built {
        Ok(s) => s,
        Err(e) => return fail(&format!("{e}")),
    };
    let show = !quiet && std::io::stderr().is_terminal();
    let result = run(&mut sim, |f| {
        if show {
            eprint!("\r{:5.1} %", 100.0 * f);
            let _ = std::io::stderr().flush();
        }
    });
    if show {
        eprint!("\r        \r");
    }
    let res = match result {
        Ok(r) => r,
        Err(e) => return fail(&format!("{e}")),
    };
    if let Some(p) = &out {
        if let Err(e) = std::fs::write(p, csv(&res.names, &res.rows)) {
            return fail(&format!("cannot write {}: {e}", p.display()));
        }
    }
    let st = &sim.stats;
    let (nodes, elements, unknowns) = sim.size();
    println!("scene        {}", scene_path.display());
    println!("model        {nodes} nodes, {elements} elements, {unknowns} unknowns");
    println!("steps        {} ({} cut-backs)", st.steps, st.cutbacks);
    println!(
        "newton       {} iterations ({:.2} per step), {} factorizations",
        st.newton_iterations,
        st.newton_iterations as f64 / st.steps.max(1) as f64,
        st.factorizations
    );
    println!(
        "wall time    {:.3} s (elements and assembly {:.3} s, factorization {:.3} s, solves {:.3} s)",
        res.wall_seconds, st.time_assembly, st.time_factor, st.time_solve
    );
    println!("cpu time     {:.3} s (thread)", res.cpu_seconds);
    if let Some((t, v)) = res.rows.last() {
        println!("final        t = {}", ancf_shell_tools::summary::time_text(*t));
        for (n, x) in res.names.iter().zip(v) {
            println!("  {n:<14} {x:.9}");
        }
    }
    if let Some(p) = &out {
        println!("csv          {}", p.display());
    }
    ExitCode::SUCCESS
}

fn fail(msg: &str) -> ExitCode {
    eprintln!("ancf-shell: {msg}");
    ExitCode::FAILURE
}

fn cmd_bench(args: &[String]) -> ExitCode {
    match ancf_shell_tools::bench_tables::cli(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => fail(&e),
    }
}
