//! The memory a process may still allocate, from the operating system: the headroom of its
//! memory cgroup (v2 `memory.max - memory.current`, v1 `memory.limit_in_bytes -
//! memory.usage_in_bytes`, reclaimable page cache added back, over every ancestor), the
//! system's `MemAvailable` (/proc/meminfo) and, when `RLIMIT_AS` is set, the address space left
//! under it (`ulimit -v`; /proc/self/statm). The smallest of these, or of the scene's own
//! `memory_limit`, is the limit.

use super::{bytes_text, MIB};
use std::path::{Path, PathBuf};

/// Where a limit comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LimitSource {
    /// The scene's `memory_limit` (or the FMU parameter of that name).
    Scene,
    /// The headroom of the process's memory cgroup.
    Cgroup,
    /// `MemAvailable` of /proc/meminfo.
    MemAvailable,
    /// The address space left under `RLIMIT_AS`.
    AddressSpace,
    /// Nothing could be read (not Linux): no limit.
    Unknown,
}

/// The bytes a model may use, and where that number comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limit {
    pub bytes: u64,
    pub source: LimitSource,
}

impl std::fmt::Display for Limit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let b = bytes_text(self.bytes);
        match self.source {
            LimitSource::Scene => write!(f, "the scene's memory_limit of {b}"),
            LimitSource::Cgroup => write!(f, "the {b} left under the memory cgroup's limit"),
            LimitSource::MemAvailable => write!(f, "the {b} of memory available (MemAvailable, /proc/meminfo)"),
            LimitSource::AddressSpace => write!(f, "the {b} of address space left under RLIMIT_AS (ulimit -v)"),
            LimitSource::Unknown => write!(f, "an unknown limit"),
        }
    }
}

impl Limit {
    /// No limit known.
    pub const UNKNOWN: Limit = Limit { bytes: u64::MAX, source: LimitSource::Unknown };

    /// The limit of this process now: the smallest of `scene_mib` (MiB, when given) and what
    /// the operating system allows.
    pub fn of_process(scene_mib: Option<f64>) -> Limit {
        let mut candidates = vec![
            (cgroup_headroom(), LimitSource::Cgroup),
            (mem_available(), LimitSource::MemAvailable),
            (address_space_headroom(), LimitSource::AddressSpace),
        ];
        if let Some(m) = scene_mib {
            candidates.insert(0, (Some((m * MIB).min(u64::MAX as f64) as u64), LimitSource::Scene));
        }
        candidates
            .into_iter()
            .filter_map(|(b, source)| b.map(|bytes| Limit { bytes, source }))
            .min_by_key(|l| l.bytes)
            .unwrap_or(Limit::UNKNOWN)
    }
}

/// The first number of the line of `text` that starts with `key`.
fn field(text: &str, key: &str) -> Option<u64> {
    text.lines().find(|l| l.starts_with(key))?.split_whitespace().nth(1)?.parse().ok()
}

/// `MemAvailable` (bytes).
fn mem_available() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    field(&text, "MemAvailable:").map(|kb| kb.saturating_mul(1024))
}

/// A number file of a cgroup (`max` and absurdly large values read as no limit).
fn read_number(path: &Path) -> Option<u64> {
    let v: u64 = std::fs::read_to_string(path).ok()?.trim().parse().ok()?;
    (v < 1 << 60).then_some(v)
}

/// Headroom of one cgroup directory: limit - usage + reclaimable page cache.
fn headroom(dir: &Path, limit: &str, usage: &str, inactive: &str) -> Option<u64> {
    let max = read_number(&dir.join(limit))?;
    let used = read_number(&dir.join(usage)).unwrap_or(0);
    let cache = std::fs::read_to_string(dir.join("memory.stat")).ok().and_then(|s| field(&s, inactive)).unwrap_or(0);
    Some(max.saturating_sub(used.saturating_sub(cache)))
}

/// The directories from the cgroup `rel` (relative to `root`) up to `root`.
fn ancestors(root: &Path, rel: &str) -> Vec<PathBuf> {
    let mut dir = root.join(rel.trim_start_matches('/'));
    let mut out = Vec::new();
    while dir.starts_with(root) {
        out.push(dir.clone());
        if !dir.pop() {
            break;
        }
    }
    out
}

/// The smallest headroom over the memory cgroup of this process and its ancestors (v2, or
/// the v1 memory controller).
fn cgroup_headroom() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    let mut best: Option<u64> = None;
    for line in text.lines() {
        let mut parts = line.splitn(3, ':');
        let (_, controllers, rel) = (parts.next()?, parts.next()?, parts.next()?);
        let (root, files) = if controllers.is_empty() {
            (Path::new("/sys/fs/cgroup"), ("memory.max", "memory.current", "inactive_file "))
        } else if controllers.split(',').any(|c| c == "memory") {
            (
                Path::new("/sys/fs/cgroup/memory"),
                ("memory.limit_in_bytes", "memory.usage_in_bytes", "total_inactive_file "),
            )
        } else {
            continue;
        };
        for dir in ancestors(root, rel) {
            if let Some(h) = headroom(&dir, files.0, files.1, files.2) {
                best = Some(best.map_or(h, |b| b.min(h)));
            }
        }
    }
    best
}

/// The address space left under `RLIMIT_AS` (None when it is unlimited).
fn address_space_headroom() -> Option<u64> {
    let mut rl = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
    // SAFETY: a valid out-pointer for getrlimit.
    if unsafe { libc::getrlimit(libc::RLIMIT_AS, &mut rl) } != 0 || rl.rlim_cur == libc::RLIM_INFINITY {
        return None;
    }
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().next()?.parse().ok()?;
    // SAFETY: sysconf has no preconditions.
    let page = unsafe { libc::sysconf(libc::_SC_PAGESIZE) }.max(4096) as u64;
    Some(rl.rlim_cur.saturating_sub(pages.saturating_mul(page)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scene_limit_wins_when_smaller() {
        let l = Limit::of_process(Some(1.0));
        assert_eq!(l, Limit { bytes: 1 << 20, source: LimitSource::Scene });
        let os = Limit::of_process(None);
        assert!(os.bytes > 1 << 20, "{os:?}");
        assert_ne!(Limit::of_process(Some(1e30)).source, LimitSource::Scene);
    }

    #[test]
    fn cgroup_paths_walk_up_to_the_root() {
        let a = ancestors(Path::new("/sys/fs/cgroup"), "/a/b");
        assert_eq!(a, [PathBuf::from("/sys/fs/cgroup/a/b"), "/sys/fs/cgroup/a".into(), "/sys/fs/cgroup".into()]);
        assert_eq!(ancestors(Path::new("/sys/fs/cgroup"), "/"), [PathBuf::from("/sys/fs/cgroup")]);
    }

    #[test]
    fn meminfo_fields() {
        assert_eq!(field("MemTotal: 10 kB\nMemAvailable:   2048 kB\n", "MemAvailable:"), Some(2048));
        assert_eq!(field("x 1", "MemAvailable:"), None);
    }
}
