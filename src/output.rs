//! Named outputs of a simulation (node positions, displacements, velocities, gradients,
//! reactions of constraints, energies). The CLI writes them as CSV (the tools crate).

use crate::math::*;
use crate::model::{PlyTarget, Quantity};
use crate::results::Face;
use crate::simulation::Simulation;

impl Simulation {
    /// Current value of output `i` (SI units: m, m/s, N, N m, J).
    pub fn output(&self, i: usize) -> f64 {
        let o = &self.model.outputs[i];
        let s = &self.state;
        let c = o.component;
        match o.quantity {
            Quantity::Position => s.x[6 * o.target + c],
            Quantity::Displacement => s.x[6 * o.target + c] - self.model.mesh.positions[o.target][c],
            Quantity::Velocity => s.v[6 * o.target + c],
            Quantity::Gradient => s.x[6 * o.target + 3 + c],
            Quantity::ReactionForce => {
                let k = &self.model.constraints[o.target];
                k.nodes.iter().map(|&n| self.node_reaction(o.target, n).0[c]).sum()
            }
            Quantity::ReactionMoment => {
                let k = &self.model.constraints[o.target];
                let mut center = k.center;
                if let Some((p, _)) = self.model.motion_at(o.target, s.t, &s.inputs_prev) {
                    center = add(&center, &p);
                }
                let mut mom = [0.0; 3];
                for &n in &k.nodes {
                    let x = [s.x[6 * n], s.x[6 * n + 1], s.x[6 * n + 2]];
                    let d = [s.x[6 * n + 3], s.x[6 * n + 4], s.x[6 * n + 5]];
                    let (rf, rd) = self.node_reaction(o.target, n);
                    mom = add(&mom, &add(&cross(&sub(&x, &center), &rf), &cross(&d, &rd)));
                }
                mom[c]
            }
            Quantity::KineticEnergy => self.asm.kinetic_energy(&self.model, &s.v),
            Quantity::StrainEnergy => s.strain_energy,
            Quantity::PlyStrain | Quantity::PlyStress | Quantity::VonMises | Quantity::EnergyDensity => {
                self.ply_output(o.quantity, o.ply.as_ref(), c)
            }
        }
    }

    /// The reaction of constraint `ci` on node `n`: on its position (N) and gradient (N m)
    /// coordinates. Where symmetry planes hold a node, its reaction r splits uniquely into
    /// the planes' normal forces and the held coordinates' components (`Model::plane_shares`):
    /// a plane reports its own, a `fix` the rest.
    fn node_reaction(&self, ci: usize, n: usize) -> (V3, V3) {
        let r = &self.state.reactions;
        let k = &self.model.constraints[ci];
        let mut out = [[0.0; 3]; 2];
        for (kind, o) in out.iter_mut().enumerate() {
            let b = 6 * n + 3 * kind;
            let rv = [r[b], r[b + 1], r[b + 2]];
            let shares = self.model.shares_of(n, kind);
            *o = match k.normal {
                Some(_) => shares
                    .iter()
                    .filter(|s| s.constraint == ci)
                    .fold([0.0; 3], |acc, s| add(&acc, &scale(&s.n, dot(&s.w, &rv)))),
                None => shares.iter().fold(rv, |acc, s| sub(&acc, &scale(&s.n, dot(&s.w, &rv)))),
            };
        }
        (out[0], out[1])
    }

    /// The largest value of a ply quantity over its elements (NaN for a state the recovery
    /// cannot evaluate: reported as a non-finite output).
    fn ply_output(&self, q: Quantity, target: Option<&PlyTarget>, c: usize) -> f64 {
        let Some(t) = target else { return f64::NAN };
        let face = if t.top { Face::Top } else { Face::Bottom };
        let mut best = f64::NEG_INFINITY;
        for &e in &t.elements {
            let Some(r) = self.ply_state(e, t.layer, face) else { return f64::NAN };
            let v = match q {
                Quantity::PlyStrain => r.strain[c],
                Quantity::PlyStress => r.stress[c],
                Quantity::VonMises => r.von_mises(),
                _ => r.energy_density,
            };
            best = best.max(v);
        }
        best
    }

    /// Index of the first output that is not finite, if any (no allocation: the FMU checks it
    /// after every step and before accepting a restored state).
    pub fn nonfinite_output(&self) -> Option<usize> {
        (0..self.model.outputs.len()).find(|&k| !self.output(k).is_finite())
    }

    /// All outputs in the scene's order.
    pub fn outputs(&self) -> Vec<f64> {
        (0..self.model.outputs.len()).map(|i| self.output(i)).collect()
    }
}
