//! The direction of imports (docs/architecture.md): no two modules import each other, the
//! numerical core (element, assembly, problem, analysis, linsolve, ...) knows nothing of the
//! scene's serde types, the FMI layer or the `Simulation` API, and the analyses do not import
//! `simulation`. Read from the source text: every `crate::a::b` path and every `super::x` names
//! a dependency of the file it appears in.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Module path of a source file: `src/fmi/state.rs` -> ["fmi", "state"], `src/model/mod.rs` ->
/// ["model"].
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel.iter().map(|c| c.to_string_lossy().into_owned()).collect();
    if parts.last().is_some_and(|l| l == "mod" || l == "lib") {
        parts.pop();
    }
    parts
}

/// The code of a file without comments and test modules (tests may reach anywhere).
fn code(text: &str) -> String {
    let text = text.split("#[cfg(test)]").next().unwrap_or("");
    text.lines().filter(|l| !l.trim_start().starts_with("//")).collect::<Vec<_>>().join("\n")
}

/// Identifier paths following `prefix` in `code` (`crate::fmi::vars::Table` -> ["fmi", "vars", "Table"]);
/// braces are expanded one level (`crate::{a, b::c}`).
fn paths_after(code: &str, prefix: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    for (i, _) in code.match_indices(prefix) {
        let rest = &code[i + prefix.len()..];
        let ident = |s: &str| {
            s.split(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':')).next().unwrap_or("").to_string()
        };
        if let Some(inner) = rest.strip_prefix('{') {
            let inner = &inner[..inner.find('}').unwrap_or(inner.len())];
            for part in inner.split(',') {
                out.push(ident(part.trim()).split("::").map(String::from).collect());
            }
        } else {
            out.push(ident(rest).split("::").map(String::from).collect());
        }
    }
    out
}

struct Graph {
    modules: BTreeSet<Vec<String>>,
    edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
}

fn graph() -> Graph {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(&src, f)).collect();
    // the longest known module that a path starts with
    let resolve = |path: &[String]| -> Option<Vec<String>> {
        (1..=path.len()).rev().map(|n| path[..n].to_vec()).find(|m| modules.contains(m))
    };
    let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for f in &files {
        let me = module_of(&src, f);
        if me.is_empty() {
            continue; // lib.rs declares and re-exports
        }
        let text = code(&std::fs::read_to_string(f).unwrap());
        let is_dir_module = f.file_name().is_some_and(|n| n == "mod.rs");
        // `super::` of `a/b.rs` and of `a/b/mod.rs` is `a`
        let parent = me[..me.len() - 1].to_vec();
        let mut targets: Vec<Vec<String>> = paths_after(&text, "crate::");
        for p in paths_after(&text, "super::") {
            targets.push(parent.iter().cloned().chain(p).collect());
        }
        // a directory module's own children (`pub use child::Item` in mod.rs)
        if is_dir_module {
            for m in &modules {
                if m.len() == me.len() + 1 && m.starts_with(&me) {
                    let child = &m[me.len()];
                    if text.contains(&format!("use {child}::")) || text.contains(&format!("use self::{child}")) {
                        targets.push(m.clone());
                    }
                }
            }
        }
        for t in targets {
            if let Some(m) = resolve(&t) {
                if m != me && !me.starts_with(&m) {
                    edges.entry(me.clone()).or_default().insert(m);
                }
            }
        }
    }
    Graph { modules, edges }
}

/// The top-level module of a module path.
fn top(m: &[String]) -> String {
    m[0].clone()
}

#[test]
fn no_two_modules_import_each_other() {
    let g = graph();
    let mut top_edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (a, bs) in &g.edges {
        for b in bs {
            if top(a) != top(b) {
                top_edges.entry(top(a)).or_default().insert(top(b));
            }
        }
    }
    // a cycle among top-level modules
    fn visit(n: &str, e: &BTreeMap<String, BTreeSet<String>>, stack: &mut Vec<String>, done: &mut BTreeSet<String>) {
        if done.contains(n) {
            return;
        }
        if let Some(k) = stack.iter().position(|s| s == n) {
            panic!("import cycle: {} -> {n}", stack[k..].join(" -> "));
        }
        stack.push(n.to_string());
        for m in e.get(n).into_iter().flatten() {
            visit(m, e, stack, done);
        }
        stack.pop();
        done.insert(n.to_string());
    }
    let mut done = BTreeSet::new();
    for n in top_edges.keys() {
        visit(n, &top_edges, &mut Vec::new(), &mut done);
    }
    // and between the files of one directory module
    for (a, bs) in &g.edges {
        for b in bs {
            assert!(
                !(g.edges.get(b).is_some_and(|x| x.contains(a))),
                "{} and {} import each other",
                a.join("::"),
                b.join("::")
            );
        }
    }
    println!("{} modules; top-level imports: {top_edges:?}", g.modules.len());
}

#[test]
fn the_core_knows_nothing_of_scene_fmi_or_the_api() {
    let g = graph();
    let core =
        ["element", "assembly", "problem", "analysis", "linsolve", "material", "section", "math", "mesh", "memory"];
    for (a, bs) in &g.edges {
        if !core.contains(&top(a).as_str()) {
            continue;
        }
        for b in bs {
            let t = top(b);
            assert!(
                !["scene", "fmi", "simulation", "run", "output"].contains(&t.as_str()),
                "{} imports {}",
                a.join("::"),
                b.join("::")
            );
        }
    }
    // the memory estimates and limits import nothing of the crate
    for (a, bs) in &g.edges {
        if top(a) == "memory" {
            assert!(bs.iter().all(|b| top(b) == "memory"), "{} imports {bs:?}", a.join("::"));
        }
    }
    // the scene is the input layer: it imports nothing of the solver (vector algebra aside)
    for (a, bs) in &g.edges {
        if top(a) == "scene" {
            for b in bs {
                assert!(["scene", "math"].contains(&top(b).as_str()), "{} imports {}", a.join("::"), b.join("::"));
            }
        }
    }
}
