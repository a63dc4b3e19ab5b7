//! How the G-buffer and the per-pixel outputs reach memory: the policy every stage that writes
//! image rows uses (`resolve`, `interpolate`, `texture`), so that the stages compute values and
//! this module alone decides how they are stored. Every choice here writes the same bytes; only
//! the memory traffic differs.
//!
//! - [`Stores`]: the output is far larger than the caches, and ordinary stores first read every
//!   cache line they write (read-for-ownership), doubling the traffic; non-temporal stores write
//!   whole lines without reading them. Into freshly allocated memory the opposite holds: the
//!   kernel has just zeroed each page through the cache when it faulted it in, so ordinary stores
//!   hit the cache and non-temporal ones would evict it.
//! - [`StreamPattern`]: whether a reused output's rows are staged and copied in long streams, or
//!   written in place as they are computed.
//! - [`drain_rows`]: the staged pattern's double buffer, one row copied out a slice at a time
//!   while the next is computed.

use crate::fragments::GBufferRow;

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

    /// Copies `src` (as long) into the G-buffer row `dst`, plane by plane.
    pub fn copy_row(self, dst: &mut GBufferRow<'_>, src: &GBufferRow<'_>) {
        self.copy(dst.tri_id, src.tri_id);
        self.copy(dst.bary, src.bary);
        self.copy(dst.depth, src.depth);
        self.copy(dst.w, src.w);
    }
}

/// How non-temporal stores reach a reused output. Both write the same bytes; which is faster
/// depends on the CPU's memory system (`bench/RESULTS.md` has the figures):
///
/// - rows staged and copied as long runs of each plane suit CPUs whose memory takes one stream
///   of stores much faster than pieces of several planes in turn;
/// - writing in place suits CPUs that write several interleaved streams as fast as one, where a
///   staged row's copy, a burst of stores at the memory's pace, stalls the arithmetic instead of
///   running under it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StreamPattern {
    /// Each image row staged, then copied one sequential stream per plane ([`drain_rows`]).
    StagedRows,
    /// Each row written in place as it is computed.
    InPlace,
}

impl StreamPattern {
    /// The faster pattern for this CPU: in place on AMD processors with AVX2 (the in-place
    /// writers are AVX2 code), staged rows elsewhere.
    pub fn for_this_cpu() -> StreamPattern {
        #[cfg(all(target_arch = "x86_64", feature = "simd"))]
        if crate::simd::Avx2::detect().is_some() && crate::simd::cpu_is_amd() {
            return StreamPattern::InPlace;
        }
        StreamPattern::StagedRows
    }
}

/// A row of output computed into staging memory before it is copied to the image: its `N`
/// planes, as bytes.
pub trait Staged<const N: usize> {
    fn planes(&self) -> [&[u8]; N];
}

/// One plane of `f32` values (interpolated attributes, texels).
impl Staged<1> for Vec<f32> {
    fn planes(&self) -> [&[u8]; 1] {
        [bytemuck::cast_slice(self)]
    }
}

/// One image row of the G-buffer's four planes, staged.
#[derive(Default)]
pub struct StagedRow {
    tri_id: Vec<i32>,
    bary: Vec<[f32; 3]>,
    depth: Vec<f32>,
    w: Vec<f32>,
}

impl StagedRow {
    /// Makes the row `width` pixels wide.
    pub fn resize(&mut self, width: usize) {
        self.tri_id.resize(width, 0);
        self.bary.resize(width, [0.0; 3]);
        self.depth.resize(width, 0.0);
        self.w.resize(width, 0.0);
    }

    /// The row's width in pixels.
    pub fn width(&self) -> usize {
        self.w.len()
    }

    /// Columns `cols` of the staged row.
    pub fn span(&mut self, cols: std::ops::Range<usize>) -> GBufferRow<'_> {
        GBufferRow { tri_id: &mut self.tri_id, bary: &mut self.bary, depth: &mut self.depth, w: &mut self.w }.into_span(cols)
    }
}

impl Staged<4> for StagedRow {
    fn planes(&self) -> [&[u8]; 4] {
        use bytemuck::cast_slice;
        [cast_slice(&self.tri_id), cast_slice(&self.bary), cast_slice(&self.depth), cast_slice(&self.w)]
    }
}

/// A staged row on its way to its place in the image, copied a slice at a time, plane after
/// plane (each plane one sequential stream); nothing, before the first row.
pub struct Drain<'a, const N: usize> {
    planes: Option<[PiecewiseCopy<'a>; N]>,
}

impl<'a, const N: usize> Drain<'a, N> {
    fn new(dst: Option<[&'a mut [u8]; N]>, src: &'a impl Staged<N>) -> Self {
        let mut src = src.planes().into_iter();
        Drain { planes: dst.map(|dst| dst.map(|d| PiecewiseCopy::new(d, src.next().expect("one source plane per destination plane")))) }
    }

    /// The bytes not copied yet.
    pub fn bytes(&self) -> usize {
        self.planes.iter().flatten().map(PiecewiseCopy::remaining).sum()
    }

    /// Copies at least `bytes` more, or all that is left.
    pub fn advance(&mut self, mut bytes: usize, stores: Stores) {
        for plane in self.planes.iter_mut().flatten() {
            while bytes > 0 && plane.remaining() > 0 {
                bytes = bytes.saturating_sub(plane.advance(bytes, stores));
            }
        }
    }
}

/// What [`drain_rows`] calls to compute each row.
pub trait FillRow<const N: usize, S> {
    /// Computes row `k` into `stage`, calling `drain.advance` after each piece of its work.
    fn fill(&mut self, k: usize, stage: &mut S, drain: &mut Drain<'_, N>);
}

/// Writes the rows `rows` (each as its `N` planes of bytes) in order, through the two staging
/// rows `stages`: `fill` computes row `k` into one stage while the row before it, in the other,
/// drains to its place a slice at a time between the pieces of `fill`'s work, so that the
/// streaming stores go to memory under that arithmetic instead of after it; what is left is
/// copied once `fill` returns. Each row's copy is one sequential stream per plane: memory takes
/// long runs of stores faster than pieces of several planes in turn. Both stages must be as
/// long as the rows. Inlined, so that `fill` is compiled for its caller's instruction set.
#[inline(always)]
pub fn drain_rows<'a, const N: usize, S: Staged<N>>(
    stages: &mut [S; 2],
    rows: impl Iterator<Item = [&'a mut [u8]; N]>,
    stores: Stores,
    mut fill: impl FillRow<N, S>,
) {
    let [even, odd] = stages;
    let mut previous = None;
    let mut k = 0;
    for dst in rows {
        let (current, staged_before) = if k % 2 == 0 { (&mut *even, &*odd) } else { (&mut *odd, &*even) };
        let mut drain = Drain::new(previous.take(), staged_before);
        fill.fill(k, current, &mut drain);
        drain.advance(usize::MAX, stores);
        previous = Some(dst);
        k += 1;
    }
    let last = if k % 2 == 1 { &*even } else { &*odd };
    Drain::new(previous, last).advance(usize::MAX, stores);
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
    #[cfg(all(target_arch = "x86_64", feature = "simd"))]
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
    #[cfg(not(all(target_arch = "x86_64", feature = "simd")))]
    dst.copy_from_slice(src);
}

/// Orders the streaming stores before any later store (they are weakly ordered otherwise).
#[inline]
pub fn fence() {
    #[cfg(all(target_arch = "x86_64", feature = "simd"))]
    // SAFETY: SSE2 is part of the x86_64 baseline.
    unsafe {
        std::arch::x86_64::_mm_sfence()
    };
}
