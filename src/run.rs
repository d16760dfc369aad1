//! Running a whole scene (what the CLI's `run` does): dynamic time stepping with rows per
//! output interval, or the static solve with a row per load increment.

use crate::simulation::{Simulation, SolveError};

/// The result of running a scene.
#[derive(Clone, Debug)]
pub struct RunResult {
    pub names: Vec<String>,
    /// The name of the first column: `time` (dynamics and load-stepped statics, whose time is
    /// the load factor) or `load_factor` (arc length, where it goes up and down).
    pub column: &'static str,
    /// (time or load factor, outputs)
    pub rows: Vec<(f64, Vec<f64>)>,
    pub wall_seconds: f64,
    /// CPU time of the calling thread over the run (s): on a loaded machine it leaves out the
    /// time the thread waited for a core.
    pub cpu_seconds: f64,
    /// The modes of a modal analysis (its `rows` are those of the pre-load, if any).
    pub modes: Option<crate::modal::Modes>,
}

/// CPU time of the calling thread (s).
pub fn thread_cpu_seconds() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid out-pointer; CLOCK_THREAD_CPUTIME_ID is supported on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64
}

/// Runs the scene's analysis to the end. `progress` is called with the fraction done.
pub fn run(sim: &mut Simulation, progress: impl FnMut(f64)) -> Result<RunResult, SolveError> {
    run_observed(sim, progress, |_| {})
}

/// As [`run`], calling `on_row` with the simulation after every output row (communication
/// point or load increment), e.g. to write results files.
pub fn run_observed(
    sim: &mut Simulation,
    mut progress: impl FnMut(f64),
    mut on_row: impl FnMut(&Simulation),
) -> Result<RunResult, SolveError> {
    let start = std::time::Instant::now();
    let cpu0 = thread_cpu_seconds();
    let names = sim.output_names();
    let mut rows = Vec::new();
    let mut modes = None;
    if let Some(m) = sim.modal_settings() {
        if m.preload.is_some() {
            sim.solve_static(|s, st| {
                rows.push((st.load_factor, s.outputs()));
                on_row(s);
            })?;
        }
        modes = Some(sim.solve_modal()?);
    } else if let Some(d) = sim.dynamic_spec().cloned() {
        sim.initialize()?;
        let interval = d.output_interval.unwrap_or(d.dt);
        let n = (d.t_end / interval - 1e-9).ceil().max(1.0) as usize;
        for k in 1..=n {
            // communication points k * interval, as fmpy and other masters step (the CSV prints
            // them rounded to 12 significant digits)
            let target = (k as f64 * interval).min(d.t_end);
            let dt = target - sim.time();
            sim.advance(dt)?;
            rows.push((target, sim.outputs()));
            on_row(sim);
            if k % 50 == 0 {
                progress(k as f64 / n as f64);
            }
        }
    } else {
        sim.solve_static(|s, st| {
            rows.push((st.load_factor, s.outputs()));
            on_row(s);
        })?;
    }
    let column = if sim.is_path_following() { "load_factor" } else { "time" };
    Ok(RunResult {
        names,
        column,
        rows,
        wall_seconds: start.elapsed().as_secs_f64(),
        cpu_seconds: thread_cpu_seconds() - cpu0,
        modes,
    })
}
