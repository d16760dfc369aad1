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

fn count(path: &str, n: usize, lo: usize, hi: usize) -> Result<(), SceneError> {
    if n < lo || n > hi {
        Err(SceneError::new(path, format!("value {n} is not allowed: must be in {lo}..={hi}")))
    } else {
        Ok(())
    }
}

fn nonzero_vec(path: &str, v: &[f64; 3]) -> Result<(), SceneError> {
    finite(path, v)?;
    if v.iter().all(|x| *x == 0.0) {
        return Err(SceneError::new(path, "the zero vector is not allowed here"));
    }
    Ok(())
}

pub(crate) fn check_profile(path: &str, p: &Profile) -> Result<(), SceneError> {
    match p {
        Profile::Constant(v) => finite(path, &[*v]),
        Profile::Step { t0, value } => finite(path, &[*t0, *value]),
        Profile::Ramp { t0, t1, value } => {
            finite(path, &[*t0, *t1, *value])?;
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
                if i > 0 && r[0] <= rows[i - 1][0] {
                    return Err(SceneError::new(
                        &format!("{path}.table.{i}"),
                        format!("time {} must be greater than the previous row's {}", r[0], rows[i - 1][0]),
                    ));
                }
            }
            Ok(())
        }
        Profile::Sine { amplitude, frequency, phase } => finite(path, &[*amplitude, *frequency, *phase]),
    }
}

impl Scene {
    /// Checks every value of the scene that can be checked without building the mesh; the
    /// error names the first offending field.
    pub fn validate(&self) -> Result<(), SceneError> {
        self.validate_mesh()?;
        self.validate_materials()?;
        self.validate_section()?;
        self.validate_node_sets()?;
        let constraints = self.validate_constraints()?;
        self.validate_loads()?;
        self.validate_masses_and_springs()?;
        self.validate_outputs(&constraints)?;
        self.validate_analysis()
    }

    /// The mesh generator or the explicit nodes and elements.
    fn validate_mesh(&self) -> Result<(), SceneError> {
        match &self.mesh {
            MeshSpec::Plate(p) => {
                finite("mesh.plate.origin", &p.origin)?;
                nonzero_vec("mesh.plate.x_axis", &p.x_axis)?;
                nonzero_vec("mesh.plate.y_axis", &p.y_axis)?;
                let c = crate::math::cross(&p.x_axis, &p.y_axis);
                if crate::math::norm(&c) <= 1e-9 * crate::math::norm(&p.x_axis) * crate::math::norm(&p.y_axis) {
                    return Err(SceneError::new("mesh.plate.y_axis", "must not be parallel to x_axis"));
                }
                positive("mesh.plate.length_x", p.length_x)?;
                positive("mesh.plate.length_y", p.length_y)?;
                count("mesh.plate.nx", p.nx, 1, 4096)?;
                count("mesh.plate.ny", p.ny, 1, 4096)?;
            }
            MeshSpec::CylinderPanel(c) => {
                positive("mesh.cylinder_panel.radius", c.radius)?;
                positive("mesh.cylinder_panel.length", c.length)?;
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
                    finite(&format!("mesh.explicit.nodes.{i}.position"), &n.position)?;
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
                    positive(&format!("{base}.isotropic.E"), *e)?;
                    positive(&format!("{base}.isotropic.rho"), *rho)?;
                    if !(nu.is_finite() && *nu > -1.0 && *nu < 0.5) {
                        return Err(SceneError::new(
                            &format!("{base}.isotropic.nu"),
                            format!("value {nu} is not allowed: an isotropic Poisson ratio must be in (-1, 0.5)"),
                        ));
                    }
                }
                MaterialSpec::Orthotropic { e, nu, g, rho } => {
                    for (i, v) in e.iter().enumerate() {
                        positive(&format!("{base}.orthotropic.E.{i}"), *v)?;
                    }
                    for (i, v) in g.iter().enumerate() {
                        positive(&format!("{base}.orthotropic.G.{i}"), *v)?;
                    }
                    finite(&format!("{base}.orthotropic.nu"), nu)?;
                    positive(&format!("{base}.orthotropic.rho"), *rho)?;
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
            positive(&format!("layers.{i}.thickness"), l.thickness)?;
            finite(&format!("layers.{i}.angle_deg"), &[l.angle_deg])?;
        }
        if !(self.structural_damping.is_finite() && self.structural_damping >= 0.0) {
            return Err(SceneError::new(
                "structural_damping",
                format!("value {} is not allowed: must be finite and >= 0 (s)", self.structural_damping),
            ));
        }
        finite("gravity", &self.gravity)?;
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
            let name = match c {
                ConstraintSpec::Fix { name, set, .. } => {
                    self.set_ok(&format!("constraints.{i}.fix.set"), set)?;
                    name.clone().unwrap_or_else(|| set.clone())
                }
                ConstraintSpec::PrescribedMotion { name, set, center, translation, rotation_axis, angle, .. } => {
                    let p = format!("constraints.{i}.prescribed_motion");
                    self.set_ok(&format!("{p}.set"), set)?;
                    if let Some(c) = center {
                        finite(&format!("{p}.center"), c)?;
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
                    name.clone().unwrap_or_else(|| set.clone())
                }
            };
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
                    finite(&format!("loads.{i}.nodal_force.force"), force)?;
                    check_profile(&format!("loads.{i}.nodal_force.profile"), profile)?;
                }
                LoadSpec::NodalMoment { set, moment, profile, .. } => {
                    self.set_ok(&format!("loads.{i}.nodal_moment.set"), set)?;
                    finite(&format!("loads.{i}.nodal_moment.moment"), moment)?;
                    check_profile(&format!("loads.{i}.nodal_moment.profile"), profile)?;
                }
                LoadSpec::EdgeLoad { set, force_per_length, profile } => {
                    self.set_ok(&format!("loads.{i}.edge_load.set"), set)?;
                    finite(&format!("loads.{i}.edge_load.force_per_length"), force_per_length)?;
                    check_profile(&format!("loads.{i}.edge_load.profile"), profile)?;
                }
                LoadSpec::Pressure { pressure, profile, .. } => {
                    finite(&format!("loads.{i}.pressure.pressure"), &[*pressure])?;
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
        }
        for (i, s) in self.springs.iter().enumerate() {
            self.set_ok(&format!("springs.{i}.set"), &s.set)?;
            finite(&format!("springs.{i}.stiffness"), &s.stiffness)?;
            finite(&format!("springs.{i}.damping"), &s.damping)?;
            if s.stiffness.iter().chain(s.damping.iter()).any(|v| *v < 0.0) {
                return Err(SceneError::new(&format!("springs.{i}"), "stiffness and damping must be >= 0"));
            }
            if let Some(a) = &s.anchor {
                finite(&format!("springs.{i}.anchor"), a)?;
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
            let vector = !matches!(o.quantity, Quantity::KineticEnergy | Quantity::StrainEnergy);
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

    /// The analysis settings.
    fn validate_analysis(&self) -> Result<(), SceneError> {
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
            }
            AnalysisSpec::Static(s) => {
                count("analysis.static.load_steps", s.load_steps, 1, 100000)?;
                count("analysis.static.max_iterations", s.max_iterations, 1, 1000)?;
                positive("analysis.static.tolerance", s.tolerance)?;
                positive("analysis.static.min_increment", s.min_increment)?;
            }
        }
        Ok(())
    }
}
