//! Run-time choice of the vector path. The vector and generic paths are the same source compiled
//! twice (`raster`, `resolve`), with no FMA, so they give identical bytes; the tests compare them
//! through `RasterOptions::simd`.

use std::sync::OnceLock;

/// Whether this CPU can run the AVX2 build of the hot loops.
pub fn avx2_available() -> bool {
    static AVAILABLE: OnceLock<bool> = OnceLock::new();
    *AVAILABLE.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            std::arch::is_x86_feature_detected!("avx2")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    })
}
