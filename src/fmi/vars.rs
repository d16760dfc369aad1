//! The variable table of an FMU, built from its scene: `time`, the exposed parameters, the
//! inputs and the outputs, with units. The same table writes `modelDescription.xml`
//! (`xml.rs`) and answers `fmi2Get*`/`fmi2Set*` (`instance.rs`), so the two cannot disagree.
//!
//! Value references are numbered 0, 1, 2, ... in table order (`time` is 0), unique across all
//! base types.

use crate::model::Quantity;
use crate::model::{InputKind, Interface};
use crate::scene::{AnalysisSpec, DynamicSpec, MaterialSpec, Scene, StaticSpec};

/// Causality of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Independent,
    Parameter,
    Input,
    Output,
}

impl Causality {
    pub fn as_str(self) -> &'static str {
        match self {
            Causality::Independent => "independent",
            Causality::Parameter => "parameter",
            Causality::Input => "input",
            Causality::Output => "output",
        }
    }
}

/// Variability of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    /// Set before `fmi2ExitInitializationMode` only.
    Fixed,
    /// May also be set between steps.
    Tunable,
    Continuous,
}

impl Variability {
    #[cfg_attr(not(feature = "internals"), allow(dead_code))]
    pub fn as_str(self) -> &'static str {
        match self {
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Continuous => "continuous",
        }
    }
}

/// Base type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarType {
    Real,
    Integer,
}

/// Where a parameter's value goes.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamTarget {
    /// A JSON pointer into the fully expanded scene (`serde_json::to_value(&scene)`): the scene
    /// is rebuilt with the new value when initialization ends.
    Json(String),
    /// Multiplies the scene's own loads (forces, moments, edge loads, pressures; not gravity
    /// and not the FMU inputs). Tunable: applied to the running model between steps.
    LoadScale,
    /// A JSON pointer as [`ParamTarget::Json`] whose value 0 stands for none (null): the
    /// optional `memory_limit`.
    JsonOrNull(String),
}

/// What a variable is.
#[derive(Clone, Debug, PartialEq)]
pub enum Role {
    Time,
    /// Index into `Table::params`.
    Param(usize),
    /// Index into the model's inputs.
    Input(usize),
    /// Index into the model's outputs.
    Output(usize),
}

/// One scalar variable.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    pub name: String,
    pub vr: u32,
    pub ty: VarType,
    pub causality: Causality,
    pub variability: Variability,
    /// Start value (parameters, inputs); None for time and outputs (initial = calculated).
    pub start: Option<f64>,
    /// Unit name (declared in `UNITS`), None for dimensionless.
    pub unit: Option<&'static str>,
    /// Largest value of an Integer (all are >= 1); None: no bound. A value above it, or below
    /// 1, is refused with an error.
    pub max: Option<i32>,
    pub description: String,
    pub role: Role,
}

/// An exposed parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// Index of its variable in `Table::vars`.
    pub var: usize,
    pub target: ParamTarget,
    pub start: f64,
}

/// A unit: name, SI base-unit exponents (kg, m, s, rad) and factor.
#[cfg_attr(not(feature = "internals"), allow(dead_code))]
pub(crate) struct UnitDef {
    pub name: &'static str,
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub rad: i32,
    pub factor: f64,
}

/// Every unit a table may use.
#[cfg_attr(not(feature = "internals"), allow(dead_code))]
const UNITS: &[UnitDef] = &[
    UnitDef { name: "s", kg: 0, m: 0, s: 1, rad: 0, factor: 1.0 },
    UnitDef { name: "m", kg: 0, m: 1, s: 0, rad: 0, factor: 1.0 },
    UnitDef { name: "m/s", kg: 0, m: 1, s: -1, rad: 0, factor: 1.0 },
    UnitDef { name: "m/s2", kg: 0, m: 1, s: -2, rad: 0, factor: 1.0 },
    UnitDef { name: "kg", kg: 1, m: 0, s: 0, rad: 0, factor: 1.0 },
    UnitDef { name: "kg/m3", kg: 1, m: -3, s: 0, rad: 0, factor: 1.0 },
    UnitDef { name: "N", kg: 1, m: 1, s: -2, rad: 0, factor: 1.0 },
    UnitDef { name: "N.m", kg: 1, m: 2, s: -2, rad: 0, factor: 1.0 },
    UnitDef { name: "J", kg: 1, m: 2, s: -2, rad: 0, factor: 1.0 },
    UnitDef { name: "Pa", kg: 1, m: -1, s: -2, rad: 0, factor: 1.0 },
    UnitDef { name: "N/m", kg: 1, m: 0, s: -2, rad: 0, factor: 1.0 },
    UnitDef { name: "N.s/m", kg: 1, m: 0, s: -1, rad: 0, factor: 1.0 },
    UnitDef { name: "rad", kg: 0, m: 0, s: 0, rad: 1, factor: 1.0 },
    UnitDef { name: "deg", kg: 0, m: 0, s: 0, rad: 1, factor: std::f64::consts::PI / 180.0 },
];

/// The variable table.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    pub vars: Vec<Variable>,
    pub params: Vec<Param>,
    /// Variable index of each model input / output.
    pub inputs: Vec<usize>,
    pub outputs: Vec<usize>,
    /// The scene is static (solved at `fmi2ExitInitializationMode`).
    pub is_static: bool,
    /// DefaultExperiment.
    pub stop_time: f64,
    pub step_size: f64,
}

/// True if `s` is a structured-name identifier segment (`abc`, `E[1]`).
fn plain_segment(s: &str) -> bool {
    let (head, idx) = match s.find('[') {
        Some(p) => (&s[..p], Some(&s[p..])),
        None => (s, None),
    };
    let mut ch = head.chars();
    let ok_head = matches!(ch.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && ch.all(|c| c.is_ascii_alphanumeric() || c == '_');
    let ok_idx = match idx {
        None => true,
        Some(i) => {
            i.len() > 2
                && i.ends_with(']')
                && i[1..i.len() - 1].split(',').all(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
        }
    };
    ok_head && ok_idx && !is_reserved(head)
}

fn is_reserved(s: &str) -> bool {
    s == "der"
}

/// A segment of a structured name: kept if it is an identifier, quoted (`'...'`) otherwise.
fn segment(s: &str) -> String {
    if plain_segment(s) {
        return s.to_string();
    }
    let mut q = String::from("'");
    for c in s.chars() {
        match c {
            '\'' => q.push_str("\\'"),
            '\\' => q.push_str("\\\\"),
            c if (c as u32) < 0x20 => q.push('_'),
            c => q.push(c),
        }
    }
    if q.len() == 1 {
        q.push('_');
    }
    q.push('\'');
    q
}

/// A scene-given name (output or input, dots separate levels) as a structured FMI name.
fn structured(name: &str) -> String {
    name.split('.').map(segment).collect::<Vec<_>>().join(".")
}

/// Errors building a table (refer to scene fields).
#[derive(Clone, Debug, PartialEq)]
pub struct TableError(pub String);

impl std::fmt::Display for TableError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.0)
    }
}
impl std::error::Error for TableError {}

struct Candidate {
    name: String,
    target: ParamTarget,
    start: f64,
    ty: VarType,
    unit: Option<&'static str>,
    max: Option<i32>,
    variability: Variability,
    description: String,
}

fn real(name: String, ptr: String, start: f64, unit: Option<&'static str>, description: String) -> Candidate {
    Candidate {
        name,
        target: ParamTarget::Json(ptr),
        start,
        ty: VarType::Real,
        unit,
        max: None,
        variability: Variability::Fixed,
        description,
    }
}

fn integer(name: String, ptr: String, start: usize, description: String) -> Candidate {
    Candidate {
        name,
        target: ParamTarget::Json(ptr),
        start: start as f64,
        ty: VarType::Integer,
        unit: None,
        max: None,
        variability: Variability::Fixed,
        description,
    }
}

/// JSON pointer escaping of one key.
fn key(s: &str) -> String {
    s.replace('~', "~0").replace('/', "~1")
}

/// Every parameter a scene can expose, in a stable order.
fn candidates(scene: &Scene) -> Vec<Candidate> {
    let mut c = Vec::new();
    for (mname, m) in &scene.materials {
        material_params(&mut c, mname, m);
    }
    for (i, l) in scene.layers.iter().enumerate() {
        let n = i + 1;
        let thickness = format!("thickness of layer {n}");
        c.push(real(
            format!("layers[{n}].thickness"),
            format!("/layers/{i}/thickness"),
            l.thickness,
            Some("m"),
            thickness,
        ));
        let angle = format!("fiber angle of layer {n} about the normal");
        c.push(real(format!("layers[{n}].angle"), format!("/layers/{i}/angle_deg"), l.angle_deg, Some("deg"), angle));
    }
    global_params(&mut c, scene);
    attachment_params(&mut c, scene);
    match &scene.analysis {
        AnalysisSpec::Dynamic(d) => dynamic_params(&mut c, d),
        AnalysisSpec::Static(s) => static_params(&mut c, s),
        AnalysisSpec::Modal(_) => {}
    }
    c.push(Candidate {
        name: "memory_limit".into(),
        target: ParamTarget::JsonOrNull("/memory_limit".into()),
        start: scene.memory_limit.unwrap_or(0.0),
        ty: VarType::Real,
        unit: None,
        max: None,
        variability: Variability::Fixed,
        description: "most memory the model may use, MiB (0: the memory available to the process)".into(),
    });
    c.push(Candidate {
        max: Some(crate::assembly::MAX_THREADS as i32),
        ..integer(
            "threads".into(),
            "/threads".into(),
            scene.threads,
            "threads for the element loop and the factorization (used on models large enough to pay, docs/scene.md)"
                .into(),
        )
    });
    c
}

/// The constants of material `mname`: E, nu, rho (isotropic) or E[1..3], nu[1..3], G[1..3], rho.
fn material_params(c: &mut Vec<Candidate>, mname: &str, m: &MaterialSpec) {
    let seg = segment(mname);
    let base = format!("/materials/{}", key(mname));
    let (p, rho) = match m {
        MaterialSpec::Isotropic { e, nu, rho } => {
            let p = format!("{base}/isotropic");
            let young = format!("Young's modulus of material {mname}");
            c.push(real(format!("materials.{seg}.E"), format!("{p}/E"), *e, Some("Pa"), young));
            let poisson = format!("Poisson ratio of material {mname}");
            c.push(real(format!("materials.{seg}.nu"), format!("{p}/nu"), *nu, None, poisson));
            (p, *rho)
        }
        MaterialSpec::Orthotropic { e, nu, g, rho } => {
            let p = format!("{base}/orthotropic");
            let groups = [
                ("E", e, ["Ex", "Ey", "Ez"], Some("Pa")),
                ("nu", nu, ["nu_xy", "nu_xz", "nu_yz"], None),
                ("G", g, ["G_xy", "G_xz", "G_yz"], Some("Pa")),
            ];
            for (field, values, what, unit) in groups {
                for k in 0..3 {
                    c.push(real(
                        format!("materials.{seg}.{field}[{}]", k + 1),
                        format!("{p}/{field}/{k}"),
                        values[k],
                        unit,
                        format!("{} of material {mname}", what[k]),
                    ));
                }
            }
            (p, *rho)
        }
    };
    let density = format!("density of material {mname}");
    c.push(real(format!("materials.{seg}.rho"), format!("{p}/rho"), rho, Some("kg/m3"), density));
}

/// Structural damping, gravity and the tunable `load_scale`.
fn global_params(c: &mut Vec<Candidate>, scene: &Scene) {
    c.push(real(
        "structural_damping".into(),
        "/structural_damping".into(),
        scene.structural_damping,
        Some("s"),
        "Kelvin-Voigt structural damping coefficient".into(),
    ));
    for k in 0..3 {
        c.push(real(
            format!("gravity[{}]", k + 1),
            format!("/gravity/{k}"),
            scene.gravity[k],
            Some("m/s2"),
            format!("gravity acceleration, {} component", ["x", "y", "z"][k]),
        ));
    }
    c.push(Candidate {
        name: "load_scale".into(),
        target: ParamTarget::LoadScale,
        start: 1.0,
        ty: VarType::Real,
        unit: None,
        max: None,
        variability: Variability::Tunable,
        description: "factor on the scene's own loads (not gravity, not the inputs); tunable".into(),
    });
}

/// Point masses and springs.
fn attachment_params(c: &mut Vec<Candidate>, scene: &Scene) {
    for (i, m) in scene.point_masses.iter().enumerate() {
        c.push(real(
            format!("point_masses[{}].mass", i + 1),
            format!("/point_masses/{i}/mass"),
            m.mass,
            Some("kg"),
            format!("point mass on each node of set {}", m.set),
        ));
    }
    for (i, s) in scene.springs.iter().enumerate() {
        for (field, values, unit) in [("stiffness", &s.stiffness, "N/m"), ("damping", &s.damping, "N.s/m")] {
            for k in 0..3 {
                c.push(real(
                    format!("springs[{}].{field}[{}]", i + 1, k + 1),
                    format!("/springs/{i}/{field}/{k}"),
                    values[k],
                    Some(unit),
                    format!("spring {field} on set {}, axis {}", s.set, k + 1),
                ));
            }
        }
    }
}

/// The integrator's internal step and Newton settings.
fn dynamic_params(c: &mut Vec<Candidate>, d: &DynamicSpec) {
    let p = "/analysis/dynamic";
    let it = &d.integrator;
    c.push(real(
        "analysis.dt".into(),
        format!("{p}/dt"),
        d.dt,
        Some("s"),
        "internal (largest) time step of the integrator".into(),
    ));
    c.push(real(
        "analysis.alpha".into(),
        format!("{p}/integrator/alpha"),
        it.alpha,
        None,
        "HHT alpha in [-1/3, 0]".into(),
    ));
    c.push(real(
        "analysis.reltol".into(),
        format!("{p}/integrator/reltol"),
        it.reltol,
        None,
        "Newton relative tolerance".into(),
    ));
    c.push(real(
        "analysis.abstol".into(),
        format!("{p}/integrator/abstol"),
        it.abstol,
        None,
        "Newton absolute tolerance (residual N, acceleration correction m/s2)".into(),
    ));
    c.push(integer(
        "analysis.max_iterations".into(),
        format!("{p}/integrator/max_iterations"),
        it.max_iterations,
        "Newton iterations per step before a cut-back".into(),
    ));
    c.push(real(
        "analysis.min_step".into(),
        format!("{p}/integrator/min_step"),
        it.min_step,
        Some("s"),
        "smallest step the cut-back may reach".into(),
    ));
}

/// The load stepping settings.
fn static_params(c: &mut Vec<Candidate>, s: &StaticSpec) {
    let p = "/analysis/static";
    c.push(integer(
        "analysis.load_steps".into(),
        format!("{p}/load_steps"),
        s.load_steps,
        "number of load increments".into(),
    ));
    c.push(integer(
        "analysis.max_iterations".into(),
        format!("{p}/max_iterations"),
        s.max_iterations,
        "Newton iterations per increment".into(),
    ));
    c.push(real(
        "analysis.tolerance".into(),
        format!("{p}/tolerance"),
        s.tolerance,
        None,
        "relative residual tolerance".into(),
    ));
    c.push(real(
        "analysis.min_increment".into(),
        format!("{p}/min_increment"),
        s.min_increment,
        None,
        "smallest load increment of the cut-back".into(),
    ));
}

fn output_unit(q: Quantity) -> Option<&'static str> {
    match q {
        Quantity::Position | Quantity::Displacement => Some("m"),
        Quantity::Velocity => Some("m/s"),
        Quantity::Gradient => None,
        Quantity::ReactionForce => Some("N"),
        Quantity::ReactionMoment => Some("N.m"),
        Quantity::KineticEnergy | Quantity::StrainEnergy => Some("J"),
        Quantity::PlyStrain => None,
        Quantity::PlyStress | Quantity::VonMises | Quantity::EnergyDensity => Some("Pa"),
    }
}

fn input_unit(k: InputKind) -> &'static str {
    match k {
        InputKind::Force => "N",
        InputKind::Moment => "N.m",
        InputKind::Translation => "m",
        InputKind::Angle => "rad",
    }
}

/// Whether selector `sel` of `fmi.parameters` (an exact name, or a prefix with `*`) selects `name`.
fn selects(sel: &str, name: &str) -> bool {
    match sel.strip_suffix('*') {
        Some(prefix) => name.starts_with(prefix),
        None => name == sel,
    }
}

/// The parameters the scene exposes (`fmi.parameters`; empty: all). A selector that selects
/// nothing is an error.
fn chosen(scene: &Scene, all: Vec<Candidate>) -> Result<Vec<Candidate>, TableError> {
    let selectors = &scene.fmi.parameters;
    if selectors.is_empty() {
        return Ok(all);
    }
    for (i, sel) in selectors.iter().enumerate() {
        if !all.iter().any(|c| selects(sel, &c.name)) {
            let names: Vec<&str> = all.iter().map(|c| c.name.as_str()).collect();
            return Err(TableError(format!(
                "scene field `fmi.parameters.{i}`: '{sel}' selects no parameter of this scene (it has: {})",
                names.join(", ")
            )));
        }
    }
    Ok(all.into_iter().filter(|c| selectors.iter().any(|sel| selects(sel, &c.name))).collect())
}

fn input_description(kind: InputKind) -> &'static str {
    match kind {
        InputKind::Force => {
            "force added to a nodal load (its value at the step's start, held or following the derivative)"
        }
        InputKind::Moment => {
            "moment added to a nodal couple (its value at the step's start, held or following the derivative)"
        }
        InputKind::Translation => "translation added to a prescribed motion (continuous, extrapolated over each step)",
        InputKind::Angle => "angle added to a prescribed rotation (continuous, extrapolated over each step)",
    }
}

/// What an output quantity is, in words (the unit is the variable's `unit`).
fn quantity_words(q: Quantity) -> &'static str {
    match q {
        Quantity::Position => "position",
        Quantity::Displacement => "displacement from the reference position",
        Quantity::Velocity => "velocity",
        Quantity::Gradient => "transverse gradient D (thickness direction)",
        Quantity::ReactionForce => "reaction force",
        Quantity::ReactionMoment => "reaction moment about the centre",
        Quantity::KineticEnergy => "kinetic energy of the whole model",
        Quantity::StrainEnergy => "strain energy of the whole model",
        Quantity::PlyStrain => "ply strain in the fibre frame (largest over the elements)",
        Quantity::PlyStress => "ply stress in the fibre frame (largest over the elements)",
        Quantity::VonMises => "von Mises stress of a ply (largest over the elements)",
        Quantity::EnergyDensity => "strain energy density of a ply (largest over the elements)",
    }
}

/// "quantity of node set S, component c" for output `i` of the scene.
fn output_description(scene: &Scene, i: usize, q: Quantity) -> String {
    let q = quantity_words(q);
    let spec = scene.outputs.get(i);
    let of = match spec {
        Some(s) if s.set.is_some() => format!(" of node set {}", s.set.as_deref().unwrap_or("")),
        Some(s) if s.constraint.is_some() => format!(" of constraint {}", s.constraint.as_deref().unwrap_or("")),
        _ => String::new(),
    };
    let comp = spec.and_then(|s| s.component.as_deref()).map(|c| format!(", component {c}")).unwrap_or_default();
    format!("{q}{of}{comp}")
}

/// A variable of type Real; `vr` is given when it is added to the table.
fn real_var(
    name: String,
    causality: Causality,
    start: Option<f64>,
    unit: Option<&'static str>,
    description: String,
    role: Role,
) -> Variable {
    Variable {
        name,
        vr: 0,
        ty: VarType::Real,
        causality,
        variability: Variability::Continuous,
        start,
        unit,
        max: None,
        description,
        role,
    }
}

impl Table {
    /// Builds the table of a validated scene and its model's interface.
    pub fn new(scene: &Scene, model: &Interface) -> Result<Table, TableError> {
        let chosen = chosen(scene, candidates(scene))?;
        let (is_static, stop_time, step_size) = match &scene.analysis {
            AnalysisSpec::Dynamic(d) => (false, d.t_end, scene.fmi.step_size.or(d.output_interval).unwrap_or(d.dt)),
            AnalysisSpec::Static(_) => (true, 1.0, scene.fmi.step_size.unwrap_or(0.1)),
            AnalysisSpec::Modal(_) => {
                return Err(TableError("scene field `analysis.modal`: a modal analysis has no time steps: run it with the CLI, an FMU needs a dynamic or static analysis".into()))
            }
        };
        if !(step_size.is_finite() && step_size > 0.0) {
            return Err(TableError(format!("scene field `fmi.step_size`: value {step_size} must be finite and > 0")));
        }
        let mut t = Table {
            vars: Vec::new(),
            params: Vec::new(),
            inputs: Vec::new(),
            outputs: Vec::new(),
            is_static,
            stop_time,
            step_size,
        };
        let time =
            if is_static { "simulation time (the static solution holds for all times)" } else { "simulation time" };
        t.push(real_var("time".into(), Causality::Independent, None, Some("s"), time.into(), Role::Time))?;
        for c in chosen {
            if !c.start.is_finite() {
                return Err(TableError(format!("parameter {} has a non-finite value {}", c.name, c.start)));
            }
            let role = Role::Param(t.params.len());
            let var = t.push(Variable {
                name: c.name,
                vr: 0,
                ty: c.ty,
                causality: Causality::Parameter,
                variability: c.variability,
                start: Some(c.start),
                unit: c.unit,
                max: c.max,
                description: c.description,
                role,
            })?;
            t.params.push(Param { var, target: c.target, start: c.start });
        }
        for (i, name) in model.inputs.iter().enumerate() {
            let kind = model.input_kinds[i];
            let (unit, description) = (Some(input_unit(kind)), input_description(kind).into());
            let var =
                t.push(real_var(structured(name), Causality::Input, Some(0.0), unit, description, Role::Input(i)))?;
            t.inputs.push(var);
        }
        for (i, (name, quantity)) in model.outputs.iter().enumerate() {
            let description = output_description(scene, i, *quantity);
            let unit = output_unit(*quantity);
            let var =
                t.push(real_var(structured(name), Causality::Output, None, unit, description, Role::Output(i)))?;
            t.outputs.push(var);
        }
        Ok(t)
    }

    /// Adds `v` with the next value reference; names must be unique.
    fn push(&mut self, mut v: Variable) -> Result<usize, TableError> {
        if let Some(o) = self.vars.iter().find(|o| o.name == v.name) {
            return Err(TableError(format!(
                "two FMU variables would be named '{}' ({} and {}): rename the scene's input or output",
                v.name,
                o.causality.as_str(),
                v.causality.as_str()
            )));
        }
        v.vr = self.vars.len() as u32;
        self.vars.push(v);
        Ok(self.vars.len() - 1)
    }

    /// The variable with value reference `vr`.
    pub fn by_vr(&self, vr: u32) -> Option<&Variable> {
        self.vars.get(vr as usize)
    }

    /// The variable named `name`.
    #[cfg_attr(not(feature = "internals"), allow(dead_code))]
    pub fn by_name(&self, name: &str) -> Option<&Variable> {
        self.vars.iter().find(|v| v.name == name)
    }

    /// The units the table uses, in `UNITS` order (for modelDescription.xml).
    #[cfg_attr(not(feature = "internals"), allow(dead_code))]
    pub(crate) fn used_units(&self) -> Vec<&'static UnitDef> {
        UNITS.iter().filter(|u| self.vars.iter().any(|v| v.unit == Some(u.name))).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn names() {
        assert_eq!(structured("tip.x"), "tip.x");
        assert_eq!(structured("E[1]"), "E[1]");
        assert_eq!(structured("my load.F z"), "'my load'.'F z'");
        assert_eq!(structured("it's"), "'it\\'s'");
        assert_eq!(structured("1a"), "'1a'");
        assert_eq!(structured("der"), "'der'");
        assert_eq!(structured("a..b"), "a.'_'.b");
    }
}
