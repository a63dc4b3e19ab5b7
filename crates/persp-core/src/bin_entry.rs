//! The packed bin entry: which setup batch, which piece within it, and whether the piece covers
//! the whole tile, in 32 bits (bins of a dense mesh hold millions), with the limits that make it
//! fit asserted at compile time.

use crate::clip::MAX_POLYGON;
use crate::limits::MAX_PRIMITIVES;

/// Primitives per setup batch, the unit of parallel setup work. Batches stay separate (no copy
/// into one array): a bin entry names its batch and its piece within it.
pub const BATCH_PRIMITIVES: usize = 4096;

/// The most pieces one primitive sets up: a triangle clipped to a polygon of `MAX_POLYGON`
/// corners is cut into that many fan triangles less two; a segment or point makes at most two.
pub const MAX_PIECES_PER_PRIMITIVE: usize = MAX_POLYGON - 2;

const LOCAL_BITS: u32 = 15;
const BATCH_BITS: u32 = 16;
const FULL: u32 = 1 << 31;

const _: () = assert!(BATCH_PRIMITIVES * MAX_PIECES_PER_PRIMITIVE <= 1 << LOCAL_BITS, "a batch's pieces must fit LOCAL_BITS");
const _: () = assert!(MAX_PRIMITIVES.div_ceil(BATCH_PRIMITIVES) <= 1 << BATCH_BITS, "every batch number must fit BATCH_BITS");
const _: () = assert!(LOCAL_BITS + BATCH_BITS < 32, "the FULL flag needs a bit of its own");

/// One entry of a tile's bin.
///
/// ```
/// use persp_core::bin_entry::BinEntry;
/// let e = BinEntry::new(3, 17);
/// assert_eq!((e.batch(), e.local(), e.covers_tile()), (3, 17, false));
/// assert!(e.covering_tile().covers_tile());
/// assert_eq!(e.covering_tile().batch(), 3);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(transparent)]
pub struct BinEntry(u32);

impl BinEntry {
    /// Piece `local` of setup batch `batch` (both within the asserted limits).
    #[inline(always)]
    pub fn new(batch: usize, local: usize) -> Self {
        debug_assert!(batch < 1 << BATCH_BITS && local < 1 << LOCAL_BITS);
        BinEntry(((batch as u32) << LOCAL_BITS) | local as u32)
    }

    /// The same entry, flagged as covering every pixel center of its tile.
    #[inline(always)]
    pub fn covering_tile(self) -> Self {
        BinEntry(self.0 | FULL)
    }

    #[inline(always)]
    pub fn batch(self) -> usize {
        ((self.0 & !FULL) >> LOCAL_BITS) as usize
    }

    #[inline(always)]
    pub fn local(self) -> usize {
        (self.0 & ((1 << LOCAL_BITS) - 1)) as usize
    }

    /// Whether the piece covers every pixel center of the tile it is binned in (within its
    /// bounding box).
    #[inline(always)]
    pub fn covers_tile(self) -> bool {
        self.0 & FULL != 0
    }
}
