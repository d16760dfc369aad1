//! The shell section: an ordered stack of layers (plies), each with its own material, thickness
//! and ply angle. Layers stack from the `zeta = -1` face (the side opposite the gradient D).

use crate::material::Material;

/// One ply of the laminate.
#[derive(Clone, Debug)]
pub struct Layer {
    pub material: Material,
    /// Ply thickness in m.
    pub thickness: f64,
    /// Ply angle in radians: rotation of the fiber axis about the shell normal, measured from the
    /// element's first in-plane axis (the xi direction).
    pub angle: f64,
}

/// A section: layers plus the Kelvin-Voigt structural damping coefficient.
#[derive(Clone, Debug)]
pub struct Section {
    pub layers: Vec<Layer>,
    /// Kelvin-Voigt coefficient alpha_d in s: stress = C (E + alpha_d dE/dt).
    pub damping: f64,
}

impl Section {
    /// Total thickness in m.
    pub fn thickness(&self) -> f64 {
        self.layers.iter().map(|l| l.thickness).sum()
    }

    /// The (zeta_bottom, zeta_top) range of each layer in the element's thickness coordinate
    /// zeta in [-1, 1].
    pub fn zeta_ranges(&self) -> Vec<(f64, f64)> {
        let c = self.thickness();
        let mut z = -1.0;
        self.layers
            .iter()
            .map(|l| {
                let z0 = z;
                z += 2.0 * l.thickness / c;
                (z0, z)
            })
            .collect()
    }
}
