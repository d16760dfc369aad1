//! Meshes from a mesher: Gmsh MSH 4.1 (read by `mshio`) and Abaqus `.inp` (its comma-separated
//! records read by `csv`). A scene's `mesh.file` is resolved, before the scene is deserialized,
//! into an explicit mesh — the file's node ids, 4-node quadrilaterals, the gradient D at each
//! node from the averaged element normals — and node sets from the file's groups (Gmsh
//! physical groups, Abaqus `*NSET` and `*ELSET`), so that everything after it sees an ordinary
//! scene.

use super::SceneError;
use serde::{Deserialize, Serialize};
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;
use std::path::Path;

/// `mesh.file` of a scene.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshFileSpec {
    /// The file, relative to the scene file (in an FMU: to its `resources/` directory).
    pub path: String,
    /// `gmsh` or `abaqus`; default from the extension (`.msh`, `.inp`).
    #[serde(default)]
    pub format: Option<MeshFormat>,
    /// `as_is`: D along the elements' normals (X_xi x X_eta of their node order); `flip`: the
    /// opposite side (every element's node order reversed).
    #[serde(default)]
    pub normals: Normals,
}

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum MeshFormat {
    Gmsh,
    Abaqus,
}

#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Normals {
    #[default]
    AsIs,
    Flip,
}

/// What a mesh file gives.
#[derive(Debug, Default)]
struct Imported {
    /// Node id -> position (m).
    nodes: BTreeMap<u64, [f64; 3]>,
    /// (file element id, node ids) of the 4-node quadrilaterals, in file order.
    quads: Vec<(u64, [u64; 4])>,
    /// Named node sets (node ids).
    sets: BTreeMap<String, Vec<u64>>,
}

/// Replaces `mesh.file` of the scene JSON `value` by the explicit mesh it names and adds the
/// file's node sets to `node_sets` (a name defined in both is an error). `base`: the directory
/// the path is relative to. A scene without `mesh.file` is left as it is.
pub fn resolve(value: &mut Value, base: &Path) -> Result<(), SceneError> {
    let Some(file) = value.get("mesh").and_then(|m| m.get("file")).cloned() else { return Ok(()) };
    let spec: MeshFileSpec = serde_json::from_value(file).map_err(|e| SceneError::new("mesh.file", format!("{e}")))?;
    let path = base.join(&spec.path);
    let err = |m: String| SceneError::new("mesh.file.path", format!("{}: {m}", path.display()));
    let bytes = std::fs::read(&path).map_err(|e| err(format!("cannot read the mesh file: {e}")))?;
    let format = match spec.format {
        Some(f) => f,
        None => match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("msh") => MeshFormat::Gmsh,
            Some("inp") => MeshFormat::Abaqus,
            _ => {
                return Err(SceneError::new(
                    "mesh.file.format",
                    "cannot tell the format from the extension: give `gmsh` or `abaqus`",
                ))
            }
        },
    };
    let mut mesh = match format {
        MeshFormat::Gmsh => read_gmsh(&bytes),
        MeshFormat::Abaqus => read_abaqus(&bytes),
    }
    .map_err(err)?;
    if spec.normals == Normals::Flip {
        for (_, q) in &mut mesh.quads {
            q.swap(1, 3);
        }
    }
    let explicit = explicit_mesh(&mesh).map_err(err)?;
    let sets = value.as_object_mut().ok_or_else(|| SceneError::new("", "the scene must be a JSON object"))?;
    sets.insert("mesh".into(), json!({ "explicit": explicit }));
    let node_sets = sets.entry("node_sets").or_insert_with(|| Value::Object(Map::new()));
    let Some(node_sets) = node_sets.as_object_mut() else {
        return Err(SceneError::new("node_sets", "must be an object"));
    };
    for (name, ids) in mesh.sets {
        if node_sets.contains_key(&name) {
            return Err(SceneError::new(
                &format!("node_sets.{name}"),
                format!("the mesh file {} defines a node set of this name too", path.display()),
            ));
        }
        node_sets.insert(name, json!({ "indices": ids }));
    }
    Ok(())
}

/// The explicit mesh JSON: the nodes used by the quads (ascending ids) with D from the averaged
/// normals, and the quads by node id. The quads must be oriented consistently: an edge shared by
/// two quads is run through in opposite directions by them.
fn explicit_mesh(m: &Imported) -> Result<Value, String> {
    if m.quads.is_empty() {
        return Err("the file holds no 4-node quadrilateral".into());
    }
    check_orientation(&m.quads)?;
    let mut normal: BTreeMap<u64, [f64; 3]> = BTreeMap::new();
    for (eid, q) in &m.quads {
        for k in 0..4 {
            let x = |j: usize| {
                m.nodes
                    .get(&q[j % 4])
                    .copied()
                    .ok_or_else(|| format!("element {eid}: node {} is not defined", q[j % 4]))
            };
            let (p, a, b) = (x(k)?, x(k + 1)?, x(k + 3)?);
            let n = cross(&sub(&a, &p), &sub(&b, &p));
            let e = normal.entry(q[k]).or_insert([0.0; 3]);
            let len = norm(&n);
            if len > 0.0 {
                for d in 0..3 {
                    e[d] += n[d] / len;
                }
            }
        }
    }
    let mut nodes = Vec::with_capacity(normal.len());
    for (&id, n) in &normal {
        let len = norm(n);
        if len.is_nan() || len <= 0.0 {
            return Err(format!("node {id}: the normals of its elements cancel (a fold in the mesh)"));
        }
        let d = [n[0] / len, n[1] / len, n[2] / len];
        nodes.push(json!({ "id": id, "position": m.nodes[&id], "gradient": d }));
    }
    let elements: Vec<[u64; 4]> = m.quads.iter().map(|(_, q)| *q).collect();
    Ok(json!({ "nodes": nodes, "elements": elements }))
}

/// Consistent orientation: an edge is used by at most two quads, in opposite directions.
fn check_orientation(quads: &[(u64, [u64; 4])]) -> Result<(), String> {
    let mut edges: BTreeMap<(u64, u64), (u64, bool)> = BTreeMap::new();
    for (eid, q) in quads {
        for k in 0..4 {
            let (a, b) = (q[k], q[(k + 1) % 4]);
            let key = (a.min(b), a.max(b));
            match edges.get(&key) {
                None => {
                    edges.insert(key, (*eid, a < b));
                }
                Some(&(other, forward)) if forward == (a < b) => {
                    return Err(format!(
                    "elements {other} and {eid} are oriented oppositely (both run through the edge from node {a} to \
                         node {b} in the same direction): orient the surface consistently in the mesher, or split it"
                ))
                }
                Some(_) => {}
            }
        }
    }
    Ok(())
}

fn sub(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn norm(a: &[f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

// ------------------------------------------------------------------------------------ Gmsh

/// Gmsh element type of the 4-node quadrilateral.
const GMSH_QUAD4: mshio::ElementType = mshio::ElementType::Qua4;

/// A Gmsh MSH 4.1 file (ASCII or binary): quadrilaterals of type 3, other surface elements
/// refused, line and point elements used only for physical groups.
fn read_gmsh(bytes: &[u8]) -> Result<Imported, String> {
    let msh = mshio::parse_msh_bytes(bytes).map_err(|e| {
        let first = format!("{e}").lines().take(6).collect::<Vec<_>>().join(" ");
        format!("not a readable Gmsh MSH 4.1 file ({first}); Gmsh writes 4.1 by default (Mesh.MshFileVersion = 4.1)")
    })?;
    let mut out = Imported::default();
    let nodes = msh.data.nodes.as_ref().ok_or("the file has no $Nodes section")?;
    let mut next = nodes.min_node_tag;
    for block in &nodes.node_blocks {
        let tags: Vec<u64> = match &block.node_tags {
            Some(map) => {
                let mut t = vec![0; block.nodes.len()];
                for (&tag, &i) in map {
                    t[i] = tag;
                }
                t
            }
            None => (0..block.nodes.len() as u64).map(|i| next + i).collect(),
        };
        next += block.nodes.len() as u64;
        for (tag, n) in tags.iter().zip(&block.nodes) {
            out.nodes.insert(*tag, [n.x, n.y, n.z]);
        }
    }
    let groups = physical_groups(&msh, bytes);
    let elements = msh.data.elements.as_ref().ok_or("the file has no $Elements section")?;
    for block in &elements.element_blocks {
        let dim = block.entity_dim;
        if dim == 2 && block.element_type != GMSH_QUAD4 {
            let tag = block.elements.first().map(|e| e.element_tag).unwrap_or(0);
            return Err(format!(
                "element {tag} (surface {}) is of Gmsh type {:?}: only 4-node quadrilaterals (type 3) are shell \
                 elements here; recombine the surface into quads (Mesh.RecombineAll = 1)",
                block.entity_tag, block.element_type
            ));
        }
        for e in &block.elements {
            if dim == 2 {
                let n = &e.nodes;
                out.quads.push((e.element_tag, [n[0], n[1], n[2], n[3]]));
            }
            for name in groups.get(&(dim, block.entity_tag)).into_iter().flatten() {
                out.sets.entry(name.clone()).or_default().extend(e.nodes.iter().copied());
            }
        }
    }
    for ids in out.sets.values_mut() {
        ids.sort_unstable();
        ids.dedup();
    }
    Ok(out)
}

/// (entity dimension, entity tag) -> names of the physical groups it belongs to. A group
/// without a name in `$PhysicalNames` is called `physical_<dim>_<tag>`.
fn physical_groups(msh: &mshio::MshFile<u64, i32, f64>, bytes: &[u8]) -> BTreeMap<(i32, i32), Vec<String>> {
    let names = physical_names(bytes);
    let name = |dim: i32, tag: i32| names.get(&(dim, tag)).cloned().unwrap_or_else(|| format!("physical_{dim}_{tag}"));
    let mut out: BTreeMap<(i32, i32), Vec<String>> = BTreeMap::new();
    if let Some(ent) = &msh.data.entities {
        let mut add = |dim: i32, tag: i32, phys: &[i32]| {
            for &p in phys {
                out.entry((dim, tag)).or_default().push(name(dim, p.abs()));
            }
        };
        for c in &ent.curves {
            add(1, c.tag, &c.physical_tags);
        }
        for s in &ent.surfaces {
            add(2, s.tag, &s.physical_tags);
        }
    }
    out
}

/// The `$PhysicalNames` section (ASCII in ASCII and binary files alike; not read by `mshio`):
/// lines `dim tag "name"`, split by `shlex`.
fn physical_names(bytes: &[u8]) -> BTreeMap<(i32, i32), String> {
    let text = String::from_utf8_lossy(bytes);
    let mut out = BTreeMap::new();
    let Some(start) = text.find("$PhysicalNames") else { return out };
    let section = &text[start..];
    let end = section.find("$EndPhysicalNames").unwrap_or(section.len());
    for line in section[..end].lines().skip(2) {
        if let Some([dim, tag, name]) = shlex::split(line).as_deref() {
            if let (Ok(d), Ok(t)) = (dim.parse(), tag.parse()) {
                out.insert((d, t), name.clone());
            }
        }
    }
    out
}

// ---------------------------------------------------------------------------------- Abaqus

/// Where the data lines of an Abaqus input file go.
enum Block {
    Ignored,
    Nodes,
    /// Quads, with the `ELSET` of the `*ELEMENT` line.
    Quads(Option<String>),
    Nset {
        name: String,
        generate: bool,
    },
    Elset {
        name: String,
        generate: bool,
    },
}

/// An Abaqus input file: `*NODE`, `*ELEMENT` of type S4, S4R or S4R5 (other types refused),
/// `*NSET` and `*ELSET` (also with `GENERATE`); other keywords are ignored. One part, no
/// instance transformations.
fn read_abaqus(bytes: &[u8]) -> Result<Imported, String> {
    let mut rdr = csv::ReaderBuilder::new().has_headers(false).flexible(true).trim(csv::Trim::All).from_reader(bytes);
    let mut out = Imported::default();
    let mut elsets: BTreeMap<String, Vec<u64>> = BTreeMap::new();
    let mut block = Block::Ignored;
    for rec in rdr.records() {
        let rec = rec.map_err(|e| format!("{e}"))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let fields: Vec<&str> = rec.iter().filter(|f| !f.is_empty()).collect();
        let Some(first) = fields.first() else { continue };
        if first.starts_with("**") {
            continue;
        }
        if first.starts_with('*') {
            block = keyword(&fields, line)?;
            continue;
        }
        let at = |m: String| format!("line {line}: {m}");
        match &block {
            Block::Ignored => {}
            Block::Nodes => {
                let v = numbers::<f64>(&fields).map_err(at)?;
                if v.len() < 3 {
                    return Err(at("a node needs an id and at least x, y".into()));
                }
                out.nodes.insert(v[0] as u64, [v[1], v[2], v.get(3).copied().unwrap_or(0.0)]);
            }
            Block::Quads(set) => {
                let v = numbers::<u64>(&fields).map_err(at)?;
                if v.len() != 5 {
                    return Err(at(format!(
                        "a 4-node shell element needs an id and 4 nodes, found {} numbers",
                        v.len()
                    )));
                }
                out.quads.push((v[0], [v[1], v[2], v[3], v[4]]));
                if let Some(s) = set {
                    elsets.entry(s.clone()).or_default().push(v[0]);
                }
            }
            Block::Nset { name, generate } => {
                let ids = id_list(&fields, *generate).map_err(at)?;
                out.sets.entry(name.clone()).or_default().extend(ids);
            }
            Block::Elset { name, generate } => {
                let ids = id_list(&fields, *generate).map_err(at)?;
                elsets.entry(name.clone()).or_default().extend(ids);
            }
        }
    }
    let by_id: BTreeMap<u64, [u64; 4]> = out.quads.iter().copied().collect();
    for (name, elements) in elsets {
        let nodes = out.sets.entry(name.clone()).or_default();
        for e in elements {
            let q = by_id.get(&e).ok_or_else(|| format!("*ELSET {name}: element {e} is not defined"))?;
            nodes.extend(q.iter().copied());
        }
    }
    for ids in out.sets.values_mut() {
        ids.sort_unstable();
        ids.dedup();
    }
    Ok(out)
}

/// The block a keyword line opens.
fn keyword(fields: &[&str], line: u64) -> Result<Block, String> {
    let word = fields[0].trim_start_matches('*').to_ascii_uppercase();
    let param = |key: &str| {
        fields[1..].iter().find_map(|f| {
            let (k, v) = f.split_once('=')?;
            k.trim().eq_ignore_ascii_case(key).then(|| v.trim().to_string())
        })
    };
    let generate = fields[1..].iter().any(|f| f.trim().eq_ignore_ascii_case("GENERATE"));
    let named = |key: &str| param(key).ok_or_else(|| format!("line {line}: *{word} needs {key}="));
    Ok(match word.as_str() {
        "NODE" => Block::Nodes,
        "ELEMENT" => {
            let ty = param("TYPE").unwrap_or_default().to_ascii_uppercase();
            if !matches!(ty.as_str(), "S4" | "S4R" | "S4R5") {
                return Err(format!(
                    "line {line}: element type {ty:?} is not supported: only the 4-node shells S4, S4R and S4R5"
                ));
            }
            Block::Quads(param("ELSET"))
        }
        "NSET" => Block::Nset { name: named("NSET")?, generate },
        "ELSET" => Block::Elset { name: named("ELSET")?, generate },
        _ => Block::Ignored,
    })
}

fn numbers<T: std::str::FromStr>(fields: &[&str]) -> Result<Vec<T>, String> {
    fields.iter().map(|f| f.parse::<T>().map_err(|_| format!("{f:?} is not a number"))).collect()
}

/// The ids of a set's data line: a list, or `first, last[, step]` with `GENERATE`.
fn id_list(fields: &[&str], generate: bool) -> Result<Vec<u64>, String> {
    let v = numbers::<u64>(fields)?;
    if !generate {
        return Ok(v);
    }
    match v[..] {
        [a, b] => Ok((a..=b).collect()),
        [a, b, s] if s > 0 => Ok((a..=b).step_by(s as usize).collect()),
        _ => Err("GENERATE needs first, last[, step > 0]".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const INP: &str = "*HEADING\n** two S4R\n*NODE\n1, 0., 0., 0.\n2, 1., 0., 0.\n3, 2., 0., 0.\n\
        4, 0., 1., 0.\n5, 1., 1., 0.\n6, 2., 1., 0.\n*ELEMENT, TYPE=S4R, ELSET=PLATE\n10, 1, 2, 5, 4\n11, 2, 3, 6, 5\n\
        *NSET, NSET=LEFT\n1, 4\n*NSET, NSET=ALL, GENERATE\n1, 6, 1\n*ELSET, ELSET=RIGHT\n11\n*STEP\n*STATIC\n*END STEP\n";

    #[test]
    fn abaqus_nodes_elements_and_sets() {
        let m = read_abaqus(INP.as_bytes()).unwrap();
        assert_eq!(m.nodes.len(), 6);
        assert_eq!(m.quads, vec![(10, [1, 2, 5, 4]), (11, [2, 3, 6, 5])]);
        assert_eq!(m.sets["LEFT"], vec![1, 4]);
        assert_eq!(m.sets["ALL"], vec![1, 2, 3, 4, 5, 6]);
        assert_eq!(m.sets["RIGHT"], vec![2, 3, 5, 6]);
        assert_eq!(m.sets["PLATE"], vec![1, 2, 3, 4, 5, 6]);
        let v = explicit_mesh(&m).unwrap();
        assert_eq!(v["nodes"][0]["gradient"], json!([0.0, 0.0, 1.0]));
    }

    #[test]
    fn refused_element_types_and_orientation_name_the_line_and_elements() {
        let bad = INP.replace("TYPE=S4R", "TYPE=S3");
        assert!(read_abaqus(bad.as_bytes()).unwrap_err().contains("line 10: element type \"S3\""));
        let flipped = INP.replace("11, 2, 3, 6, 5", "11, 2, 5, 6, 3");
        let e = explicit_mesh(&read_abaqus(flipped.as_bytes()).unwrap()).unwrap_err();
        assert!(e.contains("elements 10 and 11 are oriented oppositely"), "{e}");
    }
}
