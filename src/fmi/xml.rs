//! `modelDescription.xml` written from the variable table (quick-xml), and the content-derived
//! GUID.
//!
//! The description is written by the packager (the tools crate) only, not by the FMU at run
//! time: the writer is part of the `internals` feature (the shipped library links quick-xml
//! for its VTK results only).

// The model identifier is named by the packager only.
#![cfg_attr(not(feature = "internals"), allow(dead_code))]

#[cfg(feature = "internals")]
use super::logger::LOG_CATEGORIES;
#[cfg(feature = "internals")]
use super::vars::{Causality, Table, VarType, Variability, Variable};
use crate::scene::Scene;
#[cfg(feature = "internals")]
use quick_xml::events::attributes::Attribute;
#[cfg(feature = "internals")]
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, BytesText, Event};
#[cfg(feature = "internals")]
use quick_xml::name::QName;
#[cfg(feature = "internals")]
use quick_xml::Writer;
#[cfg(feature = "internals")]
use std::borrow::Cow;

/// The GUID of an FMU: SHA-256 of the crate version and the scene's canonical JSON (sorted
/// keys, shortest round-trip numbers), formatted as a UUID (version 8, "custom"). The binary
/// recomputes it from the scene it finds in `resources/`, so XML, scene and library agree.
pub(crate) fn guid(scene_json: &serde_json::Value) -> String {
    let text = format!(
        "ancf-shell FMU {}\n{}",
        env!("CARGO_PKG_VERSION"),
        serde_json::to_string(scene_json).unwrap_or_default()
    );
    let mut d = super::hash::sha256(text.as_bytes());
    d[6] = (d[6] & 0x0f) | 0x80;
    d[8] = (d[8] & 0x3f) | 0x80;
    let h: String = d[..16].iter().map(|b| format!("{b:02x}")).collect();
    format!("{}-{}-{}-{}-{}", &h[0..8], &h[8..12], &h[12..16], &h[16..20], &h[20..32])
}

/// The model identifier of a scene: its `name` as a C identifier (default `ancf_shell`).
pub fn model_identifier(scene: &Scene) -> String {
    let name = scene.name.clone().unwrap_or_else(|| "ancf_shell".into());
    let mut id: String = name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' { c } else { '_' }).collect();
    if id.is_empty() || id.as_bytes()[0].is_ascii_digit() {
        id.insert(0, '_');
    }
    id
}

/// XML attribute (and HTML) escaping: quick-xml's escaping of `& < > " '`, a line break as
/// `&#10;` (so that it survives attribute-value normalisation), and other control characters,
/// which XML 1.0 does not allow, as spaces.
#[cfg(feature = "internals")]
pub fn esc(s: &str) -> String {
    let clean: String = s.chars().map(|c| if (c as u32) < 0x20 && c != '\n' { ' ' } else { c }).collect();
    quick_xml::escape::escape(clean.as_str()).replace('\n', "&#10;")
}

/// An xs:double that round-trips exactly (shortest representation).
#[cfg(feature = "internals")]
fn dbl(x: f64) -> String {
    debug_assert!(x.is_finite());
    format!("{x:?}")
}

/// The document being written (indented by two spaces).
#[cfg(feature = "internals")]
type Xml = Writer<Vec<u8>>;

/// Writes one event; writing into memory cannot fail.
#[cfg(feature = "internals")]
fn emit<'a>(x: &mut Xml, e: impl Into<Event<'a>>) {
    x.write_event(e).expect("writing XML into memory");
}

/// A tag with its attributes in the given order, the values escaped by [`esc`].
#[cfg(feature = "internals")]
fn tag<'a>(name: &'a str, attrs: &'a [(&'a str, String)]) -> BytesStart<'a> {
    let mut t = BytesStart::new(name);
    for (k, v) in attrs {
        t.push_attribute(Attribute { key: QName(k), value: Cow::Owned(esc(v)) });
    }
    t
}

/// `<name attrs>`.
#[cfg(feature = "internals")]
fn open(x: &mut Xml, name: &str, attrs: &[(&str, String)]) {
    emit(x, Event::Start(tag(name, attrs)));
}

/// `<name attrs/>`.
#[cfg(feature = "internals")]
fn empty(x: &mut Xml, name: &str, attrs: &[(&str, String)]) {
    emit(x, Event::Empty(tag(name, attrs)));
}

/// `</name>`.
#[cfg(feature = "internals")]
fn close(x: &mut Xml, name: &str) {
    emit(x, Event::End(BytesEnd::new(name)));
}

/// Attribute list from string slices.
#[cfg(feature = "internals")]
fn attrs<'a>(pairs: &[(&'a str, &str)]) -> Vec<(&'a str, String)> {
    pairs.iter().map(|&(k, v)| (k, v.to_string())).collect()
}

/// The parts in which the model descriptions of FMI 2.0 and FMI 3.0 differ.
#[cfg(feature = "internals")]
struct Dialect {
    co_simulation: fn(&mut Xml, &Scene),
    variables: fn(&mut Xml, &Table),
    structure: fn(&mut Xml, &Table),
}

/// Writes a model description: the root with `root` attributes, then the dialect's
/// `<CoSimulation>`, the units, log categories and default experiment both share, and the
/// dialect's variables and `<ModelStructure>`.
#[cfg(feature = "internals")]
fn document(scene: &Scene, table: &Table, root: &[(&str, String)], d: Dialect) -> String {
    let mut x = Writer::new_with_indent(Vec::new(), b' ', 2);
    emit(&mut x, Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)));
    open(&mut x, "fmiModelDescription", root);
    (d.co_simulation)(&mut x, scene);
    unit_definitions(&mut x, table);
    log_categories(&mut x);
    empty(
        &mut x,
        "DefaultExperiment",
        &[("startTime", "0.0".into()), ("stopTime", dbl(table.stop_time)), ("stepSize", dbl(table.step_size))],
    );
    open(&mut x, "ModelVariables", &[]);
    (d.variables)(&mut x, table);
    close(&mut x, "ModelVariables");
    (d.structure)(&mut x, table);
    close(&mut x, "fmiModelDescription");
    let mut text = String::from_utf8(x.into_inner()).expect("the writer was given UTF-8 only");
    text.push('\n');
    text
}

/// Writes the model description.
#[cfg(feature = "internals")]
pub fn model_description(scene: &Scene, table: &Table, guid: &str) -> String {
    let d = Dialect { co_simulation, variables: scalar_variables, structure: model_structure };
    document(scene, table, &root_attributes(scene, guid), d)
}

/// `<ScalarVariable>`s with their index as a comment.
#[cfg(feature = "internals")]
fn scalar_variables(x: &mut Xml, table: &Table) {
    for (i, v) in table.vars.iter().enumerate() {
        emit(x, Event::Comment(BytesText::new(&format!(" index {} ", i + 1))));
        scalar_variable(x, v);
    }
}

/// The attributes of `<fmiModelDescription>`.
#[cfg(feature = "internals")]
fn root_attributes(scene: &Scene, guid: &str) -> Vec<(&'static str, String)> {
    let name = scene.name.clone().unwrap_or_else(|| model_identifier(scene));
    let version = env!("CARGO_PKG_VERSION");
    vec![
        ("fmiVersion", "2.0".into()),
        ("modelName", name),
        ("guid", guid.into()),
        ("description", scene.description.as_deref().unwrap_or("ANCF shell finite-element model").into()),
        ("version", version.into()),
        ("generationTool", format!("ancf-shell {version}")),
        ("license", "BSD-3-Clause".into()),
        ("variableNamingConvention", "structured".into()),
        ("numberOfEventIndicators", "0".into()),
    ]
}

/// `<CoSimulation .../>`: the capabilities.
#[cfg(feature = "internals")]
fn co_simulation(x: &mut Xml, scene: &Scene) {
    let id = model_identifier(scene);
    let mut a = vec![("modelIdentifier", id)];
    a.extend(attrs(&[
        ("needsExecutionTool", "false"),
        ("canHandleVariableCommunicationStepSize", "true"),
        ("canInterpolateInputs", "true"),
        ("maxOutputDerivativeOrder", "0"),
        ("canRunAsynchronuously", "false"),
        ("canBeInstantiatedOnlyOncePerProcess", "false"),
        ("canNotUseMemoryManagementFunctions", "true"),
        ("canGetAndSetFMUstate", "true"),
        ("canSerializeFMUstate", "true"),
        ("providesDirectionalDerivative", "false"),
    ]));
    empty(x, "CoSimulation", &a);
}

/// `<LogCategories>`: the logger's categories.
#[cfg(feature = "internals")]
fn log_categories(x: &mut Xml) {
    open(x, "LogCategories", &[]);
    for (n, d) in LOG_CATEGORIES {
        empty(x, "Category", &attrs(&[("name", n), ("description", d)]));
    }
    close(x, "LogCategories");
}

/// `<UnitDefinitions>` of the units the table uses (none: no element).
#[cfg(feature = "internals")]
fn unit_definitions(x: &mut Xml, table: &Table) {
    let units = table.used_units();
    if units.is_empty() {
        return;
    }
    open(x, "UnitDefinitions", &[]);
    for u in units {
        open(x, "Unit", &attrs(&[("name", u.name)]));
        let mut base: Vec<(&str, String)> = [("kg", u.kg), ("m", u.m), ("s", u.s), ("rad", u.rad)]
            .into_iter()
            .filter(|&(_, e)| e != 0)
            .map(|(k, e)| (k, e.to_string()))
            .collect();
        if u.factor != 1.0 {
            base.push(("factor", dbl(u.factor)));
        }
        empty(x, "BaseUnit", &base);
        close(x, "Unit");
    }
    close(x, "UnitDefinitions");
}

/// One `<ScalarVariable>` with its type element.
#[cfg(feature = "internals")]
fn scalar_variable(x: &mut Xml, v: &Variable) {
    let mut a = vec![
        ("name", v.name.clone()),
        ("valueReference", v.vr.to_string()),
        ("causality", v.causality.as_str().into()),
        ("variability", v.variability.as_str().into()),
    ];
    match (v.causality, v.variability) {
        (Causality::Parameter, Variability::Fixed | Variability::Tunable) => a.push(("initial", "exact".into())),
        (Causality::Output, _) => a.push(("initial", "calculated".into())),
        _ => {}
    }
    if !v.description.is_empty() {
        a.push(("description", v.description.clone()));
    }
    open(x, "ScalarVariable", &a);
    type_element(x, v);
    close(x, "ScalarVariable");
}

/// `<Real .../>` or `<Integer .../>` of a variable: unit, start, and the bounds of integers.
#[cfg(feature = "internals")]
fn type_element(x: &mut Xml, v: &Variable) {
    let mut a = Vec::new();
    if let (Some(u), VarType::Real) = (v.unit, v.ty) {
        a.push(("unit", u.to_string()));
    }
    if let Some(s) = v.start {
        a.push((
            "start",
            match v.ty {
                VarType::Real => dbl(s),
                VarType::Integer => (s as i64).to_string(),
            },
        ));
    }
    match v.ty {
        VarType::Real => empty(x, "Real", &a),
        VarType::Integer => {
            a.push(("min", "1".into()));
            if let Some(m) = v.max {
                a.push(("max", m.to_string()));
            }
            empty(x, "Integer", &a);
        }
    }
}

/// Writes the FMI 3.0 model description of the same variable table: `<Float64>` and `<Int32>`
/// variables (the independent variable `time` first), the same units and log categories, and
/// `<ModelStructure>` by value reference.
#[cfg(feature = "internals")]
pub fn model_description3(scene: &Scene, table: &Table, token: &str) -> String {
    let mut root = root_attributes(scene, token);
    root.retain(|(k, _)| *k != "numberOfEventIndicators");
    for (k, v) in root.iter_mut() {
        match *k {
            "fmiVersion" => *v = "3.0".into(),
            "guid" => *k = "instantiationToken",
            _ => {}
        }
    }
    let d = Dialect {
        co_simulation: co_simulation3,
        variables: |x, t| t.vars.iter().for_each(|v| variable3(x, v)),
        structure: model_structure3,
    };
    document(scene, table, &root, d)
}

/// `<CoSimulation .../>` of FMI 3.0: no Event Mode, no intermediate update, no early return.
#[cfg(feature = "internals")]
fn co_simulation3(x: &mut Xml, scene: &Scene) {
    let id = model_identifier(scene);
    let mut a = vec![("modelIdentifier", id)];
    a.extend(attrs(&[
        ("needsExecutionTool", "false"),
        ("canBeInstantiatedOnlyOncePerProcess", "false"),
        ("canGetAndSetFMUState", "true"),
        ("canSerializeFMUState", "true"),
        ("providesDirectionalDerivatives", "false"),
        ("providesAdjointDerivatives", "false"),
        ("providesPerElementDependencies", "false"),
        ("canHandleVariableCommunicationStepSize", "true"),
        ("maxOutputDerivativeOrder", "0"),
        ("providesIntermediateUpdate", "false"),
        ("mightReturnEarlyFromDoStep", "false"),
        ("canReturnEarlyAfterIntermediateUpdate", "false"),
        ("hasEventMode", "false"),
        ("providesEvaluateDiscreteStates", "false"),
    ]));
    empty(x, "CoSimulation", &a);
}

/// One FMI 3.0 variable element.
#[cfg(feature = "internals")]
fn variable3(x: &mut Xml, v: &Variable) {
    let mut a = vec![("name", v.name.clone()), ("valueReference", v.vr.to_string())];
    if !v.description.is_empty() {
        a.push(("description", v.description.clone()));
    }
    a.push(("causality", v.causality.as_str().into()));
    a.push(("variability", v.variability.as_str().into()));
    match (v.causality, v.variability) {
        (Causality::Parameter, Variability::Fixed | Variability::Tunable) => a.push(("initial", "exact".into())),
        (Causality::Output, _) => a.push(("initial", "calculated".into())),
        _ => {}
    }
    if let (Some(u), VarType::Real) = (v.unit, v.ty) {
        a.push(("unit", u.to_string()));
    }
    if v.ty == VarType::Integer {
        a.push(("min", "1".into()));
        if let Some(m) = v.max {
            a.push(("max", m.to_string()));
        }
    }
    if let Some(s) = v.start {
        a.push((
            "start",
            match v.ty {
                VarType::Real => dbl(s),
                VarType::Integer => (s as i64).to_string(),
            },
        ));
    }
    let element = match v.ty {
        VarType::Real => "Float64",
        VarType::Integer => "Int32",
    };
    empty(x, element, &a);
}

/// FMI 3.0 `<ModelStructure>`: the outputs by value reference, with no dependencies at
/// communication points, and as initial unknowns.
#[cfg(feature = "internals")]
fn model_structure3(x: &mut Xml, table: &Table) {
    open(x, "ModelStructure", &[]);
    for &o in &table.outputs {
        let vr = table.vars[o].vr.to_string();
        empty(x, "Output", &[("valueReference", vr), ("dependencies", String::new())]);
    }
    for &o in &table.outputs {
        empty(x, "InitialUnknown", &[("valueReference", table.vars[o].vr.to_string())]);
    }
    close(x, "ModelStructure");
}

/// `<ModelStructure>`: the outputs, with no dependencies at communication points.
#[cfg(feature = "internals")]
fn model_structure(x: &mut Xml, table: &Table) {
    open(x, "ModelStructure", &[]);
    if !table.outputs.is_empty() {
        // Outputs are computed in fmi2DoStep only: no direct feed-through from the inputs.
        open(x, "Outputs", &[]);
        for &o in &table.outputs {
            empty(x, "Unknown", &[("index", (o + 1).to_string()), ("dependencies", String::new())]);
        }
        close(x, "Outputs");
        // At the end of initialization the outputs may depend on every parameter and input.
        open(x, "InitialUnknowns", &[]);
        for &o in &table.outputs {
            empty(x, "Unknown", &[("index", (o + 1).to_string())]);
        }
        close(x, "InitialUnknowns");
    }
    close(x, "ModelStructure");
}

#[cfg(all(test, feature = "internals"))]
mod tests {
    use quick_xml::events::Event;
    use quick_xml::{Reader, XmlVersion};

    #[test]
    fn escaping_keeps_line_breaks_and_drops_control_characters() {
        assert_eq!(super::esc("a<b>&\"c\" 'd'\nx\ty\r\u{1}é"), "a&lt;b&gt;&amp;&quot;c&quot; &apos;d&apos;&#10;x y  é");
    }

    /// A description with markup and a line break reads back (an XML reader, attribute-value
    /// normalisation included) to the same text.
    #[test]
    fn model_description_reads_back() {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/fmu/scenes/iso_plate.json")).unwrap();
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let description = "plate <4x4> & \"Chrono\" 'case'\nsecond line";
        v["description"] = description.into();
        let (scene, _, table, guid) = crate::fmi::describe(&v.to_string(), std::path::Path::new(".")).unwrap();
        let xml = super::model_description(&scene, &table, &guid);
        let mut r = Reader::from_str(&xml);
        let (mut elements, mut found) = (0, None);
        loop {
            match r.read_event().unwrap() {
                Event::Eof => break,
                Event::Start(e) | Event::Empty(e) => {
                    elements += 1;
                    if e.name().as_ref() == "fmiModelDescription" {
                        let a = e.try_get_attribute("description").unwrap().unwrap();
                        found = Some(a.normalized_value(XmlVersion::Explicit1_0).unwrap().into_owned());
                    }
                }
                _ => {}
            }
        }
        assert_eq!(found.as_deref(), Some(description));
        assert!(elements > 2 * table.vars.len(), "{elements} elements");
    }
}
