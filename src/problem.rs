//! The discrete problem as the analyses see it: the model and its assembly, with internal and
//! external forces, their tangents, the mass product and the prescribed motions. A borrowed
//! view, made for each analysis call.

use crate::assembly::{Assembly, AssemblyError, LoadPoint, TangentWeights};
use crate::model::{Dof, Model};

/// The model and its assembly workspaces.
pub(crate) struct Problem<'a> {
    pub model: &'a Model,
    pub asm: &'a mut Assembly,
}

impl Problem<'_> {
    /// Internal forces at (x, v) into `f`; with `tangent`, `ck K + cd D` into the matrix
    /// values. Stores the EAS parameters in `eas`. Returns the strain energy (J).
    pub fn internal(
        &mut self,
        xv: (&[f64], &[f64]),
        tangent: Option<TangentWeights>,
        eas: &mut [[f64; 5]],
        f: &mut [f64],
    ) -> Result<f64, AssemblyError> {
        self.asm.internal(self.model, xv, tangent, eas, f)
    }

    /// External forces at `at` into `f`; with `tangent`, `-ck dF/dx` of follower loads added
    /// to the matrix values.
    pub fn external(
        &mut self,
        at: &LoadPoint,
        tangent: Option<TangentWeights>,
        f: &mut [f64],
    ) -> Result<(), AssemblyError> {
        self.asm.external(self.model, at, tangent, f)
    }

    /// `out = K(x) u` over all coordinates (elements and springs).
    pub fn stiffness_times(
        &mut self,
        x: &[f64],
        u: &[f64],
        eas: &mut [[f64; 5]],
        out: &mut [f64],
    ) -> Result<(), AssemblyError> {
        self.asm.stiffness_times(self.model, x, u, eas, out)
    }

    /// `out = M a` over all coordinates.
    pub fn mass_times(&self, a: &[f64], out: &mut [f64]) {
        self.asm.mass_times(self.model, a, out)
    }

    /// Adds `M` to the matrix values (the Newton matrix of a time step); replaces the result
    /// by its symmetric part when `symmetric_part` and it is not symmetric already.
    pub fn add_mass(&mut self, symmetric_part: bool) {
        for (vk, mk) in self.asm.vals.iter_mut().zip(&self.asm.mass_vals) {
            *vk += mk;
        }
        if symmetric_part && !self.asm.symmetric {
            self.asm.symmetrize();
        }
    }

    /// The assembled matrix values on the reduced pattern, and whether they are symmetric.
    pub fn matrix(&self) -> (&[f64], bool) {
        (&self.asm.vals, self.asm.symmetric)
    }

    /// The mass matrix on the reduced pattern.
    pub fn mass_matrix(&self) -> &[f64] {
        &self.asm.mass_vals
    }

    /// Global indices of the free coordinates, in reduced order.
    pub fn free(&self) -> &[usize] {
        &self.model.free
    }

    /// What each global coordinate is.
    pub fn dofs(&self) -> &[Dof] {
        &self.model.dofs
    }

    /// Writes the prescribed coordinates of every motion at time `t` with input values
    /// `inputs` into `x`.
    pub fn apply_motions(&self, t: f64, inputs: &[f64], x: &mut [f64]) {
        for k in 0..self.model.constraints.len() {
            self.model.apply_motion(k, t, inputs, x);
        }
    }

    /// Whether any constraint prescribes a motion.
    pub fn has_motions(&self) -> bool {
        self.model.constraints.iter().any(|c| c.motion.is_some())
    }
}
