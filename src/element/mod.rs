//! The bilinear, gradient-deficient, shear-deformable ANCF shell element: shape functions,
//! reference geometry and frames, ANS and EAS strains, force/tangent kernel, mass and gravity.

pub mod kernel;
pub mod reference;
pub mod shape;

pub use kernel::{evaluate, ElementOutput, KernelError, Workspace};
pub use reference::{ElementRef, GeometryError, Quadrature, Remedies};

#[cfg(test)]
mod tests;
