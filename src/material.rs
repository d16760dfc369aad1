//! Orthotropic Saint-Venant-Kirchhoff material: the full 3D 6x6 elasticity matrix in the
//! material (fiber) frame, strain order `[xx, yy, xy, zz, xz, yz]` with engineering shears.

/// Elastic constants of one material. Units: Pa for moduli, kg/m^3 for density.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Young's moduli (Ex, Ey, Ez) in Pa.
    pub e: [f64; 3],
    /// Poisson ratios (nu_xy, nu_xz, nu_yz).
    pub nu: [f64; 3],
    /// Shear moduli (G_xy, G_xz, G_yz) in Pa.
    pub g: [f64; 3],
    /// Density in kg/m^3.
    pub rho: f64,
}

/// Why a set of elastic constants cannot form a material.
#[derive(Clone, Debug, PartialEq)]
pub enum MaterialError {
    /// A modulus or density is not strictly positive and finite.
    NonPositive { what: &'static str, value: f64 },
    /// The compliance is not positive definite (e.g. isotropic nu >= 0.5).
    NotPositiveDefinite { delta: f64 },
}

impl std::fmt::Display for MaterialError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MaterialError::NonPositive { what, value } => {
                write!(f, "{what} = {value} must be finite and > 0")
            }
            MaterialError::NotPositiveDefinite { delta } => write!(
                f,
                "the orthotropic law is not positive definite (Delta = 1 - nu_xy^2 Ey/Ex - \
                 nu_xz^2 Ez/Ex - nu_yz^2 Ez/Ey - 2 nu_xy nu_xz nu_yz Ez/Ex = {delta:.6}, must be > 0 \
                 and each 1 - nu_ij^2 Ej/Ei > 0)"
            ),
        }
    }
}

impl Material {
    /// Isotropic material from Young's modulus `e` (Pa), Poisson ratio `nu` and density (kg/m^3):
    /// G = E / (2 (1 + nu)).
    pub fn isotropic(e: f64, nu: f64, rho: f64) -> Self {
        let g = e / (2.0 * (1.0 + nu));
        Material { e: [e; 3], nu: [nu; 3], g: [g; 3], rho }
    }

    /// Whether the constants are those of an isotropic material (equal moduli and Poisson
    /// ratios, G = E / (2 (1 + nu)) to 1e-12 relative).
    pub fn is_isotropic(&self) -> bool {
        let [e, _, _] = self.e;
        let nu = self.nu[0];
        let g = e / (2.0 * (1.0 + nu));
        self.e.iter().all(|&x| x == e)
            && self.nu.iter().all(|&x| x == nu)
            && self.g.iter().all(|&x| (x - g).abs() <= 1e-12 * g)
    }

    /// Checks positivity of moduli and of the compliance matrix.
    pub fn validate(&self) -> Result<(), MaterialError> {
        let names = ["Ex", "Ey", "Ez"];
        for (i, v) in self.e.iter().enumerate() {
            if !(v.is_finite() && *v > 0.0) {
                return Err(MaterialError::NonPositive { what: names[i], value: *v });
            }
        }
        let gn = ["G_xy", "G_xz", "G_yz"];
        for (i, v) in self.g.iter().enumerate() {
            if !(v.is_finite() && *v > 0.0) {
                return Err(MaterialError::NonPositive { what: gn[i], value: *v });
            }
        }
        if !(self.rho.is_finite() && self.rho > 0.0) {
            return Err(MaterialError::NonPositive { what: "rho", value: self.rho });
        }
        let [ex, ey, ez] = self.e;
        let [nxy, nxz, nyz] = self.nu;
        let delta = self.delta();
        let pair_ok =
            1.0 - nxy * nxy * ey / ex > 0.0 && 1.0 - nxz * nxz * ez / ex > 0.0 && 1.0 - nyz * nyz * ez / ey > 0.0;
        let delta_ok = delta.is_finite() && delta > 1e-12;
        if !delta_ok || !pair_ok || self.nu.iter().any(|v| !v.is_finite()) {
            return Err(MaterialError::NotPositiveDefinite { delta });
        }
        Ok(())
    }

    fn delta(&self) -> f64 {
        let [ex, ey, ez] = self.e;
        let [nxy, nxz, nyz] = self.nu;
        1.0 - nxy * nxy * ey / ex - nxz * nxz * ez / ex - nyz * nyz * ez / ey - 2.0 * nxy * nxz * nyz * ez / ex
    }

    /// The 6x6 elasticity matrix (Pa) in the fiber frame, order `[xx, yy, xy, zz, xz, yz]`.
    pub fn stiffness_matrix(&self) -> [[f64; 6]; 6] {
        let [ex, ey, ez] = self.e;
        let [nxy, nxz, nyz] = self.nu;
        let d = self.delta();
        let c11 = ex * (1.0 - nyz * nyz * ez / ey) / d;
        let c22 = ey * (1.0 - nxz * nxz * ez / ex) / d;
        let c33 = ez * (1.0 - nxy * nxy * ey / ex) / d;
        let c12 = ey * (nxy + nxz * nyz * ez / ey) / d;
        let c13 = ez * (nxz + nyz * nxy) / d;
        let c23 = ez * (nyz + nxz * nxy * ey / ex) / d;
        let mut c = [[0.0; 6]; 6];
        c[0][0] = c11;
        c[1][1] = c22;
        c[3][3] = c33;
        c[0][1] = c12;
        c[1][0] = c12;
        c[0][3] = c13;
        c[3][0] = c13;
        c[1][3] = c23;
        c[3][1] = c23;
        c[2][2] = self.g[0];
        c[4][4] = self.g[1];
        c[5][5] = self.g[2];
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    #[test]
    fn isotropic_check_values() {
        let c = Material::isotropic(2.1e8, 0.3, 500.0).stiffness_matrix();
        assert!(rel(c[0][0], 2.826923e8) < 1e-6, "{}", c[0][0]);
        assert!(rel(c[0][1], 1.211538e8) < 1e-6);
        assert!(rel(c[2][2], 8.076923e7) < 1e-6);
        assert!(rel(c[3][3], 2.826923e8) < 1e-6);
        assert!(rel(c[4][4], 8.076923e7) < 1e-6);
    }

    #[test]
    fn orthotropic_check_values() {
        let m = Material { e: [2e8, 1e8, 1e8], nu: [0.3; 3], g: [3.84615e7; 3], rho: 500.0 };
        let c = m.stiffness_matrix();
        assert!(rel(c[0][0], 2.295082e8) < 1e-6, "{}", c[0][0]);
        assert!(rel(c[1][1], 1.204288e8) < 1e-6, "{}", c[1][1]);
        assert!(rel(c[3][3], 1.204288e8) < 1e-6);
        assert!(rel(c[0][1], 4.918033e7) < 1e-6);
        assert!(rel(c[0][3], 4.918033e7) < 1e-6);
        assert!(rel(c[1][3], 4.350567e7) < 1e-6, "{}", c[1][3]);
    }

    #[test]
    fn refuses_incompressible_and_negative() {
        assert!(Material::isotropic(1e6, 0.5, 1.0).validate().is_err());
        assert!(Material::isotropic(1e6, 0.499, 1.0).validate().is_ok());
        assert!(Material::isotropic(-1e6, 0.3, 1.0).validate().is_err());
        assert!(Material::isotropic(1e6, 0.3, 0.0).validate().is_err());
    }
}
