//! ancf-shell: a nonlinear ANCF shell finite-element solver (bilinear, gradient-deficient,
//! shear-deformable, with ANS and EAS), layered orthotropic Saint-Venant-Kirchhoff material,
//! HHT dynamics and static Newton, driven by JSON scenes; shipped as an FMI 2.0 CS unit.

pub mod element;
pub mod material;
pub mod math;
pub mod section;
pub mod assembly;
pub mod linsolve;
pub mod mesh;
pub mod model;
pub mod profile;
pub mod scene;
pub mod integrate;
pub mod output;
pub mod simulation;

pub use scene::Scene;
pub use simulation::{Simulation, SolveError, State, Stats};
pub mod run;
pub mod fmi;
pub mod package;
