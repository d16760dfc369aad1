//! The scene: a JSON document (serde) describing what to model. Field-by-field reference with
//! units in `docs/scene.md`. Unknown fields are refused; values are checked by `validate` with
//! messages that name the field and the value.

pub mod mesh_file;
mod overrides;
pub mod results;
mod validate;

pub use overrides::apply_override;
pub use results::{ResultField, ResultsSpec};
pub use validate::SceneError;

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

fn zero3() -> [f64; 3] {
    [0.0; 3]
}
fn ex() -> [f64; 3] {
    [1.0, 0.0, 0.0]
}
fn ey() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}
fn yes() -> bool {
    true
}
fn two() -> usize {
    2
}
fn one_usize() -> usize {
    1
}

/// The whole scene.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Model name (the FMU's modelIdentifier derives from it).
    #[serde(default)]
    pub name: Option<String>,
    #[serde(default)]
    pub description: Option<String>,
    pub mesh: MeshSpec,
    /// Named materials.
    pub materials: BTreeMap<String, MaterialSpec>,
    /// The laminate, from the zeta = -1 face up.
    pub layers: Vec<LayerSpec>,
    /// Kelvin-Voigt structural damping coefficient alpha_d (s).
    #[serde(default)]
    pub structural_damping: f64,
    /// Gravity acceleration (m/s^2).
    #[serde(default = "zero3")]
    pub gravity: [f64; 3],
    #[serde(default)]
    pub element: ElementSpec,
    /// Named node sets.
    #[serde(default)]
    pub node_sets: BTreeMap<String, NodeSetSpec>,
    #[serde(default)]
    pub constraints: Vec<ConstraintSpec>,
    #[serde(default)]
    pub loads: Vec<LoadSpec>,
    #[serde(default)]
    pub point_masses: Vec<PointMassSpec>,
    #[serde(default)]
    pub springs: Vec<SpringSpec>,
    #[serde(default)]
    pub outputs: Vec<OutputSpec>,
    pub analysis: AnalysisSpec,
    /// Accuracy preset (`coarse`, `standard`, `fine`): fills the solver tolerances, static
    /// load steps and Jacobian policy that the scene leaves unset (see docs/study.md for the
    /// measured error and cost, and the mesh and step-size guidance that goes with each).
    #[serde(default)]
    pub fidelity: Option<Fidelity>,
    /// Threads for the element loop (1..=64; each gets 64 elements at least, so a mesh of
    /// fewer than 128 runs on one) and for the Cholesky factorization of systems of 10,000
    /// unknowns and more. An FMU stays on one thread unless the scene or its `threads`
    /// parameter asks for more; the element threads never outlive an evaluation, the
    /// factorization's are joined when the simulation is dropped.
    #[serde(default = "one_usize")]
    pub threads: usize,
    /// How unsymmetric Newton matrices (damping, follower loads) are solved: `krylov` (GMRES
    /// preconditioned by the Cholesky factorization of the symmetric part), `lu` (sparse LU),
    /// or `auto` (the default: LU below 1000 unknowns, Krylov above). All give the exact Newton
    /// direction; see docs/scene.md.
    #[serde(default)]
    pub unsymmetric_solver: UnsymmetricSolver,
    /// What an FMU built from this scene exposes (parameters, inputs).
    #[serde(default)]
    pub fmi: FmiSpec,
    /// Most memory the model may use (MiB); the memory available to the process rules when
    /// it is smaller or when this is not given. A model whose estimate exceeds the limit is
    /// refused before its large buffers are allocated.
    #[serde(default)]
    pub memory_limit: Option<f64>,
    /// VTK output (ParaView): nothing is written without it ([`results::ResultsSpec`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub results: Option<ResultsSpec>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum MeshSpec {
    Plate(PlateSpec),
    CylinderPanel(CylinderPanelSpec),
    Explicit(ExplicitMeshSpec),
    /// A Gmsh or Abaqus file, resolved into an explicit mesh by [`Scene::load`] (or
    /// [`mesh_file::resolve`]) before the scene is deserialized.
    File(mesh_file::MeshFileSpec),
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlateSpec {
    #[serde(default = "zero3")]
    pub origin: [f64; 3],
    #[serde(default = "ex")]
    pub x_axis: [f64; 3],
    #[serde(default = "ey")]
    pub y_axis: [f64; 3],
    pub length_x: f64,
    pub length_y: f64,
    pub nx: usize,
    pub ny: usize,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderPanelSpec {
    pub radius: f64,
    pub angle_deg: f64,
    pub length: f64,
    pub nx: usize,
    pub ny: usize,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExplicitMeshSpec {
    pub nodes: Vec<NodeSpec>,
    /// Four node ids per element (the node's `id`, or its position in `nodes` when no node has
    /// an id), counter-clockwise about D.
    pub elements: Vec<[usize; 4]>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeSpec {
    /// Optional node id (any non-negative integer, unique); elements and node sets then refer
    /// to nodes by id. Either every node has one or none has.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub id: Option<usize>,
    pub position: [f64; 3],
    pub gradient: [f64; 3],
}

impl ExplicitMeshSpec {
    /// The node index (position in `nodes`) of every node id, checked: ids are given for all
    /// nodes or for none, and are unique.
    pub fn node_ids(&self) -> Result<BTreeMap<usize, usize>, SceneError> {
        let given = self.nodes.iter().filter(|n| n.id.is_some()).count();
        let mut ids = BTreeMap::new();
        if given == 0 {
            ids.extend((0..self.nodes.len()).map(|i| (i, i)));
            return Ok(ids);
        }
        for (i, n) in self.nodes.iter().enumerate() {
            let Some(id) = n.id else {
                return Err(SceneError::new(
                    &format!("mesh.explicit.nodes.{i}.id"),
                    format!(
                        "missing: {given} of {} nodes have an `id`; give every node an id or none",
                        self.nodes.len()
                    ),
                ));
            };
            if let Some(first) = ids.insert(id, i) {
                return Err(SceneError::new(
                    &format!("mesh.explicit.nodes.{i}.id"),
                    format!("node id {id} is used twice (also by mesh.explicit.nodes.{first}); ids must be unique"),
                ));
            }
        }
        Ok(ids)
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum MaterialSpec {
    Isotropic {
        #[serde(rename = "E")]
        e: f64,
        nu: f64,
        rho: f64,
    },
    Orthotropic {
        #[serde(rename = "E")]
        e: [f64; 3],
        nu: [f64; 3],
        #[serde(rename = "G")]
        g: [f64; 3],
        rho: f64,
    },
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayerSpec {
    pub material: String,
    /// m
    pub thickness: f64,
    /// degrees, about the normal from the element's xi axis
    #[serde(default)]
    pub angle_deg: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElementSpec {
    #[serde(default = "two")]
    pub in_plane_points: usize,
    #[serde(default = "two")]
    pub thickness_points: usize,
    #[serde(default = "yes")]
    pub ans: bool,
    #[serde(default = "yes")]
    pub eas: bool,
}

impl Default for ElementSpec {
    fn default() -> Self {
        ElementSpec { in_plane_points: 2, thickness_points: 2, ans: true, eas: true }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum NodeSetSpec {
    /// Explicit node indices (node ids for an explicit mesh whose nodes have ids).
    Indices(Vec<usize>),
    /// All nodes inside an axis-aligned box (bounds inclusive, m).
    Box { min: [f64; 3], max: [f64; 3] },
    /// The single node nearest to a point (m).
    Nearest([f64; 3]),
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Eq, Copy)]
#[serde(rename_all = "snake_case")]
pub enum DofSelection {
    All,
    Position,
    Gradient,
}

fn dof_all() -> Dofs {
    Dofs::Named(DofSelection::All)
}

/// The coordinates a `fix` or `prescribed_motion` holds: a named group, or a list of the
/// node's coordinate names `x, y, z, Dx, Dy, Dz` (position and transverse gradient).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(untagged)]
pub enum Dofs {
    Named(DofSelection),
    List(Vec<String>),
}

/// The names of a node's six coordinates, in storage order.
pub const COORDINATE_NAMES: [&str; 6] = ["x", "y", "z", "Dx", "Dy", "Dz"];

impl Dofs {
    /// The node-local coordinate indices (0..6, ascending, no duplicates); the error names the
    /// list entry that is not a coordinate name or repeats one.
    pub fn indices(&self) -> Result<Vec<usize>, (usize, String)> {
        match self {
            Dofs::Named(DofSelection::All) => Ok((0..6).collect()),
            Dofs::Named(DofSelection::Position) => Ok((0..3).collect()),
            Dofs::Named(DofSelection::Gradient) => Ok((3..6).collect()),
            Dofs::List(v) => {
                let mut out = Vec::with_capacity(v.len());
                for (k, name) in v.iter().enumerate() {
                    let Some(d) = COORDINATE_NAMES.iter().position(|c| c == name) else {
                        return Err((k, format!("'{name}' is not a coordinate name (x, y, z, Dx, Dy, Dz)")));
                    };
                    if out.contains(&d) {
                        return Err((k, format!("coordinate '{name}' is listed twice")));
                    }
                    out.push(d);
                }
                if out.is_empty() {
                    return Err((0, "the list names no coordinate".into()));
                }
                out.sort_unstable();
                Ok(out)
            }
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
#[allow(clippy::large_enum_variant)] // parsed once per scene; boxing would only complicate serde
pub enum ConstraintSpec {
    /// Fixes coordinates of a node set at their reference values.
    Fix {
        #[serde(default)]
        name: Option<String>,
        set: String,
        #[serde(default = "dof_all")]
        dofs: Dofs,
    },
    /// Rigid motion of a node set: x = c + p(t) + R(t) (X - c), D = R(t) D0.
    PrescribedMotion {
        #[serde(default)]
        name: Option<String>,
        set: String,
        #[serde(default = "dof_all")]
        dofs: Dofs,
        /// Rotation centre c (m); default: centroid of the set.
        #[serde(default)]
        center: Option<[f64; 3]>,
        /// Translation p(t) components (m), each a profile; default zero.
        #[serde(default)]
        translation: Option<[Profile; 3]>,
        /// Fixed rotation axis (any length).
        #[serde(default = "ex")]
        rotation_axis: [f64; 3],
        /// Rotation angle (rad) as a profile; default zero.
        #[serde(default)]
        angle: Option<Profile>,
        /// FMU input names added to the translation components (m): [x, y, z], any may be null.
        /// Inputs are interpolated linearly across each communication step.
        #[serde(default)]
        translation_inputs: Option<[Option<String>; 3]>,
        /// FMU input name added to the rotation angle (rad).
        #[serde(default)]
        angle_input: Option<String>,
    },
    /// A symmetry plane through `point` with normal `normal` (any direction, normalized):
    /// holds n . (x - X) = 0 and n . D = n . D0 on its nodes, exactly (the constrained
    /// combination is eliminated).
    Symmetry {
        #[serde(default)]
        name: Option<String>,
        /// The nodes on the plane; default: every node within `tolerance` of the plane.
        #[serde(default)]
        set: Option<String>,
        /// A point of the plane (m).
        point: [f64; 3],
        /// The plane's normal (any non-zero length; normalized).
        normal: [f64; 3],
        /// Distance from the plane (m) within which a node is on it; default 1e-6 of the
        /// mesh's extent.
        #[serde(default)]
        tolerance: Option<f64>,
    },
}

impl ConstraintSpec {
    /// The constraint's name: its `name`, else its node set, else `symmetry.<i>` (`i` its
    /// index in `constraints`).
    pub fn display_name(&self, i: usize) -> String {
        match self {
            ConstraintSpec::Fix { name, set, .. } | ConstraintSpec::PrescribedMotion { name, set, .. } => {
                name.clone().unwrap_or_else(|| set.clone())
            }
            ConstraintSpec::Symmetry { name, set, .. } => {
                name.clone().or_else(|| set.clone()).unwrap_or_else(|| format!("symmetry.{i}"))
            }
        }
    }
}

/// A scalar function of time: `constant` (value), `step` (0 before t0, value after), `ramp`
/// (0 before t0, linear to value at t1), `table` (piecewise linear in [t, v] rows, held constant
/// outside), `sine` (amplitude sin(2 pi f t + phase)).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum Profile {
    Constant(f64),
    Step {
        t0: f64,
        #[serde(default = "one")]
        value: f64,
    },
    Ramp {
        t0: f64,
        t1: f64,
        #[serde(default = "one")]
        value: f64,
    },
    Table(Vec<[f64; 2]>),
    Sine {
        amplitude: f64,
        frequency: f64,
        #[serde(default)]
        phase: f64,
    },
}

fn one() -> f64 {
    1.0
}

impl Default for Profile {
    fn default() -> Self {
        Profile::Constant(1.0)
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum LoadSpec {
    /// A force (N) on every node of the set, times the profile.
    NodalForce {
        set: String,
        force: [f64; 3],
        #[serde(default)]
        profile: Profile,
        /// FMU input names added to the force components (N): [fx, fy, fz], any may be null.
        #[serde(default)]
        inputs: Option<[Option<String>; 3]>,
    },
    /// A couple (N m) on every node of the set, acting on the gradient coordinates.
    NodalMoment {
        set: String,
        moment: [f64; 3],
        #[serde(default)]
        profile: Profile,
        #[serde(default)]
        inputs: Option<[Option<String>; 3]>,
    },
    /// A uniform line load (N/m, fixed direction) on the element edges whose two nodes are both
    /// in the set, as consistent nodal forces.
    EdgeLoad {
        set: String,
        force_per_length: [f64; 3],
        #[serde(default)]
        profile: Profile,
    },
    /// Surface pressure (Pa) along the current normal (follower load) on all elements, or on
    /// the listed ones; positive along +D.
    Pressure {
        pressure: f64,
        #[serde(default)]
        elements: Option<Vec<usize>>,
        #[serde(default)]
        profile: Profile,
    },
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointMassSpec {
    pub set: String,
    /// kg on each node of the set
    pub mass: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpringSpec {
    pub set: String,
    /// N/m per axis
    pub stiffness: [f64; 3],
    /// N s/m per axis
    #[serde(default = "zero3")]
    pub damping: [f64; 3],
    /// Ground point (m); default: the node's reference position.
    #[serde(default)]
    pub anchor: Option<[f64; 3]>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Eq, Copy)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    Position,
    Displacement,
    Velocity,
    Gradient,
    ReactionForce,
    ReactionMoment,
    KineticEnergy,
    StrainEnergy,
    /// Green-Lagrange strain of a ply in its fibre frame (component `11` ... `23`).
    PlyStrain,
    /// 2nd Piola-Kirchhoff stress of a ply in its fibre frame (Pa).
    PlyStress,
    /// Von Mises equivalent of a ply's stress (Pa).
    VonMises,
    /// Strain energy density of a ply (J/m^3).
    EnergyDensity,
}

/// Which face of a ply a ply output reads.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum PlyFace {
    /// Towards zeta = -1.
    #[default]
    Bottom,
    /// Towards zeta = +1.
    Top,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    pub name: String,
    pub quantity: Quantity,
    /// Node set (node quantities: its first node... must hold exactly one node).
    #[serde(default)]
    pub set: Option<String>,
    /// Constraint name (reaction quantities).
    #[serde(default)]
    pub constraint: Option<String>,
    /// x, y or z (vector quantities); 11, 22, 12, 33, 13 or 23 (ply strain and stress).
    #[serde(default)]
    pub component: Option<String>,
    /// Elements (indices in mesh order) of a ply quantity: its value at the element's centre,
    /// the largest over the list.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elements: Option<Vec<usize>>,
    /// The ply (index in `layers`) of a ply quantity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ply: Option<usize>,
    /// The ply's face of a ply quantity (default bottom).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub face: Option<PlyFace>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum AnalysisSpec {
    Dynamic(DynamicSpec),
    Static(StaticSpec),
    Modal(ModalSpec),
}

fn def_modes() -> usize {
    6
}
fn def_modal_tol() -> f64 {
    1e-10
}
fn def_modal_maxit() -> usize {
    500
}

/// A modal analysis: the lowest natural frequencies and mode shapes (docs/scene.md).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModalSpec {
    /// Number of modes (1..=1000).
    #[serde(default = "def_modes")]
    pub modes: usize,
    /// Shift frequency (Hz, >= 0): the modes nearest it are found; default: from the lowest.
    #[serde(default)]
    pub shift: Option<f64>,
    /// The static solve of the scene's loads whose converged state the modes are taken about
    /// (stress stiffening); default: about the reference state, loads ignored.
    #[serde(default)]
    pub preload: Option<StaticSpec>,
    /// Relative change of the frequencies squared at convergence.
    #[serde(default = "def_modal_tol")]
    pub tolerance: f64,
    #[serde(default = "def_modal_maxit")]
    pub max_iterations: usize,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DynamicSpec {
    /// End time (s).
    pub t_end: f64,
    /// Internal step size (s).
    pub dt: f64,
    /// Time between CSV rows (s); default every step.
    #[serde(default)]
    pub output_interval: Option<f64>,
    #[serde(default)]
    pub integrator: IntegratorSpec,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Eq, Copy)]
#[serde(rename_all = "snake_case")]
pub enum JacobianUpdate {
    /// Full Newton: the matrix is rebuilt and refactored every iteration.
    EveryIteration,
    /// Modified Newton: once per step (Chrono's HHT).
    OncePerStep,
    /// Modified Newton across steps: the factorized matrix is kept until the step size
    /// changes, a step needs more than `reuse_iterations` iterations, or Newton fails with it
    /// (then the step is retried with a fresh matrix before any cut-back).
    Reuse,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Eq, Copy)]
#[serde(rename_all = "snake_case")]
pub enum InitialAcceleration {
    /// a0 = 0 (what Chrono does).
    Zero,
    /// a0 from M a0 = f_ext(0) - f_int(x0, v0).
    Consistent,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Eq, Copy)]
#[serde(rename_all = "snake_case")]
pub enum TangentKind {
    /// The exact derivative (unsymmetric with damping or follower loads: GMRES on the
    /// symmetric part's Cholesky factor, or LU; see `unsymmetric_solver`).
    Exact,
    /// A symmetric Newton matrix (Cholesky): the damping term without the strain rate's
    /// position derivative, the symmetric part of follower loads' tangents; exact when the
    /// problem is symmetric.
    Symmetric,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorSpec {
    /// HHT alpha in [-1/3, 0].
    #[serde(default = "def_alpha")]
    pub alpha: f64,
    #[serde(default = "def_reltol")]
    pub reltol: f64,
    /// Absolute tolerance: on the residual norm (N) and on acceleration corrections (m/s^2).
    #[serde(default = "def_abstol")]
    pub abstol: f64,
    #[serde(default = "def_maxit")]
    pub max_iterations: usize,
    #[serde(default = "def_jac")]
    pub jacobian: JacobianUpdate,
    #[serde(default = "def_a0")]
    pub initial_acceleration: InitialAcceleration,
    #[serde(default = "def_tangent")]
    pub tangent: TangentKind,
    /// Smallest step the cut-back may reach (s).
    #[serde(default = "def_min_step")]
    pub min_step: f64,
    /// With `jacobian: reuse`: refresh the matrix after a step that took more iterations.
    #[serde(default = "def_reuse_its")]
    pub reuse_iterations: usize,
    /// Error-controlled stepping: the tolerance (1) of the time-integration error relative to
    /// the response's scale; `dt` is then the first and the largest step. None: fixed steps
    /// of `dt`.
    #[serde(default)]
    pub error_tolerance: Option<f64>,
    /// With `error_tolerance`: the floor of the response scale (m), below which the error is
    /// held to `error_tolerance` times this floor; default 1 % of the model's size (the
    /// diagonal of its bounding box).
    #[serde(default)]
    pub error_floor: Option<f64>,
}

fn def_reuse_its() -> usize {
    4
}

fn def_alpha() -> f64 {
    -0.05
}
fn def_reltol() -> f64 {
    1e-4
}
fn def_abstol() -> f64 {
    1e-6
}
fn def_maxit() -> usize {
    20
}
fn def_jac() -> JacobianUpdate {
    JacobianUpdate::Reuse
}
fn def_a0() -> InitialAcceleration {
    InitialAcceleration::Consistent
}
/// The symmetric tangent: on damped models it costs 1-5 % more Newton iterations than the
/// exact tangent and much less per iteration (BENCHMARKS.md, "Damped models").
fn def_tangent() -> TangentKind {
    TangentKind::Symmetric
}
fn def_min_step() -> f64 {
    1e-9
}

impl Default for IntegratorSpec {
    fn default() -> Self {
        IntegratorSpec {
            alpha: def_alpha(),
            reltol: def_reltol(),
            abstol: def_abstol(),
            max_iterations: def_maxit(),
            jacobian: def_jac(),
            initial_acceleration: def_a0(),
            tangent: def_tangent(),
            min_step: def_min_step(),
            reuse_iterations: def_reuse_its(),
            error_tolerance: None,
            error_floor: None,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StaticSpec {
    /// Number of equal load increments (cut back automatically on failure).
    #[serde(default = "def_load_steps")]
    pub load_steps: usize,
    #[serde(default = "def_static_maxit")]
    pub max_iterations: usize,
    /// Relative residual tolerance: |R| <= tol (|lambda F_ext| + |reactions|).
    #[serde(default = "def_static_tol")]
    pub tolerance: f64,
    /// Smallest load increment the cut-back may reach.
    #[serde(default = "def_min_inc")]
    pub min_increment: f64,
    /// `nonlinear` (large displacements, load stepping) or `linear` (one solve with the
    /// tangent at the reference state, loads at full value).
    #[serde(default)]
    pub geometry: Geometry,
    /// How the path is followed: `load` (the load factor stepped, as above) or `arc_length`.
    #[serde(default)]
    pub control: Control,
    /// Settings of `control: arc_length` (and the increment control of `displacement`).
    #[serde(default)]
    pub arc_length: ArcLengthSpec,
    /// The driven output of `control: displacement`.
    #[serde(default)]
    pub displacement: Option<DisplacementSpec>,
}

/// The path-following control of a nonlinear static analysis.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Control {
    #[default]
    Load,
    ArcLength,
    /// A free coordinate (an output's component) driven to a target; the load factor follows.
    Displacement,
}

/// `control: displacement`: the output (a displacement of one node component, a free
/// coordinate) is driven from 0 to `target` in `load_steps` increments (adapted and cut back
/// as arc length's); the load factor is the unknown.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DisplacementSpec {
    pub output: String,
    /// The displacement to reach (m).
    pub target: f64,
}

/// The arc-length constraint's form.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ArcConstraint {
    /// |du|^2 = dl^2 (Crisfield's cylindrical arc length).
    #[default]
    Cylindrical,
    /// |du|^2 + dlambda^2 |f|^2 = dl^2 (spherical).
    Spherical,
}

/// Arc-length settings: the first increment is the load-factor increment 1/`load_steps` turned
/// into an arc length; it adapts by sqrt(desired_iterations / iterations) within
/// [`min_increment`, `max_ratio`] times the first, and is halved on failure.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ArcLengthSpec {
    #[serde(default)]
    pub constraint: ArcConstraint,
    #[serde(default = "def_desired")]
    pub desired_iterations: usize,
    /// The largest arc length as a multiple of the first.
    #[serde(default = "def_max_ratio")]
    pub max_ratio: f64,
    /// Stop after this many increments.
    #[serde(default = "def_max_increments")]
    pub max_increments: usize,
    /// Stop once the load factor reaches this value (after passing any limit points).
    #[serde(default = "one")]
    pub max_load_factor: f64,
    /// Stop once this output (by name) reaches `stop_value` in magnitude.
    #[serde(default)]
    pub stop_output: Option<String>,
    #[serde(default)]
    pub stop_value: Option<f64>,
}

impl Default for ArcLengthSpec {
    fn default() -> Self {
        ArcLengthSpec {
            constraint: ArcConstraint::Cylindrical,
            desired_iterations: def_desired(),
            max_ratio: def_max_ratio(),
            max_increments: def_max_increments(),
            max_load_factor: 1.0,
            stop_output: None,
            stop_value: None,
        }
    }
}

fn def_desired() -> usize {
    5
}
fn def_max_ratio() -> f64 {
    10.0
}
fn def_max_increments() -> usize {
    500
}

/// The kinematics of a static analysis.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Geometry {
    #[default]
    Nonlinear,
    Linear,
}

fn def_load_steps() -> usize {
    10
}
fn def_static_maxit() -> usize {
    30
}
fn def_static_tol() -> f64 {
    1e-10
}
fn def_min_inc() -> f64 {
    1e-6
}

/// The solver of unsymmetric Newton matrices.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum UnsymmetricSolver {
    /// LU below 1000 unknowns, Krylov from there on (the measured crossover).
    #[default]
    Auto,
    Krylov,
    Lu,
}

/// Accuracy presets measured in docs/study.md (about 10 %, 1 % and 0.1 % on the tip
/// displacement with the recommended mesh).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Fidelity {
    Coarse,
    Standard,
    Fine,
}

impl Fidelity {
    /// (static tolerance, static load steps, dynamic reltol, Jacobian policy)
    fn settings(self) -> (f64, usize, f64, &'static str) {
        match self {
            Fidelity::Coarse => (1e-4, 1, 1e-2, "once_per_step"),
            Fidelity::Standard => (1e-6, 1, 1e-4, "once_per_step"),
            Fidelity::Fine => (1e-10, 2, 1e-6, "reuse"),
        }
    }
}

/// Fills the preset's values into the fields the document leaves unset.
fn apply_fidelity(value: &mut serde_json::Value) -> Result<(), SceneError> {
    let Some(f) = value.get("fidelity").filter(|f| !f.is_null()) else { return Ok(()) };
    let fid: Fidelity = serde_json::from_value(f.clone()).map_err(|_| {
        SceneError::new("fidelity", format!("value {f} is not allowed: must be \"coarse\", \"standard\" or \"fine\""))
    })?;
    let (stol, steps, reltol, jac) = fid.settings();
    let fill = |obj: &mut serde_json::Value, key: &str, v: serde_json::Value| {
        if let Some(m) = obj.as_object_mut() {
            m.entry(key.to_string()).or_insert(v);
        }
    };
    if let Some(a) = value.get_mut("analysis") {
        if let Some(st) = a.get_mut("static") {
            fill(st, "tolerance", stol.into());
            fill(st, "load_steps", steps.into());
        }
        if let Some(d) = a.get_mut("dynamic") {
            if d.get("integrator").is_none() {
                fill(d, "integrator", serde_json::json!({}));
            }
            if let Some(i) = d.get_mut("integrator") {
                fill(i, "reltol", reltol.into());
                fill(i, "jacobian", jac.into());
            }
        }
    }
    Ok(())
}

/// FMU exposure of a scene: which parameters the FMU has (inputs come from the loads'
/// `inputs` and the motions' `translation_inputs`/`angle_input`; outputs from `outputs`).
/// See docs/fmi.md.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FmiSpec {
    /// Exposed parameters by FMU variable name (`materials.ply.E[1]`, `layers[1].thickness`,
    /// `load_scale`, ...); an entry ending in `*` selects every parameter with that prefix.
    /// Empty: every parameter the scene has.
    #[serde(default)]
    pub parameters: Vec<String>,
    /// Preferred communication step (s), written as `DefaultExperiment/@stepSize`; default:
    /// the dynamic analysis' `output_interval`, else its `dt`.
    #[serde(default)]
    pub step_size: Option<f64>,
}

/// A JSON syntax error with the offending line quoted. JSON has no NaN or infinity, so such
/// values (and numbers out of the double range, such as 1e999) end up here.
fn syntax_error(text: &str, e: &serde_json::Error, origin: &str) -> SceneError {
    let line = text.lines().nth(e.line().saturating_sub(1)).unwrap_or("").trim();
    let line: String = line.chars().take(120).collect();
    let lower = line.to_ascii_lowercase();
    let hint = if lower.contains("nan") || lower.contains("inf") || e.to_string().contains("out of range") {
        " (numbers must be finite: JSON has no NaN or infinity, and a number must fit a double)"
    } else {
        ""
    };
    SceneError::new("", format!("invalid JSON{origin}: {e}: `{line}`{hint}"))
}

/// The dotted scene path (`layers.0.thickness`) of a serde path.
fn dotted(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let parts: Vec<String> = path
        .iter()
        .filter_map(|s| match s {
            Segment::Seq { index } => Some(index.to_string()),
            Segment::Map { key } => Some(key.clone()),
            Segment::Enum { variant } => Some(variant.clone()),
            Segment::Unknown => None,
        })
        .collect();
    parts.join(".")
}

impl Scene {
    /// Parses a scene from JSON text and validates it.
    pub fn from_json(text: &str) -> Result<Scene, SceneError> {
        Scene::from_value(Scene::json_value(text)?)
    }

    /// The JSON document of a scene text (syntax only), with the offending line quoted on error.
    pub fn json_value(text: &str) -> Result<serde_json::Value, SceneError> {
        serde_json::from_str(text).map_err(|e| syntax_error(text, &e, ""))
    }

    /// Builds a scene from a JSON value (after overrides) and validates it. A field of the
    /// wrong type, an unknown field or a missing one is reported with its dotted path.
    pub fn from_value(mut value: serde_json::Value) -> Result<Scene, SceneError> {
        apply_fidelity(&mut value)?;
        let scene: Scene = serde_path_to_error::deserialize(value).map_err(|e| {
            let path = dotted(e.path());
            let inner = e.into_inner().to_string();
            let lower = inner.to_ascii_lowercase();
            let hint =
                if ["string \"nan", "string \"inf", "string \"-inf", "string \"+inf"].iter().any(|p| lower.contains(p))
                {
                    " (numbers must be finite: NaN and infinity are not allowed)"
                } else {
                    ""
                };
            SceneError::new(&path, format!("{inner}{hint}"))
        })?;
        scene.validate()?;
        Ok(scene)
    }

    /// Reads, overrides (`path=value` strings) and validates a scene file.
    pub fn load(path: &std::path::Path, overrides: &[String]) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| SceneError::new("", format!("cannot read scene {}: {e}", path.display())))?;
        let mut value: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| syntax_error(&text, &e, &format!(" in {}", path.display())))?;
        for o in overrides {
            apply_override(&mut value, o)?;
        }
        mesh_file::resolve(&mut value, path.parent().unwrap_or(std::path::Path::new(".")))?;
        Scene::from_value(value)
    }
}
