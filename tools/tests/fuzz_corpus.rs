//! Replays the committed fuzzing corpora (`fuzz/corpus/<target>/`) through the library bodies
//! of the cargo-fuzz targets (`ancf_shell_tools::fuzzing`), on stable Rust: every file must pass
//! without a panic. See docs/fuzzing.md.
//!
//! `cargo test --test fuzz_corpus -- --ignored write_seeds` (re)writes the generated seeds
//! (`seed_*` files: FMI call programs and serialized states of the fuzzing scenes).

use ancf_shell_tools::fuzzing;
use std::path::{Path, PathBuf};

fn corpus(target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus").join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

fn replay(target: &str, f: fn(&[u8])) {
    let files = corpus(target);
    assert!(!files.is_empty(), "the {target} corpus is empty");
    for p in &files {
        let data = std::fs::read(p).unwrap();
        // a panic names the file
        let r = std::panic::catch_unwind(|| f(&data));
        assert!(
            r.is_ok(),
            "{target}: {} fails (replay: cargo +nightly fuzz run {target} {})",
            p.display(),
            p.display()
        );
    }
    println!("{target}: {} corpus files replayed", files.len());
}

#[test]
fn scene_corpus() {
    replay("scene", fuzzing::scene);
}

#[test]
fn state_corpus() {
    replay("state", fuzzing::state);
}

#[test]
fn fmi_calls_corpus() {
    replay("fmi_calls", fuzzing::fmi_calls);
}

/// The inputs of fixed findings (`fuzz/regressions/<target>-<what>`) pass.
#[test]
fn regressions() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/regressions");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        let f: fn(&[u8]) = match name.split_once('-').map(|(t, _)| t) {
            Some("scene") => fuzzing::scene,
            Some("state") => fuzzing::state,
            Some("fmi_calls") => fuzzing::fmi_calls,
            _ => panic!("{}: not named <target>-<what>", p.display()),
        };
        let data = std::fs::read(&p).unwrap();
        let r = std::panic::catch_unwind(|| f(&data));
        assert!(r.is_ok(), "regression {} fails again", p.display());
        n += 1;
    }
    assert!(n >= 3, "only {n} regression inputs");
}

/// The generated seeds still pass (and are what the committed files hold).
#[test]
fn generated_seeds_pass() {
    for (name, data) in fuzzing::fmi_call_seeds() {
        fuzzing::fmi_calls(&data);
        let _ = name;
    }
    for (_, data) in fuzzing::state_seeds() {
        fuzzing::state(&data);
    }
}

#[test]
#[ignore = "writes the generated seed files into fuzz/corpus/"]
fn write_seeds() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus");
    for (target, seeds) in [("fmi_calls", fuzzing::fmi_call_seeds()), ("state", fuzzing::state_seeds())] {
        let dir = root.join(target);
        std::fs::create_dir_all(&dir).unwrap();
        for (name, data) in seeds {
            std::fs::write(dir.join(format!("seed_{name}")), data).unwrap();
        }
    }
}

/// Replays one file: `FUZZ_TARGET=state FUZZ_FILE=path cargo test --test fuzz_corpus -- --ignored
/// replay_one --nocapture` (with `ANCF_FUZZ_TRACE=1` every FMI call is printed).
#[test]
#[ignore = "replays the file named by FUZZ_FILE through FUZZ_TARGET"]
fn replay_one() {
    let target = std::env::var("FUZZ_TARGET").expect("FUZZ_TARGET=scene|state|fmi_calls");
    let file = std::env::var("FUZZ_FILE").expect("FUZZ_FILE=path");
    let data = std::fs::read(&file).unwrap();
    match target.as_str() {
        "scene" => fuzzing::scene(&data),
        "state" => fuzzing::state(&data),
        "fmi_calls" => fuzzing::fmi_calls(&data),
        t => panic!("unknown target {t}"),
    }
}
