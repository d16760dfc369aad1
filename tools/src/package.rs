//! `ancf-shell package SCENE.json --out FILE.fmu [--lib PATH] [--fmi-version 2|3]`: writes an
//! FMI 2.0 (default) or FMI 3.0 Co-Simulation FMU of a scene. The library is the same (it
//! exports both APIs); FMI 3.0 has its model description (`model_description3`) and puts the
//! library in `binaries/x86_64-linux/`.
//!
//! Archive layout (the `zip` crate; forward slashes, no leading `./`, no symlinks, entries
//! deflated, fixed timestamps and order: the same input gives the same bytes):
//! ```text
//! modelDescription.xml                  from the scene's variable table (src/fmi/xml.rs)
//! binaries/linux64/<modelIdentifier>.so this crate's cdylib, renamed
//! resources/<scene file name>           the scene, verbatim (the binary reads it)
//! documentation/index.html              the variables, units and behaviour
//! documentation/licenses/...            licence of this crate and the statically linked crates
//!                                       (tools/licenses/third-party.txt)
//! documentation/externalDependencies.txt
//! ```
//! The library is found with `--lib`, else `$ANCF_SHELL_LIB`, else `libancf_shell.so` beside
//! the running executable (cargo puts both in `target/<profile>/`).

use ancf_shell::fmi_internals::vars::{Causality, Table};
use ancf_shell::fmi_internals::xml::{esc, model_description, model_description3, model_identifier};
use std::io::{Cursor, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

/// The FMI version of an FMU.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FmiVersion {
    #[default]
    V2,
    V3,
}

impl FmiVersion {
    /// The folder of the Linux x86-64 binary.
    fn binaries(self) -> &'static str {
        match self {
            FmiVersion::V2 => "binaries/linux64",
            FmiVersion::V3 => "binaries/x86_64-linux",
        }
    }
}

/// CLI entry point: packages `scene` into `out` with the library `lib` (or the default one).
pub fn cli(scene: &Path, out: &Path, lib: Option<PathBuf>, version: FmiVersion) -> ExitCode {
    let lib = lib.or_else(|| std::env::var_os("ANCF_SHELL_LIB").map(PathBuf::from)).or_else(default_library);
    let Some(lib) = lib else {
        eprintln!("ancf-shell package: cannot find libancf_shell.so beside the executable; build it (cargo build --release) or pass --lib");
        return ExitCode::FAILURE;
    };
    match package_version(scene, &lib, out, version) {
        Ok(info) => {
            println!("fmu          {}", out.display());
            println!("model        {} (GUID {})", info.model_identifier, info.guid);
            println!("variables    {}", info.variables);
            if let Some(note) = info.note {
                eprintln!("ancf-shell package: note: {note}");
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("ancf-shell package: {e}");
            ExitCode::FAILURE
        }
    }
}

fn default_library() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let dir = exe.parent()?;
    let name = format!("{}ancf_shell{}", std::env::consts::DLL_PREFIX, std::env::consts::DLL_SUFFIX);
    [dir.join(&name), dir.join("..").join(&name)].into_iter().find(|p| p.is_file())
}

/// What was packaged.
pub struct PackageInfo {
    pub model_identifier: String,
    pub guid: String,
    pub variables: usize,
    /// Why the model could not be checked on this machine (it does not fit in its memory).
    pub note: Option<String>,
}

/// Builds the model of `scene` to check it. A model too large for this machine's memory is
/// not an error (the FMU may run on a larger one, and refuses it at `fmi2Instantiate` where it
/// does not fit): the note says so.
fn check_model(scene: &ancf_shell::Scene) -> Result<Option<String>, String> {
    match ancf_shell::model::Model::new(scene) {
        Ok(_) => Ok(None),
        Err(ancf_shell::ModelError::Memory(e)) => {
            Ok(Some(format!("the model was not built here ({e}); an FMU instance refuses it where it does not fit")))
        }
        Err(e) => Err(e.to_string()),
    }
}

/// Packages `scene` with the shared library `lib` into `out` (FMI 2.0).
pub fn package(scene_path: &Path, lib: &Path, out: &Path) -> Result<PackageInfo, String> {
    package_version(scene_path, lib, out, FmiVersion::V2)
}

/// Packages `scene` with the shared library `lib` into `out` as an FMU of `version`.
pub fn package_version(scene_path: &Path, lib: &Path, out: &Path, version: FmiVersion) -> Result<PackageInfo, String> {
    let text =
        std::fs::read_to_string(scene_path).map_err(|e| format!("cannot read scene {}: {e}", scene_path.display()))?;
    let so = std::fs::read(lib).map_err(|e| format!("cannot read the library {}: {e}", lib.display()))?;
    let (bytes, info) = fmu_bytes_version(scene_path, &text, &so, version)?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    std::fs::write(out, bytes).map_err(|e| format!("cannot write {}: {e}", out.display()))?;
    Ok(info)
}

/// The archive of a scene (`text`, read from `scene_path`) with the library's bytes `so`: the
/// same input gives the same bytes. A mesh file the scene names is packaged beside the scene in
/// `resources/`, and the packaged scene names it there.
pub fn fmu_bytes(scene_path: &Path, text: &str, so: &[u8]) -> Result<(Vec<u8>, PackageInfo), String> {
    fmu_bytes_version(scene_path, text, so, FmiVersion::V2)
}

/// The archive of `fmu_bytes` as an FMU of `version`.
pub fn fmu_bytes_version(
    scene_path: &Path,
    text: &str,
    so: &[u8],
    version: FmiVersion,
) -> Result<(Vec<u8>, PackageInfo), String> {
    let base = scene_path.parent().unwrap_or(Path::new("."));
    let (scene, _, table, guid) = ancf_shell::fmi_internals::describe_unbuilt(text, base)?;
    let note = check_model(&scene)?;
    let (text, mesh) = with_mesh_file(text, base)?;
    let id = model_identifier(&scene);
    let xml = match version {
        FmiVersion::V2 => model_description(&scene, &table, &guid),
        FmiVersion::V3 => model_description3(&scene, &table, &guid),
    };
    let html = index_html(&scene, &table, &id, &guid, version);
    let scene_name = scene_path
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .filter(|f| f.ends_with(".json"))
        .unwrap_or_else(|| format!("{id}.json"));
    let mut files: Vec<(String, &[u8], bool)> = vec![
        ("modelDescription.xml".into(), xml.as_bytes(), false),
        (format!("{}/{id}.so", version.binaries()), so, true),
        (format!("resources/{scene_name}"), text.as_bytes(), false),
        ("documentation/index.html".into(), html.as_bytes(), false),
        ("documentation/licenses/ancf-shell.txt".into(), LICENSE.as_bytes(), false),
        ("documentation/licenses/third-party.txt".into(), THIRD_PARTY.as_bytes(), false),
        ("documentation/externalDependencies.txt".into(), EXTERNAL.as_bytes(), false),
    ];
    if let Some((name, bytes)) = &mesh {
        files.insert(3, (format!("resources/{name}"), bytes.as_slice(), false));
    }
    let bytes = archive(&files).map_err(|e| format!("cannot write the archive: {e}"))?;
    Ok((bytes, PackageInfo { model_identifier: id, guid, variables: table.vars.len(), note }))
}

/// A mesh file to package: its name in `resources/` and its bytes.
type MeshFile = (String, Vec<u8>);

/// The scene text to package and the mesh file it names (file name, bytes), if any: the mesh
/// goes into `resources/` under its file name and the packaged scene's `mesh.file.path` names
/// it there. A scene without a mesh file is packaged byte for byte.
fn with_mesh_file(text: &str, base: &Path) -> Result<(String, Option<MeshFile>), String> {
    let mut value: serde_json::Value = serde_json::from_str(text).map_err(|e| format!("scene: {e}"))?;
    let Some(path) = value.pointer("/mesh/file/path").and_then(|p| p.as_str()).map(PathBuf::from) else {
        return Ok((text.to_string(), None));
    };
    let file = base.join(&path);
    let bytes = std::fs::read(&file).map_err(|e| format!("cannot read the mesh file {}: {e}", file.display()))?;
    let name =
        path.file_name().map(|f| f.to_string_lossy().into_owned()).filter(|f| !f.ends_with(".json")).ok_or_else(
            || format!("mesh.file.path {}: needs a file name that does not end in .json", path.display()),
        )?;
    value["mesh"]["file"]["path"] = serde_json::Value::String(name.clone());
    let text = serde_json::to_string_pretty(&value).map_err(|e| format!("scene: {e}"))?;
    Ok((text, Some((name, bytes))))
}

fn index_html(scene: &ancf_shell::Scene, t: &Table, id: &str, guid: &str, version: FmiVersion) -> String {
    let mut h = String::new();
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">");
    h.push_str(&format!("<title>{}</title>", esc(id)));
    h.push_str("<style>body{font-family:sans-serif;max-width:60em;margin:2em auto}td,th{padding:2px 8px;border-bottom:1px solid #ddd;text-align:left}</style></head><body>\n");
    h.push_str(&format!("<h1>{} &mdash; ANCF shell FMU</h1>\n", esc(id)));
    if let Some(d) = &scene.description {
        h.push_str(&format!("<p>{}</p>\n", esc(d)));
    }
    h.push_str(&format!(
        "<p>FMI {} Co-Simulation, generated by ancf-shell {} (GUID <code>{}</code>). The scene is in \
         <code>resources/</code>.</p>\n",
        if version == FmiVersion::V3 { "3.0" } else { "2.0" },
        env!("CARGO_PKG_VERSION"),
        esc(guid)
    ));
    h.push_str(if t.is_static {
        "<p>Static scene (quasi-static FMU): solved when initialization ends, and again at a step after an input or \
         <code>load_scale</code> changed, from the last equilibrium; otherwise a step only advances the time.</p>\n"
    } else {
        "<p>Dynamic scene: each <code>fmi2DoStep</code> integrates with HHT in internal steps of <code>analysis.dt</code>, \
         halving them when Newton fails. A step that cannot be completed returns Discard with the state at the \
         step's start. An input's value set before a step is its value at the step's start: force and moment inputs \
         hold it (or follow the derivative given to <code>fmi2SetRealInputDerivatives</code>); motion inputs move \
         continuously, extrapolated with that derivative or the slope from the previous communication point.</p>\n"
    });
    h.push_str(
        "<p>Parameters are applied when initialization ends; only <code>load_scale</code> is tunable between steps. \
                FMU states can be saved, restored and serialized.</p>\n",
    );
    h.push_str("<table><tr><th>vr</th><th>name</th><th>causality</th><th>variability</th><th>start</th><th>unit</th><th>description</th></tr>\n");
    for v in &t.vars {
        h.push_str(&format!(
            "<tr><td>{}</td><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            v.vr,
            esc(&v.name),
            v.causality.as_str(),
            v.variability.as_str(),
            v.start.map(|s| format!("{s}")).unwrap_or_default(),
            v.unit.unwrap_or(""),
            esc(&v.description)
        ));
    }
    h.push_str("</table>\n");
    let n_out = t.vars.iter().filter(|v| v.causality == Causality::Output).count();
    h.push_str(&format!(
        "<p>{} variables, {} outputs. Licences: <code>documentation/licenses/</code>.</p>\n",
        t.vars.len(),
        n_out
    ));
    h.push_str("</body></html>\n");
    h
}

const LICENSE: &str = "ancf-shell (the model code and this FMU's binary)

BSD 3-Clause License

Copyright (c) the ancf-shell authors. All rights reserved.

Redistribution and use in source and binary forms, with or without modification, are permitted
provided that the following conditions are met:

1. Redistributions of source code must retain the above copyright notice, this list of
   conditions and the following disclaimer.
2. Redistributions in binary form must reproduce the above copyright notice, this list of
   conditions and the following disclaimer in the documentation and/or other materials provided
   with the distribution.
3. Neither the name of the copyright holder nor the names of its contributors may be used to
   endorse or promote products derived from this software without specific prior written
   permission.

THIS SOFTWARE IS PROVIDED BY THE COPYRIGHT HOLDERS AND CONTRIBUTORS \"AS IS\" AND ANY EXPRESS OR
IMPLIED WARRANTIES, INCLUDING, BUT NOT LIMITED TO, THE IMPLIED WARRANTIES OF MERCHANTABILITY AND
FITNESS FOR A PARTICULAR PURPOSE ARE DISCLAIMED. IN NO EVENT SHALL THE COPYRIGHT HOLDER OR
CONTRIBUTORS BE LIABLE FOR ANY DIRECT, INDIRECT, INCIDENTAL, SPECIAL, EXEMPLARY, OR CONSEQUENTIAL
DAMAGES (INCLUDING, BUT NOT LIMITED TO, PROCUREMENT OF SUBSTITUTE GOODS OR SERVICES; LOSS OF USE,
DATA, OR PROFITS; OR BUSINESS INTERRUPTION) HOWEVER CAUSED AND ON ANY THEORY OF LIABILITY, WHETHER
IN CONTRACT, STRICT LIABILITY, OR TORT (INCLUDING NEGLIGENCE OR OTHERWISE) ARISING IN ANY WAY OUT
OF THE USE OF THIS SOFTWARE, EVEN IF ADVISED OF THE POSSIBILITY OF SUCH DAMAGE.
";

/// Name, version and licence of every crate statically linked into the library, from the
/// dependency tree (`cargo metadata`): `tools/tests/third_party.rs` fails when it is stale.
const THIRD_PARTY: &str = include_str!("../licenses/third-party.txt");

const EXTERNAL: &str = "binaries/linux64/*.so needs only system libraries present on every glibc Linux:
libc.so.6, libm.so.6, libgcc_s.so.1 and the dynamic loader (glibc 2.34 or newer when built on
Debian 12). Nothing else is loaded at run time; no network, no files outside resources/.
";

/// Options of every entry: deflated, the fixed timestamp 1980-01-01 00:00 (the earliest a ZIP
/// can hold) and Unix permissions, so that the same files give the same archive.
fn entry_options(mode: u32) -> SimpleFileOptions {
    SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .last_modified_time(DateTime::default())
        .unix_permissions(mode)
}

/// A ZIP archive of `files` (name, bytes, executable) in the given order, each preceded by
/// entries for its parent folders not yet written.
pub fn archive(files: &[(String, &[u8], bool)]) -> zip::result::ZipResult<Vec<u8>> {
    let mut z = ZipWriter::new(Cursor::new(Vec::new()));
    let mut dirs: Vec<String> = Vec::new();
    for (name, body, executable) in files {
        for (k, _) in name.match_indices('/') {
            let dir = &name[..=k];
            if !dirs.iter().any(|d| d == dir) {
                z.add_directory(dir, entry_options(0o755))?;
                dirs.push(dir.to_string());
            }
        }
        z.start_file(name.as_str(), entry_options(if *executable { 0o755 } else { 0o644 }))?;
        z.write_all(body)?;
    }
    Ok(z.finish()?.into_inner())
}

#[cfg(test)]
mod tests {
    use std::io::Read;

    #[test]
    fn archive_round_trips_with_folders_and_modes() {
        let big: Vec<u8> = (0..200_000u32).flat_map(|k| (k % 251).to_le_bytes()).collect();
        let files = [
            ("a/b/c.txt".to_string(), &b"hello"[..], false),
            ("a/run.so".to_string(), &big[..], true),
            ("empty".to_string(), &b""[..], false),
        ];
        let bytes = super::archive(&files).unwrap();
        let mut z = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
        let names: Vec<String> = (0..z.len()).map(|i| z.by_index(i).unwrap().name().unwrap().to_string()).collect();
        assert_eq!(names, ["a/", "a/b/", "a/b/c.txt", "a/run.so", "empty"]);
        for (name, body, executable) in &files {
            let mut f = z.by_name(name).unwrap();
            assert_eq!(f.compression(), zip::CompressionMethod::Deflated);
            assert_eq!(f.unix_mode().unwrap() & 0o777, if *executable { 0o755 } else { 0o644 });
            let mut back = Vec::new();
            f.read_to_end(&mut back).unwrap();
            assert_eq!(&back, body);
        }
        assert!(z.by_name("a/").unwrap().is_dir());
    }
}
