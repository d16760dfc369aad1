//! The FMI 2.0 and FMI 3.0 Co-Simulation layer. User documentation: docs/fmi.md.
//!
//! - `ffi`: the FMI 2.0 C ABI of the `cdylib` (pointer checks, the panic boundary, the registry
//!   of live instances), and `ffi3`, the FMI 3.0 one over the same registry and boundary,
//!   calling
//! - `instance`: one FMU instance, which composes
//!   - `machine`: the modes, the one allowed-state table and the transitions, and
//!   - `adapter`: the model side (parameters -> scene -> `Simulation`, inputs, outputs, steps,
//!     FMU-state glue),
//!   - with `state` (the serialized FMU-state format) and `logger` (the master's logger);
//! - `vars`: the variable table generated from the scene, which both writes
//!   `modelDescription.xml` (`xml`) and answers get/set calls;
//! - `types` (the C types), `uri` (resource locations), `hash` (SHA-256).
//!
//! Imports (one way; no two modules import each other): `ffi3` -> `ffi`, `instance`,
//! `machine`, `logger`; `ffi` -> `instance`, `machine`, `logger`, `uri`; `logger` -> `machine`; `instance` -> `adapter`, `machine`, `state`, `logger`, `vars`; `state` ->
//! `adapter`, `machine`, `hash`; `adapter` -> `machine`, `vars`, `xml`, `logger`; `xml` ->
//! `vars`, `logger`, `hash`; `types` (and `types3`) are used throughout. `machine`, `vars`, `types`, `uri` and
//! `hash` import nothing of this layer. The model side of the crate (scene, model, simulation)
//! is used by `adapter` and `vars`, and named as a type by `instance`, `state` and `xml`.

mod adapter;
pub mod ffi;
pub mod ffi3;
pub mod hash;
mod instance;
pub mod logger;
mod machine;
pub mod state;
pub mod types;
pub mod types3;
mod uri;
pub mod vars;
pub mod xml;

// what the project's tools and tests use
#[cfg(feature = "internals")]
pub use adapter::{describe, describe_unbuilt, Snapshot};
#[cfg(feature = "internals")]
pub use instance::{Instance, InstantiateError};
#[cfg(feature = "internals")]
pub use logger::{Logger, Sink};
#[cfg(feature = "internals")]
pub use machine::{Mode, Standard};
#[cfg(feature = "internals")]
pub use vars::Table;
