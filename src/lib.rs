//! ancf-shell: a nonlinear ANCF shell finite-element solver (bilinear, gradient-deficient,
//! shear-deformable, with ANS and EAS), layered orthotropic Saint-Venant-Kirchhoff material,
//! HHT dynamics and static Newton, driven by JSON scenes; shipped as an FMI 2.0 CS unit.

// The numeric kernels index several fixed-size arrays in lockstep (B rows, nodal vectors,
// strain components); index loops say that more plainly than zipped iterators.
#![allow(clippy::needless_range_loop)]

pub mod assembly;
pub mod element;
pub mod integrate;
pub mod linsolve;
pub mod material;
pub mod math;
pub mod mesh;
pub mod model;
pub mod output;
pub mod profile;
pub mod scene;
pub mod section;
pub mod simulation;

pub use scene::Scene;
pub use simulation::{Simulation, SolveError, State, Stats};
pub mod bench;
pub mod extremes;
pub mod fmi;
#[doc(hidden)]
pub mod fuzzing;
pub mod package;
pub mod run;
