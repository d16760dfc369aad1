//! Scene validation: every value is checked and refused with the field's path, the value and
//! what is allowed.

use super::*;

/// A scene error: the dotted path of the offending field and what is wrong with it.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneError {
    pub path: String,
    pub message: String,
}

impl SceneError {
    pub fn new(path: &str, message: impl Into<String>) -> Self {
        SceneError { path: path.to_string(), message: message.into() }
    }
}

impl std::fmt::Display for SceneError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.path.is_empty() {
            write!(f, "scene: {}", self.message)
        } else {
            write!(f, "scene field `{}`: {}", self.path, self.message)
        }
    }
}

impl std::error::Error for SceneError {}

/// Largest magnitude of a scene number that enters the element's products (moduli, densities,
/// thicknesses, lengths, coordinates, loads). The element multiplies a handful of them (a
/// modulus by the fourth power of an inverse length in its constitutive matrix, by an area and
/// a thickness in its energy), so values up to 1e100 keep every product inside the range of a
/// double (1e308) once the derived products below are within bounds too.
pub const MAGNITUDE_MAX: f64 = 1e100;
/// Smallest magnitude of a positive scale (modulus, density, thickness, length, mass): smaller
/// ones underflow in the same products.
pub const MAGNITUDE_MIN: f64 = 1e-100;
/// Bound of the derived products of a material with the mesh and the laminate (log10): each
/// must lie within [1e-250, 1e250], a margin of 1e58 to the double range for the sums and
/// squares the solver forms from them (norms of residuals, Newton matrices).
const PRODUCT_LG: f64 = 250.0;

fn positive(path: &str, v: f64) -> Result<(), SceneError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(SceneError::new(path, format!("value {v} is not allowed: must be finite and > 0")))
    }
}

fn finite(path: &str, v: &[f64]) -> Result<(), SceneError> {
    match v.iter().find(|x| !x.is_finite()) {
        Some(x) => Err(SceneError::new(path, format!("value {x} is not allowed: must be finite"))),
        None => Ok(()),
    }
}

/// Finite and of magnitude at most [`MAGNITUDE_MAX`] (signed quantities: coordinates, loads).
fn bounded(path: &str, v: &[f64]) -> Result<(), SceneError> {
    finite(path, v)?;
    match v.iter().find(|x| x.abs() > MAGNITUDE_MAX) {
        Some(x) => Err(SceneError::new(
            path,
            format!(
                "value {x:e} is not allowed: it overflows the element's products (magnitudes must be at most 1e100)"
            ),
        )),
        None => Ok(()),
    }
}

/// A positive scale (modulus, density, thickness, length) within [`MAGNITUDE_MIN`,
/// `MAGNITUDE_MAX`].
fn scale(path: &str, v: f64) -> Result<(), SceneError> {
    positive(path, v)?;
    let what = if v > MAGNITUDE_MAX {
        "overflows"
    } else if v < MAGNITUDE_MIN {
        "underflows"
    } else {
        return Ok(());
    };
    Err(SceneError::new(
        path,
        format!("value {v:e} is not allowed: it {what} the element's products (it must be within [1e-100, 1e100])"),
    ))
}

fn count(path: &str, n: usize, lo: usize, hi: usize) -> Result<(), SceneError> {
    if n < lo || n > hi {
        Err(SceneError::new(path, format!("value {n} is not allowed: must be in {lo}..={hi}")))
    } else {
        Ok(())
    }
}

/// A `dofs` list names each of `x, y, z, Dx, Dy, Dz` at most once.
fn dofs_ok(path: &str, dofs: &Dofs) -> Result<(), SceneError> {
    dofs.indices().map(|_| ()).map_err(|(k, msg)| SceneError::new(&format!("{path}.{k}"), msg))
}

fn nonzero_vec(path: &str, v: &[f64; 3]) -> Result<(), SceneError> {
    bounded(path, v)?;
    if v.iter().all(|x| *x == 0.0) {
        return Err(SceneError::new(path, "the zero vector is not allowed here"));
    }
    Ok(())
}

pub(crate) fn check_profile(path: &str, p: &Profile) -> Result<(), SceneError> {
    match p {
        Profile::Constant(v) => bounded(path, &[*v]),
        Profile::Step { t0, value } => finite(path, &[*t0]).and(bounded(path, &[*value])),
        Profile::Ramp { t0, t1, value } => {
            finite(path, &[*t0, *t1])?;
            bounded(path, &[*value])?;
            if t1 <= t0 {
                return Err(SceneError::new(&format!("{path}.ramp.t1"), format!("value {t1} must be > t0 = {t0}")));
            }
            Ok(())
        }
        Profile::Table(rows) => {
            if rows.is_empty() {
                return Err(SceneError::new(&format!("{path}.table"), "an empty table is not allowed"));
            }
            for (i, r) in rows.iter().enumerate() {
                finite(&format!("{path}.table.{i}"), r)?;
                bounded(&format!("{path}.table.{i}.1"), &[r[1]])?;
                if i > 0 && r[0] <= rows[i - 1][0] {
                    return Err(SceneError::new(
                        &format!("{path}.table.{i}"),
                        format!("time {} must be greater than the previous row's {}", r[0], rows[i - 1][0]),
                    ));
                }
            }
            Ok(())
        }
        Profile::Sine { amplitude, frequency, phase } => {
            finite(path, &[*frequency, *phase])?;
            bounded(&format!("{path}.sine.amplitude"), &[*amplitude])
        }
    }
}

impl Scene {
    /// Checks every value of the scene that can be checked without building the mesh; the
    /// error names the first offending field.
    pub fn validate(&self) -> Result<(), SceneError> {
        self.validate_mesh()?;
        self.validate_materials()?;
        self.validate_section()?;
        self.validate_products()?;
        self.validate_node_sets()?;
        let constraints = self.validate_constraints()?;
        self.validate_loads()?;
        self.validate_masses_and_springs()?;
        self.validate_outputs(&constraints)?;
        if let Some(r) = &self.results {
            r.validate()?;
        }
        self.validate_analysis()
    }

    /// The mesh generator or the explicit nodes and elements.
    fn validate_mesh(&self) -> Result<(), SceneError> {
        match &self.mesh {
            MeshSpec::Plate(p) => {
                bounded("mesh.plate.origin", &p.origin)?;
                nonzero_vec("mesh.plate.x_axis", &p.x_axis)?;
                nonzero_vec("mesh.plate.y_axis", &p.y_axis)?;
                let c = crate::math::cross(&p.x_axis, &p.y_axis);
                if crate::math::norm(&c) <= 1e-9 * crate::math::norm(&p.x_axis) * crate::math::norm(&p.y_axis) {
                    return Err(SceneError::new("mesh.plate.y_axis", "must not be parallel to x_axis"));
                }
                scale("mesh.plate.length_x", p.length_x)?;
                scale("mesh.plate.length_y", p.length_y)?;
                count("mesh.plate.nx", p.nx, 1, 4096)?;
                count("mesh.plate.ny", p.ny, 1, 4096)?;
            }
            MeshSpec::CylinderPanel(c) => {
                scale("mesh.cylinder_panel.radius", c.radius)?;
                scale("mesh.cylinder_panel.length", c.length)?;
                positive("mesh.cylinder_panel.angle_deg", c.angle_deg)?;
                if c.angle_deg > 360.0 {
                    return Err(SceneError::new(
                        "mesh.cylinder_panel.angle_deg",
                        format!("value {} is not allowed: must be in (0, 360]", c.angle_deg),
                    ));
                }
                count("mesh.cylinder_panel.nx", c.nx, 1, 4096)?;
                count("mesh.cylinder_panel.ny", c.ny, 1, 4096)?;
            }
            MeshSpec::File(_) => {
                return Err(SceneError::new(
                    "mesh.file",
                    "a mesh file is read relative to the scene file: load the scene with Scene::load (the CLI and the \
                     FMU do), or resolve it with scene::mesh_file::resolve before Scene::from_value",
                ))
            }
            MeshSpec::Explicit(m) => {
                if m.nodes.is_empty() {
                    return Err(SceneError::new("mesh.explicit.nodes", "an empty mesh is not allowed"));
                }
                if m.elements.is_empty() {
                    return Err(SceneError::new("mesh.explicit.elements", "an empty mesh is not allowed"));
                }
                for (i, n) in m.nodes.iter().enumerate() {
                    bounded(&format!("mesh.explicit.nodes.{i}.position"), &n.position)?;
                    nonzero_vec(&format!("mesh.explicit.nodes.{i}.gradient"), &n.gradient)?;
                }
                let ids = m.node_ids()?;
                let with_ids = m.nodes[0].id.is_some();
                for (i, e) in m.elements.iter().enumerate() {
                    for (k, &n) in e.iter().enumerate() {
                        if !ids.contains_key(&n) {
                            let what = if with_ids {
                                format!("node id {n} does not exist (no node has this `id`)")
                            } else {
                                format!("node index {n} does not exist (the mesh has {} nodes)", m.nodes.len())
                            };
                            return Err(SceneError::new(&format!("mesh.explicit.elements.{i}.{k}"), what));
                        }
                        if e[..k].contains(&n) {
                            return Err(SceneError::new(
                                &format!("mesh.explicit.elements.{i}"),
                                format!("node {n} appears twice in {e:?}"),
                            ));
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// Material constants (their stiffness is checked when the model is built).
    fn validate_materials(&self) -> Result<(), SceneError> {
        if self.materials.is_empty() {
            return Err(SceneError::new("materials", "at least one material is required"));
        }
        for (name, m) in &self.materials {
            let base = format!("materials.{name}");
            match m {
                MaterialSpec::Isotropic { e, nu, rho } => {
                    scale(&format!("{base}.isotropic.E"), *e)?;
                    scale(&format!("{base}.isotropic.rho"), *rho)?;
                    if !(nu.is_finite() && *nu > -1.0 && *nu < 0.5) {
                        return Err(SceneError::new(
                            &format!("{base}.isotropic.nu"),
                            format!("value {nu} is not allowed: an isotropic Poisson ratio must be in (-1, 0.5)"),
                        ));
                    }
                }
                MaterialSpec::Orthotropic { e, nu, g, rho } => {
                    for (i, v) in e.iter().enumerate() {
                        scale(&format!("{base}.orthotropic.E.{i}"), *v)?;
                    }
                    for (i, v) in g.iter().enumerate() {
                        scale(&format!("{base}.orthotropic.G.{i}"), *v)?;
                    }
                    bounded(&format!("{base}.orthotropic.nu"), nu)?;
                    scale(&format!("{base}.orthotropic.rho"), *rho)?;
                }
            }
            // the stiffness's positive definiteness is checked when the model is built
        }
        Ok(())
    }

    /// Layers, damping, gravity, quadrature and threads.
    fn validate_section(&self) -> Result<(), SceneError> {
        if self.layers.is_empty() {
            return Err(SceneError::new("layers", "at least one layer is required"));
        }
        for (i, l) in self.layers.iter().enumerate() {
            if !self.materials.contains_key(&l.material) {
                return Err(SceneError::new(
                    &format!("layers.{i}.material"),
                    format!(
                        "unknown material '{}' (defined: {})",
                        l.material,
                        self.materials.keys().cloned().collect::<Vec<_>>().join(", ")
                    ),
                ));
            }
            scale(&format!("layers.{i}.thickness"), l.thickness)?;
            finite(&format!("layers.{i}.angle_deg"), &[l.angle_deg])?;
        }
        if !(self.structural_damping.is_finite() && (0.0..=MAGNITUDE_MAX).contains(&self.structural_damping)) {
            return Err(SceneError::new(
                "structural_damping",
                format!("value {} is not allowed: must be finite, >= 0 and at most 1e100 (s)", self.structural_damping),
            ));
        }
        bounded("gravity", &self.gravity)?;
        count("element.in_plane_points", self.element.in_plane_points, 1, 5)?;
        count("threads", self.threads, 1, 64)?;
        count("element.thickness_points", self.element.thickness_points, 1, 5)?;
        Ok(())
    }

    /// Node set selectors.
    fn validate_node_sets(&self) -> Result<(), SceneError> {
        for (name, s) in &self.node_sets {
            let p = format!("node_sets.{name}");
            match s {
                NodeSetSpec::Indices(v) if v.is_empty() => {
                    return Err(SceneError::new(&format!("{p}.indices"), "an empty node set is not allowed"))
                }
                NodeSetSpec::Box { min, max } => {
                    finite(&format!("{p}.box.min"), min)?;
                    finite(&format!("{p}.box.max"), max)?;
                }
                NodeSetSpec::Nearest(x) => finite(&format!("{p}.nearest"), x)?,
                _ => {}
            }
        }
        Ok(())
    }

    /// `s` names a node set of the scene.
    /// Displacement control: a displacement output of a node component, a non-zero target.
    fn displacement_ok(&self, s: &StaticSpec) -> Result<(), SceneError> {
        let p = "analysis.static.displacement";
        let Some(d) = &s.displacement else {
            return Err(SceneError::new(p, "`control: displacement` needs `displacement: { output, target }`"));
        };
        match self.outputs.iter().find(|o| o.name == d.output) {
            Some(o) if o.quantity == Quantity::Displacement => {}
            Some(_) => {
                return Err(SceneError::new(
                    &format!("{p}.output"),
                    format!("output '{}' is not a displacement", d.output),
                ))
            }
            None => return Err(SceneError::new(&format!("{p}.output"), format!("no output is named '{}'", d.output))),
        }
        if !(d.target.is_finite() && d.target != 0.0) {
            return Err(SceneError::new(
                &format!("{p}.target"),
                format!("value {} is not allowed: finite and non-zero", d.target),
            ));
        }
        Ok(())
    }

    /// Arc length: positive settings, a named stop output, no prescribed motion (the path's
    /// parameter is the load factor), nonlinear geometry.
    fn arc_length_ok(&self, s: &StaticSpec) -> Result<(), SceneError> {
        let p = "analysis.static.arc_length";
        if s.geometry == Geometry::Linear {
            return Err(SceneError::new(
                "analysis.static.control",
                "arc length follows a nonlinear path: it needs `geometry: nonlinear`",
            ));
        }
        count(&format!("{p}.desired_iterations"), s.arc_length.desired_iterations, 1, 1000)?;
        count(&format!("{p}.max_increments"), s.arc_length.max_increments, 1, 1_000_000)?;
        positive(&format!("{p}.max_ratio"), s.arc_length.max_ratio)?;
        positive(&format!("{p}.max_load_factor"), s.arc_length.max_load_factor)?;
        match (&s.arc_length.stop_output, s.arc_length.stop_value) {
            (Some(name), Some(v)) => {
                if !self.outputs.iter().any(|o| &o.name == name) {
                    return Err(SceneError::new(&format!("{p}.stop_output"), format!("no output is named '{name}'")));
                }
                positive(&format!("{p}.stop_value"), v.abs())?;
            }
            (None, None) => {}
            (Some(_), None) => {
                return Err(SceneError::new(&format!("{p}.stop_value"), "`stop_output` needs a `stop_value`"))
            }
            (None, Some(_)) => {
                return Err(SceneError::new(&format!("{p}.stop_output"), "`stop_value` needs a `stop_output`"))
            }
        }
        // FMU inputs change loads between solves, which a re-solve follows by load stepping
        let with_inputs = self.loads.iter().position(|l| match l {
            LoadSpec::NodalForce { inputs, .. } | LoadSpec::NodalMoment { inputs, .. } => {
                inputs.as_ref().is_some_and(|v| v.iter().any(Option::is_some))
            }
            _ => false,
        });
        if let Some(i) = with_inputs {
            return Err(SceneError::new(
                &format!("loads.{i}"),
                "arc-length control does not take FMU inputs (a re-solve after an input change follows the \
                 loads by load stepping): use `control: load`, or drop the load's `inputs`",
            ));
        }
        match self.constraints.iter().position(|c| matches!(c, ConstraintSpec::PrescribedMotion { .. })) {
            Some(i) => Err(SceneError::new(
                &format!("constraints.{i}.prescribed_motion"),
                "arc-length control scales the loads only: prescribed motions are not supported with it",
            )),
            None => Ok(()),
        }
    }

    /// Linear statics solves with the tangent at the reference state: prescribed motions
    /// (whose nonlinear motion would enter) are refused.
    fn linear_constraints_ok(&self) -> Result<(), SceneError> {
        match self.constraints.iter().position(|c| matches!(c, ConstraintSpec::PrescribedMotion { .. })) {
            Some(i) => Err(SceneError::new(
                &format!("constraints.{i}.prescribed_motion"),
                "a linear static analysis (analysis.static.geometry = \"linear\") takes `fix` and \
                 `symmetry` constraints only: use `fix` for a support that does not move",
            )),
            None => Ok(()),
        }
    }

    fn set_ok(&self, path: &str, s: &str) -> Result<(), SceneError> {
        if self.node_sets.contains_key(s) {
            Ok(())
        } else {
            Err(SceneError::new(
                path,
                format!(
                    "unknown node set '{s}' (defined: {})",
                    self.node_sets.keys().cloned().collect::<Vec<_>>().join(", ")
                ),
            ))
        }
    }

    /// The constraints; returns their names.
    fn validate_constraints(&self) -> Result<Vec<String>, SceneError> {
        let mut cnames: Vec<String> = Vec::new();
        for (i, c) in self.constraints.iter().enumerate() {
            match c {
                ConstraintSpec::Fix { set, dofs, .. } => {
                    self.set_ok(&format!("constraints.{i}.fix.set"), set)?;
                    dofs_ok(&format!("constraints.{i}.fix.dofs"), dofs)?;
                }
                ConstraintSpec::PrescribedMotion { set, dofs, center, translation, rotation_axis, angle, .. } => {
                    let p = format!("constraints.{i}.prescribed_motion");
                    self.set_ok(&format!("{p}.set"), set)?;
                    dofs_ok(&format!("{p}.dofs"), dofs)?;
                    if let Some(c) = center {
                        bounded(&format!("{p}.center"), c)?;
                    }
                    if let Some(t) = translation {
                        for (k, pr) in t.iter().enumerate() {
                            check_profile(&format!("{p}.translation.{k}"), pr)?;
                        }
                    }
                    nonzero_vec(&format!("{p}.rotation_axis"), rotation_axis)?;
                    if let Some(a) = angle {
                        check_profile(&format!("{p}.angle"), a)?;
                    }
                }
                ConstraintSpec::Symmetry { set, point, normal, tolerance, .. } => {
                    let p = format!("constraints.{i}.symmetry");
                    if let Some(set) = set {
                        self.set_ok(&format!("{p}.set"), set)?;
                    }
                    bounded(&format!("{p}.point"), point)?;
                    nonzero_vec(&format!("{p}.normal"), normal)?;
                    if let Some(t) = tolerance {
                        positive(&format!("{p}.tolerance"), *t)?;
                    }
                }
            }
            let name = c.display_name(i);
            if cnames.contains(&name) {
                return Err(SceneError::new(
                    &format!("constraints.{i}"),
                    format!("constraint name '{name}' is used twice (give each a distinct `name`)"),
                ));
            }
            cnames.push(name);
        }
        Ok(cnames)
    }

    /// Loads and their profiles.
    fn validate_loads(&self) -> Result<(), SceneError> {
        for (i, l) in self.loads.iter().enumerate() {
            match l {
                LoadSpec::NodalForce { set, force, profile, .. } => {
                    self.set_ok(&format!("loads.{i}.nodal_force.set"), set)?;
                    bounded(&format!("loads.{i}.nodal_force.force"), force)?;
                    check_profile(&format!("loads.{i}.nodal_force.profile"), profile)?;
                }
                LoadSpec::NodalMoment { set, moment, profile, .. } => {
                    self.set_ok(&format!("loads.{i}.nodal_moment.set"), set)?;
                    bounded(&format!("loads.{i}.nodal_moment.moment"), moment)?;
                    check_profile(&format!("loads.{i}.nodal_moment.profile"), profile)?;
                }
                LoadSpec::EdgeLoad { set, force_per_length, profile } => {
                    self.set_ok(&format!("loads.{i}.edge_load.set"), set)?;
                    bounded(&format!("loads.{i}.edge_load.force_per_length"), force_per_length)?;
                    check_profile(&format!("loads.{i}.edge_load.profile"), profile)?;
                }
                LoadSpec::Pressure { pressure, profile, .. } => {
                    bounded(&format!("loads.{i}.pressure.pressure"), &[*pressure])?;
                    check_profile(&format!("loads.{i}.pressure.profile"), profile)?;
                }
            }
        }
        Ok(())
    }

    /// Point masses and springs.
    fn validate_masses_and_springs(&self) -> Result<(), SceneError> {
        for (i, m) in self.point_masses.iter().enumerate() {
            self.set_ok(&format!("point_masses.{i}.set"), &m.set)?;
            positive(&format!("point_masses.{i}.mass"), m.mass)?;
            bounded(&format!("point_masses.{i}.mass"), &[m.mass])?;
        }
        for (i, s) in self.springs.iter().enumerate() {
            self.set_ok(&format!("springs.{i}.set"), &s.set)?;
            bounded(&format!("springs.{i}.stiffness"), &s.stiffness)?;
            bounded(&format!("springs.{i}.damping"), &s.damping)?;
            if s.stiffness.iter().chain(s.damping.iter()).any(|v| *v < 0.0) {
                return Err(SceneError::new(&format!("springs.{i}"), "stiffness and damping must be >= 0"));
            }
            if let Some(a) = &s.anchor {
                bounded(&format!("springs.{i}.anchor"), a)?;
            }
        }
        Ok(())
    }

    /// Output names, components and targets.
    fn validate_outputs(&self, cnames: &[String]) -> Result<(), SceneError> {
        let mut onames: Vec<&str> = Vec::new();
        for (i, o) in self.outputs.iter().enumerate() {
            let p = format!("outputs.{i}");
            if o.name.trim().is_empty() {
                return Err(SceneError::new(&format!("{p}.name"), "an empty output name is not allowed"));
            }
            if onames.contains(&o.name.as_str()) || o.name == "time" {
                return Err(SceneError::new(
                    &format!("{p}.name"),
                    format!("output name '{}' is used twice or reserved", o.name),
                ));
            }
            onames.push(&o.name);
            let ply = matches!(
                o.quantity,
                Quantity::PlyStrain | Quantity::PlyStress | Quantity::VonMises | Quantity::EnergyDensity
            );
            if ply {
                self.validate_ply_output(&p, o)?;
            }
            let vector = !ply && !matches!(o.quantity, Quantity::KineticEnergy | Quantity::StrainEnergy);
            if vector {
                match o.component.as_deref() {
                    Some("x") | Some("y") | Some("z") => {}
                    other => {
                        return Err(SceneError::new(
                            &format!("{p}.component"),
                            format!("value {other:?} is not allowed: must be \"x\", \"y\" or \"z\""),
                        ))
                    }
                }
            }
            match o.quantity {
                Quantity::Position | Quantity::Displacement | Quantity::Velocity | Quantity::Gradient => match &o.set {
                    Some(s) => self.set_ok(&format!("{p}.set"), s)?,
                    None => return Err(SceneError::new(&format!("{p}.set"), "a node quantity needs a `set`")),
                },
                Quantity::ReactionForce | Quantity::ReactionMoment => match &o.constraint {
                    Some(c) if cnames.contains(c) => {}
                    Some(c) => {
                        return Err(SceneError::new(
                            &format!("{p}.constraint"),
                            format!("unknown constraint '{c}' (defined: {})", cnames.join(", ")),
                        ))
                    }
                    None => return Err(SceneError::new(&format!("{p}.constraint"), "a reaction needs a `constraint`")),
                },
                _ => {}
            }
        }
        Ok(())
    }

    /// A ply output: its elements, ply and component (the element indices are checked against
    /// the mesh when the model is built).
    fn validate_ply_output(&self, p: &str, o: &OutputSpec) -> Result<(), SceneError> {
        if o.elements.as_ref().is_none_or(|e| e.is_empty()) {
            return Err(SceneError::new(
                &format!("{p}.elements"),
                "a ply output needs `elements` (at least one index)",
            ));
        }
        let ply = o.ply.unwrap_or(0);
        if ply >= self.layers.len() {
            return Err(SceneError::new(
                &format!("{p}.ply"),
                format!(
                    "value {ply} is not allowed: the laminate has {} layers (0..={})",
                    self.layers.len(),
                    self.layers.len() - 1
                ),
            ));
        }
        if matches!(o.quantity, Quantity::PlyStrain | Quantity::PlyStress) {
            let names = ["11", "22", "12", "33", "13", "23"];
            if !o.component.as_deref().is_some_and(|c| names.contains(&c)) {
                return Err(SceneError::new(
                    &format!("{p}.component"),
                    format!("value {:?} is not allowed: must be one of {}", o.component, names.join(", ")),
                ));
            }
        }
        Ok(())
    }

    /// The analysis settings and the memory limit.
    fn validate_analysis(&self) -> Result<(), SceneError> {
        if let Some(m) = self.memory_limit {
            positive("memory_limit", m)?;
        }
        match &self.analysis {
            AnalysisSpec::Dynamic(d) => {
                positive("analysis.dynamic.t_end", d.t_end)?;
                positive("analysis.dynamic.dt", d.dt)?;
                if let Some(o) = d.output_interval {
                    positive("analysis.dynamic.output_interval", o)?;
                }
                let it = &d.integrator;
                if !(it.alpha.is_finite() && it.alpha >= -1.0 / 3.0 - 1e-12 && it.alpha <= 0.0) {
                    return Err(SceneError::new(
                        "analysis.dynamic.integrator.alpha",
                        format!("value {} is not allowed: must be in [-1/3, 0]", it.alpha),
                    ));
                }
                positive("analysis.dynamic.integrator.reltol", it.reltol)?;
                positive("analysis.dynamic.integrator.abstol", it.abstol)?;
                positive("analysis.dynamic.integrator.min_step", it.min_step)?;
                count("analysis.dynamic.integrator.max_iterations", it.max_iterations, 1, 1000)?;
                if let Some(tol) = it.error_tolerance {
                    if !(tol.is_finite() && tol > 0.0 && tol <= 0.1) {
                        return Err(SceneError::new(
                            "analysis.dynamic.integrator.error_tolerance",
                            format!("value {tol} is not allowed: must be in (0, 0.1] (a relative error)"),
                        ));
                    }
                }
                if let Some(f) = it.error_floor {
                    positive("analysis.dynamic.integrator.error_floor", f)?;
                }
            }
            AnalysisSpec::Static(s) => {
                static_spec("analysis.static", s)?;
                if s.geometry == Geometry::Linear {
                    self.linear_constraints_ok()?;
                }
                if s.control != Control::Load {
                    self.arc_length_ok(s)?;
                }
                if s.control == Control::Displacement {
                    self.displacement_ok(s)?;
                }
            }
            AnalysisSpec::Modal(m) => {
                count("analysis.modal.modes", m.modes, 1, 1000)?;
                if let Some(f) = m.shift {
                    if !(f.is_finite() && f >= 0.0) {
                        return Err(SceneError::new(
                            "analysis.modal.shift",
                            format!("value {f} is not allowed: must be a finite frequency >= 0 (Hz)"),
                        ));
                    }
                }
                positive("analysis.modal.tolerance", m.tolerance)?;
                count("analysis.modal.max_iterations", m.max_iterations, 1, 100000)?;
                if let Some(s) = &m.preload {
                    static_spec("analysis.modal.preload", s)?;
                }
            }
        }
        Ok(())
    }
}

/// The settings of a static solve at `path`.
fn static_spec(path: &str, s: &StaticSpec) -> Result<(), SceneError> {
    count(&format!("{path}.load_steps"), s.load_steps, 1, 100000)?;
    count(&format!("{path}.max_iterations"), s.max_iterations, 1, 1000)?;
    positive(&format!("{path}.tolerance"), s.tolerance)?;
    positive(&format!("{path}.min_increment"), s.min_increment)
}

/// The lengths of the element's products (m): `small`, the shortest element edge or the
/// laminate's thickness; `large`, the mesh's extent or the thickness; `thickness`.
struct Lengths {
    small: f64,
    large: f64,
    thickness: f64,
}

/// The shortest non-zero element edge and the largest bounding-box extent of an explicit mesh
/// (zero edges are left to the model's det J0 check).
fn explicit_lengths(m: &ExplicitMeshSpec) -> (f64, f64) {
    let ids = m.node_ids().unwrap_or_default();
    let pos = |id: &usize| ids.get(id).map(|&i| m.nodes[i].position);
    let mut edge = f64::INFINITY;
    for e in &m.elements {
        for k in 0..4 {
            if let (Some(a), Some(b)) = (pos(&e[k]), pos(&e[(k + 1) % 4])) {
                let d = crate::math::norm(&crate::math::sub(&a, &b));
                if d > 0.0 {
                    edge = edge.min(d);
                }
            }
        }
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for n in &m.nodes {
        for d in 0..3 {
            lo[d] = lo[d].min(n.position[d]);
            hi[d] = hi[d].max(n.position[d]);
        }
    }
    (edge, (0..3).map(|d| hi[d] - lo[d]).fold(0.0, f64::max))
}

/// The moduli of material `name` with the field each comes from (an isotropic shear modulus
/// E / (2 (1 + nu)) is named by its E), and its density's field and value.
fn moduli(name: &str, m: &MaterialSpec) -> (Vec<(String, f64)>, (String, f64)) {
    let base = format!("materials.{name}");
    match m {
        MaterialSpec::Isotropic { e, nu, rho } => {
            let p = format!("{base}.isotropic.E");
            (vec![(p.clone(), *e), (p, e / (2.0 * (1.0 + nu)))], (format!("{base}.isotropic.rho"), *rho))
        }
        MaterialSpec::Orthotropic { e, g, rho, .. } => {
            let mut v: Vec<(String, f64)> =
                e.iter().enumerate().map(|(i, x)| (format!("{base}.orthotropic.E.{i}"), *x)).collect();
            v.extend(g.iter().enumerate().map(|(i, x)| (format!("{base}.orthotropic.G.{i}"), *x)));
            (v, (format!("{base}.orthotropic.rho"), *rho))
        }
    }
}

/// One derived product `what` of the value at `path`, given by its log10 `lg`: refused above
/// 1e250 when `upper`, below 1e-250 otherwise.
fn product(path: &str, value: f64, lg: f64, upper: bool, what: &str, lengths: &str) -> Result<(), SceneError> {
    let (bad, verb, bound) =
        if upper { (lg > PRODUCT_LG, "overflows", "1e250") } else { (lg < -PRODUCT_LG, "underflows", "1e-250") };
    if !bad {
        return Ok(());
    }
    Err(SceneError::new(
        path,
        format!("value {value:e} is not allowed: {what} = 1e{lg:.0} {verb} the bound {bound} of the element's products {lengths}"),
    ))
}

impl Scene {
    /// The lengths of the element's products, from the mesh generator's parameters or the
    /// explicit nodes, and the layers.
    fn lengths(&self) -> Lengths {
        let h: f64 = self.layers.iter().map(|l| l.thickness).sum();
        let (edge, extent) = match &self.mesh {
            MeshSpec::Plate(p) => {
                ((p.length_x / p.nx as f64).min(p.length_y / p.ny as f64), p.length_x.max(p.length_y))
            }
            MeshSpec::CylinderPanel(c) => {
                let arc = c.radius * c.angle_deg.to_radians();
                ((arc / c.nx as f64).min(c.length / c.ny as f64), arc.max(c.length).max(c.radius))
            }
            MeshSpec::Explicit(m) => explicit_lengths(m),
            // refused by validate_mesh before the products are checked
            MeshSpec::File(_) => (1.0, 1.0),
        };
        Lengths { small: edge.min(h), large: extent.max(h), thickness: h }
    }

    /// The products of each material that a layer uses with the mesh's lengths s (shortest),
    /// L (largest) and the thickness h stay within [1e-250, 1e250]: E / s^4 and E / L^4 (the
    /// constitutive matrix in element coordinates), E L^2 h (the strain energy at unit strain),
    /// E s^3 (the bending stiffness), rho L^2 h and rho s^3 (the mass), for every modulus E.
    fn validate_products(&self) -> Result<(), SceneError> {
        let l = self.lengths();
        let (s, big, h) = (l.small.log10(), l.large.log10(), l.thickness.log10());
        let lengths = format!(
            "(s = {:.3e} m the shortest element edge or the thickness, L = {:.3e} m the mesh's extent or the \
             thickness, h = {:.3e} m the thickness)",
            l.small, l.large, l.thickness
        );
        for (name, m) in &self.materials {
            if !self.layers.iter().any(|layer| &layer.material == name) {
                continue;
            }
            let (mods, (rho_path, rho)) = moduli(name, m);
            for (path, e) in mods {
                let lg = e.log10();
                product(&path, e, lg - 4.0 * s, true, "E / s^4 (Pa/m^4)", &lengths)?;
                product(&path, e, lg - 4.0 * big, false, "E / L^4 (Pa/m^4)", &lengths)?;
                product(&path, e, lg + 2.0 * big + h, true, "E L^2 h (J)", &lengths)?;
                product(&path, e, lg + 3.0 * s, false, "E s^3 (N m)", &lengths)?;
            }
            let lg = rho.log10();
            product(&rho_path, rho, lg + 2.0 * big + h, true, "rho L^2 h (kg)", &lengths)?;
            product(&rho_path, rho, lg + 3.0 * s, false, "rho s^3 (kg)", &lengths)?;
        }
        Ok(())
    }
}
