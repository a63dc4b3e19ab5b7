//! Per-pixel passes in parallel, on the core's pool of the thread count every persp call takes:
//! each pixel's value depends on that pixel alone, so the result is the same for any count.

use rayon::prelude::*;

use crate::error::Result;

/// Pixels per unit of parallel work.
const CHUNK: usize = 4096;

/// Runs `f(first pixel, values)` on each chunk of [`CHUNK`] pixels of `values` (`channels` a
/// pixel).
pub(crate) fn pixels<T: Send>(threads: Option<usize>, values: &mut [T], channels: usize, f: impl Fn(usize, &mut [T]) + Sync) -> Result<()> {
    map_pixels(threads, values, channels, f).map(drop)
}

/// Runs `f(row, values)` on each row of `values` (`row_len` values a row), rows in parallel.
pub(crate) fn rows<T: Send>(threads: Option<usize>, values: &mut [T], row_len: usize, f: impl Fn(usize, &mut [T]) + Sync) -> Result<()> {
    let pool = persp_core::threads::pool(persp_core::threads::thread_count(threads)?)?;
    pool.install(|| values.par_chunks_mut(row_len).enumerate().for_each(|(row, values)| f(row, values)));
    Ok(())
}

/// [`pixels`], returning each chunk's result, in order.
pub(crate) fn map_pixels<T: Send, R: Send>(
    threads: Option<usize>,
    values: &mut [T],
    channels: usize,
    f: impl Fn(usize, &mut [T]) -> R + Sync,
) -> Result<Vec<R>> {
    let pool = persp_core::threads::pool(persp_core::threads::thread_count(threads)?)?;
    Ok(pool.install(|| values.par_chunks_mut(CHUNK * channels).enumerate().map(|(k, chunk)| f(k * CHUNK, chunk)).collect()))
}
