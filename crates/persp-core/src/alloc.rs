//! Large buffers, allocated fallibly: an allocation the system refuses becomes
//! [`Error::OutOfMemory`] naming the output, because an abort would take the host process with it.

use crate::error::{Error, Result};

/// `n` zero values, or `OutOfMemory { arg }` if they cannot be allocated.
///
/// The size is asked for first without touching memory; the buffer itself then comes from
/// `vec!`, whose zeroed pages the allocator hands out lazily (calloc), so there is no extra pass.
pub(crate) fn zeroed<T: bytemuck::Zeroable + Clone>(arg: &'static str, n: usize) -> Result<Vec<T>> {
    reserve::<T>(arg, n)?;
    let v = vec![T::zeroed(); n];
    advise_huge_pages(&v);
    Ok(v)
}

/// Asks the kernel to back the whole 2 MiB pages of a new, untouched buffer with transparent huge
/// pages, as numpy does for its large arrays: each then faults in once instead of 512 times, the
/// larger part of what a fresh output costs. Advice only (the kernel may decline; the bytes are
/// the same either way), and only for buffers spanning a few huge pages.
#[cfg(target_os = "linux")]
fn advise_huge_pages<T>(v: &[T]) {
    const HUGE_PAGE: usize = 2 << 20;
    let start = v.as_ptr() as usize;
    let (first, end) = (start.next_multiple_of(HUGE_PAGE), (start + size_of_val(v)) / HUGE_PAGE * HUGE_PAGE);
    if end >= first + 2 * HUGE_PAGE {
        // SAFETY: `first..end` lies inside `v`'s allocation, which this process owns; the advice
        // changes how its pages are mapped in, never their contents.
        unsafe { libc::madvise(first as *mut libc::c_void, end - first, libc::MADV_HUGEPAGE) };
    }
}

#[cfg(not(target_os = "linux"))]
fn advise_huge_pages<T>(_: &[T]) {}

/// An empty `Vec` with room for `n` values, or `OutOfMemory { arg }`.
pub(crate) fn with_capacity<T>(arg: &'static str, n: usize) -> Result<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| Error::OutOfMemory { arg, bytes: n as u128 * size_of::<T>() as u128 })?;
    Ok(v)
}

/// Whether `n` values of `T` can be allocated now.
fn reserve<T>(arg: &'static str, n: usize) -> Result<()> {
    with_capacity::<T>(arg, n).map(drop)
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::zeroed;

    /// A large new buffer's whole huge pages carry the advice (`hg` among the flags of their
    /// mapping in `/proc/self/smaps`), where the kernel has transparent huge pages.
    #[test]
    fn large_buffers_are_advised_huge_pages() {
        if !std::path::Path::new("/sys/kernel/mm/transparent_hugepage/enabled").exists() {
            return;
        }
        let v: Vec<f32> = zeroed("test", 16 << 20).unwrap();
        let middle = v.as_ptr() as usize + (32 << 20);
        let smaps = std::fs::read_to_string("/proc/self/smaps").unwrap();
        let mut inside = false;
        for line in smaps.lines() {
            let range = line.split_once(' ').and_then(|(r, _)| r.split_once('-'));
            if let Some((Ok(lo), Ok(hi))) = range.map(|(lo, hi)| (usize::from_str_radix(lo, 16), usize::from_str_radix(hi, 16))) {
                inside = (lo..hi).contains(&middle);
            } else if inside && line.starts_with("VmFlags:") {
                assert!(line.split_whitespace().any(|flag| flag == "hg"), "{line}");
                return;
            }
        }
        panic!("no mapping holds the buffer");
    }
}
