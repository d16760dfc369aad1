//! `ancf-shell package SCENE.json --out FILE.fmu [--lib PATH]`: writes an FMI 2.0
//! Co-Simulation FMU of a scene.
//!
//! Archive layout (forward slashes, no leading `./`, no symlinks, entries deflated):
//! ```text
//! modelDescription.xml                  from the scene's variable table (src/fmi/xml.rs)
//! binaries/linux64/<modelIdentifier>.so this crate's cdylib, renamed
//! resources/<scene file name>           the scene, verbatim (the binary reads it)
//! documentation/index.html              the variables, units and behaviour
//! documentation/licenses/...            licence of this crate and the statically linked crates
//! documentation/externalDependencies.txt
//! ```
//! The library is found with `--lib`, else `$ANCF_SHELL_LIB`, else `libancf_shell.so` beside
//! the running executable (cargo puts both in `target/<profile>/`).

use ancf_shell::fmi::vars::{Causality, Table};
use ancf_shell::fmi::xml::{esc, model_description, model_identifier};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

const USAGE: &str = "usage: ancf-shell package SCENE.json --out FILE.fmu [--lib libancf_shell.so]";

/// CLI entry point.
pub fn cli(args: &[String]) -> ExitCode {
    let mut scene: Option<PathBuf> = None;
    let mut out: Option<PathBuf> = None;
    let mut lib: Option<PathBuf> = None;
    let mut i = 0;
    while i < args.len() {
        match args[i].as_str() {
            "--out" | "-o" | "--lib" => {
                let flag = args[i].clone();
                i += 1;
                let Some(v) = args.get(i) else {
                    eprintln!("ancf-shell package: {flag} needs a value\n{USAGE}");
                    return ExitCode::from(2);
                };
                if flag == "--lib" {
                    lib = Some(PathBuf::from(v));
                } else {
                    out = Some(PathBuf::from(v));
                }
            }
            "-h" | "--help" => {
                println!("{USAGE}");
                return ExitCode::SUCCESS;
            }
            s if s.starts_with('-') => {
                eprintln!("ancf-shell package: unknown option {s}\n{USAGE}");
                return ExitCode::from(2);
            }
            s => {
                if scene.is_some() {
                    eprintln!("ancf-shell package: unexpected argument {s}\n{USAGE}");
                    return ExitCode::from(2);
                }
                scene = Some(PathBuf::from(s));
            }
        }
        i += 1;
    }
    let (Some(scene), Some(out)) = (scene, out) else {
        eprintln!("{USAGE}");
        return ExitCode::from(2);
    };
    let lib = lib.or_else(|| std::env::var_os("ANCF_SHELL_LIB").map(PathBuf::from)).or_else(default_library);
    let Some(lib) = lib else {
        eprintln!("ancf-shell package: cannot find libancf_shell.so beside the executable; build it (cargo build --release) or pass --lib");
        return ExitCode::FAILURE;
    };
    match package(&scene, &lib, &out) {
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

/// Packages `scene` with the shared library `lib` into `out`.
pub fn package(scene_path: &Path, lib: &Path, out: &Path) -> Result<PackageInfo, String> {
    let text =
        std::fs::read_to_string(scene_path).map_err(|e| format!("cannot read scene {}: {e}", scene_path.display()))?;
    let (scene, _, table, guid) = ancf_shell::fmi::describe_unbuilt(&text)?;
    let note = check_model(&scene)?;
    let id = model_identifier(&scene);
    let xml = model_description(&scene, &table, &guid);
    let so = std::fs::read(lib).map_err(|e| format!("cannot read the library {}: {e}", lib.display()))?;
    let scene_name = scene_path
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .filter(|f| f.ends_with(".json"))
        .unwrap_or_else(|| format!("{id}.json"));
    let mut z = ZipWriter::default();
    z.add("modelDescription.xml", xml.as_bytes(), false);
    z.add(&format!("binaries/linux64/{id}.so"), &so, true);
    z.add(&format!("resources/{scene_name}"), text.as_bytes(), false);
    z.add("documentation/index.html", index_html(&scene, &table, &id, &guid).as_bytes(), false);
    z.add("documentation/licenses/ancf-shell.txt", LICENSE.as_bytes(), false);
    z.add("documentation/licenses/third-party.txt", THIRD_PARTY.as_bytes(), false);
    z.add("documentation/externalDependencies.txt", EXTERNAL.as_bytes(), false);
    let bytes = z.finish();
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    std::fs::write(out, bytes).map_err(|e| format!("cannot write {}: {e}", out.display()))?;
    Ok(PackageInfo { model_identifier: id, guid, variables: table.vars.len(), note })
}

fn index_html(scene: &ancf_shell::Scene, t: &Table, id: &str, guid: &str) -> String {
    let mut h = String::new();
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">");
    h.push_str(&format!("<title>{}</title>", esc(id)));
    h.push_str("<style>body{font-family:sans-serif;max-width:60em;margin:2em auto}td,th{padding:2px 8px;border-bottom:1px solid #ddd;text-align:left}</style></head><body>\n");
    h.push_str(&format!("<h1>{} &mdash; ANCF shell FMU</h1>\n", esc(id)));
    if let Some(d) = &scene.description {
        h.push_str(&format!("<p>{}</p>\n", esc(d)));
    }
    h.push_str(&format!(
        "<p>FMI 2.0 Co-Simulation, generated by ancf-shell {} (GUID <code>{}</code>). The scene is in \
         <code>resources/</code>.</p>\n",
        env!("CARGO_PKG_VERSION"),
        esc(guid)
    ));
    h.push_str(if t.is_static {
        "<p>Static scene: solved when initialization ends; the outputs are constant and <code>fmi2DoStep</code> only advances time.</p>\n"
    } else {
        "<p>Dynamic scene: each <code>fmi2DoStep</code> integrates with HHT in internal steps of <code>analysis.dt</code>, \
         halving them when Newton fails. A step that cannot be completed returns <code>fmi2Discard</code> with \
         <code>fmi2Terminated</code> true and the state at the step's start. Force and moment inputs are held constant \
         over a communication step; motion inputs are interpolated linearly across it.</p>\n"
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

const THIRD_PARTY: &str = "Rust crates statically linked into binaries/linux64/*.so, with their licences
(full texts in each crate's source distribution on crates.io):

faer, faer-traits, pulp, gemm*, dyn-stack, equator, reborrow   MIT
nalgebra, simba, num-*                                          Apache-2.0 (nalgebra), MIT OR Apache-2.0
serde, serde_json, itoa, ryu, memchr                            MIT OR Apache-2.0
libc                                                            MIT OR Apache-2.0
the Rust standard library                                       MIT OR Apache-2.0
";

const EXTERNAL: &str = "binaries/linux64/*.so needs only system libraries present on every glibc Linux:
libc.so.6, libm.so.6, libgcc_s.so.1 and the dynamic loader (glibc 2.34 or newer when built on
Debian 12). Nothing else is loaded at run time; no network, no files outside resources/.
";

// ------------------------------------------------------------------------- a minimal ZIP writer

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320).
pub fn crc32(data: &[u8]) -> u32 {
    let mut table = [0u32; 256];
    for (i, e) in table.iter_mut().enumerate() {
        let mut c = i as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
        }
        *e = c;
    }
    let mut c = 0xFFFF_FFFFu32;
    for &b in data {
        c = table[((c ^ b as u32) & 0xFF) as usize] ^ (c >> 8);
    }
    !c
}

/// Raw DEFLATE (RFC 1951) with the fixed Huffman code and greedy LZ77 matching (32 KiB window,
/// hash chains): a small, dependency-free compressor, good enough for shared libraries and XML.
pub fn deflate(data: &[u8]) -> Vec<u8> {
    const LEN_BASE: [u16; 29] = [
        3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27, 31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195, 227,
        258,
    ];
    const LEN_EXTRA: [u8; 29] = [0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0];
    const DIST_BASE: [u16; 30] = [
        1, 2, 3, 4, 5, 7, 9, 13, 17, 25, 33, 49, 65, 97, 129, 193, 257, 385, 513, 769, 1025, 1537, 2049, 3073, 4097,
        6145, 8193, 12289, 16385, 24577,
    ];
    const DIST_EXTRA: [u8; 30] =
        [0, 0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7, 8, 8, 9, 9, 10, 10, 11, 11, 12, 12, 13, 13];
    const WINDOW: usize = 32768;
    const HASH_BITS: u32 = 15;
    const MAX_CHAIN: usize = 48;

    struct Bits {
        out: Vec<u8>,
        acc: u64,
        n: u32,
    }
    impl Bits {
        /// `count` bits of `v`, least significant first.
        fn put(&mut self, v: u32, count: u32) {
            self.acc |= (v as u64) << self.n;
            self.n += count;
            while self.n >= 8 {
                self.out.push(self.acc as u8);
                self.acc >>= 8;
                self.n -= 8;
            }
        }
        /// A Huffman code of `len` bits, most significant first.
        fn code(&mut self, code: u32, len: u32) {
            let rev = code.reverse_bits() >> (32 - len);
            self.put(rev, len);
        }
        fn literal(&mut self, v: u32) {
            match v {
                0..=143 => self.code(0x30 + v, 8),
                144..=255 => self.code(0x190 + v - 144, 9),
                256..=279 => self.code(v - 256, 7),
                _ => self.code(0xC0 + v - 280, 8),
            }
        }
        fn finish(mut self) -> Vec<u8> {
            if self.n > 0 {
                self.out.push(self.acc as u8);
            }
            self.out
        }
    }

    let mut b = Bits { out: Vec::with_capacity(data.len() / 2 + 64), acc: 0, n: 0 };
    b.put(1, 1); // BFINAL
    b.put(1, 2); // BTYPE = 01, fixed Huffman
    let hash = |i: usize| -> usize {
        let v = (data[i] as u32) | (data[i + 1] as u32) << 8 | (data[i + 2] as u32) << 16;
        (v.wrapping_mul(0x9E37_79B1) >> (32 - HASH_BITS)) as usize
    };
    let mut head = vec![usize::MAX; 1 << HASH_BITS];
    let mut prev = vec![usize::MAX; WINDOW];
    let insert = |i: usize, head: &mut [usize], prev: &mut [usize]| {
        if i + 2 < data.len() {
            let h = hash(i);
            prev[i % WINDOW] = head[h];
            head[h] = i;
        }
    };
    let mut i = 0;
    while i < data.len() {
        let mut best_len = 0;
        let mut best_dist = 0;
        if i + 2 < data.len() {
            let mut cand = head[hash(i)];
            let mut chain = 0;
            let max = (data.len() - i).min(258);
            while cand != usize::MAX && i - cand <= WINDOW && chain < MAX_CHAIN {
                let mut l = 0;
                while l < max && data[cand + l] == data[i + l] {
                    l += 1;
                }
                if l > best_len {
                    best_len = l;
                    best_dist = i - cand;
                    if l == max {
                        break;
                    }
                }
                let p = prev[cand % WINDOW];
                if p == usize::MAX || p >= cand {
                    break;
                }
                cand = p;
                chain += 1;
            }
        }
        if best_len >= 3 {
            let li = LEN_BASE.iter().rposition(|&x| x as usize <= best_len).unwrap();
            b.literal(257 + li as u32);
            b.put((best_len - LEN_BASE[li] as usize) as u32, LEN_EXTRA[li] as u32);
            let di = DIST_BASE.iter().rposition(|&x| x as usize <= best_dist).unwrap();
            b.code(di as u32, 5);
            b.put((best_dist - DIST_BASE[di] as usize) as u32, DIST_EXTRA[di] as u32);
            for k in i..i + best_len {
                insert(k, &mut head, &mut prev);
            }
            i += best_len;
        } else {
            b.literal(data[i] as u32);
            insert(i, &mut head, &mut prev);
            i += 1;
        }
    }
    b.literal(256);
    b.finish()
}

/// Writes a ZIP archive: deflated entries (stored where deflate does not help), UTF-8 names,
/// Unix permissions and a fixed timestamp (1980-01-01), so the same input gives the same bytes.
#[derive(Default)]
pub struct ZipWriter {
    data: Vec<u8>,
    central: Vec<u8>,
    entries: u16,
    dirs: Vec<String>,
}

impl ZipWriter {
    fn header(&mut self, name: &str, body: &[u8], mode: u32) {
        let crc = crc32(body);
        let offset = self.data.len() as u32;
        let size = body.len() as u32;
        let packed = if body.is_empty() { Vec::new() } else { deflate(body) };
        let (method, stored): (u16, &[u8]) =
            if !body.is_empty() && packed.len() < body.len() { (8, &packed) } else { (0, body) };
        let csize = stored.len() as u32;
        let n = name.as_bytes();
        let (time, date) = (0u16, (1 << 5) | 1u16);
        let d = &mut self.data;
        d.extend_from_slice(&0x0403_4b50u32.to_le_bytes());
        d.extend_from_slice(&20u16.to_le_bytes()); // version needed: 2.0
        d.extend_from_slice(&0x0800u16.to_le_bytes()); // UTF-8 names
        d.extend_from_slice(&method.to_le_bytes());
        d.extend_from_slice(&time.to_le_bytes());
        d.extend_from_slice(&date.to_le_bytes());
        d.extend_from_slice(&crc.to_le_bytes());
        d.extend_from_slice(&csize.to_le_bytes());
        d.extend_from_slice(&size.to_le_bytes());
        d.extend_from_slice(&(n.len() as u16).to_le_bytes());
        d.extend_from_slice(&0u16.to_le_bytes());
        d.extend_from_slice(n);
        d.extend_from_slice(stored);
        let c = &mut self.central;
        c.extend_from_slice(&0x0201_4b50u32.to_le_bytes());
        c.extend_from_slice(&((3u16 << 8) | 20).to_le_bytes()); // made by: Unix, 2.0
        c.extend_from_slice(&20u16.to_le_bytes());
        c.extend_from_slice(&0x0800u16.to_le_bytes());
        c.extend_from_slice(&method.to_le_bytes());
        c.extend_from_slice(&time.to_le_bytes());
        c.extend_from_slice(&date.to_le_bytes());
        c.extend_from_slice(&crc.to_le_bytes());
        c.extend_from_slice(&csize.to_le_bytes());
        c.extend_from_slice(&size.to_le_bytes());
        c.extend_from_slice(&(n.len() as u16).to_le_bytes());
        c.extend_from_slice(&0u16.to_le_bytes()); // extra
        c.extend_from_slice(&0u16.to_le_bytes()); // comment
        c.extend_from_slice(&0u16.to_le_bytes()); // disk
        c.extend_from_slice(&0u16.to_le_bytes()); // internal attributes
        let dos_dir = if name.ends_with('/') { 0x10 } else { 0 };
        c.extend_from_slice(&((mode << 16) | dos_dir).to_le_bytes());
        c.extend_from_slice(&offset.to_le_bytes());
        c.extend_from_slice(n);
        self.entries += 1;
    }

    /// Adds a file (and entries for its parent folders).
    pub fn add(&mut self, name: &str, body: &[u8], executable: bool) {
        let parts: Vec<&str> = name.split('/').collect();
        for k in 1..parts.len() {
            let dir = format!("{}/", parts[..k].join("/"));
            if !self.dirs.contains(&dir) {
                self.header(&dir, &[], 0o040755);
                self.dirs.push(dir);
            }
        }
        self.header(name, body, if executable { 0o100755 } else { 0o100644 });
    }

    /// The archive bytes.
    pub fn finish(mut self) -> Vec<u8> {
        let cd_offset = self.data.len() as u32;
        let cd_size = self.central.len() as u32;
        self.data.extend_from_slice(&self.central);
        let d = &mut self.data;
        d.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
        d.extend_from_slice(&0u16.to_le_bytes());
        d.extend_from_slice(&0u16.to_le_bytes());
        d.extend_from_slice(&self.entries.to_le_bytes());
        d.extend_from_slice(&self.entries.to_le_bytes());
        d.extend_from_slice(&cd_size.to_le_bytes());
        d.extend_from_slice(&cd_offset.to_le_bytes());
        d.extend_from_slice(&0u16.to_le_bytes());
        self.data
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn crc() {
        assert_eq!(super::crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(super::crc32(b""), 0);
    }

    /// A minimal inflater for one fixed-Huffman block (what `deflate` writes), to check it.
    fn inflate_fixed(d: &[u8]) -> Vec<u8> {
        let mut pos = 0usize;
        let mut bit = |n: u32| -> u32 {
            let mut v = 0;
            for k in 0..n {
                let b = (d[pos / 8] >> (pos % 8)) & 1;
                v |= (b as u32) << k;
                pos += 1;
            }
            v
        };
        assert_eq!(bit(1), 1);
        assert_eq!(bit(2), 1);
        const LB: [u32; 29] = [
            3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27, 31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195,
            227, 258,
        ];
        const LE: [u32; 29] = [0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0];
        let mut out = Vec::new();
        loop {
            // read a fixed code MSB-first
            let mut c = 0u32;
            for _ in 0..7 {
                c = (c << 1) | bit(1);
            }
            let sym = if c <= 0x17 {
                256 + c
            } else {
                c = (c << 1) | bit(1);
                if (0x30..=0xBF).contains(&c) {
                    c - 0x30
                } else if (0xC0..=0xC7).contains(&c) {
                    280 + c - 0xC0
                } else {
                    c = (c << 1) | bit(1);
                    144 + c - 0x190
                }
            };
            match sym {
                0..=255 => out.push(sym as u8),
                256 => return out,
                _ => {
                    let li = (sym - 257) as usize;
                    let len = LB[li] + bit(LE[li]);
                    let mut dc = 0;
                    for _ in 0..5 {
                        dc = (dc << 1) | bit(1);
                    }
                    const DB: [u32; 30] = [
                        1, 2, 3, 4, 5, 7, 9, 13, 17, 25, 33, 49, 65, 97, 129, 193, 257, 385, 513, 769, 1025, 1537,
                        2049, 3073, 4097, 6145, 8193, 12289, 16385, 24577,
                    ];
                    let (base, extra) = (DB[dc as usize], if dc < 4 { 0 } else { (dc - 2) / 2 });
                    let dist = base + bit(extra);
                    for _ in 0..len {
                        let b = out[out.len() - dist as usize];
                        out.push(b);
                    }
                }
            }
        }
    }

    #[test]
    fn deflate_round_trips() {
        let mut data = Vec::new();
        for k in 0..20000u32 {
            data.extend_from_slice(format!("line {} of {} ", k % 97, k * 7 % 13).as_bytes());
            data.push((k.wrapping_mul(2654435761) >> 24) as u8);
        }
        for d in [&b""[..], b"a", b"aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa", b"abcabcabcabd", &data[..]] {
            let z = super::deflate(d);
            assert_eq!(inflate_fixed(&z), d);
        }
        assert!(super::deflate(&data).len() < data.len() / 2);
    }
}
