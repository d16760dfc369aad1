//! The model: everything the solver needs, built once from a validated scene — reference
//! element data, the DOF map (free / fixed / prescribed), loads, constraints, outputs and the
//! analysis settings — in solver-side types ([`settings`], [`Profile`]). The scene's serde types
//! stop at [`build`].

mod build;
mod footprint;
mod held;
mod interface;
mod profile;
pub mod settings;
mod symmetry;

pub use interface::Interface;
pub use profile::Profile;
pub use settings::{Analysis, DynamicSettings, ErrorControl, HhtSettings, Quantity, StaticSettings};

use crate::element::ElementRef;
use crate::math::*;
use crate::memory::{AllocError, Counts, Estimate, Limit, MemoryError};
use crate::mesh::Mesh;
use crate::scene::SceneError;
use crate::section::Section;

/// Errors building a model from a scene.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelError {
    /// A scene value refused (the field is named).
    Scene(SceneError),
    /// The model does not fit in the memory limit.
    Memory(MemoryError),
}

impl std::fmt::Display for ModelError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ModelError::Scene(e) => write!(f, "{e}"),
            ModelError::Memory(e) => write!(f, "{e}"),
        }
    }
}
impl std::error::Error for ModelError {}
impl From<SceneError> for ModelError {
    fn from(e: SceneError) -> Self {
        ModelError::Scene(e)
    }
}
impl From<MemoryError> for ModelError {
    fn from(e: MemoryError) -> Self {
        ModelError::Memory(e)
    }
}
impl From<AllocError> for ModelError {
    fn from(e: AllocError) -> Self {
        ModelError::Memory(MemoryError::Alloc(e))
    }
}

/// What a global coordinate is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dof {
    /// An unknown, with its index in the reduced system.
    Free(usize),
    /// Held at its reference value.
    Fixed,
    /// Moved by prescribed motion number `k`.
    Prescribed(usize),
    /// Eliminated by a linear constraint of its node (a symmetry plane): follows the free
    /// coordinates of its link number `k` ([`Link`]).
    Linked(usize),
}

/// A coordinate eliminated by an oblique symmetry plane: `x[coord] = offset + sum w x[m]` over
/// its masters `(m, w)`, free coordinates of the same node and kind (position or gradient).
#[derive(Clone, Debug, PartialEq)]
pub struct Link {
    pub coord: usize,
    /// m (position) or 1 (gradient).
    pub offset: f64,
    /// Global master coordinates and their weights; the first `count` are used.
    pub masters: [(usize, f64); 2],
    pub count: usize,
}

impl Link {
    /// The masters in use.
    pub fn masters(&self) -> &[(usize, f64)] {
        &self.masters[..self.count]
    }
}

/// A symmetry plane's share of the reaction of one node triple: multiplier `w . r` (r the
/// triple's reaction), reaction `(w . r) n`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneShare {
    pub node: usize,
    /// 0: position, 1: gradient.
    pub kind: usize,
    /// The constraint (index in `Model::constraints`).
    pub constraint: usize,
    pub w: V3,
    /// The plane's unit normal.
    pub n: V3,
}

/// One constraint equation `a . (v - v0) = 0` on a node's position (`kind` 0) or gradient
/// (`kind` 1) triple `v`: what the rigid-body check sees of the constraints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeldRow {
    pub node: usize,
    pub kind: usize,
    pub a: V3,
}

/// A constraint on a node set.
#[derive(Clone, Debug)]
pub struct Constraint {
    pub name: String,
    pub nodes: Vec<usize>,
    /// Global coordinates it holds.
    pub dofs: Vec<usize>,
    pub motion: Option<Motion>,
    /// Reference point for reaction moments (m).
    pub center: V3,
    /// The unit normal of a symmetry plane (its reactions are the normal components).
    pub normal: Option<V3>,
}

/// A prescribed rigid motion: x = c + p(t) + R(t)(X - c), D = R(t) D0.
#[derive(Clone, Debug)]
pub struct Motion {
    pub translation: [Profile; 3],
    pub axis: V3,
    pub angle: Profile,
    /// Inputs added to the translation (m) and to the angle (rad).
    pub translation_inputs: [Option<usize>; 3],
    pub angle_input: Option<usize>,
}

/// What an input drives (sets its unit in the FMU).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputKind {
    /// N
    Force,
    /// N m
    Moment,
    /// m
    Translation,
    /// rad
    Angle,
}

/// A load.
#[derive(Clone, Debug)]
pub enum Load {
    /// Force (N) on the position of each node.
    NodalForce { nodes: Vec<usize>, force: V3, profile: Profile, inputs: [Option<usize>; 3] },
    /// Couple (N m) on each node, acting on its gradient: f_D = (M x D)/|D|^2.
    NodalMoment { nodes: Vec<usize>, moment: V3, profile: Profile, inputs: [Option<usize>; 3] },
    /// Dead nodal forces (N) from an edge line load.
    Nodal { forces: Vec<(usize, V3)>, profile: Profile },
    /// Follower pressure (Pa) on elements.
    Pressure { elements: Vec<usize>, pressure: f64, profile: Profile },
}

/// A spring/damper from a node's position to a ground point.
#[derive(Clone, Debug)]
pub struct Spring {
    pub node: usize,
    pub k: V3,
    pub c: V3,
    pub anchor: V3,
}

/// A named output.
#[derive(Clone, Debug)]
pub struct Output {
    pub name: String,
    pub quantity: Quantity,
    /// Node (node quantities) or constraint index (reactions).
    pub target: usize,
    pub component: usize,
    /// Ply quantities: the elements (the largest value over them), the ply and its face.
    pub ply: Option<PlyTarget>,
}

/// Where a ply output reads: element centres, a ply, its top (else bottom) face.
#[derive(Clone, Debug, PartialEq)]
pub struct PlyTarget {
    pub elements: Vec<usize>,
    pub layer: usize,
    pub top: bool,
}

/// A model built from a scene.
#[derive(Clone, Debug)]
pub struct Model {
    pub mesh: Mesh,
    pub section: Section,
    pub elements: Vec<ElementRef>,
    pub dofs: Vec<Dof>,
    /// Global index of each free coordinate.
    pub free: Vec<usize>,
    /// The coordinates eliminated by oblique symmetry planes ([`Dof::Linked`]).
    pub links: Vec<Link>,
    /// The symmetry planes' shares of the reactions, sorted by (node, kind).
    pub plane_shares: Vec<PlaneShare>,
    pub constraints: Vec<Constraint>,
    pub loads: Vec<Load>,
    /// Extra lumped mass on each node's position (kg).
    pub point_mass: Vec<f64>,
    pub springs: Vec<Spring>,
    pub gravity: V3,
    pub outputs: Vec<Output>,
    /// FMU input names (their values live in the simulation state).
    pub inputs: Vec<String>,
    /// What each input drives.
    pub input_kinds: Vec<InputKind>,
    pub analysis: Analysis,
    /// Total mass (kg), elements and point masses (checked by the tests).
    #[cfg_attr(not(feature = "internals"), allow(dead_code))]
    pub total_mass: f64,
    /// Threads for element evaluation.
    pub threads: usize,
    /// How unsymmetric Newton matrices are solved.
    pub unsymmetric: crate::linsolve::Unsymmetric,
    /// The results files show reactions: every converged step books its forces.
    pub reactions_wanted: bool,
    /// The memory the simulation may use (bytes), fixed when the model is built.
    pub memory_limit: Limit,
    /// The counts the memory estimates are made of.
    pub counts: Counts,
}

impl Model {
    /// The memory estimate made before the model was built (the factorization by its lower
    /// bound; `Simulation::memory_estimate` has the fill).
    pub fn memory_estimate(&self) -> Estimate {
        Estimate::before_build(&self.counts)
    }

    /// Number of coordinates, 6 per node (free and constrained).
    pub fn ndof(&self) -> usize {
        self.dofs.len()
    }

    /// Global coordinate vector of the reference configuration.
    pub fn reference_state(&self) -> Vec<f64> {
        let mut x = vec![0.0; self.ndof()];
        for n in 0..self.mesh.num_nodes() {
            x[6 * n..6 * n + 3].copy_from_slice(&self.mesh.positions[n]);
            x[6 * n + 3..6 * n + 6].copy_from_slice(&self.mesh.gradients[n]);
        }
        x
    }

    /// Translation (m) and angle (rad) of prescribed motion `k` at time `t` with input values
    /// `inputs`.
    pub fn motion_at(&self, k: usize, t: f64, inputs: &[f64]) -> Option<(V3, f64)> {
        let m = self.constraints[k].motion.as_ref()?;
        let mut p = [m.translation[0].value(t), m.translation[1].value(t), m.translation[2].value(t)];
        for d in 0..3 {
            if let Some(i) = m.translation_inputs[d] {
                p[d] += inputs[i];
            }
        }
        let angle = m.angle.value(t) + m.angle_input.map(|i| inputs[i]).unwrap_or(0.0);
        Some((p, angle))
    }

    /// The shares of the symmetry planes in the reaction of node `n`'s triple `kind`.
    pub fn shares_of(&self, n: usize, kind: usize) -> &[PlaneShare] {
        let s = &self.plane_shares;
        let lo = s.partition_point(|p| (p.node, p.kind) < (n, kind));
        let hi = s.partition_point(|p| (p.node, p.kind) <= (n, kind));
        &s[lo..hi]
    }

    /// Sets every linked coordinate from its masters (after the free ones changed).
    pub fn update_links(&self, x: &mut [f64]) {
        for l in &self.links {
            x[l.coord] = l.offset + l.masters().iter().map(|&(m, w)| w * x[m]).sum::<f64>();
        }
    }

    /// Adds the linked coordinates' entries of a vector over all coordinates, `r(g)`, to the
    /// reduced vector `out` (the transpose of the elimination: `out_m += w r(coord)`).
    pub fn reduce_links(&self, r: impl Fn(usize) -> f64, out: &mut [f64]) {
        for l in &self.links {
            let rs = r(l.coord);
            for &(m, w) in l.masters() {
                if let Dof::Free(i) = self.dofs[m] {
                    out[i] += w * rs;
                }
            }
        }
    }

    /// Prescribed values of the coordinates of constraint `k` at time `t` (written into `x`).
    pub fn apply_motion(&self, k: usize, t: f64, inputs: &[f64], x: &mut [f64]) {
        let c = &self.constraints[k];
        let Some((p, angle)) = self.motion_at(k, t, inputs) else { return };
        let m = c.motion.as_ref().unwrap();
        let rot = rotation_axis_angle(&m.axis, angle);
        for &g in &c.dofs {
            let n = g / 6;
            let d = g % 6;
            let val = if d < 3 {
                let arm = sub(&self.mesh.positions[n], &c.center);
                add(&add(&c.center, &p), &matvec(&rot, &arm))[d]
            } else {
                matvec(&rot, &self.mesh.gradients[n])[d - 3]
            };
            x[g] = val;
        }
    }
}
