//! Builds a [`Model`] from a validated scene: mesh and node sets, elements, the DOF map of the
//! constraints, loads, point masses and springs, outputs. Each builder maps one part of the
//! scene; errors name the scene field.

use super::held::check_held;
use super::interface::InputTable;
use super::*;
use crate::element::{ElementRef, Quadrature, Remedies};
use crate::material::Material;
use crate::memory::{try_vec, try_with_capacity, Estimate, Limit};
use crate::scene::{ConstraintSpec, LoadSpec, MaterialSpec, MeshSpec, NodeSetSpec, Scene, SceneError};
use crate::section::{Layer, Section};
use std::collections::BTreeMap;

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

/// The diagonal of the reference bounding box of the nodes (m); 1 m for a single point.
fn model_size(mesh: &Mesh) -> f64 {
    let (lo, hi) = mesh.bounding_box();
    let size = norm(&sub(&hi, &lo));
    if size.is_finite() && size > 0.0 {
        size
    } else {
        1.0
    }
}

/// The mesh, and for an explicit mesh with node ids the map id -> node index.
fn build_mesh(spec: &MeshSpec) -> Result<(Mesh, Option<BTreeMap<usize, usize>>), ModelError> {
    Ok(match spec {
        MeshSpec::Plate(p) => (Mesh::plate(p.origin, p.x_axis, p.y_axis, p.length_x, p.length_y, p.nx, p.ny)?, None),
        MeshSpec::CylinderPanel(c) => {
            (Mesh::cylinder_panel(c.radius, c.angle_deg.to_radians(), c.length, c.nx, c.ny)?, None)
        }
        MeshSpec::File(_) => {
            return Err(SceneError::new("mesh.file", "the mesh file was not resolved (Scene::load)").into())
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

/// Index of a ply strain or stress component `11, 22, 12, 33, 13, 23`.
fn ply_component(c: &Option<String>) -> usize {
    ["11", "22", "12", "33", "13", "23"].iter().position(|n| Some(*n) == c.as_deref()).unwrap_or(0)
}

/// The elements, ply and face of output `i` when it is a ply quantity (element indices
/// checked against the mesh).
fn ply_target(i: usize, o: &crate::scene::OutputSpec, count: usize) -> Result<Option<PlyTarget>, SceneError> {
    let Some(elements) = &o.elements else { return Ok(None) };
    if let Some(bad) = elements.iter().find(|&&e| e >= count) {
        return Err(SceneError::new(
            &format!("outputs.{i}.elements"),
            format!("element {bad} does not exist: the mesh has {count} elements (0..={})", count.saturating_sub(1)),
        ));
    }
    let top = o.face == Some(crate::scene::PlyFace::Top);
    Ok(Some(PlyTarget { elements: elements.clone(), layer: o.ply.unwrap_or(0), top }))
}

impl Model {
    /// Builds the model from a scene (validated first), unless its memory estimate exceeds
    /// the limit (the scene's `memory_limit` or what the process may allocate): that is
    /// checked from the mesh size before anything large is allocated.
    pub fn new(scene: &Scene) -> Result<Model, ModelError> {
        scene.validate()?;
        let memory_limit = Limit::of_process(scene.memory_limit);
        let counts = super::footprint::counts(scene);
        Estimate::before_build(&counts).check(&memory_limit)?;
        let (mesh, node_ids) = build_mesh(&scene.mesh)?;
        let section = build_section(scene)?;
        let elements = build_elements(scene, &mesh, &section)?;
        let mut node_sets = BTreeMap::new();
        for (name, spec) in &scene.node_sets {
            node_sets.insert(name.clone(), resolve_set(&mesh, node_ids.as_ref(), name, spec)?);
        }
        let mut inputs = InputTable::of_scene(scene)?;
        let mut map = build_dof_map(scene, &mesh, &node_sets, &mut inputs)?;
        let loads = build_loads(scene, &mesh, &node_sets, &mut inputs)?;
        let mut point_mass = try_vec(mesh.num_nodes(), 0.0, "point masses")?;
        for m in &scene.point_masses {
            for &n in &node_sets[&m.set] {
                point_mass[n] += m.mass;
            }
        }
        let springs = build_springs(scene, &mesh, &node_sets);
        let outputs = build_outputs(scene, &node_sets, &map.constraints, mesh.elements.len())?;
        let mut analysis = Analysis::from(&scene.analysis);
        if let (Analysis::Static(st), crate::scene::AnalysisSpec::Static(spec)) = (&mut analysis, &scene.analysis) {
            if let (Some(a), Some(name)) = (&mut st.arc_length, &spec.arc_length.stop_output) {
                // validation has checked the name
                if let (Some(stop), Some(i)) = (&mut a.stop, outputs.iter().position(|o| &o.name == name)) {
                    stop.0 = i;
                }
            }
            if let (Some(a), Some(d)) = (&mut st.arc_length, &spec.displacement) {
                match driven_coordinate(&outputs, &map.dofs, &d.output)? {
                    Driven::Free(i) => {
                        if let Some(driven) = &mut a.driven {
                            driven.0 = i;
                        }
                    }
                    Driven::Support(g) => {
                        // the support moves by load stepping: its motion is the load path
                        move_support(&mut map, g, d.target)?;
                        st.arc_length = None;
                    }
                }
            }
        }
        if let Analysis::Dynamic(DynamicSettings { integrator: HhtSettings { error_control: Some(e), .. }, .. }) =
            &mut analysis
        {
            if e.floor.is_nan() {
                e.floor = 1e-2 * model_size(&mesh);
            }
        }
        match &analysis {
            Analysis::Static(_) => check_held(&mesh, &map.held, &springs)?,
            Analysis::Modal(m) => {
                oblique_planes_static(scene, &map)?;
                if m.preload.is_some() {
                    check_held(&mesh, &map.held, &springs)?;
                }
            }
            Analysis::Dynamic(_) => oblique_planes_static(scene, &map)?,
        }
        let total_mass = elements.iter().map(|e| e.mass).sum::<f64>() + point_mass.iter().sum::<f64>();
        Ok(Model {
            mesh,
            section,
            elements,
            dofs: map.dofs,
            free: map.free,
            links: map.links,
            plane_shares: map.plane_shares,
            constraints: map.constraints,
            loads,
            point_mass,
            springs,
            gravity: scene.gravity,
            outputs,
            inputs: inputs.names,
            input_kinds: inputs.kinds,
            analysis,
            total_mass,
            threads: scene.threads,
            unsymmetric: match scene.unsymmetric_solver {
                crate::scene::UnsymmetricSolver::Auto => crate::linsolve::Unsymmetric::Auto,
                crate::scene::UnsymmetricSolver::Krylov => crate::linsolve::Unsymmetric::Krylov,
                crate::scene::UnsymmetricSolver::Lu => crate::linsolve::Unsymmetric::Lu,
            },
            reactions_wanted: scene
                .results
                .as_ref()
                .is_some_and(|r| r.fields.contains(&crate::scene::ResultField::Reactions)),
            memory_limit,
            counts,
        })
    }
}

/// The coordinate that displacement control drives.
enum Driven {
    /// A free coordinate (its reduced index): the load factor is the unknown.
    Free(usize),
    /// A coordinate held by a `fix` (its global index): that support moves.
    Support(usize),
}

/// What the displacement output `name` measures (validation has checked that it names a
/// displacement): a free coordinate or one held by a `fix`.
fn driven_coordinate(outputs: &[Output], dofs: &[Dof], name: &str) -> Result<Driven, SceneError> {
    let o = outputs.iter().find(|o| o.name == name).ok_or_else(|| {
        SceneError::new("analysis.static.displacement.output", format!("no output is named '{name}'"))
    })?;
    let g = 6 * o.target + o.component;
    match dofs[g] {
        Dof::Free(i) => Ok(Driven::Free(i)),
        Dof::Fixed => Ok(Driven::Support(g)),
        _ => Err(SceneError::new(
            "analysis.static.displacement.output",
            format!(
                "output '{name}' measures a coordinate moved by a prescribed motion or tied by an oblique \
                 symmetry plane: displacement control drives a free coordinate or moves a `fix` support"
            ),
        )),
    }
}

/// Turns the `fix` that holds global coordinate `g` into a motion: every node of its set moves
/// by `target` (m) along `g`'s axis, its other coordinates stay held, and the load path (load
/// factor 0 to 1) carries the support from its reference place to the target.
fn move_support(map: &mut DofMap, g: usize, target: f64) -> Result<(), SceneError> {
    let path = "analysis.static.displacement.output";
    let k = map.constraints.iter().position(|c| c.dofs.contains(&g)).ok_or_else(|| {
        SceneError::new(path, format!("node {} coordinate {} is held by no constraint", g / 6, g % 6))
    })?;
    let c = &mut map.constraints[k];
    if c.normal.is_some() {
        return Err(SceneError::new(
            path,
            format!(
                "the output's coordinate is held by the symmetry plane '{}': displacement control moves a \
                 `fix` support, not a symmetry plane",
                c.name
            ),
        ));
    }
    let mut translation = [Profile::ZERO, Profile::ZERO, Profile::ZERO];
    translation[g % 6] = Profile::Constant(target);
    c.motion = Some(Motion {
        translation,
        axis: [0.0, 0.0, 1.0],
        angle: Profile::ZERO,
        translation_inputs: [None; 3],
        angle_input: None,
    });
    for &h in &c.dofs {
        map.dofs[h] = Dof::Prescribed(k);
    }
    Ok(())
}

/// Oblique symmetry planes (linked coordinates) are solved by the static analyses only.
fn oblique_planes_static(scene: &Scene, map: &DofMap) -> Result<(), SceneError> {
    let Some(l) = map.links.first() else { return Ok(()) };
    let node = l.coord / 6;
    let i = scene
        .constraints
        .iter()
        .enumerate()
        .position(|(i, c)| {
            matches!(c, ConstraintSpec::Symmetry { .. })
                && map.constraints.iter().any(|k| k.name == c.display_name(i) && k.nodes.contains(&node))
        })
        .unwrap_or(0);
    Err(SceneError::new(
        &format!("constraints.{i}.symmetry.normal"),
        "a symmetry plane oblique to the global axes is supported by static analyses only (a plane \
         normal to x, y or z works in dynamic analyses too)",
    ))
}

/// The plies; every material of the scene is checked for a positive definite stiffness (the
/// error names the material).
fn build_section(scene: &Scene) -> Result<Section, SceneError> {
    let mut materials = BTreeMap::new();
    for (name, spec) in &scene.materials {
        let m = material_of(spec);
        m.validate().map_err(|err| SceneError::new(&format!("materials.{name}"), format!("{err}")))?;
        materials.insert(name.as_str(), m);
    }
    Ok(Section {
        layers: scene
            .layers
            .iter()
            .map(|l| Layer {
                material: materials[l.material.as_str()].clone(),
                thickness: l.thickness,
                angle: l.angle_deg.to_radians(),
            })
            .collect(),
        damping: scene.structural_damping,
    })
}

/// The elements' reference data; gradients must start normal to the surface and of unit length.
fn build_elements(scene: &Scene, mesh: &Mesh, section: &Section) -> Result<Vec<ElementRef>, ModelError> {
    let quad = Quadrature { in_plane: scene.element.in_plane_points, thickness: scene.element.thickness_points };
    let remedies = Remedies { ans: scene.element.ans, eas: scene.element.eas };
    let explicit = matches!(scene.mesh, MeshSpec::Explicit(_));
    let mut elements = try_with_capacity(mesh.elements.len(), "element data")?;
    for e in 0..mesh.elements.len() {
        let q0 = mesh.element_vectors(e);
        let elem_path = if explicit {
            format!("mesh.explicit.elements.{e}")
        } else {
            format!("mesh (generated element {e}, nodes {:?})", mesh.elements[e])
        };
        let er =
            ElementRef::new(&q0, section, quad, remedies).map_err(|g| SceneError::new(&elem_path, format!("{g}")))?;
        check_node_gradients(mesh, e, &q0, &er, explicit)?;
        elements.push(er);
    }
    Ok(elements)
}

/// The normal check at the nodes of element `e`: D of unit length, within 45 degrees of the
/// direction X_xi x X_eta.
fn check_node_gradients(
    mesh: &Mesh,
    e: usize,
    q0: &[V3; 8],
    er: &ElementRef,
    explicit: bool,
) -> Result<(), SceneError> {
    for k in 0..4 {
        let a = crate::element::shape::NODE_XI[k];
        let s = crate::element::shape::coefficient_vectors(a[0], a[1], 0.0, er.thickness);
        let xx = crate::element::reference::combine(&s[0], q0);
        let xe = crate::element::reference::combine(&s[1], q0);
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
            ));
        }
    }
    Ok(())
}

/// The constraints and the DOF map they make.
struct DofMap {
    dofs: Vec<Dof>,
    free: Vec<usize>,
    links: Vec<Link>,
    plane_shares: Vec<PlaneShare>,
    constraints: Vec<Constraint>,
    /// The constraint equations for the rigid-body check.
    held: Vec<HeldRow>,
}

/// The prescribed motion of a `prescribed_motion` constraint (None for `fix`), with its inputs.
fn motion_of(c: &ConstraintSpec, i: usize, inputs: &mut InputTable) -> Result<Option<Motion>, SceneError> {
    let ConstraintSpec::PrescribedMotion { translation, rotation_axis, angle, translation_inputs, angle_input, .. } = c
    else {
        return Ok(None);
    };
    let path = format!("constraints.{i}.prescribed_motion");
    let translation = match translation {
        Some(t) => [Profile::from(&t[0]), Profile::from(&t[1]), Profile::from(&t[2])],
        None => [Profile::ZERO, Profile::ZERO, Profile::ZERO],
    };
    Ok(Some(Motion {
        translation_inputs: inputs.index3(
            translation_inputs,
            InputKind::Translation,
            &format!("{path}.translation_inputs"),
        )?,
        angle_input: inputs.index(angle_input, InputKind::Angle, &format!("{path}.angle_input"))?,
        translation,
        axis: *rotation_axis,
        angle: angle.as_ref().map(Profile::from).unwrap_or(Profile::ZERO),
    }))
}

fn centroid(mesh: &Mesh, nodes: &[usize]) -> V3 {
    let mut c = [0.0; 3];
    for &n in nodes {
        c = add(&c, &mesh.positions[n]);
    }
    scale(&c, 1.0 / nodes.len() as f64)
}

/// The nodes of a symmetry plane: its set (each node checked to lie on the plane) or every
/// node within the tolerance.
fn plane_nodes(
    mesh: &Mesh,
    node_sets: &BTreeMap<String, Vec<usize>>,
    i: usize,
    (set, point, normal, tolerance): (&Option<String>, &V3, &V3, Option<f64>),
) -> Result<Vec<usize>, SceneError> {
    let tol = tolerance.unwrap_or(1e-6 * mesh.extent());
    let distance = |n: usize| dot(normal, &sub(&mesh.positions[n], point));
    let path = format!("constraints.{i}.symmetry");
    let nodes: Vec<usize> = match set {
        Some(s) => {
            let nodes = node_sets[s].clone();
            if let Some(&n) = nodes.iter().find(|&&n| distance(n).abs() > tol) {
                return Err(SceneError::new(
                    &format!("{path}.set"),
                    format!(
                        "node {n} of set '{s}' is {:.6e} m from the plane (tolerance {tol:.3e} m): a symmetry \
                         plane's nodes must lie on it",
                        distance(n)
                    ),
                ));
            }
            nodes
        }
        None => (0..mesh.num_nodes()).filter(|&n| distance(n).abs() <= tol).collect(),
    };
    if nodes.is_empty() {
        return Err(SceneError::new(&path, format!("no node lies within {tol:.3e} m of the plane")));
    }
    Ok(nodes)
}

/// `fix` and `prescribed_motion`: their coordinates, one by one.
fn held_coordinates(
    scene: &Scene,
    mesh: &Mesh,
    node_sets: &BTreeMap<String, Vec<usize>>,
    inputs: &mut InputTable,
    dofs: &mut [Dof],
    constraints: &mut Vec<Constraint>,
) -> Result<(), ModelError> {
    for (i, c) in scene.constraints.iter().enumerate() {
        let (set, sel, center) = match c {
            ConstraintSpec::Fix { set, dofs, .. } => (set, dofs, None),
            ConstraintSpec::PrescribedMotion { set, dofs, center, .. } => (set, dofs, *center),
            ConstraintSpec::Symmetry { .. } => continue,
        };
        let motion = motion_of(c, i, inputs)?;
        let nodes = node_sets[set].clone();
        // validation has checked the list
        let local = sel.indices().map_err(|(k, m)| SceneError::new(&format!("constraints.{i}.dofs.{k}"), m))?;
        let mut cdofs = Vec::new();
        for &n in &nodes {
            for &d in &local {
                let g = 6 * n + d;
                if dofs[g] != Dof::Free(0) {
                    return Err(SceneError::new(
                        &format!("constraints.{i}"),
                        format!(
                            "node {n} coordinate {} is already constrained by another constraint",
                            crate::scene::COORDINATE_NAMES[d]
                        ),
                    )
                    .into());
                }
                dofs[g] = if motion.is_some() { Dof::Prescribed(constraints.len()) } else { Dof::Fixed };
                cdofs.push(g);
            }
        }
        let centre = centroid(mesh, &nodes);
        constraints.push(Constraint {
            name: c.display_name(i),
            nodes,
            dofs: cdofs,
            motion,
            center: center.unwrap_or(centre),
            normal: None,
        });
    }
    Ok(())
}

/// `symmetry`: the planes' equations eliminated node by node ([`super::symmetry`]). The
/// constraints are appended after the others (validation gives every constraint its own name).
fn symmetry_planes(
    scene: &Scene,
    mesh: &Mesh,
    node_sets: &BTreeMap<String, Vec<usize>>,
    map: &mut DofMap,
) -> Result<(), ModelError> {
    let mut through: BTreeMap<usize, Vec<(usize, V3)>> = BTreeMap::new();
    // scene index of a plane -> index in the model's constraints
    let mut index_of = BTreeMap::new();
    for (i, c) in scene.constraints.iter().enumerate() {
        let ConstraintSpec::Symmetry { set, point, normal, tolerance, .. } = c else { continue };
        let n = normalize(normal);
        let nodes = plane_nodes(mesh, node_sets, i, (set, point, &n, *tolerance))?;
        for &node in &nodes {
            through.entry(node).or_default().push((i, n));
        }
        index_of.insert(i, map.constraints.len());
        let mut cdofs: Vec<usize> = nodes.iter().flat_map(|&k| 6 * k..6 * k + 6).collect();
        cdofs.sort_unstable();
        map.constraints.push(Constraint {
            name: c.display_name(i),
            center: centroid(mesh, &nodes),
            nodes,
            dofs: cdofs,
            motion: None,
            normal: Some(n),
        });
    }
    let path = |k: usize| format!("constraints.{k}.symmetry");
    let mut in_element = vec![false; mesh.num_nodes()];
    for e in &mesh.elements {
        for &n in e {
            in_element[n] = true;
        }
    }
    for (&node, normals) in &through {
        for kind in 0..2 {
            let reference = if kind == 0 { mesh.positions[node] } else { mesh.gradients[node] };
            let t = super::symmetry::Triple { node, kind, reference, normals };
            let before = map.links.len();
            let base = 6 * node + 3 * kind;
            let held: Vec<usize> = (0..3).filter(|&d| !matches!(map.dofs[base + d], Dof::Free(_))).collect();
            let rows = super::symmetry::eliminate(&t, &mut map.dofs, &mut map.links, path)?;
            for &(_, a) in &rows {
                map.held.push(HeldRow { node, kind, a });
            }
            for (k, w) in super::symmetry::shares(&held, &rows) {
                let n = rows.iter().find(|r| r.0 == k).map(|r| r.1).unwrap_or_default();
                map.plane_shares.push(PlaneShare { node, kind, constraint: index_of[&k], w, n });
            }
            if map.links.len() > before && !in_element[node] {
                return Err(SceneError::new(
                    &path(normals[0].0),
                    format!("node {node} on the oblique plane belongs to no element: it cannot be linked"),
                )
                .into());
            }
        }
    }
    Ok(())
}

fn build_dof_map(
    scene: &Scene,
    mesh: &Mesh,
    node_sets: &BTreeMap<String, Vec<usize>>,
    inputs: &mut InputTable,
) -> Result<DofMap, ModelError> {
    let ndof = 6 * mesh.num_nodes();
    let mut map = DofMap {
        dofs: try_vec(ndof, Dof::Free(0), "DOF map")?,
        free: Vec::new(),
        links: Vec::new(),
        plane_shares: Vec::new(),
        constraints: Vec::new(),
        held: Vec::new(),
    };
    held_coordinates(scene, mesh, node_sets, inputs, &mut map.dofs, &mut map.constraints)?;
    symmetry_planes(scene, mesh, node_sets, &mut map)?;
    super::symmetry::axis_rows(&map.dofs, &mut map.held);
    let mut free = try_with_capacity(ndof, "free coordinates")?;
    for (g, d) in map.dofs.iter_mut().enumerate() {
        if *d == Dof::Free(0) {
            *d = Dof::Free(free.len());
            free.push(g);
        }
    }
    map.free = free;
    Ok(map)
}

fn build_loads(
    scene: &Scene,
    mesh: &Mesh,
    node_sets: &BTreeMap<String, Vec<usize>>,
    inputs: &mut InputTable,
) -> Result<Vec<Load>, SceneError> {
    let mut loads = Vec::new();
    for (i, l) in scene.loads.iter().enumerate() {
        loads.push(match l {
            LoadSpec::NodalForce { set, force, profile, inputs: names } => Load::NodalForce {
                nodes: node_sets[set].clone(),
                force: *force,
                profile: profile.into(),
                inputs: inputs.index3(names, InputKind::Force, &format!("loads.{i}.nodal_force.inputs"))?,
            },
            LoadSpec::NodalMoment { set, moment, profile, inputs: names } => Load::NodalMoment {
                nodes: node_sets[set].clone(),
                moment: *moment,
                profile: profile.into(),
                inputs: inputs.index3(names, InputKind::Moment, &format!("loads.{i}.nodal_moment.inputs"))?,
            },
            LoadSpec::EdgeLoad { set, force_per_length, profile } => {
                let forces = edge_forces(mesh, &node_sets[set], force_per_length);
                if forces.is_empty() {
                    return Err(SceneError::new(
                        &format!("loads.{i}.edge_load.set"),
                        format!("node set '{set}' contains no boundary edge (both end nodes in the set)"),
                    ));
                }
                Load::Nodal { forces, profile: profile.into() }
            }
            LoadSpec::Pressure { pressure, elements, profile } => {
                let list = match elements {
                    Some(v) => {
                        if let Some(k) = v.iter().position(|&e| e >= mesh.elements.len()) {
                            return Err(SceneError::new(
                                &format!("loads.{i}.pressure.elements.{k}"),
                                format!("element {} does not exist (the mesh has {})", v[k], mesh.elements.len()),
                            ));
                        }
                        v.clone()
                    }
                    None => (0..mesh.elements.len()).collect(),
                };
                Load::Pressure { elements: list, pressure: *pressure, profile: profile.into() }
            }
        });
    }
    Ok(loads)
}

/// Consistent nodal forces of a uniform line load (N/m) on the boundary edges (edges of one
/// element) whose two end nodes are in `members` (sorted).
fn edge_forces(mesh: &Mesh, members: &[usize], force_per_length: &V3) -> Vec<(usize, V3)> {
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
    forces.into_iter().collect()
}

fn build_springs(scene: &Scene, mesh: &Mesh, node_sets: &BTreeMap<String, Vec<usize>>) -> Vec<Spring> {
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
    springs
}

fn build_outputs(
    scene: &Scene,
    node_sets: &BTreeMap<String, Vec<usize>>,
    constraints: &[Constraint],
    elements: usize,
) -> Result<Vec<Output>, SceneError> {
    let mut outputs = Vec::new();
    for (i, o) in scene.outputs.iter().enumerate() {
        let quantity = Quantity::from(o.quantity);
        // validation has checked that node outputs name a set and reactions a constraint
        let target = match quantity {
            Quantity::Position | Quantity::Displacement | Quantity::Velocity | Quantity::Gradient => {
                let set = o.set.as_deref().unwrap_or_default();
                let nodes = node_sets.get(set).map(Vec::as_slice).unwrap_or_default();
                if nodes.len() != 1 {
                    return Err(SceneError::new(
                        &format!("outputs.{i}.set"),
                        format!("node set '{set}' holds {} nodes: a node output needs exactly one", nodes.len()),
                    ));
                }
                nodes[0]
            }
            Quantity::ReactionForce | Quantity::ReactionMoment => {
                let c = o.constraint.as_deref().unwrap_or_default();
                constraints.iter().position(|k| k.name == c).ok_or_else(|| {
                    SceneError::new(&format!("outputs.{i}.constraint"), format!("no constraint is named '{c}'"))
                })?
            }
            _ => 0,
        };
        let ply = ply_target(i, o, elements)?;
        let component = if ply.is_some() { ply_component(&o.component) } else { component(&o.component) };
        outputs.push(Output { name: o.name.clone(), quantity, target, component, ply });
    }
    Ok(outputs)
}
