//! The command line (clap): subcommands, help, usage errors, shell completions, `--set` in both
//! spellings, the CSV of `run` and no progress display when stderr is not a terminal.

use std::path::Path;
use std::process::{Command, Output};

fn cli(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ancf-shell"))
        .args(args)
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .output()
        .unwrap()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn help_lists_every_subcommand() {
    let o = cli(&["--help"]);
    assert!(o.status.success());
    for sub in ["run", "package", "bench", "extremes", "completions"] {
        assert!(stdout(&o).contains(sub), "{sub} missing from\n{}", stdout(&o));
    }
    let o = cli(&["run", "--help"]);
    for opt in ["--out", "--set", "--quiet", "SCENE.json"] {
        assert!(stdout(&o).contains(opt), "{opt} missing from\n{}", stdout(&o));
    }
}

#[test]
fn usage_errors_exit_with_2() {
    for args in
        [&[][..], &["frobnicate"], &["run"], &["run", "a.json", "--bogus"], &["package", "a.json"], &["bench", "nope"]]
    {
        let o = cli(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains("Usage") || e.contains("possible values"), "{args:?}: {e}");
    }
}

/// Every benchmark the README and BENCHMARKS.md name is one the command line takes; the memory
/// table runs each size in a child process of the same executable.
#[test]
fn bench_takes_every_benchmark() {
    let o = cli(&["bench", "--help"]);
    for b in [
        "kernels",
        "strip",
        "scaling",
        "linear",
        "threads",
        "ordering",
        "cases",
        "accuracy",
        "fmu",
        "fmu-steps",
        "memory",
    ] {
        assert!(stdout(&o).contains(b), "{b} missing from\n{}", stdout(&o));
    }
    let o = cli(&["bench", "memory", "2,4"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let rows: Vec<&str> = out.lines().filter(|l| l.starts_with("| 2x2 |") || l.starts_with("| 4x4 |")).collect();
    assert_eq!(rows.len(), 2, "one row per size:\n{out}");
    assert!(rows.iter().all(|r| r.trim_end().ends_with("| true |")), "both solved:\n{out}");
}

#[test]
fn completions_for_the_shells() {
    for shell in ["bash", "zsh", "fish"] {
        let o = cli(&["completions", shell]);
        assert!(o.status.success(), "{shell}: {}", stderr(&o));
        assert!(stdout(&o).contains("ancf-shell") && stdout(&o).contains("package"), "{shell}");
    }
}

#[test]
fn run_writes_the_csv_and_shows_no_progress_without_a_terminal() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli-run");
    std::fs::create_dir_all(&dir).unwrap();
    let (a, b) = (dir.join("a.csv"), dir.join("b.csv"));
    let scene = "fmu/scenes/iso_plate.json";
    let o = cli(&["run", scene, "--set", "analysis.dynamic.t_end=0.005", "--out", a.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stderr(&o), "", "stderr is not a terminal: no progress");
    assert!(stdout(&o).contains("steps        5 "), "{}", stdout(&o));
    let o = cli(&["run", scene, "-q", "--set=analysis.dynamic.t_end=0.005", "-o", b.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&a).unwrap();
    assert_eq!(text, std::fs::read_to_string(&b).unwrap());
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "time,tip.x,tip.y,tip.z");
    assert_eq!(lines.len(), 6);
    assert!(lines[1].starts_with("1e-3,"), "{}", lines[1]);
}
