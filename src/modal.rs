//! Modal analysis from the public API: [`Simulation::solve_modal`] finds the lowest natural
//! frequencies and mode shapes about the current state (the reference, or the converged state
//! of a static pre-load), and [`write_modes_csv`] writes the table the CLI prints.

use crate::analysis::modal;
pub use crate::analysis::modal::Modes;
use crate::model::settings::{Analysis, ModalSettings};
use crate::model::Dof;
use crate::problem::Problem;
use crate::simulation::{Simulation, SolveError};

impl Simulation {
    /// The modal settings of a modal scene (None for dynamic and static scenes).
    pub fn modal_settings(&self) -> Option<&ModalSettings> {
        match &self.model.analysis {
            Analysis::Modal(m) => Some(m),
            _ => None,
        }
    }

    /// The lowest modes of the structure linearised about the current state: the scene's
    /// `analysis.modal` settings (or 6 modes from the lowest for another scene). After a
    /// static pre-load (`solve_static`) the follower loads' stiffness enters at the load factor
    /// reached. The state is left as it is.
    pub fn solve_modal(&mut self) -> Result<Modes, SolveError> {
        let settings = self.modal_settings().cloned().unwrap_or(ModalSettings {
            modes: 6,
            shift: None,
            preload: None,
            tolerance: 1e-10,
            max_iterations: 500,
        });
        let load_factor = if settings.preload.is_some() { self.state.t } else { 0.0 };
        let mut eas = self.state.eas.clone();
        let x = self.state.x.clone();
        let mut problem = Problem { model: &self.model, asm: &mut self.asm };
        modal::solve(&mut problem, &x, load_factor, &settings, &mut eas).map_err(SolveError::Modal)
    }

    /// Mode `i` of `modes` on all coordinates (6 per node: position, then gradient part; zero
    /// on constrained coordinates).
    pub fn mode_coordinates(&self, modes: &Modes, i: usize) -> Vec<f64> {
        let phi = &modes.shapes[i];
        self.model.dofs.iter().map(|d| if let Dof::Free(k) = d { phi[*k] } else { 0.0 }).collect()
    }

    /// Residual norms `|K phi - omega^2 M phi| / |K phi|` of the modes about the reference
    /// state (for checks).
    #[cfg(feature = "internals")]
    pub fn modal_residuals(&mut self, modes: &Modes) -> Result<Vec<f64>, SolveError> {
        let mut eas = self.state.eas.clone();
        let x = self.state.x.clone();
        let mut problem = Problem { model: &self.model, asm: &mut self.asm };
        modal::residuals(&mut problem, &x, modes, &mut eas).map_err(SolveError::Modal)
    }
}

/// Writes the modes as CSV: `mode,frequency_hz,period_s,omega2,mass_fraction_x,_y,_z`.
pub fn write_modes_csv<W: std::io::Write>(out: W, modes: &Modes) -> Result<(), csv::Error> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record([
        "mode",
        "frequency_hz",
        "period_s",
        "omega2",
        "mass_fraction_x",
        "mass_fraction_y",
        "mass_fraction_z",
    ])?;
    for i in 0..modes.omega2.len() {
        let f = modes.frequency(i);
        let m = modes.mass_fractions[i];
        let row = [
            (i + 1).to_string(),
            format!("{f:.9e}"),
            format!("{:.9e}", 1.0 / f),
            format!("{:.9e}", modes.omega2[i]),
            format!("{:.6e}", m[0]),
            format!("{:.6e}", m[1]),
            format!("{:.6e}", m[2]),
        ];
        w.write_record(&row)?;
    }
    w.flush()?;
    Ok(())
}
