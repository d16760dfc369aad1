//! The scene's `results` block: which VTK files (ParaView) a run writes, where and how often.
//! Nothing is written unless a scene has the block (or the CLI's `--results DIR` asks).

use super::validate::SceneError;
use serde::{Deserialize, Serialize};

/// A field of the VTK output (docs/scene.md, "results").
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ResultField {
    /// Point data: displacement from the reference position (m).
    Displacement,
    /// Point data: velocity (m/s).
    Velocity,
    /// Point data: the gradient D (1).
    Gradient,
    /// Point data: the reaction force on constrained nodes (N).
    Reactions,
    /// Cell data per ply face: Green-Lagrange strain in the fibre frame (1).
    Strain,
    /// Cell data per ply face: 2nd Piola-Kirchhoff stress in the fibre frame (Pa).
    Stress,
    /// Cell data per ply face: strain energy density (J/m^3).
    EnergyDensity,
    /// Cell data per isotropic ply face: von Mises equivalent stress (Pa).
    VonMises,
}

impl ResultField {
    /// Every field, the default of `fields`.
    pub const ALL: [ResultField; 8] = [
        ResultField::Displacement,
        ResultField::Velocity,
        ResultField::Gradient,
        ResultField::Reactions,
        ResultField::Strain,
        ResultField::Stress,
        ResultField::EnergyDensity,
        ResultField::VonMises,
    ];
}

fn all_fields() -> Vec<ResultField> {
    ResultField::ALL.to_vec()
}
fn directory_default() -> String {
    "results".into()
}
fn every_default() -> usize {
    1
}

/// The `results` block.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResultsSpec {
    /// Directory of the files: relative to the working directory of the process (the CLI's,
    /// or the FMU master's), or absolute. Created when missing. Default `results`.
    #[serde(default = "directory_default")]
    pub directory: String,
    /// File name stem: `<name>.pvd`, `<name>_000001.vtu`, ...; default the scene's `name`,
    /// else `results`.
    #[serde(default)]
    pub name: Option<String>,
    /// Write every n-th output row (dynamic: communication point; static: load increment).
    #[serde(default = "every_default")]
    pub every: usize,
    /// Dynamic only: write at the first output row at or after each multiple of this time (s)
    /// instead of counting rows.
    #[serde(default)]
    pub interval: Option<f64>,
    /// The fields written (default: all).
    #[serde(default = "all_fields")]
    pub fields: Vec<ResultField>,
    /// Also write the laminate as a solid: the mid-surface offset along D to every ply
    /// interface, one hexahedron per element and ply (`<name>_solid.pvd`).
    #[serde(default)]
    pub solid: bool,
}

impl ResultsSpec {
    /// The block as `--results DIR` makes it: every row, every field, no solid.
    pub fn in_directory(directory: &str) -> ResultsSpec {
        ResultsSpec {
            directory: directory.into(),
            name: None,
            every: 1,
            interval: None,
            fields: all_fields(),
            solid: false,
        }
    }

    /// Checks the values; errors name the field under `results`.
    pub fn validate(&self) -> Result<(), SceneError> {
        if self.directory.trim().is_empty() {
            return Err(SceneError::new("results.directory", "an empty directory is not allowed"));
        }
        if let Some(n) = &self.name {
            let bad = n.is_empty() || n.contains(['/', '\\', '\0']) || n == "." || n == "..";
            if bad {
                return Err(SceneError::new(
                    "results.name",
                    format!("value {n:?} is not allowed: must be a file name without a directory"),
                ));
            }
        }
        if self.every == 0 {
            return Err(SceneError::new("results.every", "value 0 is not allowed: must be at least 1"));
        }
        if let Some(i) = self.interval {
            if !(i.is_finite() && i > 0.0) {
                return Err(SceneError::new(
                    "results.interval",
                    format!("value {i} is not allowed: must be finite and > 0"),
                ));
            }
        }
        Ok(())
    }
}
