//! Decoding of `fmuResourceLocation` (RFC 3986 `file` URIs as masters really pass them) and
//! the fallback to `<library>/../../resources`.
//!
//! Accepted: `file:///abs/path`, `file:/abs/path`, `file://localhost/abs/path`,
//! `file:////abs/path`, any case of `file:`, with or without a trailing slash, with
//! percent-encoding (`%20`, `%7B`, UTF-8 sequences); plain absolute paths. NULL, empty, other
//! schemes or remote hosts give `None` (the caller falls back to the library's location).

use std::ffi::OsString;
use std::os::unix::ffi::OsStringExt;
use std::path::{Path, PathBuf};

fn percent_decode(s: &str) -> Vec<u8> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    let hex = |c: u8| -> Option<u8> {
        match c {
            b'0'..=b'9' => Some(c - b'0'),
            b'a'..=b'f' => Some(c - b'a' + 10),
            b'A'..=b'F' => Some(c - b'A' + 10),
            _ => None,
        }
    };
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            if let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2])) {
                out.push(h * 16 + l);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    out
}

fn trim_trailing_slashes(mut p: Vec<u8>) -> Vec<u8> {
    while p.len() > 1 && p.last() == Some(&b'/') {
        p.pop();
    }
    p
}

/// The local directory a resource location names, or None.
pub fn decode_resource_location(uri: &str) -> Option<PathBuf> {
    let u = uri.trim();
    if u.is_empty() {
        return None;
    }
    // compare bytes: a multi-byte character may straddle byte 5 (fuzz finding: slicing the
    // str there panicked)
    let path: Vec<u8> = if u.len() >= 5 && u.as_bytes()[..5].eq_ignore_ascii_case(b"file:") {
        // the five bytes are ASCII, so byte 5 is a character boundary
        let rest = &u[5..];
        let raw = if let Some(after) = rest.strip_prefix("//") {
            // authority: empty, "localhost", or (file:////abs) the start of the path
            match after.find('/') {
                Some(0) => after,
                Some(p) if after[..p].eq_ignore_ascii_case("localhost") => &after[p..],
                _ => return None,
            }
        } else {
            rest
        };
        if !raw.starts_with('/') {
            return None;
        }
        let mut d = percent_decode(raw);
        // collapse leading slashes (file:////abs)
        while d.len() > 1 && d[0] == b'/' && d[1] == b'/' {
            d.remove(0);
        }
        d
    } else if u.starts_with('/') {
        let literal = u.as_bytes().to_vec();
        if Path::new(u).exists() {
            literal
        } else {
            percent_decode(u)
        }
    } else {
        return None;
    };
    Some(PathBuf::from(OsString::from_vec(trim_trailing_slashes(path))))
}

/// `<dir of the library>/../../resources` for a library at `binaries/<platform>/<id>.so`.
pub fn resources_beside_library(library: &Path) -> Option<PathBuf> {
    let platform_dir = library.parent()?;
    let binaries = platform_dir.parent()?;
    let root = binaries.parent()?;
    let r = root.join("resources");
    r.is_dir().then_some(r)
}

#[cfg(test)]
mod tests {
    use super::*;
    fn d(s: &str) -> Option<String> {
        decode_resource_location(s).map(|p| p.to_string_lossy().into_owned())
    }
    #[test]
    fn forms() {
        assert_eq!(d("file:///tmp/a%20b/resources").as_deref(), Some("/tmp/a b/resources"));
        assert_eq!(d("file:///tmp/x/resources/").as_deref(), Some("/tmp/x/resources"));
        assert_eq!(d("file:/tmp/x/resources").as_deref(), Some("/tmp/x/resources"));
        assert_eq!(d("FILE://localhost/tmp/x").as_deref(), Some("/tmp/x"));
        assert_eq!(d("file:////tmp/x").as_deref(), Some("/tmp/x"));
        assert_eq!(d("file:///tmp/%7Bguid%7D/r%C3%A9s").as_deref(), Some("/tmp/{guid}/rés"));
        assert_eq!(d("file:///tmp/100%/x").as_deref(), Some("/tmp/100%/x"));
        assert_eq!(d("/tmp/plain/").as_deref(), Some("/tmp/plain"));
        assert_eq!(d(""), None);
        assert_eq!(d("http://host/x"), None);
        assert_eq!(d("file://remote/x"), None);
        assert_eq!(d("file:relative"), None);
        // a multi-byte character across byte 5 (fuzz finding): refused, no panic
        assert_eq!(d("abcd\u{e9}"), None);
        assert_eq!(d("file\u{e9}///tmp"), None);
    }
}
