//! ancf-shell: a nonlinear ANCF shell finite-element solver (bilinear, gradient-deficient,
//! shear-deformable, with ANS and EAS), layered orthotropic Saint-Venant-Kirchhoff material,
//! HHT dynamics and static Newton, driven by JSON scenes; shipped as an FMI 2.0 CS unit.
//!
//! The public API is small: a [`Scene`] (the JSON input, [`scene`]) builds a [`Simulation`],
//! which advances in time ([`Simulation::advance`]) or solves statically
//! ([`Simulation::solve_static`]) and reports the scene's named outputs
//! ([`Simulation::outputs`]); [`run()`] drives a whole scene and collects its rows. The
//! FMI 2.0 functions are the library's C API (`include/ancf_shell.h`).
//!
//! ```no_run
//! use ancf_shell::{Scene, Simulation};
//! let scene = Scene::load(std::path::Path::new("fmu/scenes/iso_plate.json"), &[]).unwrap();
//! let mut sim = Simulation::new(&scene).unwrap();
//! sim.advance(0.01).unwrap();
//! println!("{:?} = {:?}", sim.output_names(), sim.outputs());
//! ```

// The numeric kernels index several fixed-size arrays in lockstep (B rows, nodal vectors,
// strain components); index loops say that more plainly than zipped iterators.
#![allow(clippy::needless_range_loop)]

// The solver's internal modules: crate-private, or public (hidden from the docs) with the
// `internals` feature that the project's tools and tests enable. Written out, not by a macro,
// so that rustfmt and cbindgen see them.
#[cfg(feature = "internals")]
#[doc(hidden)]
pub mod analysis;
#[cfg(not(feature = "internals"))]
mod analysis;
#[cfg(feature = "internals")]
#[doc(hidden)]
pub mod assembly;
#[cfg(not(feature = "internals"))]
mod assembly;
#[cfg(feature = "internals")]
#[doc(hidden)]
pub mod element;
#[cfg(not(feature = "internals"))]
mod element;
mod gmres;
#[cfg(feature = "internals")]
#[doc(hidden)]
pub mod linsolve;
#[cfg(not(feature = "internals"))]
mod linsolve;
#[cfg(feature = "internals")]
#[doc(hidden)]
pub mod material;
#[cfg(not(feature = "internals"))]
mod material;
#[cfg(feature = "internals")]
#[doc(hidden)]
pub mod math;
#[cfg(not(feature = "internals"))]
mod math;
#[cfg(feature = "internals")]
#[doc(hidden)]
pub mod memory;
#[cfg(not(feature = "internals"))]
mod memory;
#[cfg(feature = "internals")]
#[doc(hidden)]
pub mod mesh;
#[cfg(not(feature = "internals"))]
mod mesh;
#[cfg(feature = "internals")]
#[doc(hidden)]
pub mod model;
#[cfg(not(feature = "internals"))]
mod model;
#[cfg(feature = "internals")]
#[doc(hidden)]
pub mod ordering;
#[cfg(not(feature = "internals"))]
mod ordering;
#[cfg(feature = "internals")]
#[doc(hidden)]
pub mod output;
#[cfg(not(feature = "internals"))]
mod output;
#[cfg(feature = "internals")]
#[doc(hidden)]
pub mod problem;
#[cfg(not(feature = "internals"))]
mod problem;
mod profile_cholesky;
#[cfg(feature = "internals")]
#[doc(hidden)]
pub mod section;
#[cfg(not(feature = "internals"))]
mod section;
mod split_cholesky;

// The FMI layer, declared once so that cbindgen finds the exports once; the project's tools
// and tests reach its internals through `fmi_internals`.
mod fmi;
#[cfg(feature = "internals")]
#[doc(hidden)]
pub mod fmi_internals {
    // named, not a glob: cbindgen loses the exports behind a glob re-export
    pub use crate::fmi::{describe, describe_unbuilt, ffi, ffi3, hash, logger, state, types, types3, vars, xml};
    pub use crate::fmi::{Instance, InstantiateError, Logger, Mode, Sink, Snapshot, Standard, Table};
}

pub mod modal;
pub mod results;
pub mod run;
pub mod scene;
mod simulation;

/// The name of every thread the library starts (element-loop and factorization workers): the
/// FMI panic hook keeps their panics off stderr too (they reach the FMI call that joins them).
pub(crate) const WORKER_THREAD_NAME: &str = "ancf-shell worker";

pub use linsolve::LinearStats;
pub use memory::{AllocError, Estimate, Limit, LimitSource, MemoryError};
pub use model::ModelError;
pub use run::{run, RunResult};
pub use scene::{Scene, SceneError};
pub use simulation::{Simulation, SolveError, State, StaticStep, Stats};
