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

/// Whether this CPU is an AMD one (where `resolve::StreamPattern` differs).
pub fn cpu_is_amd() -> bool {
    static AMD: OnceLock<bool> = OnceLock::new();
    *AMD.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            let id = std::arch::x86_64::__cpuid(0);
            // The vendor string, 12 bytes in EBX, EDX, ECX: "AuthenticAMD".
            [id.ebx, id.edx, id.ecx] == [0x6874_7541, 0x6974_6e65, 0x444d_4163]
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    })
}
