//! `--set path.to.field=value` overrides applied to the scene's JSON before it is parsed, so any
//! field can be swept without editing files. Path segments are object keys or array indices;
//! the value is parsed as JSON, or taken as a string when it is not valid JSON.

use super::SceneError;
use serde_json::Value;

/// Applies one `dotted.path=value` override to a JSON document. Missing object keys are
/// created; array indices must exist.
pub fn apply_override(doc: &mut Value, spec: &str) -> Result<(), SceneError> {
    let (path, raw) = spec
        .split_once('=')
        .ok_or_else(|| SceneError::new("--set", format!("'{spec}' is not of the form path.to.field=value")))?;
    let path = path.trim();
    if path.is_empty() {
        return Err(SceneError::new("--set", format!("'{spec}' has an empty path")));
    }
    let value: Value = serde_json::from_str(raw.trim()).unwrap_or_else(|_| Value::String(raw.trim().to_string()));
    let mut cur = doc;
    let segs: Vec<&str> = path.split('.').collect();
    for (i, seg) in segs.iter().enumerate() {
        let last = i + 1 == segs.len();
        let here = segs[..=i].join(".");
        cur = match cur {
            Value::Object(map) => {
                if last {
                    map.insert(seg.to_string(), value);
                    return Ok(());
                }
                map.entry(seg.to_string()).or_insert_with(|| Value::Object(Default::default()))
            }
            Value::Array(arr) => {
                let idx: usize =
                    seg.parse().map_err(|_| SceneError::new(&here, format!("'{seg}' is not an array index")))?;
                let len = arr.len();
                let slot = arr
                    .get_mut(idx)
                    .ok_or_else(|| SceneError::new(&here, format!("index {idx} out of range (length {len})")))?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
            other => {
                return Err(SceneError::new(
                    &here,
                    format!("cannot descend into {} (a {})", segs[..i].join("."), kind(other)),
                ))
            }
        };
    }
    Ok(())
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "boolean",
        Value::Number(_) => "number",
        Value::String(_) => "string",
        Value::Array(_) => "array",
        Value::Object(_) => "object",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn sets_nested_fields_and_indices() {
        let mut v: Value = serde_json::from_str(r#"{"a":{"b":[1,{"c":2}]}}"#).unwrap();
        apply_override(&mut v, "a.b.1.c=5").unwrap();
        apply_override(&mut v, "a.b.0=[1,2]").unwrap();
        apply_override(&mut v, "a.d=hello").unwrap();
        assert_eq!(v, serde_json::json!({"a":{"b":[[1,2],{"c":5}],"d":"hello"}}));
        assert!(apply_override(&mut v, "a.b.7=1").is_err());
        assert!(apply_override(&mut v, "novalue").is_err());
    }
}
