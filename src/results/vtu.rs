//! VTK XML files: an unstructured grid (`.vtu`) with its arrays as raw binary appended data
//! (little-endian, UInt64 block headers: the compact form ParaView and the `vtk` package read
//! fastest), and the `.pvd` collection that lists the files of a series with their times. The
//! XML is written by quick-xml; the binary block follows the `_` marker of `AppendedData`.

use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, Event};
use quick_xml::Writer;
use std::io::Write;
use std::path::Path;

/// VTK cell type of a 4-node quadrilateral.
pub const VTK_QUAD: u8 = 9;
/// VTK cell type of an 8-node hexahedron.
pub const VTK_HEXAHEDRON: u8 = 12;

/// A named array of doubles with `components` values per point or cell.
#[derive(Clone, Debug, PartialEq)]
pub struct DataArray {
    pub name: String,
    pub components: usize,
    /// Names of the components (`ComponentName0`, ...), empty for none.
    pub component_names: Vec<String>,
    pub values: Vec<f64>,
}

impl DataArray {
    /// An array without component names.
    pub fn new(name: impl Into<String>, components: usize, values: Vec<f64>) -> DataArray {
        DataArray { name: name.into(), components, component_names: Vec::new(), values }
    }
}

/// An unstructured grid: points, cells (connectivity, the end offset of each cell, VTK types)
/// and the arrays on points and on cells.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Grid {
    pub points: Vec<[f64; 3]>,
    pub connectivity: Vec<i64>,
    pub offsets: Vec<i64>,
    pub types: Vec<u8>,
    pub point_data: Vec<DataArray>,
    pub cell_data: Vec<DataArray>,
}

impl Grid {
    /// Adds a cell of type `kind` over `nodes` (point indices).
    pub fn add_cell(&mut self, kind: u8, nodes: &[usize]) {
        self.connectivity.extend(nodes.iter().map(|&n| n as i64));
        self.offsets.push(self.connectivity.len() as i64);
        self.types.push(kind);
    }
}

/// The appended binary block and the offsets of its arrays.
#[derive(Default)]
struct Appended {
    bytes: Vec<u8>,
}

impl Appended {
    /// Appends one array (UInt64 byte count, then the values) and returns its offset.
    fn push<T: Copy, const N: usize>(&mut self, values: &[T], to_le: impl Fn(T) -> [u8; N]) -> usize {
        let offset = self.bytes.len();
        self.bytes.extend_from_slice(&((values.len() * N) as u64).to_le_bytes());
        for &v in values {
            self.bytes.extend_from_slice(&to_le(v));
        }
        offset
    }
}

type Xml<W> = Writer<W>;

fn start(name: &str, attrs: &[(&str, String)]) -> BytesStart<'static> {
    let mut t = BytesStart::new(name.to_string());
    for (k, v) in attrs {
        t.push_attribute((*k, v.as_str()));
    }
    t
}

/// `<DataArray .../>` of an appended array.
fn data_array<W: Write>(
    x: &mut Xml<W>,
    kind: &str,
    name: Option<&str>,
    components: usize,
    component_names: &[String],
    offset: usize,
) -> std::io::Result<()> {
    let mut attrs = vec![("type", kind.to_string())];
    if let Some(n) = name {
        attrs.push(("Name", n.to_string()));
    }
    attrs.push(("NumberOfComponents", components.to_string()));
    let keys: Vec<String> = (0..component_names.len()).map(|i| format!("ComponentName{i}")).collect();
    for (k, v) in keys.iter().zip(component_names) {
        attrs.push((k.as_str(), v.clone()));
    }
    attrs.push(("format", "appended".into()));
    attrs.push(("offset", offset.to_string()));
    x.write_event(Event::Empty(start("DataArray", &attrs)))
}

/// Writes the arrays of a `PointData` or `CellData` section.
fn arrays<W: Write>(x: &mut Xml<W>, section: &str, list: &[DataArray], app: &mut Appended) -> std::io::Result<()> {
    x.write_event(Event::Start(start(section, &[])))?;
    for a in list {
        let off = app.push(&a.values, f64::to_le_bytes);
        data_array(x, "Float64", Some(&a.name), a.components, &a.component_names, off)?;
    }
    x.write_event(Event::End(BytesEnd::new(section)))
}

/// The grid as a `.vtu` document into `out`.
pub fn write_vtu<W: Write>(grid: &Grid, out: W) -> std::io::Result<()> {
    let mut x = Writer::new_with_indent(out, b' ', 2);
    let mut app = Appended::default();
    x.write_event(Event::Decl(BytesDecl::new("1.0", None, None)))?;
    let root = [
        ("type", "UnstructuredGrid".to_string()),
        ("version", "1.0".into()),
        ("byte_order", "LittleEndian".into()),
        ("header_type", "UInt64".into()),
    ];
    x.write_event(Event::Start(start("VTKFile", &root)))?;
    x.write_event(Event::Start(start("UnstructuredGrid", &[])))?;
    let piece = [("NumberOfPoints", grid.points.len().to_string()), ("NumberOfCells", grid.types.len().to_string())];
    x.write_event(Event::Start(start("Piece", &piece)))?;
    arrays(&mut x, "PointData", &grid.point_data, &mut app)?;
    arrays(&mut x, "CellData", &grid.cell_data, &mut app)?;
    x.write_event(Event::Start(start("Points", &[])))?;
    let flat: Vec<f64> = grid.points.iter().flatten().copied().collect();
    let off = app.push(&flat, f64::to_le_bytes);
    data_array(&mut x, "Float64", Some("Points"), 3, &[], off)?;
    x.write_event(Event::End(BytesEnd::new("Points")))?;
    x.write_event(Event::Start(start("Cells", &[])))?;
    let off = app.push(&grid.connectivity, i64::to_le_bytes);
    data_array(&mut x, "Int64", Some("connectivity"), 1, &[], off)?;
    let off = app.push(&grid.offsets, i64::to_le_bytes);
    data_array(&mut x, "Int64", Some("offsets"), 1, &[], off)?;
    let off = app.push(&grid.types, |t: u8| [t]);
    data_array(&mut x, "UInt8", Some("types"), 1, &[], off)?;
    x.write_event(Event::End(BytesEnd::new("Cells")))?;
    x.write_event(Event::End(BytesEnd::new("Piece")))?;
    x.write_event(Event::End(BytesEnd::new("UnstructuredGrid")))?;
    x.write_event(Event::Start(start("AppendedData", &[("encoding", "raw".into())])))?;
    // the raw block: `_` marks its start, the offsets count from the byte after it
    let inner = x.get_mut();
    inner.write_all(b"\n_")?;
    inner.write_all(&app.bytes)?;
    inner.write_all(b"\n")?;
    x.write_event(Event::End(BytesEnd::new("AppendedData")))?;
    x.write_event(Event::End(BytesEnd::new("VTKFile")))?;
    x.get_mut().write_all(b"\n")
}

/// A `.pvd` collection: one `DataSet` per (time, file name relative to the collection).
pub fn write_pvd<W: Write>(steps: &[(f64, String)], out: W) -> std::io::Result<()> {
    let mut x = Writer::new_with_indent(out, b' ', 2);
    x.write_event(Event::Decl(BytesDecl::new("1.0", None, None)))?;
    let root = [("type", "Collection".to_string()), ("version", "0.1".into()), ("byte_order", "LittleEndian".into())];
    x.write_event(Event::Start(start("VTKFile", &root)))?;
    x.write_event(Event::Start(start("Collection", &[])))?;
    for (t, file) in steps {
        // shortest round-trip text of the time
        let attrs =
            [("timestep", format!("{t:?}")), ("group", String::new()), ("part", "0".into()), ("file", file.clone())];
        x.write_event(Event::Empty(start("DataSet", &attrs)))?;
    }
    x.write_event(Event::End(BytesEnd::new("Collection")))?;
    x.write_event(Event::End(BytesEnd::new("VTKFile")))?;
    x.get_mut().write_all(b"\n")
}

/// Writes `path` whole or not at all: into `path.tmp`, then renamed over it, so that a viewer
/// never opens half a file.
pub fn write_file(
    path: &Path,
    body: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    {
        let mut w = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        body(&mut w)?;
        w.flush()?;
    }
    std::fs::rename(&tmp, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The appended block holds each array after its byte count, at the offset the XML names.
    #[test]
    fn appended_offsets_point_at_the_arrays() {
        let mut g = Grid {
            points: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
            ..Grid::default()
        };
        g.add_cell(VTK_QUAD, &[0, 1, 2, 3]);
        g.point_data.push(DataArray::new("u", 1, vec![1.5, 2.5, 3.5, 4.5]));
        let mut out = Vec::new();
        write_vtu(&g, &mut out).unwrap();
        let text = String::from_utf8_lossy(&out);
        assert!(text.contains(r#"Name="u" NumberOfComponents="1" format="appended" offset="0""#), "{text}");
        let start = out.windows(2).position(|w| w == b"\n_").unwrap() + 2;
        let n = u64::from_le_bytes(out[start..start + 8].try_into().unwrap());
        assert_eq!(n, 32);
        let v = f64::from_le_bytes(out[start + 16..start + 24].try_into().unwrap());
        assert_eq!(v, 2.5);
        // points follow at 8 + 32 = 40
        assert!(text.contains(r#"Name="Points" NumberOfComponents="3" format="appended" offset="40""#), "{text}");
    }
}
