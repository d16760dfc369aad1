//! The FMI 2.0 Co-Simulation layer: the C ABI of the `cdylib` (`ffi`), the instance state
//! machine around a `Simulation` (`instance`), the variable table generated from the scene
//! (`vars`) that both writes `modelDescription.xml` (`xml`) and answers get/set calls, the
//! master's logger (`logger`), resource-URI decoding (`uri`) and serialized FMU states
//! (`state`). User documentation: docs/fmi.md.

pub mod ffi;
pub mod hash;
pub mod instance;
pub mod logger;
pub mod state;
pub mod types;
pub mod uri;
pub mod vars;
pub mod xml;

pub use instance::{describe, Instance, Mode, Snapshot};
pub use logger::{Logger, Sink, LOG_CATEGORIES};
pub use vars::Table;
