//! Worker threads: all cores by default, `PERSP_NUM_THREADS` or an explicit count otherwise.
//! Pools are built once per count and kept, so a call does not pay for spawning threads; only the
//! [`POOL_CACHE`] most recently used counts are kept, so sweeping `threads=` does not pile up threads.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, OnceLock};

use crate::error::{Error, Result};

/// The largest thread count accepted.
pub const MAX_THREADS: usize = 1024;

/// The thread count to use: `explicit` if given, else `PERSP_NUM_THREADS`, else all cores.
pub fn thread_count(explicit: Option<usize>) -> Result<usize> {
    let check = |n: usize, arg: &'static str| {
        if n == 0 || n > MAX_THREADS {
            Err(Error::argument(arg, format!("thread count must be between 1 and {MAX_THREADS}, got {n}")))
        } else {
            Ok(n)
        }
    };
    if let Some(n) = explicit {
        return check(n, "threads");
    }
    match std::env::var("PERSP_NUM_THREADS") {
        Ok(v) => {
            let n = v
                .trim()
                .parse::<usize>()
                .map_err(|_| Error::argument("PERSP_NUM_THREADS", format!("expected a whole number of threads, got {v:?}")))?;
            check(n, "PERSP_NUM_THREADS")
        }
        Err(_) => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
    }
}

/// How many pools (distinct thread counts) are kept: the least recently used one beyond this is
/// dropped, its threads exiting once the calls still holding it finish, so at most this many pools'
/// threads stay alive between calls.
pub const POOL_CACHE: usize = 4;

/// The kept pools with their thread counts, most recently used first.
type PoolCache = Mutex<VecDeque<(usize, Arc<rayon::ThreadPool>)>>;

/// A shared pool of exactly `n` threads.
pub fn pool(n: usize) -> Result<Arc<rayon::ThreadPool>> {
    // A short list, so a linear search is the cheapest lookup.
    static POOLS: OnceLock<PoolCache> = OnceLock::new();
    let mut pools = POOLS.get_or_init(Default::default).lock().unwrap_or_else(|e| e.into_inner());
    if let Some(entry) = pools.iter().position(|(count, _)| *count == n).and_then(|i| pools.remove(i)) {
        let pool = entry.1.clone();
        pools.push_front(entry);
        return Ok(pool);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .thread_name(|i| format!("persp-{i}"))
        .build()
        .map_err(|e| Error::argument("threads", format!("could not start {n} threads: {e}")))?;
    let pool = Arc::new(pool);
    pools.truncate(POOL_CACHE - 1);
    pools.push_front((n, pool.clone()));
    Ok(pool)
}

/// The first index `i` of `values` where `pred(i, &values[i])` holds, searched in parallel on
/// the current pool by pieces (each piece one plain loop: rayon's element-wise
/// `position_first` pays a shared check per element, and these searches run on every frame).
pub fn position_first<T: Sync>(values: &[T], pred: impl Fn(usize, &T) -> bool + Sync) -> Option<usize> {
    use rayon::prelude::*;
    const PIECE: usize = 1 << 14;
    values.par_chunks(PIECE).enumerate().find_map_first(|(k, piece)| {
        let first = k * PIECE;
        piece.iter().enumerate().position(|(i, v)| pred(first + i, v)).map(|i| first + i)
    })
}

/// Fills `bytes` with `value` on `threads` threads, in contiguous chunks: a streaming write that
/// measures the memory-write floor the G-buffer is compared against.
pub fn parallel_fill(bytes: &mut [u8], value: u8, threads: usize) -> Result<()> {
    use rayon::prelude::*;
    let pool = pool(thread_count(Some(threads))?)?;
    let chunk = bytes.len().div_ceil(threads).max(1);
    pool.install(|| bytes.par_chunks_mut(chunk).for_each(|c| c.fill(value)));
    Ok(())
}

/// How a call runs: on `threads` threads (`None`: [`thread_count`]'s default), and with the
/// vector (AVX2) build of its hot loops where the CPU has it if `simd` (`false` forces the
/// portable code, which gives the same bytes; as `RasterOptions::simd`). A thread count alone,
/// `Option<usize>`, converts to it with `simd` on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Execution {
    pub threads: Option<usize>,
    pub simd: bool,
}

impl Default for Execution {
    fn default() -> Self {
        Execution { threads: None, simd: true }
    }
}

impl From<Option<usize>> for Execution {
    fn from(threads: Option<usize>) -> Self {
        Execution { threads, simd: true }
    }
}
