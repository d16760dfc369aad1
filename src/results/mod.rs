//! Results for ParaView: the deformed shell as VTK unstructured grids (`.vtu`, raw binary
//! appended data) with a `.pvd` collection that ParaView opens as one animated data set, as
//! the scene's `results` block asks (docs/scene.md). The CLI and the FMU drive the same
//! [`ResultsWriter`]; the recovered ply strains and stresses are also reachable one by one
//! ([`Simulation::ply_state`]).

pub mod fields;
pub mod vtu;

pub use crate::element::recovery::{Face, Recovered};

use crate::element::recovery::Recovery;
use crate::scene::{ResultField, ResultsSpec};
use crate::simulation::Simulation;
use fields::FieldSource;
use std::path::{Path, PathBuf};

/// Writing results failed: the file and the reason.
#[derive(Clone, Debug, PartialEq)]
pub struct ResultsError {
    pub path: PathBuf,
    pub message: String,
}

impl std::fmt::Display for ResultsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "cannot write results {}: {}", self.path.display(), self.message)
    }
}
impl std::error::Error for ResultsError {}

/// Writes the VTK files of a run: one `.vtu` per written step (and one solid `.vtu` when
/// asked for), and the `.pvd` collections, rewritten after every step so that they list every
/// file written so far with its time (load factor in statics).
#[derive(Clone, Debug)]
pub struct ResultsWriter {
    dir: PathBuf,
    name: String,
    every: usize,
    interval: Option<f64>,
    fields: Vec<ResultField>,
    solid: bool,
    /// Output rows seen (see [`ResultsWriter::row`]).
    rows: usize,
    /// The next time due with `interval`.
    next_time: f64,
    steps: Vec<(f64, String)>,
    solid_steps: Vec<(f64, String)>,
}

impl ResultsWriter {
    /// A writer for the scene's block (`scene_name`: the default file stem). The directory is
    /// taken as given (relative to the working directory, or absolute) and created.
    pub fn new(spec: &ResultsSpec, scene_name: Option<&str>) -> Result<ResultsWriter, ResultsError> {
        ResultsWriter::in_dir(spec, scene_name, Path::new(&spec.directory))
    }

    /// As [`ResultsWriter::new`], into `dir` instead of the block's directory.
    pub fn in_dir(spec: &ResultsSpec, scene_name: Option<&str>, dir: &Path) -> Result<ResultsWriter, ResultsError> {
        std::fs::create_dir_all(dir).map_err(|e| ResultsError { path: dir.to_path_buf(), message: e.to_string() })?;
        let stem = spec.name.as_deref().or(scene_name).unwrap_or("results");
        let name: String =
            stem.chars().map(|c| if c.is_alphanumeric() || "-_.".contains(c) { c } else { '_' }).collect();
        Ok(ResultsWriter {
            dir: dir.to_path_buf(),
            name,
            every: spec.every.max(1),
            interval: spec.interval,
            fields: spec.fields.clone(),
            solid: spec.solid,
            rows: 0,
            next_time: spec.interval.unwrap_or(0.0),
            steps: Vec::new(),
            solid_steps: Vec::new(),
        })
    }

    /// For the FMU: the writer of the scene's block (`spec`) with the initial state written (at
    /// the FMU's start time `t`, s), or None (no block, or the directory cannot be made: `warn` hears why, and every later
    /// failure to write goes to the caller of [`ResultsWriter::row`]).
    pub fn logged(
        spec: Option<&ResultsSpec>,
        scene_name: Option<&str>,
        sim: &Simulation,
        t: f64,
        mut warn: impl FnMut(&str),
    ) -> Option<ResultsWriter> {
        let mut w = match ResultsWriter::new(spec?, scene_name) {
            Ok(w) => w,
            Err(e) => {
                warn(&format!("{e}; no results are written"));
                return None;
            }
        };
        if let Err(e) = w.write_at(sim, t) {
            warn(&e.to_string());
        }
        Some(w)
    }

    /// The `.pvd` collection of the mid-surface.
    pub fn collection(&self) -> PathBuf {
        self.dir.join(format!("{}.pvd", self.name))
    }

    /// The (time, file) of every step written, file names relative to the directory.
    pub fn written(&self) -> &[(f64, String)] {
        &self.steps
    }

    /// Counts one output row (a communication point or a load increment) and writes the
    /// state if it is due: every `every`-th row, or with `interval` the first row at or after
    /// each multiple of it. Returns whether a step was written.
    pub fn row(&mut self, sim: &Simulation) -> Result<bool, ResultsError> {
        self.rows += 1;
        let t = sim.time();
        let due = match self.interval {
            Some(dt) => {
                let due = t >= self.next_time - 1e-9 * dt;
                if due {
                    self.next_time = ((t / dt + 1e-9).floor() + 1.0) * dt;
                }
                due
            }
            None => self.rows.is_multiple_of(self.every),
        };
        if due {
            self.write(sim)?;
        }
        Ok(due)
    }

    /// Writes the current state now, at the simulation's time.
    pub fn write(&mut self, sim: &Simulation) -> Result<(), ResultsError> {
        self.write_at(sim, sim.state.t)
    }

    /// Writes the current state now, listed at time `t` (s) in the collection (a quasi-static
    /// FMU's equilibrium at the master's time; the static state's own time is its load factor).
    pub fn write_at(&mut self, sim: &Simulation, t: f64) -> Result<(), ResultsError> {
        let s = &sim.state;
        let src = FieldSource { model: &sim.model, x: &s.x, v: &s.v, reactions: &s.reactions, fields: &self.fields };
        let index = self.steps.len();
        let grid = fields::mid_surface(&src).map_err(|m| self.error(&self.name, m))?;
        let file = format!("{}_{index:06}.vtu", self.name);
        self.grid_file(&file, &grid)?;
        self.steps.push((t, file));
        let pvd = format!("{}.pvd", self.name);
        self.collection_file(&pvd, &self.steps)?;
        if self.solid {
            let grid = fields::solid(&src).map_err(|m| self.error(&self.name, m))?;
            let file = format!("{}_solid_{index:06}.vtu", self.name);
            self.grid_file(&file, &grid)?;
            self.solid_steps.push((t, file));
            let pvd = format!("{}_solid.pvd", self.name);
            self.collection_file(&pvd, &self.solid_steps)?;
        }
        Ok(())
    }

    /// Writes the mode shapes of a modal analysis: `<name>_modes.pvd` with one file per mode
    /// (its "time" the mode number), the reference mid-surface with point data `mode_shape`
    /// (the position part, m per unit modal mass) and `mode_gradient`, and the frequency (Hz)
    /// as cell data `frequency`. Returns the collection's path.
    pub fn write_modes(&self, sim: &Simulation, modes: &crate::modal::Modes) -> Result<PathBuf, ResultsError> {
        let model = &sim.model;
        let reference = model.reference_state();
        let mut steps = Vec::new();
        for i in 0..modes.omega2.len() {
            let phi = sim.mode_coordinates(modes, i);
            let zero = vec![0.0; phi.len()];
            let none: [ResultField; 0] = [];
            let src = FieldSource { model, x: &reference, v: &zero, reactions: &zero, fields: &none };
            let mut grid = fields::mid_surface(&src).map_err(|m| self.error(&self.name, m))?;
            let part = |at: usize| -> Vec<f64> {
                (0..model.mesh.num_nodes()).flat_map(|n| (0..3).map(move |d| 6 * n + at + d)).map(|k| phi[k]).collect()
            };
            grid.point_data.push(vtu::DataArray::new("mode_shape", 3, part(0)));
            grid.point_data.push(vtu::DataArray::new("mode_gradient", 3, part(3)));
            grid.cell_data.push(vtu::DataArray::new("frequency", 1, vec![modes.frequency(i); model.elements.len()]));
            let file = format!("{}_mode_{:03}.vtu", self.name, i + 1);
            self.grid_file(&file, &grid)?;
            steps.push(((i + 1) as f64, file));
        }
        let pvd = format!("{}_modes.pvd", self.name);
        self.collection_file(&pvd, &steps)?;
        Ok(self.dir.join(pvd))
    }

    fn error(&self, file: &str, message: impl std::fmt::Display) -> ResultsError {
        ResultsError { path: self.dir.join(file), message: message.to_string() }
    }

    fn grid_file(&self, file: &str, grid: &vtu::Grid) -> Result<(), ResultsError> {
        vtu::write_file(&self.dir.join(file), |w| vtu::write_vtu(grid, w)).map_err(|e| self.error(file, e))
    }

    fn collection_file(&self, file: &str, steps: &[(f64, String)]) -> Result<(), ResultsError> {
        vtu::write_file(&self.dir.join(file), |w| vtu::write_pvd(steps, w)).map_err(|e| self.error(file, e))
    }
}

impl Simulation {
    /// The recovered strain, stress and energy density at the centre of element `element`,
    /// on face `face` of ply `layer`, in the ply's fibre frame (see [`Recovered`]); None for
    /// an element or ply that does not exist.
    pub fn ply_state(&self, element: usize, layer: usize, face: Face) -> Option<Recovered> {
        let er = self.model.elements.get(element)?;
        if layer >= er.layers {
            return None;
        }
        let q = fields::element_vector(&self.model, &self.state.x, element);
        let rec = Recovery::new(er, &self.model.section, &q);
        rec.at(rec.face_point(layer, face)).ok()
    }
}
