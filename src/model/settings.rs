//! Solver-side settings and output kinds: what the analyses read. The scene's serde types are
//! mapped onto these when the model is built, so that a change of the file format stops here.

use crate::scene;

/// What a named output measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// Node position (m).
    Position,
    /// Node displacement from the reference position (m).
    Displacement,
    /// Node velocity (m/s).
    Velocity,
    /// Node gradient D (1).
    Gradient,
    /// Sum of the reaction forces of a constraint's nodes (N).
    ReactionForce,
    /// Reaction moment of a constraint about its (moving) centre (N m).
    ReactionMoment,
    /// Kinetic energy of the whole model (J).
    KineticEnergy,
    /// Elastic strain energy of the whole model (J).
    StrainEnergy,
    /// A ply's Green-Lagrange strain component in its fibre frame (1).
    PlyStrain,
    /// A ply's 2nd Piola-Kirchhoff stress component in its fibre frame (Pa).
    PlyStress,
    /// A ply's von Mises stress (Pa).
    VonMises,
    /// A ply's strain energy density (J/m^3).
    EnergyDensity,
}

/// How often the Newton matrix is rebuilt and factorized in a time step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JacobianPolicy {
    /// Full Newton: every iteration.
    EveryIteration,
    /// Modified Newton: at the first iteration of each step (Chrono's HHT).
    OncePerStep,
    /// Modified Newton across steps: kept until the step size changes, a step needs more than
    /// `reuse_iterations` iterations, or Newton fails with it.
    Reuse,
}

/// The initial acceleration of a dynamic analysis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InitialAcceleration {
    /// a0 = 0 (Chrono).
    Zero,
    /// a0 from M a0 = f_ext(0) - f_int(x0, v0), prescribed accelerations taken as zero.
    Consistent,
}

/// Which tangent the Newton matrix uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TangentKind {
    /// The exact derivative (unsymmetric with damping or follower loads: LU).
    Exact,
    /// A symmetric approximation (Cholesky): the damping term without the strain rate's
    /// position derivative, the symmetric part of follower loads' tangents.
    Symmetric,
}

/// HHT-alpha settings.
#[derive(Clone, Debug, PartialEq)]
pub struct HhtSettings {
    /// alpha in [-1/3, 0].
    pub alpha: f64,
    /// Relative tolerance of the acceleration correction (WRMS test).
    pub reltol: f64,
    /// Absolute tolerance: on the residual norm (N) and on acceleration corrections (m/s^2).
    pub abstol: f64,
    pub max_iterations: usize,
    pub jacobian: JacobianPolicy,
    pub initial_acceleration: InitialAcceleration,
    pub tangent: TangentKind,
    /// Smallest step the cut-back may reach (s).
    pub min_step: f64,
    /// With [`JacobianPolicy::Reuse`]: refresh the matrix after a step that took more iterations.
    pub reuse_iterations: usize,
    /// Error-controlled step sizes; None: fixed steps of [`DynamicSettings::dt`].
    pub error_control: Option<ErrorControl>,
}

/// Error-controlled stepping: each step's local position error estimate (see `analysis::hht`)
/// is held below `tolerance` times the response's scale (the largest displacement so far, at
/// least `floor`) per unit of the run's length `horizon`, so that the local errors of a whole
/// run add up to about `tolerance` of the response.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorControl {
    /// Relative tolerance (1).
    pub tolerance: f64,
    /// Floor of the response scale (m).
    pub floor: f64,
    /// The time over which the local errors may add up to the tolerance (s): the analysis'
    /// `t_end`.
    pub horizon: f64,
}

/// A dynamic analysis.
#[derive(Clone, Debug, PartialEq)]
pub struct DynamicSettings {
    /// End time (s) of a whole run.
    pub t_end: f64,
    /// Internal step size (s); with error control the first and the largest step.
    pub dt: f64,
    /// Time between output rows (s); None: every step.
    pub output_interval: Option<f64>,
    pub integrator: HhtSettings,
}

/// A load-stepped static analysis.
#[derive(Clone, Debug, PartialEq)]
pub struct StaticSettings {
    /// Number of equal load increments (cut back on failure).
    pub load_steps: usize,
    pub max_iterations: usize,
    /// Relative residual tolerance: |R| <= tolerance (|f_ext| + |f_int|).
    pub tolerance: f64,
    /// Smallest load increment the cut-back may reach.
    pub min_increment: f64,
    /// Large displacements (load stepping) or the linear solve at the reference state.
    pub geometry: Geometry,
    /// Arc-length path following instead of load stepping.
    pub arc_length: Option<ArcLengthSettings>,
}

/// Arc-length path following (Crisfield): the first arc length is the first load increment's;
/// it adapts by sqrt(desired / iterations), between `min_increment` and `max_ratio` times the
/// first, and halves on failure.
#[derive(Clone, Debug, PartialEq)]
pub struct ArcLengthSettings {
    /// The weight of the load term: 0 cylindrical, 1 spherical.
    pub psi: f64,
    pub desired_iterations: usize,
    pub max_ratio: f64,
    pub max_increments: usize,
    pub max_load_factor: f64,
    /// Output index and the magnitude at which the path stops.
    pub stop: Option<(usize, f64)>,
    /// Displacement control: the driven free coordinate (reduced index) and its target (m);
    /// the increment is then a displacement of it instead of an arc length.
    pub driven: Option<(usize, f64)>,
}

/// The kinematics of a static analysis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Geometry {
    /// Large displacements: Newton on the nonlinear equilibrium, load stepped.
    Nonlinear,
    /// Small displacements: one solve `K0 u = f_ext` with the tangent at the reference state
    /// and the loads at full value (dead, in their reference directions).
    Linear,
}

/// A modal analysis: the lowest natural frequencies and mode shapes.
#[derive(Clone, Debug, PartialEq)]
pub struct ModalSettings {
    /// Number of modes.
    pub modes: usize,
    /// Shift sigma of the shift-invert iteration (rad^2/s^2): the modes nearest it converge
    /// first; None: just below zero (all modes from the lowest).
    pub shift: Option<f64>,
    /// Linearise about the converged state of this static solve (stress stiffening) instead
    /// of the reference.
    pub preload: Option<StaticSettings>,
    /// Relative change of the Ritz values at convergence.
    pub tolerance: f64,
    pub max_iterations: usize,
}

impl StaticSettings {
    /// The static settings a modal simulation carries when it has no pre-load (never solved).
    pub const NO_PRELOAD: StaticSettings = StaticSettings {
        load_steps: 1,
        max_iterations: 30,
        tolerance: 1e-10,
        min_increment: 1e-6,
        geometry: Geometry::Nonlinear,
        arc_length: None,
    };
}

/// The analysis a model is built for.
#[derive(Clone, Debug, PartialEq)]
pub enum Analysis {
    Dynamic(DynamicSettings),
    Static(StaticSettings),
    Modal(ModalSettings),
}

impl From<scene::Quantity> for Quantity {
    fn from(q: scene::Quantity) -> Self {
        match q {
            scene::Quantity::Position => Quantity::Position,
            scene::Quantity::Displacement => Quantity::Displacement,
            scene::Quantity::Velocity => Quantity::Velocity,
            scene::Quantity::Gradient => Quantity::Gradient,
            scene::Quantity::ReactionForce => Quantity::ReactionForce,
            scene::Quantity::ReactionMoment => Quantity::ReactionMoment,
            scene::Quantity::KineticEnergy => Quantity::KineticEnergy,
            scene::Quantity::StrainEnergy => Quantity::StrainEnergy,
            scene::Quantity::PlyStrain => Quantity::PlyStrain,
            scene::Quantity::PlyStress => Quantity::PlyStress,
            scene::Quantity::VonMises => Quantity::VonMises,
            scene::Quantity::EnergyDensity => Quantity::EnergyDensity,
        }
    }
}

impl From<&scene::IntegratorSpec> for HhtSettings {
    fn from(s: &scene::IntegratorSpec) -> Self {
        HhtSettings {
            alpha: s.alpha,
            reltol: s.reltol,
            abstol: s.abstol,
            max_iterations: s.max_iterations,
            jacobian: match s.jacobian {
                scene::JacobianUpdate::EveryIteration => JacobianPolicy::EveryIteration,
                scene::JacobianUpdate::OncePerStep => JacobianPolicy::OncePerStep,
                scene::JacobianUpdate::Reuse => JacobianPolicy::Reuse,
            },
            initial_acceleration: match s.initial_acceleration {
                scene::InitialAcceleration::Zero => InitialAcceleration::Zero,
                scene::InitialAcceleration::Consistent => InitialAcceleration::Consistent,
            },
            tangent: match s.tangent {
                scene::TangentKind::Exact => TangentKind::Exact,
                scene::TangentKind::Symmetric => TangentKind::Symmetric,
            },
            min_step: s.min_step,
            reuse_iterations: s.reuse_iterations,
            // the floor's default and the horizon are filled in by the model builder
            error_control: s.error_tolerance.map(|tolerance| ErrorControl {
                tolerance,
                floor: s.error_floor.unwrap_or(f64::NAN),
                horizon: f64::NAN,
            }),
        }
    }
}

impl From<&scene::AnalysisSpec> for Analysis {
    fn from(a: &scene::AnalysisSpec) -> Self {
        match a {
            scene::AnalysisSpec::Dynamic(d) => {
                let mut integrator = HhtSettings::from(&d.integrator);
                if let Some(e) = &mut integrator.error_control {
                    e.horizon = d.t_end;
                }
                Analysis::Dynamic(DynamicSettings {
                    t_end: d.t_end,
                    dt: d.dt,
                    output_interval: d.output_interval,
                    integrator,
                })
            }
            scene::AnalysisSpec::Static(s) => Analysis::Static(StaticSettings::from(s)),
            scene::AnalysisSpec::Modal(m) => Analysis::Modal(ModalSettings {
                modes: m.modes,
                shift: m.shift.map(|f| (2.0 * std::f64::consts::PI * f).powi(2)),
                preload: m.preload.as_ref().map(StaticSettings::from),
                tolerance: m.tolerance,
                max_iterations: m.max_iterations,
            }),
        }
    }
}

impl From<&scene::StaticSpec> for StaticSettings {
    fn from(s: &scene::StaticSpec) -> Self {
        StaticSettings {
            load_steps: s.load_steps,
            max_iterations: s.max_iterations,
            tolerance: s.tolerance,
            min_increment: s.min_increment,
            geometry: match s.geometry {
                scene::Geometry::Nonlinear => Geometry::Nonlinear,
                scene::Geometry::Linear => Geometry::Linear,
            },
            arc_length: (s.control != scene::Control::Load).then(|| ArcLengthSettings {
                psi: match s.arc_length.constraint {
                    scene::ArcConstraint::Cylindrical => 0.0,
                    scene::ArcConstraint::Spherical => 1.0,
                },
                desired_iterations: s.arc_length.desired_iterations,
                max_ratio: s.arc_length.max_ratio,
                max_increments: s.arc_length.max_increments,
                max_load_factor: s.arc_length.max_load_factor,
                // the output index is resolved by the model builder
                stop: s.arc_length.stop_value.map(|v| (usize::MAX, v.abs())),
                // the coordinate is resolved by the model builder
                driven: s.displacement.as_ref().map(|d| (usize::MAX, d.target)),
            }),
        }
    }
}
