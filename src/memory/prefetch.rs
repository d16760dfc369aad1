//! Cache hints: asking the CPU to bring data into its level-2 cache ahead of its use, for loops
//! over data larger than the caches whose next accesses are known but scattered over several
//! arrays (where the hardware's own prefetchers, which follow sequential streams, do not help).
//! A hint changes no value; it is a no-op on targets other than x86-64.

/// Prefetches every 64-byte line of `s`.
#[inline(always)]
pub(crate) fn prefetch<T>(s: &[T]) {
    let p = s.as_ptr().cast::<u8>();
    for off in (0..std::mem::size_of_val(s)).step_by(64) {
        prefetch_at(p.wrapping_add(off));
    }
}

/// Prefetches the line that holds the byte at `p` (any address: a prefetch cannot fault).
#[inline(always)]
fn prefetch_at<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T1};
        // SAFETY: SSE is part of x86-64, and a prefetch reads nothing architecturally and
        // cannot fault, whatever the address.
        unsafe { _mm_prefetch::<_MM_HINT_T1>(p.cast::<i8>()) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}
