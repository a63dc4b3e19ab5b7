//! Streaming stores for the G-buffer: the output is far larger than the caches, and ordinary
//! stores first read every cache line they write (read-for-ownership), doubling the memory
//! traffic. Non-temporal stores write whole lines without reading them. The bytes written are
//! the same as a plain copy's; only the traffic differs.
//!
//! Into freshly allocated memory the opposite holds: the kernel has just zeroed each page through
//! the cache when it faulted it in, so ordinary stores hit the cache and non-temporal ones would
//! evict it (measured: 2x slower). [`Stores`] says which kind a call writes with.

/// Which stores write the G-buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stores {
    /// Ordinary stores: for freshly allocated buffers.
    Cached,
    /// Non-temporal stores: for reused buffers larger than the caches.
    Streaming,
}

impl Stores {
    /// Copies `src` into `dst` (same length) with this kind of store.
    #[inline]
    pub fn copy<T: bytemuck::Pod>(self, dst: &mut [T], src: &[T]) {
        match self {
            Stores::Cached => dst.copy_from_slice(src),
            Stores::Streaming => copy_streaming(dst, src),
        }
    }
}

/// A copy done a slice at a time, interleaved with the computing of what comes next, so that its
/// streaming stores drain to memory under that arithmetic instead of stalling after it. Slices
/// end on 64-byte boundaries of the destination, so that streaming stores write whole cache
/// lines.
pub struct PiecewiseCopy<'a> {
    dst: &'a mut [u8],
    src: &'a [u8],
    done: usize,
}

impl<'a> PiecewiseCopy<'a> {
    /// `src` into `dst` (same length).
    pub fn new<T: bytemuck::Pod>(dst: &'a mut [T], src: &'a [T]) -> Self {
        assert_eq!(dst.len(), src.len(), "PiecewiseCopy needs equal lengths");
        PiecewiseCopy { dst: bytemuck::cast_slice_mut(dst), src: bytemuck::cast_slice(src), done: 0 }
    }

    /// The bytes not copied yet.
    pub fn remaining(&self) -> usize {
        self.dst.len() - self.done
    }

    /// Copies at least `bytes` more (rounded up to a line boundary), or what is left; returns
    /// how many bytes it copied.
    pub fn advance(&mut self, bytes: usize, stores: Stores) -> usize {
        let (len, start) = (self.dst.len(), self.done);
        let mut end = start.saturating_add(bytes).min(len);
        if end < len {
            let addr = self.dst.as_ptr() as usize;
            end = ((addr + end).next_multiple_of(64) - addr).min(len);
        }
        stores.copy(&mut self.dst[start..end], &self.src[start..end]);
        self.done = end;
        end - start
    }
}

/// Copies `src` into `dst` (same length), with non-temporal stores where the CPU has them.
/// Call [`fence`] before the written memory is handed to another thread.
#[inline]
pub fn copy_streaming<T: bytemuck::Pod>(dst: &mut [T], src: &[T]) {
    let dst: &mut [u8] = bytemuck::cast_slice_mut(dst);
    let src: &[u8] = bytemuck::cast_slice(src);
    assert_eq!(dst.len(), src.len(), "copy_streaming needs equal lengths");
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{__m128i, _mm_loadu_si128, _mm_stream_si128};
        let head = dst.as_ptr().align_offset(16).min(dst.len());
        dst[..head].copy_from_slice(&src[..head]);
        let body = (dst.len() - head) / 16 * 16;
        for i in (head..head + body).step_by(16) {
            // SAFETY: `i..i + 16` is in bounds of both slices, and `dst[i..]` is 16-byte aligned
            // (SSE2, which these instructions need, is part of the x86_64 baseline).
            unsafe {
                let v = _mm_loadu_si128(src.as_ptr().add(i).cast::<__m128i>());
                _mm_stream_si128(dst.as_mut_ptr().add(i).cast::<__m128i>(), v);
            }
        }
        dst[head + body..].copy_from_slice(&src[head + body..]);
    }
    #[cfg(not(target_arch = "x86_64"))]
    dst.copy_from_slice(src);
}

/// Orders the streaming stores before any later store (they are weakly ordered otherwise).
#[inline]
pub fn fence() {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: SSE2 is part of the x86_64 baseline.
    unsafe {
        std::arch::x86_64::_mm_sfence()
    };
}
