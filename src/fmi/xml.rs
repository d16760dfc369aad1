//! `modelDescription.xml` written from the variable table, and the content-derived GUID.

// Written by the packager (the tools crate), not by the FMU at run time.
#![cfg_attr(not(feature = "internals"), allow(dead_code))]

use super::logger::LOG_CATEGORIES;
use super::vars::{Causality, Table, VarType, Variability, Variable};
use crate::scene::Scene;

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

/// XML attribute escaping.
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            '\n' => o.push_str("&#10;"),
            c if (c as u32) < 0x20 => o.push(' '),
            c => o.push(c),
        }
    }
    o
}

/// An xs:double that round-trips exactly (shortest representation).
fn dbl(x: f64) -> String {
    debug_assert!(x.is_finite());
    format!("{x:?}")
}

/// Writes the model description.
pub fn model_description(scene: &Scene, table: &Table, guid: &str) -> String {
    let mut x = String::new();
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    header(&mut x, scene, guid);
    unit_definitions(&mut x, table);
    x.push_str("  <LogCategories>\n");
    for (n, d) in LOG_CATEGORIES {
        x.push_str(&format!("    <Category name=\"{n}\" description=\"{}\"/>\n", esc(d)));
    }
    x.push_str("  </LogCategories>\n");
    x.push_str(&format!(
        "  <DefaultExperiment startTime=\"0.0\" stopTime=\"{}\" stepSize=\"{}\"/>\n",
        dbl(table.stop_time),
        dbl(table.step_size)
    ));
    x.push_str("  <ModelVariables>\n");
    for (i, v) in table.vars.iter().enumerate() {
        x.push_str(&format!("    <!-- index {} -->\n", i + 1));
        scalar_variable(&mut x, v);
    }
    x.push_str("  </ModelVariables>\n");
    model_structure(&mut x, table);
    x.push_str("</fmiModelDescription>\n");
    x
}

/// `<fmiModelDescription ...>` and `<CoSimulation .../>` (the capabilities).
fn header(x: &mut String, scene: &Scene, guid: &str) {
    let id = model_identifier(scene);
    let name = scene.name.clone().unwrap_or_else(|| id.clone());
    x.push_str(&format!(
        "<fmiModelDescription\n  fmiVersion=\"2.0\"\n  modelName=\"{}\"\n  guid=\"{}\"\n  description=\"{}\"\n  \
         version=\"{}\"\n  generationTool=\"ancf-shell {}\"\n  license=\"BSD-3-Clause\"\n  \
         variableNamingConvention=\"structured\"\n  numberOfEventIndicators=\"0\">\n",
        esc(&name),
        esc(guid),
        esc(scene.description.as_deref().unwrap_or("ANCF shell finite-element model")),
        env!("CARGO_PKG_VERSION"),
        env!("CARGO_PKG_VERSION"),
    ));
    x.push_str(&format!(
        "  <CoSimulation\n    modelIdentifier=\"{}\"\n    needsExecutionTool=\"false\"\n    \
         canHandleVariableCommunicationStepSize=\"true\"\n    canInterpolateInputs=\"false\"\n    \
         maxOutputDerivativeOrder=\"0\"\n    canRunAsynchronuously=\"false\"\n    \
         canBeInstantiatedOnlyOncePerProcess=\"false\"\n    canNotUseMemoryManagementFunctions=\"true\"\n    \
         canGetAndSetFMUstate=\"true\"\n    canSerializeFMUstate=\"true\"\n    \
         providesDirectionalDerivative=\"false\"/>\n",
        esc(&id)
    ));
}

/// `<UnitDefinitions>` of the units the table uses (none: no element).
fn unit_definitions(x: &mut String, table: &Table) {
    let units = table.used_units();
    if units.is_empty() {
        return;
    }
    x.push_str("  <UnitDefinitions>\n");
    for u in units {
        let mut b = String::new();
        for (k, e) in [("kg", u.kg), ("m", u.m), ("s", u.s), ("rad", u.rad)] {
            if e != 0 {
                b.push_str(&format!(" {k}=\"{e}\""));
            }
        }
        if u.factor != 1.0 {
            b.push_str(&format!(" factor=\"{}\"", dbl(u.factor)));
        }
        x.push_str(&format!("    <Unit name=\"{}\">\n      <BaseUnit{b}/>\n    </Unit>\n", esc(u.name)));
    }
    x.push_str("  </UnitDefinitions>\n");
}

/// One `<ScalarVariable>` with its type element.
fn scalar_variable(x: &mut String, v: &Variable) {
    let mut a = format!(
        "    <ScalarVariable name=\"{}\" valueReference=\"{}\" causality=\"{}\" variability=\"{}\"",
        esc(&v.name),
        v.vr,
        v.causality.as_str(),
        v.variability.as_str()
    );
    match (v.causality, v.variability) {
        (Causality::Parameter, Variability::Fixed | Variability::Tunable) => a.push_str(" initial=\"exact\""),
        (Causality::Output, _) => a.push_str(" initial=\"calculated\""),
        _ => {}
    }
    if !v.description.is_empty() {
        a.push_str(&format!(" description=\"{}\"", esc(&v.description)));
    }
    a.push_str(">\n");
    let mut e = match v.ty {
        VarType::Real => String::from("      <Real"),
        VarType::Integer => String::from("      <Integer"),
    };
    if let Some(u) = v.unit {
        if v.ty == VarType::Real {
            e.push_str(&format!(" unit=\"{}\"", esc(u)));
        }
    }
    if let Some(s) = v.start {
        match v.ty {
            VarType::Real => e.push_str(&format!(" start=\"{}\"", dbl(s))),
            VarType::Integer => e.push_str(&format!(" start=\"{}\"", s as i64)),
        }
    }
    if v.ty == VarType::Integer {
        e.push_str(" min=\"1\"");
    }
    e.push_str("/>\n");
    x.push_str(&a);
    x.push_str(&e);
    x.push_str("    </ScalarVariable>\n");
}

/// `<ModelStructure>`: the outputs, with no dependencies at communication points.
fn model_structure(x: &mut String, table: &Table) {
    x.push_str("  <ModelStructure>\n");
    if !table.outputs.is_empty() {
        // Outputs are computed in fmi2DoStep only: no direct feed-through from the inputs.
        x.push_str("    <Outputs>\n");
        for &o in &table.outputs {
            x.push_str(&format!("      <Unknown index=\"{}\" dependencies=\"\"/>\n", o + 1));
        }
        x.push_str("    </Outputs>\n");
        // At the end of initialization the outputs may depend on every parameter and input.
        x.push_str("    <InitialUnknowns>\n");
        for &o in &table.outputs {
            x.push_str(&format!("      <Unknown index=\"{}\"/>\n", o + 1));
        }
        x.push_str("    </InitialUnknowns>\n");
    }
    x.push_str("  </ModelStructure>\n");
}
