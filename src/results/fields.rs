//! The fields of the VTK output, computed from a simulation's state: nodal point data, the
//! recovered ply strains and stresses per element as cell data, the mid-surface quads and the
//! laminate as hexahedra per ply.

use super::vtu::{DataArray, Grid, VTK_HEXAHEDRON, VTK_QUAD};
use crate::element::recovery::{Face, Recovered, Recovery};
use crate::math::V3;
use crate::model::Model;
use crate::scene::ResultField;

/// Names of the six strain and stress components in the fibre frame.
pub const COMPONENTS: [&str; 6] = ["11", "22", "12", "33", "13", "23"];

/// What a grid is built from: the model, the coordinates and velocities (all, 6 per node),
/// the reactions (6 per node) and the fields asked for.
pub struct FieldSource<'a> {
    pub model: &'a Model,
    pub x: &'a [f64],
    pub v: &'a [f64],
    pub reactions: &'a [f64],
    pub fields: &'a [ResultField],
}

impl FieldSource<'_> {
    fn wants(&self, f: ResultField) -> bool {
        self.fields.contains(&f)
    }

    fn wants_plies(&self) -> bool {
        [ResultField::Strain, ResultField::Stress, ResultField::EnergyDensity, ResultField::VonMises]
            .iter()
            .any(|f| self.wants(*f))
    }
}

/// The element vector of element `e` from the coordinates `x`.
pub fn element_vector(model: &Model, x: &[f64], e: usize) -> [V3; 8] {
    let nodes = &model.mesh.elements[e];
    std::array::from_fn(|j| {
        let base = 6 * nodes[j / 2] + 3 * (j % 2);
        [x[base], x[base + 1], x[base + 2]]
    })
}

/// The recovered state at the bottom and top faces of every ply at every element's centre:
/// `[element][layer][face]`.
pub fn ply_faces(model: &Model, x: &[f64]) -> Result<Vec<Vec<[Recovered; 2]>>, String> {
    let mut all = Vec::with_capacity(model.elements.len());
    for (e, er) in model.elements.iter().enumerate() {
        let q = element_vector(model, x, e);
        let rec = Recovery::new(er, &model.section, &q);
        let mut layers = Vec::with_capacity(er.layers);
        for l in 0..er.layers {
            let at = |face| rec.at(rec.face_point(l, face)).map_err(|g| format!("element {e}, ply {l}: {g}"));
            layers.push([at(Face::Bottom)?, at(Face::Top)?]);
        }
        all.push(layers);
    }
    Ok(all)
}

/// Whether ply `l` of the model is isotropic (its von Mises stress is written).
fn isotropic(model: &Model, l: usize) -> bool {
    model.section.layers[l].material.is_isotropic()
}

fn named(name: String, components: usize, values: Vec<f64>) -> DataArray {
    let component_names = if components == 6 { COMPONENTS.iter().map(|c| c.to_string()).collect() } else { Vec::new() };
    DataArray { name, components, component_names, values }
}

/// The arrays of one ply face over a list of recovered states (one per cell).
fn face_arrays(src: &FieldSource, states: &[&Recovered], suffix: &str, von_mises: bool, out: &mut Vec<DataArray>) {
    if src.wants(ResultField::Strain) {
        out.push(named(format!("strain{suffix}"), 6, states.iter().flat_map(|r| r.strain).collect()));
    }
    if src.wants(ResultField::Stress) {
        out.push(named(format!("stress{suffix}"), 6, states.iter().flat_map(|r| r.stress).collect()));
    }
    if src.wants(ResultField::EnergyDensity) {
        out.push(named(format!("energy_density{suffix}"), 1, states.iter().map(|r| r.energy_density).collect()));
    }
    if von_mises && src.wants(ResultField::VonMises) {
        out.push(named(format!("von_mises{suffix}"), 1, states.iter().map(|r| r.von_mises()).collect()));
    }
}

/// A 3-vector point array from the 6-per-node vector `all` at offset `at` (0: position part,
/// 3: gradient part), minus `minus` (the reference positions) when given.
fn nodal(model: &Model, all: &[f64], at: usize, minus: Option<&[V3]>) -> Vec<f64> {
    let n = model.mesh.num_nodes();
    let mut out = Vec::with_capacity(3 * n);
    for i in 0..n {
        for d in 0..3 {
            out.push(all[6 * i + at + d] - minus.map_or(0.0, |m| m[i][d]));
        }
    }
    out
}

/// The mid-surface: current node positions, quads, the nodal fields and the ply faces
/// (`ply<l>_bottom_stress`, ...) as cell data.
pub fn mid_surface(src: &FieldSource) -> Result<Grid, String> {
    let model = src.model;
    let points = (0..model.mesh.num_nodes()).map(|i| [src.x[6 * i], src.x[6 * i + 1], src.x[6 * i + 2]]).collect();
    let mut g = Grid { points, ..Grid::default() };
    for nodes in &model.mesh.elements {
        g.add_cell(VTK_QUAD, nodes);
    }
    let p = &mut g.point_data;
    if src.wants(ResultField::Displacement) {
        p.push(DataArray::new("displacement", 3, nodal(model, src.x, 0, Some(&model.mesh.positions))));
    }
    if src.wants(ResultField::Velocity) {
        p.push(DataArray::new("velocity", 3, nodal(model, src.v, 0, None)));
    }
    if src.wants(ResultField::Gradient) {
        p.push(DataArray::new("gradient", 3, nodal(model, src.x, 3, None)));
    }
    if src.wants(ResultField::Reactions) {
        p.push(DataArray::new("reaction_force", 3, nodal(model, src.reactions, 0, None)));
    }
    if src.wants_plies() {
        let faces = ply_faces(model, src.x)?;
        for l in 0..model.section.layers.len() {
            for (f, face) in ["bottom", "top"].iter().enumerate() {
                let states: Vec<&Recovered> = faces.iter().map(|e| &e[l][f]).collect();
                face_arrays(src, &states, &format!("_ply{l}_{face}"), isotropic(model, l), &mut g.cell_data);
            }
        }
    }
    Ok(g)
}

/// The laminate as a solid: every node offset along its gradient to each ply interface
/// (`x + zeta c/2 D`), one hexahedron per element and ply; cell data `ply` and the ply's
/// fields at its bottom and top faces (`stress_bottom`, ...), point data the displacement.
pub fn solid(src: &FieldSource) -> Result<Grid, String> {
    let model = src.model;
    let nn = model.mesh.num_nodes();
    let nl = model.section.layers.len();
    let half = 0.5 * model.section.thickness();
    let mut levels = vec![-1.0];
    levels.extend(model.section.zeta_ranges().iter().map(|r| r.1));
    let mut g = Grid::default();
    let mut disp = Vec::new();
    for &zeta in &levels {
        for i in 0..nn {
            let x: V3 = std::array::from_fn(|d| src.x[6 * i + d] + zeta * half * src.x[6 * i + 3 + d]);
            let x0: V3 = std::array::from_fn(|d| model.mesh.positions[i][d] + zeta * half * model.mesh.gradients[i][d]);
            g.points.push(x);
            disp.extend((0..3).map(|d| x[d] - x0[d]));
        }
    }
    let mut ply = Vec::new();
    for nodes in &model.mesh.elements {
        for l in 0..nl {
            let hex: Vec<usize> =
                nodes.iter().map(|&n| l * nn + n).chain(nodes.iter().map(|&n| (l + 1) * nn + n)).collect();
            g.add_cell(VTK_HEXAHEDRON, &hex);
            ply.push(l as f64);
        }
    }
    if src.wants(ResultField::Displacement) {
        g.point_data.push(DataArray::new("displacement", 3, disp));
    }
    g.cell_data.push(DataArray::new("ply", 1, ply));
    if src.wants_plies() {
        let faces = ply_faces(model, src.x)?;
        let all_isotropic = (0..nl).all(|l| isotropic(model, l));
        for (f, face) in ["bottom", "top"].iter().enumerate() {
            let states: Vec<&Recovered> = faces.iter().flat_map(|e| e.iter().map(move |p| &p[f])).collect();
            face_arrays(src, &states, &format!("_{face}"), all_isotropic, &mut g.cell_data);
        }
    }
    Ok(g)
}
