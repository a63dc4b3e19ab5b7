//! Recycled output memory for the plain calls: the planes a call returns are persp buffers lent
//! to numpy ([`Lent`], each array's base object). When numpy frees the last array or view of one,
//! its buffer goes back to a bounded pool, and the next call that needs a buffer of that length
//! renders into it, memory already faulted in, as `out=` does. A buffer is pooled only from its
//! owner's drop, so one any array still refers to is never reused.
//!
//! The pool keeps at most [`DEFAULT_LIMIT_BYTES`] (changed by `set_buffer_pool_limit`), the most
//! recently freed buffers first; `release_buffers` empties it.

use std::sync::Mutex;

use numpy::ndarray::{ArrayView, Dimension, ShapeBuilder};
use numpy::{Element, PyArray};
use pyo3::prelude::*;

/// The pool's default cap: a 3840 x 2160 G-buffer with four channels of attributes fits.
pub const DEFAULT_LIMIT_BYTES: usize = 512 << 20;

/// A buffer of one of the element types the planes use.
pub enum Buffer {
    I32(Vec<i32>),
    F32(Vec<f32>),
    F64(Vec<f64>),
}

impl Buffer {
    fn bytes(&self) -> usize {
        match self {
            Buffer::I32(v) => v.len() * 4,
            Buffer::F32(v) => v.len() * 4,
            Buffer::F64(v) => v.len() * 8,
        }
    }
}

/// An element type the pool keeps.
pub trait Pooled: Element + Copy {
    fn wrap(v: Vec<Self>) -> Buffer;
    fn unwrap(b: Buffer) -> Result<Vec<Self>, Buffer>;
    fn slice(b: &Buffer) -> Option<&[Self]>;
}

/// `Pooled` for element type `$t`, kept as `Buffer::$variant`.
macro_rules! pooled {
    ($t:ty, $variant:ident) => {
        impl Pooled for $t {
            fn wrap(v: Vec<$t>) -> Buffer {
                Buffer::$variant(v)
            }
            fn unwrap(b: Buffer) -> Result<Vec<$t>, Buffer> {
                if let Buffer::$variant(v) = b { Ok(v) } else { Err(b) }
            }
            fn slice(b: &Buffer) -> Option<&[$t]> {
                if let Buffer::$variant(v) = b { Some(v) } else { None }
            }
        }
    };
}

pooled!(i32, I32);
pooled!(f32, F32);
pooled!(f64, F64);

struct Pool {
    /// Free buffers, least recently freed first.
    free: Vec<Buffer>,
    bytes: usize,
    limit: usize,
}

static POOL: Mutex<Pool> = Mutex::new(Pool { free: Vec::new(), bytes: 0, limit: DEFAULT_LIMIT_BYTES });

fn pool() -> std::sync::MutexGuard<'static, Pool> {
    POOL.lock().unwrap_or_else(|e| e.into_inner())
}

impl Pool {
    /// Drops the least recently freed buffers until the pool is within its limit.
    fn trim(&mut self) {
        let mut drop = 0;
        while self.bytes > self.limit {
            self.bytes -= self.free[drop].bytes();
            drop += 1;
        }
        self.free.drain(..drop);
    }
}

/// A free buffer of exactly `len` elements, the most recently freed one, if the pool has one.
pub fn take<T: Pooled>(len: usize) -> Option<Vec<T>> {
    let mut pool = pool();
    let i = pool.free.iter().rposition(|b| T::slice(b).is_some_and(|s| s.len() == len))?;
    let buffer = pool.free.remove(i);
    pool.bytes -= buffer.bytes();
    T::unwrap(buffer).ok()
}

/// A plain call's output of `len` values: a recycled buffer from the pool, every value written by
/// `into`, when the pool has one of that length; else the new one `fresh` makes.
pub fn recycled_or<T: Pooled, E>(
    len: usize,
    into: impl FnOnce(&mut [T]) -> Result<(), E>,
    fresh: impl FnOnce() -> Result<Vec<T>, E>,
) -> Result<Vec<T>, E> {
    match take::<T>(len) {
        Some(mut values) => into(&mut values).map(|()| values),
        None => fresh(),
    }
}

/// `N` free buffers of `len` elements each, if the pool has that many; otherwise it keeps them
/// all.
pub fn take_all<T: Pooled, const N: usize>(len: usize) -> Option<[Vec<T>; N]> {
    let mut taken = Vec::with_capacity(N);
    while taken.len() < N {
        match take::<T>(len) {
            Some(v) => taken.push(v),
            None => {
                taken.into_iter().for_each(|v| give(T::wrap(v)));
                return None;
            }
        }
    }
    taken.try_into().ok()
}

/// A G-buffer's planes: `tri_id`, `bary` flat, `depth`, `w`.
pub type GBufferPlanes = (Vec<i32>, Vec<f32>, Vec<f32>, Vec<f32>);

/// The four planes of an `n`-pixel G-buffer (`tri_id`, `bary` flat, `depth`, `w`), if the pool
/// has all four; otherwise it keeps them all.
pub fn take_gbuffer(n: usize) -> Option<GBufferPlanes> {
    let tri_id = take::<i32>(n)?;
    let planes = (take::<f32>(3 * n), take::<f32>(n), take::<f32>(n));
    match planes {
        (Some(bary), Some(depth), Some(w)) => Some((tri_id, bary, depth, w)),
        (bary, depth, w) => {
            give(Buffer::I32(tri_id));
            [bary, depth, w].into_iter().flatten().for_each(|v| give(Buffer::F32(v)));
            None
        }
    }
}

/// Returns `buffer` to the pool (dropped instead if it alone exceeds the limit).
pub fn give(buffer: Buffer) {
    let mut pool = pool();
    pool.bytes += buffer.bytes();
    pool.free.push(buffer);
    pool.trim();
}

/// Sets the pool's limit in bytes (0 disables pooling), trimming it at once; returns the old one.
pub fn set_limit(limit: usize) -> usize {
    let mut pool = pool();
    let old = std::mem::replace(&mut pool.limit, limit);
    pool.trim();
    old
}

/// Frees every pooled buffer; returns how many bytes that released.
pub fn release() -> usize {
    let mut pool = pool();
    pool.free.clear();
    std::mem::take(&mut pool.bytes)
}

/// The base object of a numpy array whose memory persp lent it.
#[pyclass(module = "persp._persp", frozen)]
pub struct Lent {
    buffer: Option<Buffer>,
}

impl Drop for Lent {
    fn drop(&mut self) {
        if let Some(buffer) = self.buffer.take() {
            give(buffer);
        }
    }
}

/// `values` as a numpy array of `shape` (whose size must be `values.len()`), lent by persp: no
/// copy, and its memory returns to the pool when numpy frees it.
pub fn lend<'py, T: Pooled, D: Dimension>(
    py: Python<'py>,
    shape: impl ShapeBuilder<Dim = D>,
    values: Vec<T>,
) -> PyResult<Bound<'py, PyArray<T, D>>> {
    let owner = Bound::new(py, Lent { buffer: Some(T::wrap(values)) })?;
    let Some(data) = owner.get().buffer.as_ref().and_then(T::slice) else {
        return Err(crate::errors::value("output", "lost its buffer"));
    };
    let view = ArrayView::from_shape(shape, data).map_err(crate::errors::shape)?;
    // SAFETY: `owner`, the array's base, owns the memory and never reallocates or frees it while
    // alive; it returns the buffer to the pool only when numpy drops the last reference to it.
    Ok(unsafe { PyArray::borrow_from_array(&view, owner.clone().into_any()) })
}
