//! The model: everything the solver needs, built once from a validated scene — reference
//! element data, the DOF map (free / fixed / prescribed), loads, constraints and outputs.

use crate::element::{ElementRef, Quadrature, Remedies};
use crate::material::Material;
use crate::math::*;
use crate::mesh::Mesh;
use crate::scene::*;
use crate::section::{Layer, Section};
use std::collections::BTreeMap;

/// Errors building a model from a scene.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelError {
    Scene(SceneError),
}

impl std::fmt::Display for ModelError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ModelError::Scene(e) => write!(f, "{e}"),
        }
    }
}
impl std::error::Error for ModelError {}
impl From<SceneError> for ModelError {
    fn from(e: SceneError) -> Self {
        ModelError::Scene(e)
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
}

/// Analysis settings.
#[derive(Clone, Debug)]
pub enum Analysis {
    Dynamic(DynamicSpec),
    Static(StaticSpec),
}

/// A model built from a scene.
#[derive(Clone, Debug)]
pub struct Model {
    pub name: String,
    pub mesh: Mesh,
    pub section: Section,
    pub elements: Vec<ElementRef>,
    pub node_sets: BTreeMap<String, Vec<usize>>,
    pub dofs: Vec<Dof>,
    /// Global index of each free coordinate.
    pub free: Vec<usize>,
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
    /// Total mass (kg), elements and point masses.
    pub total_mass: f64,
    /// Threads for element evaluation.
    pub threads: usize,
}

/// `ids`: node id -> node index for an explicit mesh whose nodes have ids.
fn resolve_set(
    mesh: &Mesh,
    ids: Option<&BTreeMap<usize, usize>>,
    name: &str,
    spec: &NodeSetSpec,
) -> Result<Vec<usize>, SceneError> {
    let path = format!("node_sets.{name}");
    let nodes: Vec<usize> = match spec {
        NodeSetSpec::Indices(v) => {
            let mut v = v.clone();
            for (i, n) in v.iter_mut().enumerate() {
                match ids {
                    Some(ids) => match ids.get(n) {
                        Some(&k) => *n = k,
                        None => {
                            return Err(SceneError::new(
                                &format!("{path}.indices.{i}"),
                                format!("node id {n} does not exist (no node of mesh.explicit has this `id`)"),
                            ))
                        }
                    },
                    None if *n >= mesh.num_nodes() => {
                        return Err(SceneError::new(
                            &format!("{path}.indices.{i}"),
                            format!("node index {n} does not exist (the mesh has {} nodes)", mesh.num_nodes()),
                        ))
                    }
                    None => {}
                }
            }
            v.sort_unstable();
            v.dedup();
            v
        }
        NodeSetSpec::Box { min, max } => (0..mesh.num_nodes())
            .filter(|&n| (0..3).all(|d| mesh.positions[n][d] >= min[d] && mesh.positions[n][d] <= max[d]))
            .collect(),
        NodeSetSpec::Nearest(p) => {
            let mut best = 0;
            let mut bd = f64::INFINITY;
            for n in 0..mesh.num_nodes() {
                let d = norm(&sub(&mesh.positions[n], p));
                if d < bd {
                    bd = d;
                    best = n;
                }
            }
            vec![best]
        }
    };
    if nodes.is_empty() {
        return Err(SceneError::new(&path, "the selector matches no node"));
    }
    Ok(nodes)
}

/// The mesh, and for an explicit mesh with node ids the map id -> node index.
fn build_mesh(spec: &MeshSpec) -> Result<(Mesh, Option<BTreeMap<usize, usize>>), SceneError> {
    Ok(match spec {
        MeshSpec::Plate(p) => (Mesh::plate(p.origin, p.x_axis, p.y_axis, p.length_x, p.length_y, p.nx, p.ny), None),
        MeshSpec::CylinderPanel(c) => {
            (Mesh::cylinder_panel(c.radius, c.angle_deg.to_radians(), c.length, c.nx, c.ny), None)
        }
        MeshSpec::Explicit(m) => {
            let ids = m.node_ids()?;
            let index = |i: usize, k: usize, n: usize| {
                ids.get(&n).copied().ok_or_else(|| {
                    SceneError::new(&format!("mesh.explicit.elements.{i}.{k}"), format!("node {n} does not exist"))
                })
            };
            let mut elements = Vec::with_capacity(m.elements.len());
            for (i, e) in m.elements.iter().enumerate() {
                elements.push([index(i, 0, e[0])?, index(i, 1, e[1])?, index(i, 2, e[2])?, index(i, 3, e[3])?]);
            }
            let mesh = Mesh {
                positions: m.nodes.iter().map(|n| n.position).collect(),
                gradients: m.nodes.iter().map(|n| n.gradient).collect(),
                elements,
            };
            (mesh, m.nodes.iter().any(|n| n.id.is_some()).then_some(ids))
        }
    })
}

/// A static analysis needs every connected part of the mesh held against all six rigid-body
/// motions, or its tangent is singular. For each part, the six infinitesimal rigid motions of
/// the reference configuration (translations; rotations about the part's centroid, scaled by its
/// size, moving positions by w x (X - c) and gradients by w x D) are restricted to the held
/// coordinates (fixed or prescribed, and springs with positive stiffness); a motion that none of
/// them sees is an eigenvector of the 6x6 Gram matrix with a zero eigenvalue. The error says
/// which motion is free.
fn check_held(mesh: &Mesh, dofs: &[Dof], springs: &[Spring]) -> Result<(), SceneError> {
    let nn = mesh.num_nodes();
    // connected parts (union-find over the elements)
    let mut parent: Vec<usize> = (0..nn).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for e in &mesh.elements {
        for k in 1..4 {
            let (a, b) = (root(&mut parent, e[0]), root(&mut parent, e[k]));
            parent[a] = b;
        }
    }
    let mut parts: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
    for n in 0..nn {
        let r = root(&mut parent, n);
        parts.entry(r).or_default().push(n);
    }
    let mut spring_k = vec![[0.0f64; 3]; nn];
    for s in springs {
        for d in 0..3 {
            spring_k[s.node][d] += s.k[d];
        }
    }
    for nodes in parts.values() {
        let mut c = [0.0; 3];
        for &n in nodes {
            c = add(&c, &mesh.positions[n]);
        }
        let c = scale(&c, 1.0 / nodes.len() as f64);
        let size = nodes.iter().map(|&n| norm(&sub(&mesh.positions[n], &c))).fold(0.0, f64::max).max(1e-300);
        let mut g = nalgebra::Matrix6::<f64>::zeros();
        let mut add_row = |m: &[f64; 6]| {
            for i in 0..6 {
                for j in 0..6 {
                    g[(i, j)] += m[i] * m[j];
                }
            }
        };
        for &n in nodes {
            let x = scale(&sub(&mesh.positions[n], &c), 1.0 / size);
            let dvec = mesh.gradients[n];
            for d in 0..6 {
                let held =
                    matches!(dofs[6 * n + d], Dof::Fixed | Dof::Prescribed(_)) || (d < 3 && spring_k[n][d] > 0.0);
                if !held {
                    continue;
                }
                // row: coordinate (n, d) under each of the six unit motions
                let mut m = [0.0; 6];
                for w in 0..3 {
                    let mut axis = [0.0; 3];
                    axis[w] = 1.0;
                    if d < 3 {
                        m[w] = if w == d { 1.0 } else { 0.0 };
                        m[3 + w] = cross(&axis, &x)[d];
                    } else {
                        m[3 + w] = cross(&axis, &dvec)[d - 3];
                    }
                }
                add_row(&m);
            }
        }
        let eig = nalgebra::SymmetricEigen::new(g);
        let (mut kmin, mut kmax) = (0, 0);
        for k in 0..6 {
            if eig.eigenvalues[k] < eig.eigenvalues[kmin] {
                kmin = k;
            }
            if eig.eigenvalues[k] > eig.eigenvalues[kmax] {
                kmax = k;
            }
        }
        let (lmin, lmax) = (eig.eigenvalues[kmin], eig.eigenvalues[kmax]);
        if lmax > 0.0 && lmin > 1e-9 * lmax {
            continue;
        }
        let v = eig.eigenvectors.column(kmin);
        let t = [v[0], v[1], v[2]];
        let w = [v[3] / size, v[4] / size, v[5] / size];
        let fmt = |a: &[f64; 3]| {
            let n = norm(a);
            let u = scale(a, 1.0 / n);
            let r = |x: f64| if x.abs() < 5e-7 { 0.0 } else { (x * 1e6).round() / 1e6 };
            format!("[{}, {}, {}]", r(u[0]), r(u[1]), r(u[2]))
        };
        let motion = if norm(&w) * size < 1e-6 {
            format!("the translation along {}", fmt(&t))
        } else {
            // velocity t + w x (X - c) = w x (X - p) with p = c + (w x t) / |w|^2 (plus a slide
            // along the axis)
            let p = add(&c, &scale(&cross(&w, &t), 1.0 / dot(&w, &w)));
            let r = |x: f64| (x * 1e6).round() / 1e6 + 0.0;
            format!("the rotation about the axis {} through [{}, {}, {}] m", fmt(&w), r(p[0]), r(p[1]), r(p[2]))
        };
        let part = if parts.len() > 1 {
            format!(" of the mesh part with nodes {}..{} ({} nodes)", nodes[0], nodes[nodes.len() - 1], nodes.len())
        } else {
            String::new()
        };
        return Err(SceneError::new(
            "constraints",
            format!(
                "the static analysis leaves a rigid-body motion free: {motion}{part} is held by no constraint or \
                 spring, so the stiffness is singular; fix more nodes or coordinates, add springs, or run a \
                 dynamic analysis"
            ),
        ));
    }
    Ok(())
}

fn material_of(spec: &MaterialSpec) -> Material {
    match spec {
        MaterialSpec::Isotropic { e, nu, rho } => Material::isotropic(*e, *nu, *rho),
        MaterialSpec::Orthotropic { e, nu, g, rho } => Material { e: *e, nu: *nu, g: *g, rho: *rho },
    }
}

fn component(c: &Option<String>) -> usize {
    match c.as_deref() {
        Some("y") => 1,
        Some("z") => 2,
        _ => 0,
    }
}

impl Model {
    /// Builds the model from a validated scene.
    pub fn new(scene: &Scene) -> Result<Model, ModelError> {
        scene.validate()?;
        let (mesh, node_ids) = build_mesh(&scene.mesh)?;
        let section = Section {
            layers: scene
                .layers
                .iter()
                .map(|l| Layer {
                    material: material_of(&scene.materials[&l.material]),
                    thickness: l.thickness,
                    angle: l.angle_deg.to_radians(),
                })
                .collect(),
            damping: scene.structural_damping,
        };
        let quad = Quadrature { in_plane: scene.element.in_plane_points, thickness: scene.element.thickness_points };
        let remedies = Remedies { ans: scene.element.ans, eas: scene.element.eas };
        // Gradients must start normal to the surface and of unit length.
        let mut elements = Vec::with_capacity(mesh.elements.len());
        for e in 0..mesh.elements.len() {
            let q0 = mesh.element_vectors(e);
            let explicit = matches!(scene.mesh, MeshSpec::Explicit(_));
            let elem_path = if explicit {
                format!("mesh.explicit.elements.{e}")
            } else {
                format!("mesh (generated element {e}, nodes {:?})", mesh.elements[e])
            };
            let er = ElementRef::new(&q0, &section, quad, remedies)
                .map_err(|g| SceneError::new(&elem_path, format!("{g}")))?;
            // normal check at the nodes: D . (X_xi x X_eta) direction
            for k in 0..4 {
                let a = crate::element::shape::NODE_XI[k];
                let s = crate::element::shape::coefficient_vectors(a[0], a[1], 0.0, er.thickness);
                let xx = crate::element::reference::combine(&s[0], &q0);
                let xe = crate::element::reference::combine(&s[1], &q0);
                let n = normalize(&cross(&xx, &xe));
                let d = q0[2 * k + 1];
                let dn = norm(&d);
                let cosang = dot(&n, &d) / dn;
                if (dn - 1.0).abs() > 1e-3 || cosang < (45f64).to_radians().cos() {
                    let node = mesh.elements[e][k];
                    let node_path = if explicit {
                        format!("mesh.explicit.nodes.{node}.gradient")
                    } else {
                        format!("mesh (generated node {node}) gradient")
                    };
                    return Err(SceneError::new(
                        &node_path,
                        format!(
                            "gradient {:?} (length {dn:.4}) is {:.2} degrees from the shell normal of element \
                             {e}: it must be a unit vector within 45 degrees of the element normal",
                            d,
                            cosang.clamp(-1.0, 1.0).acos().to_degrees()
                        ),
                    )
                    .into());
                }
            }
            elements.push(er);
        }
        let mut node_sets = BTreeMap::new();
        for (name, spec) in &scene.node_sets {
            node_sets.insert(name.clone(), resolve_set(&mesh, node_ids.as_ref(), name, spec)?);
        }
        let nn = mesh.num_nodes();
        let ndof = 6 * nn;
        let mut inputs: Vec<String> = Vec::new();
        let mut input_kinds: Vec<InputKind> = Vec::new();
        let mut input_index =
            |name: &Option<String>, kind: InputKind, path: &str| -> Result<Option<usize>, SceneError> {
                match name {
                    None => Ok(None),
                    Some(n) => match inputs.iter().position(|x| x == n) {
                        Some(i) if input_kinds[i] == kind => Ok(Some(i)),
                        Some(i) => Err(SceneError::new(
                            path,
                            format!(
                                "input '{n}' already drives a {:?}; an input drives one kind of quantity",
                                input_kinds[i]
                            ),
                        )),
                        None => {
                            if n.trim().is_empty() {
                                return Err(SceneError::new(path, "an empty input name is not allowed"));
                            }
                            inputs.push(n.clone());
                            input_kinds.push(kind);
                            Ok(Some(inputs.len() - 1))
                        }
                    },
                }
            };
        let mut dofs = vec![Dof::Free(0); ndof];
        let mut constraints = Vec::new();
        for (i, c) in scene.constraints.iter().enumerate() {
            let (name, set, sel, motion, center) = match c {
                ConstraintSpec::Fix { name, set, dofs } => (name, set, *dofs, None, None),
                ConstraintSpec::PrescribedMotion {
                    name,
                    set,
                    dofs,
                    center,
                    translation,
                    rotation_axis,
                    angle,
                    translation_inputs,
                    angle_input,
                } => (
                    name,
                    set,
                    *dofs,
                    Some(Motion {
                        translation_inputs: {
                            let p = format!("constraints.{i}.prescribed_motion.translation_inputs");
                            let ti = translation_inputs.clone().unwrap_or([None, None, None]);
                            [
                                input_index(&ti[0], InputKind::Translation, &p)?,
                                input_index(&ti[1], InputKind::Translation, &p)?,
                                input_index(&ti[2], InputKind::Translation, &p)?,
                            ]
                        },
                        angle_input: input_index(
                            angle_input,
                            InputKind::Angle,
                            &format!("constraints.{i}.prescribed_motion.angle_input"),
                        )?,
                        translation: translation.clone().unwrap_or([
                            Profile::Constant(0.0),
                            Profile::Constant(0.0),
                            Profile::Constant(0.0),
                        ]),
                        axis: *rotation_axis,
                        angle: angle.clone().unwrap_or(Profile::Constant(0.0)),
                    }),
                    *center,
                ),
            };
            let nodes = node_sets[set].clone();
            let mut cdofs = Vec::new();
            for &n in &nodes {
                let range = match sel {
                    DofSelection::All => 0..6,
                    DofSelection::Position => 0..3,
                    DofSelection::Gradient => 3..6,
                };
                for d in range {
                    let g = 6 * n + d;
                    if dofs[g] != Dof::Free(0) {
                        return Err(SceneError::new(
                            &format!("constraints.{i}"),
                            format!("node {n} coordinate {d} is already constrained by another constraint"),
                        )
                        .into());
                    }
                    dofs[g] = if motion.is_some() { Dof::Prescribed(constraints.len()) } else { Dof::Fixed };
                    cdofs.push(g);
                }
            }
            let centroid = {
                let mut c = [0.0; 3];
                for &n in &nodes {
                    c = add(&c, &mesh.positions[n]);
                }
                scale(&c, 1.0 / nodes.len() as f64)
            };
            constraints.push(Constraint {
                name: name.clone().unwrap_or_else(|| set.clone()),
                nodes,
                dofs: cdofs,
                motion,
                center: center.unwrap_or(centroid),
            });
        }
        let mut free = Vec::new();
        for g in 0..ndof {
            if dofs[g] == Dof::Free(0) {
                dofs[g] = Dof::Free(free.len());
                free.push(g);
            }
        }
        // Loads.
        let mut loads = Vec::new();
        for (i, l) in scene.loads.iter().enumerate() {
            match l {
                LoadSpec::NodalForce { set, force, profile, inputs } => {
                    let p = format!("loads.{i}.nodal_force.inputs");
                    let v = inputs.clone().unwrap_or([None, None, None]);
                    let ins = [
                        input_index(&v[0], InputKind::Force, &p)?,
                        input_index(&v[1], InputKind::Force, &p)?,
                        input_index(&v[2], InputKind::Force, &p)?,
                    ];
                    loads.push(Load::NodalForce {
                        nodes: node_sets[set].clone(),
                        force: *force,
                        profile: profile.clone(),
                        inputs: ins,
                    })
                }
                LoadSpec::NodalMoment { set, moment, profile, inputs } => {
                    let p = format!("loads.{i}.nodal_moment.inputs");
                    let v = inputs.clone().unwrap_or([None, None, None]);
                    let ins = [
                        input_index(&v[0], InputKind::Moment, &p)?,
                        input_index(&v[1], InputKind::Moment, &p)?,
                        input_index(&v[2], InputKind::Moment, &p)?,
                    ];
                    loads.push(Load::NodalMoment {
                        nodes: node_sets[set].clone(),
                        moment: *moment,
                        profile: profile.clone(),
                        inputs: ins,
                    })
                }
                LoadSpec::EdgeLoad { set, force_per_length, profile } => {
                    let members = &node_sets[set];
                    let mut edge_count: BTreeMap<(usize, usize), usize> = BTreeMap::new();
                    for el in &mesh.elements {
                        for k in 0..4 {
                            let (a, b) = (el[k], el[(k + 1) % 4]);
                            *edge_count.entry((a.min(b), a.max(b))).or_default() += 1;
                        }
                    }
                    let mut forces: BTreeMap<usize, V3> = BTreeMap::new();
                    for (&(a, b), &cnt) in &edge_count {
                        if cnt == 1 && members.binary_search(&a).is_ok() && members.binary_search(&b).is_ok() {
                            let len = norm(&sub(&mesh.positions[a], &mesh.positions[b]));
                            let f = scale(force_per_length, 0.5 * len);
                            for n in [a, b] {
                                let e = forces.entry(n).or_insert([0.0; 3]);
                                *e = add(e, &f);
                            }
                        }
                    }
                    if forces.is_empty() {
                        return Err(SceneError::new(
                            &format!("loads.{i}.edge_load.set"),
                            format!("node set '{set}' contains no boundary edge (both end nodes in the set)"),
                        )
                        .into());
                    }
                    loads.push(Load::Nodal { forces: forces.into_iter().collect(), profile: profile.clone() });
                }
                LoadSpec::Pressure { pressure, elements: els, profile } => {
                    let list = match els {
                        Some(v) => {
                            for (k, &e) in v.iter().enumerate() {
                                if e >= mesh.elements.len() {
                                    return Err(SceneError::new(
                                        &format!("loads.{i}.pressure.elements.{k}"),
                                        format!("element {e} does not exist (the mesh has {})", mesh.elements.len()),
                                    )
                                    .into());
                                }
                            }
                            v.clone()
                        }
                        None => (0..mesh.elements.len()).collect(),
                    };
                    loads.push(Load::Pressure { elements: list, pressure: *pressure, profile: profile.clone() });
                }
            }
        }
        let mut point_mass = vec![0.0; nn];
        for m in &scene.point_masses {
            for &n in &node_sets[&m.set] {
                point_mass[n] += m.mass;
            }
        }
        let mut springs = Vec::new();
        for s in &scene.springs {
            for &n in &node_sets[&s.set] {
                springs.push(Spring {
                    node: n,
                    k: s.stiffness,
                    c: s.damping,
                    anchor: s.anchor.unwrap_or(mesh.positions[n]),
                });
            }
        }
        let mut outputs = Vec::new();
        for (i, o) in scene.outputs.iter().enumerate() {
            let target = match o.quantity {
                Quantity::Position | Quantity::Displacement | Quantity::Velocity | Quantity::Gradient => {
                    let set = o.set.as_ref().unwrap();
                    let nodes = &node_sets[set];
                    if nodes.len() != 1 {
                        return Err(SceneError::new(
                            &format!("outputs.{i}.set"),
                            format!("node set '{set}' holds {} nodes: a node output needs exactly one", nodes.len()),
                        )
                        .into());
                    }
                    nodes[0]
                }
                Quantity::ReactionForce | Quantity::ReactionMoment => {
                    let c = o.constraint.as_ref().unwrap();
                    constraints.iter().position(|k| &k.name == c).unwrap()
                }
                _ => 0,
            };
            outputs.push(Output {
                name: o.name.clone(),
                quantity: o.quantity,
                target,
                component: component(&o.component),
            });
        }
        let analysis = match &scene.analysis {
            AnalysisSpec::Dynamic(d) => Analysis::Dynamic(d.clone()),
            AnalysisSpec::Static(s) => Analysis::Static(s.clone()),
        };
        if matches!(analysis, Analysis::Static(_)) {
            check_held(&mesh, &dofs, &springs)?;
        }
        let total_mass = elements.iter().map(|e| e.mass).sum::<f64>() + point_mass.iter().sum::<f64>();
        Ok(Model {
            name: scene.name.clone().unwrap_or_else(|| "ancf_shell".into()),
            mesh,
            section,
            elements,
            node_sets,
            dofs,
            free,
            constraints,
            loads,
            point_mass,
            springs,
            gravity: scene.gravity,
            outputs,
            inputs,
            input_kinds,
            analysis,
            total_mass,
            threads: scene.threads,
        })
    }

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
