//! Strain and stress recovery: the Green-Lagrange strain, the 2nd Piola-Kirchhoff stress and
//! the strain energy density at any point of a ply, in the ply's fibre frame, from an element's
//! nodal vectors. The same strains as the force kernel (ANS interpolation, EAS enhancement
//! solved per layer), computed separately so that the hot kernel stays as it is.
//!
//! The recovered state is the elastic one: with Kelvin-Voigt damping the kernel's stress also
//! holds `C alpha_d dE/dt`, which is not part of the recovered stress, and the EAS parameters
//! are solved from the elastic strains.

use super::reference::{strain, AnsSamples, ElementRef, Frames, GeometryError, PlyFrame, PointRef, PointTransforms};
use crate::math::*;
use crate::section::Section;

/// A point of a ply: the layer and the element's coordinates (xi, eta in [-1, 1], zeta in
/// [-1, 1] over the whole laminate, -1 at the face opposite D).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlyPoint {
    pub layer: usize,
    pub xi: f64,
    pub eta: f64,
    pub zeta: f64,
}

/// Which face of a ply.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Face {
    /// The face towards zeta = -1.
    Bottom,
    /// The face towards zeta = +1.
    Top,
}

/// Strain, stress and energy density at a point, in the ply's fibre frame (1 along the fibre,
/// 2 across it in the shell's plane, 3 the shell normal), component order
/// `[11, 22, 12, 33, 13, 23]` with engineering shears (`gamma_12 = 2 E_12`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Recovered {
    /// Green-Lagrange strain (1).
    pub strain: [f64; 6],
    /// 2nd Piola-Kirchhoff stress (Pa).
    pub stress: [f64; 6],
    /// Strain energy per unit reference volume, `E . S / 2` (J/m^3).
    pub energy_density: f64,
}

impl Recovered {
    /// The von Mises equivalent of the stress (Pa): meaningful for isotropic plies.
    pub fn von_mises(&self) -> f64 {
        let [s11, s22, s12, s33, s13, s23] = self.stress;
        let d = (s11 - s22).powi(2) + (s22 - s33).powi(2) + (s33 - s11).powi(2);
        (0.5 * d + 3.0 * (s12 * s12 + s13 * s13 + s23 * s23)).sqrt()
    }
}

/// The element-level part of a recovery: displacements, ANS samples and the EAS parameters of
/// every layer for one deformed state.
pub struct Recovery<'a> {
    er: &'a ElementRef,
    section: &'a Section,
    u: [V3; 8],
    samples: Option<AnsSamples>,
    alpha: Vec<[f64; 5]>,
}

impl<'a> Recovery<'a> {
    /// Prepares the recovery of element `er` (of laminate `section`) at nodal vectors `q`
    /// (positions m, gradients 1, node-major as the element vector).
    pub fn new(er: &'a ElementRef, section: &'a Section, q: &[V3; 8]) -> Recovery<'a> {
        let mut u = [[0.0; 3]; 8];
        for j in 0..8 {
            u[j] = sub(&q[j], &er.q0[j]);
        }
        let samples = er.remedies.ans.then(|| {
            let fu = Frames::new(&u, &er.ans_t);
            AnsSamples::new(&er.q0, &u, &er.frames0, &fu, er.thickness)
        });
        let mut rec = Recovery { er, section, u, samples, alpha: vec![[0.0; 5]; er.layers] };
        if er.remedies.eas {
            for l in 0..er.layers {
                rec.alpha[l] = rec.eas_parameters(l);
            }
        }
        rec
    }

    /// The EAS parameters of layer `l`: the exact solution of `h0 + K_aa alpha = 0` over the
    /// layer's quadrature points, as in the kernel (elastic strains only).
    fn eas_parameters(&self, l: usize) -> [f64; 5] {
        let npl = self.er.points_per_layer;
        let mut h0 = [0.0; 5];
        for pt in &self.er.points[l * npl..(l + 1) * npl] {
            let (_, eps) = strain(&self.u, pt, self.samples.as_ref());
            for a in 0..5 {
                h0[a] += pt.w * (0..6).map(|k| pt.cg_par[k][a] * eps[k]).sum::<f64>();
            }
        }
        let kinv = &self.er.eas_inv[l];
        std::array::from_fn(|a| -(0..5).map(|b| kinv[a][b] * h0[b]).sum::<f64>())
    }

    /// The EAS parameters of each layer (for checks against the kernel's).
    #[cfg(test)]
    pub fn alpha(&self) -> &[[f64; 5]] {
        &self.alpha
    }

    /// Strain, stress and energy density at `p`. An error only where the reference geometry
    /// is degenerate at that point (never at the points of a valid element's interior).
    pub fn at(&self, p: PlyPoint) -> Result<Recovered, GeometryError> {
        let layer = &self.section.layers[p.layer];
        let ply = PlyFrame::new(&self.er.q0, self.er.thickness, layer)?;
        let PointTransforms { j, s, t, g, .. } =
            ply.transforms(&self.er.q0, self.er.thickness, (p.xi, p.eta, p.zeta))?;
        let geometry = PointRef {
            s,
            w: 0.0,
            c_par: [[0.0; 6]; 6],
            cg_par: [[0.0; 5]; 6],
            gcg: [[0.0; 5]; 5],
            r0: j,
            sv: super::shape::values(p.xi, p.eta),
            aw: super::reference::ans_weights(p.xi, p.eta),
            zeta: p.zeta,
        };
        let (_, eps) = strain(&self.u, &geometry, self.samples.as_ref());
        let al = &self.alpha[p.layer];
        let strain: [f64; 6] = std::array::from_fn(|a| {
            (0..6).map(|k| t[a][k] * eps[k]).sum::<f64>() + (0..5).map(|b| g[a][b] * al[b]).sum::<f64>()
        });
        let c = &ply.cmat;
        let stress: [f64; 6] = std::array::from_fn(|a| (0..6).map(|k| c[a][k] * strain[k]).sum());
        let energy_density = 0.5 * (0..6).map(|k| strain[k] * stress[k]).sum::<f64>();
        Ok(Recovered { strain, stress, energy_density })
    }

    /// The point at the element's centre (xi = eta = 0) on face `face` of ply `layer`.
    pub fn face_point(&self, layer: usize, face: Face) -> PlyPoint {
        let (z0, z1) = self.section.zeta_ranges()[layer];
        let zeta = match face {
            Face::Bottom => z0,
            Face::Top => z1,
        };
        PlyPoint { layer, xi: 0.0, eta: 0.0, zeta }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::shape::gauss;
    use crate::element::tests::curved_element;
    use crate::element::{evaluate, ElementOutput, EvalRequest, Quadrature, Remedies, Workspace};
    use crate::material::Material;
    use crate::section::Layer;

    fn laminate() -> Section {
        let m = Material { e: [2e8, 1e8, 1e8], nu: [0.3; 3], g: [3.84615e7; 3], rho: 500.0 };
        Section {
            layers: vec![
                Layer { material: m.clone(), thickness: 0.005, angle: 20f64.to_radians() },
                Layer { material: Material::isotropic(1e8, 0.3, 500.0), thickness: 0.003, angle: 0.0 },
                Layer { material: m, thickness: 0.004, angle: -35f64.to_radians() },
            ],
            damping: 0.0,
        }
    }

    /// A large deformation of the element: a rotation, a stretch and a nodal perturbation.
    fn deformed(q0: &[V3; 8]) -> [V3; 8] {
        let rot = rotation_axis_angle(&[0.3, -0.5, 0.8], 0.7);
        std::array::from_fn(|j| {
            let p = [0.011 * (j as f64 + 1.0).sin(), 0.007 * (2.0 * j as f64).cos(), 0.013 * (0.5 * j as f64).sin()];
            let v = add(&q0[j], &p);
            if j % 2 == 0 {
                add(&matvec(&rot, &v), &[0.1, -0.2, 0.3])
            } else {
                matvec(&rot, &scale(&v, 1.02))
            }
        })
    }

    fn kernel(er: &ElementRef, q: &[V3; 8]) -> (f64, Vec<[f64; 5]>) {
        let mut ws = Workspace::new(er.points.len());
        let mut alpha = vec![[0.0; 5]; er.layers];
        let mut out = ElementOutput::default();
        let req =
            EvalRequest { q, qd: &[[0.0; 3]; 8], ck: 1.0, cd: 0.0, want_tangent: false, symmetric: false, next: None };
        evaluate(er, &req, &mut ws, &mut alpha, &mut out).unwrap();
        (out.energy, alpha)
    }

    /// The energy density integrated with the kernel's quadrature equals the kernel's strain
    /// energy, and the EAS parameters are the kernel's: with and without ANS/EAS.
    #[test]
    fn integrated_energy_density_is_the_kernel_energy() {
        let q0 = curved_element();
        let section = laminate();
        let quad = Quadrature::default();
        for remedies in [Remedies::default(), Remedies { ans: false, eas: false }, Remedies { ans: true, eas: false }] {
            let er = ElementRef::new(&q0, &section, quad, remedies).unwrap();
            let q = deformed(&q0);
            let (energy, alpha) = kernel(&er, &q);
            let rec = Recovery::new(&er, &section, &q);
            for (a, b) in rec.alpha().iter().flatten().zip(alpha.iter().flatten()) {
                assert!((a - b).abs() <= 1e-9 * b.abs().max(1e-6), "alpha {a} vs {b}");
            }
            let (gp, _) = gauss(quad.in_plane);
            let (tp, _) = gauss(quad.thickness);
            let zr = section.zeta_ranges();
            let mut sum = 0.0;
            let mut k = 0;
            for (l, &(z0, z1)) in zr.iter().enumerate() {
                for zl in tp {
                    let zeta = 0.5 * (z0 + z1) + 0.5 * (z1 - z0) * zl;
                    for eta in gp {
                        for xi in gp {
                            let r = rec.at(PlyPoint { layer: l, xi: *xi, eta: *eta, zeta }).unwrap();
                            sum += er.points[k].w * r.energy_density;
                            k += 1;
                        }
                    }
                }
            }
            assert!(energy > 1.0, "a strained state: {energy} J");
            assert!((sum - energy).abs() < 1e-10 * energy, "{remedies:?}: {sum} vs kernel {energy}");
        }
    }

    /// A rigid motion strains nothing: the recovered strains and stresses vanish.
    #[test]
    fn rigid_motion_is_strain_free() {
        let q0 = curved_element();
        let section = laminate();
        let er = ElementRef::new(&q0, &section, Quadrature::default(), Remedies::default()).unwrap();
        let rot = rotation_axis_angle(&[0.1, 0.9, -0.4], 1.1);
        let q: [V3; 8] = std::array::from_fn(|j| {
            let v = matvec(&rot, &q0[j]);
            if j % 2 == 0 {
                add(&v, &[1.0, 2.0, -3.0])
            } else {
                v
            }
        });
        let rec = Recovery::new(&er, &section, &q);
        for l in 0..3 {
            for face in [Face::Bottom, Face::Top] {
                let r = rec.at(rec.face_point(l, face)).unwrap();
                assert!(r.strain.iter().all(|e| e.abs() < 1e-12), "{:?}", r.strain);
                assert!(r.stress.iter().all(|s| s.abs() < 1e-3), "{:?}", r.stress);
            }
        }
    }

    /// Von Mises of uniaxial stress is the stress; of pure shear sqrt(3) times it.
    #[test]
    fn von_mises_of_simple_states() {
        let uni = Recovered { strain: [0.0; 6], stress: [5.0, 0.0, 0.0, 0.0, 0.0, 0.0], energy_density: 0.0 };
        assert!((uni.von_mises() - 5.0).abs() < 1e-12);
        let shear = Recovered { strain: [0.0; 6], stress: [0.0, 0.0, 2.0, 0.0, 0.0, 0.0], energy_density: 0.0 };
        assert!((shear.von_mises() - 2.0 * 3f64.sqrt()).abs() < 1e-12);
    }
}
