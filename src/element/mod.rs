//! The bilinear, gradient-deficient, shear-deformable ANCF shell element: shape functions,
//! reference geometry and frames, ANS and EAS strains, force/tangent kernel, mass and gravity.

pub mod factors;
pub mod kernel;
pub mod recovery;
pub mod reference;
pub mod shape;

#[cfg(feature = "internals")]
pub use kernel::cap_simd;
pub use kernel::{evaluate, ElementOutput, EvalRequest, KernelError, Workspace};
#[cfg(test)]
use reference::GeometryError;
pub use reference::{ElementRef, Quadrature, Remedies};

#[cfg(test)]
mod tests;
