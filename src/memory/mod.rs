//! Memory: what the process may still allocate ([`Limit`]: the scene's `memory_limit`, the
//! cgroup's headroom, `MemAvailable`, the address-space limit), what a model will need
//! ([`Estimate`], from the mesh size before anything is built and again after the symbolic
//! factorization), and fallible allocation of the large buffers, so that an estimate that was
//! too low still ends in an error and not in an abort. The limits are read from the operating
//! system (files under `/proc` and `/sys`, `getrlimit`), never from environment variables.
//! Also the cache hint of loops over data larger than the caches ([`prefetch`]).

mod estimate;
mod limit;
mod prefetch;

pub use estimate::{Counts, Estimate, FactorSizes, Sizes, LU_PART, LU_PER_CHOLESKY};
pub use limit::{Limit, LimitSource};
pub(crate) use prefetch::prefetch;

/// Bytes per MiB.
pub const MIB: f64 = 1_048_576.0;

/// An allocation that failed: out of memory, or beyond the address-space limit.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AllocError {
    /// What the buffer holds.
    pub what: &'static str,
    /// Its size (bytes).
    pub bytes: u64,
}

impl std::fmt::Display for AllocError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "cannot allocate {} for the {}: out of memory", bytes_text(self.bytes), self.what)
    }
}
impl std::error::Error for AllocError {}

/// Why a model cannot be built within the memory limit.
#[derive(Clone, Debug, PartialEq)]
pub enum MemoryError {
    /// The estimate exceeds the limit (nothing large was allocated).
    TooLarge { estimate: Estimate, limit: Limit },
    /// A buffer could not be allocated although the estimate fitted.
    Alloc(AllocError),
}

impl std::fmt::Display for MemoryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MemoryError::TooLarge { estimate, limit } => write!(
                f,
                "the model needs an estimated {} of memory ({}), more than {}; use a coarser mesh \
                 or fewer quadrature points, or run it where more memory is available",
                bytes_text(estimate.total()),
                estimate.parts_text(),
                limit
            ),
            MemoryError::Alloc(e) => write!(f, "{e}"),
        }
    }
}
impl std::error::Error for MemoryError {}

impl From<AllocError> for MemoryError {
    fn from(e: AllocError) -> Self {
        MemoryError::Alloc(e)
    }
}

/// `n` bytes of `T` elements, saturating.
fn bytes_of<T>(n: usize) -> u64 {
    (n as u64).saturating_mul(std::mem::size_of::<T>() as u64)
}

/// An empty vector with room for `n` elements, or the error naming `what`.
pub fn try_with_capacity<T>(n: usize, what: &'static str) -> Result<Vec<T>, AllocError> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| AllocError { what, bytes: bytes_of::<T>(n) })?;
    Ok(v)
}

/// `n` copies of `value` (`vec![value; n]` that fails with an error instead of aborting).
pub fn try_vec<T: Clone>(n: usize, value: T, what: &'static str) -> Result<Vec<T>, AllocError> {
    let mut v = try_with_capacity(n, what)?;
    v.resize(n, value);
    Ok(v)
}

/// A copy of `src` in a new vector (a fallible `to_vec`).
pub fn try_copy<T: Clone>(src: &[T], what: &'static str) -> Result<Vec<T>, AllocError> {
    let mut v = try_with_capacity(src.len(), what)?;
    v.extend_from_slice(src);
    Ok(v)
}

/// A byte count for people: `512 B`, `12.0 KiB`, `3.4 MiB`, `45.2 GiB`.
pub fn bytes_text(b: u64) -> String {
    let x = b as f64;
    if x < 1024.0 {
        format!("{b} B")
    } else if x < MIB {
        format!("{:.1} KiB", x / 1024.0)
    } else if x < 1024.0 * MIB {
        format!("{:.1} MiB", x / MIB)
    } else {
        format!("{:.1} GiB", x / (1024.0 * MIB))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn byte_texts() {
        assert_eq!(bytes_text(512), "512 B");
        assert_eq!(bytes_text(12 * 1024), "12.0 KiB");
        assert_eq!(bytes_text(3 * 1024 * 1024 + 400 * 1024), "3.4 MiB");
        assert_eq!(bytes_text(45_231_374_336), "42.1 GiB");
    }

    #[test]
    fn impossible_allocations_are_errors() {
        let e = try_vec(usize::MAX / 8, 0.0f64, "test buffer").unwrap_err();
        assert_eq!(e.what, "test buffer");
        assert!(e.to_string().contains("cannot allocate"), "{e}");
        assert_eq!(try_vec(3, 1u8, "x").unwrap(), vec![1, 1, 1]);
        assert_eq!(try_copy(&[1, 2], "x").unwrap(), vec![1, 2]);
    }
}
