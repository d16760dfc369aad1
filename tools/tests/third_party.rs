//! `tools/licenses/third-party.txt`, which the packager puts into every FMU as
//! `documentation/licenses/third-party.txt`, is generated from the dependency tree: the crates
//! statically linked into the library (the normal-dependency closure of `ancf-shell` for
//! x86_64 Linux, as `cargo metadata` resolves it) with their versions and licences. This test
//! fails while the committed file differs; `ANCF_UPDATE_THIRD_PARTY=1 cargo test -p
//! ancf-shell-tools --test third_party` rewrites it.

use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

/// The platform of `binaries/linux64`.
const TARGET: &str = "x86_64-unknown-linux-gnu";

/// The packages of the workspace's resolve and their dependency edges (`cargo metadata`).
///
/// The resolve's own feature lists are unified over the workspace and count features that only
/// unbuilt optional dependencies ask for, so the features are resolved here from the library's
/// defaults ([`resolve_features`]).
struct Metadata {
    packages: BTreeMap<String, Value>,
    deps: BTreeMap<String, Vec<Value>>,
}

/// Runs `cargo metadata` in the workspace, filtered to the FMU's platform.
fn metadata() -> Metadata {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--filter-platform", TARGET])
        .current_dir(root)
        .output()
        .expect("cargo metadata runs");
    assert!(out.status.success(), "cargo metadata: {}", String::from_utf8_lossy(&out.stderr));
    let m: Value = serde_json::from_slice(&out.stdout).expect("cargo metadata prints JSON");
    Metadata {
        packages: list(&m["packages"]).into_iter().map(|p| (id(&p), p)).collect(),
        deps: list(&m["resolve"]["nodes"]).iter().map(|n| (id(n), list(&n["deps"]))).collect(),
    }
}

fn id(v: &Value) -> String {
    v["id"].as_str().unwrap().to_string()
}

fn list(v: &Value) -> Vec<Value> {
    v.as_array().cloned().unwrap_or_default()
}

fn text(v: &Value) -> &str {
    v.as_str().unwrap()
}

/// A dependency's name as the resolve's edges spell it (`-` as `_`).
fn key(name: &str) -> String {
    name.replace('-', "_")
}

/// Whether an edge of the resolve is a normal (linked) dependency.
fn is_normal(edge: &Value) -> bool {
    list(&edge["dep_kinds"]).iter().any(|k| k["kind"].is_null())
}

/// Whether a package is a procedural macro (run by the compiler, not linked).
fn is_proc_macro(p: &Value) -> bool {
    list(&p["targets"]).iter().any(|t| list(&t["kind"]).iter().any(|k| k == "proc-macro"))
}

/// The feature names of `p` that the requests `on` switch on, with those they imply.
fn expand(p: &Value, on: &BTreeSet<String>) -> BTreeSet<String> {
    let features = &p["features"];
    let mut todo: Vec<String> = on.iter().cloned().collect();
    let mut out = BTreeSet::new();
    while let Some(f) = todo.pop() {
        let known = features.get(f.as_str()).is_some() || optional_keys(p).contains(&key(&f));
        if (f == "default" && !known) || !out.insert(f.clone()) {
            continue;
        }
        for item in list(&features[f.as_str()]) {
            let item = text(&item);
            if !item.starts_with("dep:") && !item.contains('/') {
                todo.push(item.to_string());
            }
        }
    }
    out
}

/// The optional dependencies of `p`, as [`key`]s.
fn optional_keys(p: &Value) -> BTreeSet<String> {
    list(&p["dependencies"]).iter().filter(|d| d["optional"] == true).map(declared_key).collect()
}

/// The key of a dependency declaration (its rename, else its name).
fn declared_key(d: &Value) -> String {
    key(d["rename"].as_str().unwrap_or_else(|| text(&d["name"])))
}

/// The items (`dep:x`, `x/feature`, `x?/feature`) of the features `on` of `p`, with the implicit
/// feature of an optional dependency as `dep:x`.
fn items(p: &Value, on: &BTreeSet<String>) -> Vec<String> {
    let mut out = Vec::new();
    for f in on {
        match p["features"].get(f.as_str()) {
            Some(v) => out.extend(list(v).iter().map(|i| text(i).to_string())),
            None => out.push(format!("dep:{f}")),
        }
    }
    out
}

/// Whether `p`, with its expanded features `on`, builds the dependency edge `edge`: a
/// non-optional dependency always, an optional one when a feature enables it.
fn builds(p: &Value, on: &BTreeSet<String>, edge: &Value) -> bool {
    let name = text(&edge["name"]);
    let decls = list(&p["dependencies"]);
    let required = decls.iter().any(|d| declared_key(d) == name && d["optional"] == false && d["kind"].is_null());
    required
        || items(p, on).iter().any(|i| {
            let dep = i.strip_prefix("dep:").or_else(|| i.split_once('/').map(|(d, _)| d)).unwrap_or("");
            !dep.ends_with('?') && key(dep) == name
        })
}

/// The features that `p` (features `on`) asks of the dependency `edge`: the declaration's, its
/// default features unless turned off, and the `x/feature` items of `on`.
fn requested(p: &Value, on: &BTreeSet<String>, edge: &Value) -> BTreeSet<String> {
    let name = text(&edge["name"]);
    let mut out = BTreeSet::new();
    for d in list(&p["dependencies"]).iter().filter(|d| declared_key(d) == name && d["kind"].is_null()) {
        out.extend(list(&d["features"]).iter().map(|f| text(f).to_string()));
        if d["uses_default_features"] == true {
            out.insert("default".to_string());
        }
    }
    for i in items(p, on) {
        if let Some((d, f)) = i.split_once('/') {
            if key(d.trim_end_matches('?')) == name {
                out.insert(f.to_string());
            }
        }
    }
    out
}

/// The linked packages and their features: from the library's default features, over the
/// normal dependencies that are built, without procedural macros (and what only they use),
/// until nothing changes.
fn resolve_features(m: &Metadata) -> BTreeMap<String, BTreeSet<String>> {
    let root = id(m.packages.values().find(|p| p["name"] == "ancf-shell").expect("the ancf-shell package"));
    let mut on: BTreeMap<String, BTreeSet<String>> = BTreeMap::from([(root, BTreeSet::from(["default".into()]))]);
    loop {
        let before = on.clone();
        for (at, requests) in &before {
            let p = &m.packages[at];
            let features = expand(p, requests);
            for edge in m.deps[at].iter().filter(|e| is_normal(e) && builds(p, &features, e)) {
                let pkg = text(&edge["pkg"]).to_string();
                if !is_proc_macro(&m.packages[&pkg]) {
                    on.entry(pkg).or_default().extend(requested(p, &features, edge));
                }
            }
        }
        if on == before {
            return on;
        }
    }
}

/// The packages linked into the library (without the library itself).
fn linked(m: &Metadata) -> BTreeSet<String> {
    resolve_features(m).into_keys().filter(|p| m.packages[p]["name"] != "ancf-shell").collect()
}

/// The text of `third-party.txt`.
fn third_party_text(m: &Metadata) -> String {
    let mut rows: Vec<(String, String, String)> = linked(m)
        .iter()
        .map(|pkg| {
            let p = &m.packages[pkg];
            let s = |k: &str| p[k].as_str().unwrap_or("(not stated)").to_string();
            (s("name"), s("version"), s("license"))
        })
        .collect();
    rows.sort();
    rows.push(("the Rust standard library".into(), String::new(), "MIT OR Apache-2.0".into()));
    let mut t = String::from(
        "Rust crates statically linked into binaries/linux64/*.so, with their versions and licences\n\
         (the normal-dependency closure of the ancf-shell library for x86_64 Linux, from cargo\n\
         metadata; the full licence texts are in each crate's source distribution on crates.io):\n\n",
    );
    for (name, version, license) in rows {
        t.push_str(&format!("{:<34} {:<10} {}\n", name, version, license).replace("  \n", "\n"));
    }
    t
}

#[test]
fn third_party_licences_match_the_dependency_tree() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("licenses/third-party.txt");
    let want = third_party_text(&metadata());
    if std::env::var_os("ANCF_UPDATE_THIRD_PARTY").is_some() {
        std::fs::write(&file, &want).unwrap();
    }
    let have = std::fs::read_to_string(&file).unwrap_or_default();
    assert!(
        have == want,
        "{} is stale; regenerate it with ANCF_UPDATE_THIRD_PARTY=1 cargo test -p ancf-shell-tools --test \
         third_party\n--- committed\n{have}\n--- from cargo metadata\n{want}",
        file.display()
    );
}

#[test]
fn the_closure_has_the_solver_crates_and_none_of_the_tools() {
    let m = metadata();
    let names: BTreeSet<String> =
        linked(&m).iter().map(|p| m.packages[p]["name"].as_str().unwrap().to_string()).collect();
    // the solver, the FMU's GUID and state checksum, the mesh-file readers (Gmsh, Abaqus), the
    // VTK results writer (quick-xml)
    for must in ["faer", "nalgebra", "serde", "serde_json", "sha2", "libc", "mshio", "csv", "shlex", "quick-xml"] {
        assert!(names.contains(must), "{must} is missing: {names:?}");
    }
    // tools-only, build-time or compiler-only crates
    for never in ["zip", "clap", "indicatif", "serde_derive", "ancf-shell"] {
        assert!(!names.contains(never), "{never} is not linked into the library: {names:?}");
    }
}
