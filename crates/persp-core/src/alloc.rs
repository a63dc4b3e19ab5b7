//! Large buffers, allocated fallibly: an allocation the system refuses becomes
//! [`Error::OutOfMemory`] naming the output, because an abort would take the host process with it.

use crate::error::{Error, Result};

/// `n` zero values, or `OutOfMemory { arg }` if they cannot be allocated.
///
/// The size is asked for first without touching memory; the buffer itself then comes from
/// `vec!`, whose zeroed pages the allocator hands out lazily (calloc), so there is no extra pass.
pub(crate) fn zeroed<T: bytemuck::Zeroable + Clone>(arg: &'static str, n: usize) -> Result<Vec<T>> {
    reserve::<T>(arg, n)?;
    Ok(vec![T::zeroed(); n])
}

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
