//! Command line (clap): `ancf-shell run SCENE [--out FILE.csv] [--set path=value ...]
//! [--quiet]`, `package`, `bench`, `extremes` and `completions`.

use ancf_shell::linsolve::Method;
use ancf_shell::modal::{write_modes_csv, Modes};
use ancf_shell::model::Model;
use ancf_shell::results::ResultsWriter;
use ancf_shell::run::run_observed;
use ancf_shell::scene::ResultsSpec;
use ancf_shell::{RunResult, Scene, Simulation};
use ancf_shell_tools::package::FmiVersion;
use clap::{CommandFactory, Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Nonlinear ANCF shell finite-element solver: runs JSON scenes and packages them as FMI 2.0
/// Co-Simulation FMUs.
#[derive(Parser)]
#[command(name = "ancf-shell", version, arg_required_else_help = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Runs the scene; writes a CSV (time,<outputs>) and prints a summary.
    Run(RunArgs),
    /// Packages the scene as an FMI 2.0 (default) or FMI 3.0 Co-Simulation FMU (docs/fmi.md).
    Package(PackageArgs),
    /// Benchmarks (BENCHMARKS.md).
    Bench(BenchArgs),
    /// Runs the extremes matrix and prints the tables of docs/extremes.md.
    Extremes {
        /// Only the fast corners.
        #[arg(long)]
        quick: bool,
    },
    /// Prints a shell completion script (e.g. `ancf-shell completions bash > /etc/bash_completion.d/ancf-shell`).
    Completions {
        /// The shell to complete in.
        shell: clap_complete::Shell,
    },
}

#[derive(clap::Args)]
struct RunArgs {
    /// The scene (JSON, docs/scene.md).
    #[arg(value_name = "SCENE.json")]
    scene: PathBuf,
    /// Writes the CSV here (without it, no CSV is written).
    #[arg(short, long, value_name = "FILE.csv")]
    out: Option<PathBuf>,
    /// Overrides a scene field (repeatable, applied in order).
    #[arg(long = "set", value_name = "path.to.field=value")]
    sets: Vec<String>,
    /// No progress display (shown on stderr only when it is a terminal).
    #[arg(short, long)]
    quiet: bool,
    /// Writes VTK results (ParaView: DIR/<name>.pvd) into DIR: the scene's `results` block
    /// with this directory, or every row and field when the scene has none.
    #[arg(long, value_name = "DIR")]
    results: Option<PathBuf>,
}

#[derive(clap::Args)]
struct PackageArgs {
    /// The scene (JSON).
    #[arg(value_name = "SCENE.json")]
    scene: PathBuf,
    /// The FMU to write.
    #[arg(short, long, value_name = "FILE.fmu")]
    out: PathBuf,
    /// The library to package [default: $ANCF_SHELL_LIB, else libancf_shell.so beside this program].
    #[arg(long, value_name = "libancf_shell.so")]
    lib: Option<PathBuf>,
    /// The FMI version of the FMU: 2 (FMI 2.0) or 3 (FMI 3.0). The library is the same.
    #[arg(long, value_name = "2|3", default_value_t = 2, value_parser = clap::value_parser!(u8).range(2..=3))]
    fmi_version: u8,
}

#[derive(clap::Args)]
struct BenchArgs {
    /// What to measure.
    #[arg(value_enum, default_value_t = Bench::Kernels)]
    what: Bench,
    /// Arguments of the benchmark (kernels: calls, repeats and optionally only the undamped element of 1 or 2 layers, e.g. `200 1 1`; scaling: sizes and threads, e.g. `8,16,32 1`; linear: sizes;
    /// threads: element-loop sizes and iteration sizes, e.g. `4,8,16 16,32`; ordering: sizes; memory: sizes and damping, e.g. `16,32 0.05`).
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    args: Vec<String>,
}

/// The benchmarks of `ancf-shell bench`.
#[derive(Clone, Copy, ValueEnum)]
enum Bench {
    Kernels,
    Strip,
    Scaling,
    Linear,
    Threads,
    Ordering,
    Cases,
    Accuracy,
    Fmu,
    FmuSteps,
    Memory,
    /// One size of `memory`, in its own process (what `memory` runs).
    #[value(hide = true)]
    MemoryOne,
}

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
    match Cli::parse().command {
        Command::Run(args) => cmd_run(&args),
        Command::Package(p) => {
            let version = if p.fmi_version == 3 { FmiVersion::V3 } else { FmiVersion::V2 };
            ancf_shell_tools::package::cli(&p.scene, &p.out, p.lib, version)
        }
        Command::Bench(b) => cmd_bench(b),
        Command::Extremes { quick } => {
            ancf_shell_tools::extremes::sweep(quick);
            ExitCode::SUCCESS
        }
        Command::Completions { shell } => {
            clap_complete::generate(shell, &mut Cli::command(), "ancf-shell", &mut std::io::stdout());
            ExitCode::SUCCESS
        }
    }
}

/// The simulation of a scene, with the linear-solver override applied, and its results
/// writer when the scene or `--results` asks for one.
fn simulation(args: &RunArgs) -> Result<(Simulation, Option<ResultsWriter>), String> {
    let mut scene = Scene::load(&args.scene, &args.sets).map_err(|e| e.to_string())?;
    // `--results DIR`: the scene's block in DIR, or every row and field
    if let Some(dir) = &args.results {
        let dir = dir.to_string_lossy();
        let mut spec = scene.results.take().unwrap_or_else(|| ResultsSpec::in_directory(&dir));
        spec.directory = dir.into_owned();
        scene.results = Some(spec);
    }
    let built = match linear_method_override() {
        Some(m) => Model::new(&scene).and_then(|model| Simulation::with_linear_method(model, m)),
        None => Simulation::new(&scene),
    };
    let sim = built.map_err(|e| e.to_string())?;
    let writer = scene.results.as_ref().map(|spec| ResultsWriter::new(spec, scene.name.as_deref()));
    Ok((sim, writer.transpose().map_err(|e| e.to_string())?))
}

/// The progress bar of a run on stderr: hidden with `--quiet` and when stderr is no terminal.
fn progress_bar(quiet: bool) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::stderr());
    let style = ProgressStyle::with_template("{bar:40} {percent:>3} %  {elapsed} elapsed, {eta} left")
        .expect("a valid progress template");
    bar.set_style(style);
    bar
}

fn cmd_run(args: &RunArgs) -> ExitCode {
    let (mut sim, mut writer) = match simulation(args) {
        Ok(s) => s,
        Err(e) => return fail(&e),
    };
    let bar = progress_bar(args.quiet);
    let mut write_error = None;
    // the initial state, unless the run only finds modes about it
    let steps = sim.modal_settings().is_none_or(|m| m.preload.is_some());
    if let (Some(w), true) = (writer.as_mut(), steps) {
        write_error = w.write(&sim).err();
    }
    let result = run_observed(
        &mut sim,
        |f| bar.set_position((1000.0 * f).round() as u64),
        |s| {
            if let (Some(w), None) = (writer.as_mut(), &write_error) {
                write_error = w.row(s).err();
            }
        },
    );
    bar.finish_and_clear();
    let res = match result {
        Ok(r) => r,
        Err(e) => return fail(&format!("{e}")),
    };
    if let Some(e) = write_error {
        return fail(&e.to_string());
    }
    if let Some(modes) = &res.modes {
        return modal_outputs(args, &sim, &res, modes, writer.as_ref());
    }
    if let Some(p) = &args.out {
        if let Err(e) = write_csv(p, &res) {
            return fail(&format!("cannot write {}: {e}", p.display()));
        }
    }
    summary(&args.scene, &sim, &res, args.out.as_deref(), writer.as_ref());
    ExitCode::SUCCESS
}

/// A modal run: the modes table as CSV (`--out`), the mode shapes as VTK (results), and the
/// printed table.
fn modal_outputs(
    args: &RunArgs,
    sim: &Simulation,
    res: &RunResult,
    modes: &Modes,
    writer: Option<&ResultsWriter>,
) -> ExitCode {
    if let Some(p) = &args.out {
        let written = std::fs::File::create(p)
            .map_err(|e| e.to_string())
            .and_then(|f| write_modes_csv(std::io::BufWriter::new(f), modes).map_err(|e| e.to_string()));
        if let Err(e) = written {
            return fail(&format!("cannot write {}: {e}", p.display()));
        }
    }
    let shapes = match writer.map(|w| w.write_modes(sim, modes)).transpose() {
        Ok(p) => p,
        Err(e) => return fail(&e.to_string()),
    };
    summary(&args.scene, sim, res, None, None);
    println!("modes        {} ({} subspace iterations)", modes.omega2.len(), modes.iterations);
    println!(
        "  {:>4} {:>14} {:>14} {:>9} {:>9} {:>9}",
        "mode", "frequency Hz", "period s", "mass x", "mass y", "mass z"
    );
    for i in 0..modes.omega2.len() {
        let f = modes.frequency(i);
        let m = modes.mass_fractions[i];
        println!("  {:>4} {f:>14.6} {:>14.6} {:>9.4} {:>9.4} {:>9.4}", i + 1, 1.0 / f, m[0], m[1], m[2]);
    }
    if let Some(p) = &args.out {
        println!("csv          {}", p.display());
    }
    if let Some(p) = shapes {
        println!("mode shapes  {}", p.display());
    }
    ExitCode::SUCCESS
}

/// Writes the rows of a run as CSV.
fn write_csv(path: &Path, res: &RunResult) -> Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| e.to_string())?;
    ancf_shell_tools::output::write_csv_with(std::io::BufWriter::new(file), res.column, &res.names, &res.rows)
        .map_err(|e| e.to_string())
}

/// Prints the size, the solver counters, the times and the final outputs of a run.
fn summary(scene: &Path, sim: &Simulation, res: &RunResult, out: Option<&Path>, results: Option<&ResultsWriter>) {
    let st = &sim.stats;
    let (nodes, elements, unknowns) = sim.size();
    println!("scene        {}", scene.display());
    println!("model        {nodes} nodes, {elements} elements, {unknowns} unknowns");
    if st.rejected_steps > 0 {
        println!(
            "steps        {} ({} cut-backs, {} refused by the error control)",
            st.steps, st.cutbacks, st.rejected_steps
        );
    } else {
        println!("steps        {} ({} cut-backs)", st.steps, st.cutbacks);
    }
    println!(
        "newton       {} iterations ({:.2} per step), {} factorizations",
        st.newton_iterations,
        st.newton_iterations as f64 / st.steps.max(1) as f64,
        st.factorizations
    );
    let lin = sim.linear_stats();
    if lin.krylov_solves > 0 || lin.lu > 0 {
        println!(
            "linear       {} Cholesky, {} LU factorizations; {} GMRES solves ({:.2} iterations each, {} fell back to LU)",
            lin.llt,
            lin.lu,
            lin.krylov_solves,
            lin.krylov_iterations as f64 / lin.krylov_solves.max(1) as f64,
            lin.krylov_fallbacks
        );
    }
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
    if let Some(p) = out {
        println!("csv          {}", p.display());
    }
    if let Some(w) = results {
        println!("results      {} ({} steps)", w.collection().display(), w.written().len());
    }
}

fn fail(msg: &str) -> ExitCode {
    eprintln!("ancf-shell: {msg}");
    ExitCode::FAILURE
}

fn cmd_bench(b: BenchArgs) -> ExitCode {
    let name = b.what.to_possible_value().expect("every benchmark has a name").get_name().to_string();
    let args: Vec<String> = std::iter::once(name).chain(b.args).collect();
    match ancf_shell_tools::bench_tables::cli(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => fail(&e),
    }
}
