//! Issue 18 item 12: a sweep of `threads=` values must not leave one pool per value alive.
//! Its own test binary, so no other test's threads share the process.

use std::time::{Duration, Instant};

use persp_core::threads::{POOL_CACHE, parallel_fill};

/// Threads of this process named by the pool builder (`persp-<i>`), read from /proc/self/task.
fn persp_threads() -> usize {
    std::fs::read_dir("/proc/self/task")
        .expect("/proc/self/task is readable")
        .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("comm")).ok())
        .filter(|name| name.starts_with("persp-"))
        .count()
}

#[test]
fn sweeping_thread_counts_keeps_only_the_cached_pools_threads() {
    let counts: Vec<usize> = (1..=32).collect();
    let mut bytes = vec![0u8; 1 << 12];
    for &n in &counts {
        parallel_fill(&mut bytes, n as u8, n).unwrap();
        assert!(bytes.iter().all(|&b| b == n as u8));
    }
    // The kept pools are the last POOL_CACHE counts; evicted pools' threads exit asynchronously.
    let bound: usize = counts.iter().rev().take(POOL_CACHE).sum();
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut alive = persp_threads();
    while alive > bound && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
        alive = persp_threads();
    }
    assert!(alive <= bound, "{alive} pool threads alive after the sweep, at most {bound} expected");
    assert!(alive > 0, "the most recent pools stay cached");
}
