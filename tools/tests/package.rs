//! The `.fmu` archive: the same input gives the same bytes (fixed timestamps, fixed order), the
//! layout of docs/fmi.md, and the licence files.

use ancf_shell_tools::package::package;
use std::io::Read;
use std::path::{Path, PathBuf};

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)
}

/// A stand-in for the library: the archive does not look inside it.
fn fake_library(dir: &Path) -> PathBuf {
    let lib = dir.join("libancf_shell.so");
    let bytes: Vec<u8> = (0..300_000u32).map(|k| (k.wrapping_mul(2_654_435_761) >> 24) as u8 ^ (k % 7) as u8).collect();
    std::fs::write(&lib, bytes).unwrap();
    lib
}

fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn packaging_twice_gives_the_same_bytes() {
    let dir = scratch("package-twice");
    let lib = fake_library(&dir);
    let (a, b) = (dir.join("a.fmu"), dir.join("b.fmu"));
    package(&repo("fmu/scenes/iso_plate.json"), &lib, &a).unwrap();
    // a newer modification time of the inputs changes nothing
    std::fs::File::options().append(true).open(&lib).unwrap().set_modified(std::time::SystemTime::now()).unwrap();
    package(&repo("fmu/scenes/iso_plate.json"), &lib, &b).unwrap();
    let (a, b) = (std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
    assert!(a == b, "two packagings differ ({} and {} bytes)", a.len(), b.len());
}

#[test]
fn the_archive_has_the_documented_layout() {
    let dir = scratch("package-layout");
    let lib = fake_library(&dir);
    let out = dir.join("iso_plate.fmu");
    let info = package(&repo("fmu/scenes/iso_plate.json"), &lib, &out).unwrap();
    assert_eq!(info.model_identifier, "iso_plate");
    let mut z = zip::ZipArchive::new(std::fs::File::open(&out).unwrap()).unwrap();
    let names: Vec<String> = (0..z.len()).map(|i| z.by_index(i).unwrap().name().unwrap().to_string()).collect();
    let want = [
        "modelDescription.xml",
        "binaries/",
        "binaries/linux64/",
        "binaries/linux64/iso_plate.so",
        "resources/",
        "resources/iso_plate.json",
        "documentation/",
        "documentation/index.html",
        "documentation/licenses/",
        "documentation/licenses/ancf-shell.txt",
        "documentation/licenses/third-party.txt",
        "documentation/externalDependencies.txt",
    ];
    assert_eq!(names, want);
    for i in 0..z.len() {
        let f = z.by_index(i).unwrap();
        assert_eq!(f.last_modified(), Some(zip::DateTime::default()), "{}: not the fixed timestamp", f.name().unwrap());
        let mode = if f.is_dir() || f.name().unwrap().ends_with(".so") { 0o755 } else { 0o644 };
        assert_eq!(f.unix_mode().unwrap() & 0o777, mode, "{}", f.name().unwrap());
    }
    let read = |z: &mut zip::ZipArchive<std::fs::File>, name: &str| {
        let mut s = Vec::new();
        z.by_name(name).unwrap().read_to_end(&mut s).unwrap();
        s
    };
    assert_eq!(read(&mut z, "binaries/linux64/iso_plate.so"), std::fs::read(&lib).unwrap());
    assert_eq!(read(&mut z, "resources/iso_plate.json"), std::fs::read(repo("fmu/scenes/iso_plate.json")).unwrap());
    let third_party = read(&mut z, "documentation/licenses/third-party.txt");
    assert_eq!(third_party, std::fs::read(repo("tools/licenses/third-party.txt")).unwrap());
    let xml = String::from_utf8(read(&mut z, "modelDescription.xml")).unwrap();
    assert!(xml.contains(&format!("guid=\"{}\"", info.guid)));
}

/// A scene with a mesh file: the file is packaged beside the scene in `resources/`, the packaged
/// scene names it there, and an instance made from the unpacked resources has the packager's GUID.
#[test]
fn a_mesh_file_is_packaged_beside_the_scene() {
    use ancf_shell_tools::package::fmu_bytes;
    let dir = scratch("package-mesh");
    std::fs::create_dir_all(dir.join("meshes")).unwrap();
    std::fs::copy(repo("tests/data/meshes/iso_plate_4x4.msh"), dir.join("meshes/plate.msh")).unwrap();
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(repo("fmu/scenes/iso_plate.json")).unwrap()).unwrap();
    v["mesh"] = serde_json::json!({ "file": { "path": "meshes/plate.msh" } });
    v["node_sets"] = serde_json::json!({ "tip": { "nearest": [1.0, 1.0, 0.0] } });
    let scene = dir.join("gmsh_plate.json");
    std::fs::write(&scene, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    let text = std::fs::read_to_string(&scene).unwrap();
    let (bytes, info) = fmu_bytes(&scene, &text, b"not a library").unwrap();
    let mut z = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
    let res = dir.join("unpacked/resources");
    std::fs::create_dir_all(&res).unwrap();
    for name in ["resources/gmsh_plate.json", "resources/plate.msh"] {
        let mut f = z.by_name(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        let mut out = Vec::new();
        f.read_to_end(&mut out).unwrap();
        std::fs::write(res.join(Path::new(name).file_name().unwrap()), out).unwrap();
    }
    let packaged: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(res.join("gmsh_plate.json")).unwrap()).unwrap();
    assert_eq!(packaged["mesh"]["file"]["path"], "plate.msh");
    let log = ancf_shell::fmi_internals::Logger::new(
        ancf_shell::fmi_internals::Sink::C { logger: None, env: std::ptr::null_mut() },
        "mesh",
        false,
    );
    let inst = ancf_shell::fmi_internals::Instance::new(log, &res, Some(&info.guid), None);
    assert!(inst.is_ok(), "{:?}", inst.err().map(|e| e.0));
}
