//! The pair crossings around a band of image rows, computed once per pair and read by both of its
//! pixels (the unit of work of both passes).

use super::Scene;
use super::crossing::{Axis, Hit};

/// Rows in a band: fixed, so that the work units do not depend on the thread count.
pub(crate) const BAND_ROWS: usize = 16;

/// One pair as seen from one of its pixels.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Seen {
    pub hit: Hit,
    /// The other pixel of the pair.
    pub other: usize,
    /// Whether the pixel looking is A (the occluder).
    pub is_a: bool,
}

impl Seen {
    /// Whether the pixel looking is the pair's target.
    pub fn is_target(&self) -> bool {
        self.is_a == self.hit.targets_a()
    }
}

/// The crossings of the pairs touching rows `first_row..first_row + rows`: `right[i]` is the pair
/// of the band's `i`-th pixel and its right neighbour, `down[i]` that of pixel `i - width` (from
/// the row above the band) and the one below it. Each is a slot: 0 for no crossing, else 1 + the
/// crossing's index in `hits` (most pairs have none, and a slot is a sixth of a crossing's size).
#[derive(Default)]
pub(crate) struct BandHits {
    first_row: usize,
    rows: usize,
    right: Vec<u32>,
    down: Vec<u32>,
    hits: Vec<Hit>,
}

/// The slot of `hit`, pushed onto `hits` if there is one.
fn slot(hits: &mut Vec<Hit>, hit: Option<Hit>) -> u32 {
    hit.map_or(0, |h| {
        hits.push(h);
        hits.len() as u32
    })
}

impl BandHits {
    /// Computes the crossings around the band starting at row `first_row`, reusing the buffers.
    pub fn fill(&mut self, scene: &Scene, first_row: usize) {
        let (width, height) = (scene.width, scene.height);
        let rows = BAND_ROWS.min(height - first_row);
        (self.first_row, self.rows) = (first_row, rows);
        let hits = &mut self.hits;
        hits.clear();
        self.right.clear();
        // Pairs of one triangle (most of them) are told apart by their ids alone, here, before
        // the call that looks at the others.
        let ids = scene.tri_id;
        for row in first_row..first_row + rows {
            let start = row * width;
            let row_ids = &ids[start..start + width];
            self.right.extend(
                row_ids
                    .windows(2)
                    .enumerate()
                    .map(|(i, pair)| if pair[0] == pair[1] { 0 } else { slot(hits, scene.pair(start + i, Axis::Right)) }),
            );
            self.right.push(0);
        }
        self.down.clear();
        if first_row == 0 {
            self.down.resize(width, 0);
        }
        // Rows from the one above the band, each paired with the row below it if there is one.
        for row in first_row.saturating_sub(1)..first_row + rows {
            let start = row * width;
            if row + 1 < height {
                let (row_ids, below) = (&ids[start..start + width], &ids[start + width..start + 2 * width]);
                self.down.extend(
                    row_ids
                        .iter()
                        .zip(below)
                        .enumerate()
                        .map(|(i, (a, b))| if a == b { 0 } else { slot(hits, scene.pair(start + i, Axis::Down)) }),
                );
            } else {
                self.down.resize(self.down.len() + width, 0);
            }
        }
    }

    /// The crossing in `slot`, if any.
    #[inline]
    fn hit(&self, slot: u32) -> Option<Hit> {
        (slot != 0).then(|| self.hits[slot as usize - 1])
    }

    /// Whether pixel `p` (in the band) has a pair with a crossing: a cheap test that lets the
    /// passes skip the pixels away from silhouettes, most of an image.
    #[inline]
    pub fn any_around(&self, p: usize, width: usize) -> bool {
        let i = p - self.first_row * width;
        self.right[i] != 0
            || self.down[i + width] != 0
            || (!p.is_multiple_of(width) && self.right[i - 1] != 0)
            || (p >= width && self.down[i] != 0)
    }

    /// The pairs of pixel `p` (in the band) that have a crossing, in the fixed order right, down,
    /// left, up.
    pub fn around(&self, p: usize, width: usize) -> impl Iterator<Item = Seen> + '_ {
        let i = p - self.first_row * width;
        let col = p % width;
        let first = |slot: u32, other: usize| self.hit(slot).map(|hit| Seen { hit, other, is_a: hit.a_first });
        let second = |slot: u32, other: usize| self.hit(slot).map(|hit| Seen { hit, other, is_a: !hit.a_first });
        [
            first(self.right[i], p + 1),
            first(self.down[i + width], p + width),
            if col > 0 { second(self.right[i - 1], p - 1) } else { None },
            if p >= width { second(self.down[i], p - width) } else { None },
        ]
        .into_iter()
        .flatten()
    }

    /// Calls `f(first pixel, axis, hit)` for each pair the band owns (horizontal ones in its rows,
    /// vertical ones from its rows down), once each, in image order of their first pixel (right
    /// before down). Plain loops: most pixels own no pair, and an iterator adapter per pixel
    /// would cost more than the test.
    pub fn for_each_owned(&self, width: usize, mut f: impl FnMut(usize, Axis, Hit)) {
        let start = self.first_row * width;
        for i in 0..self.rows * width {
            if let Some(hit) = self.hit(self.right[i]) {
                f(start + i, Axis::Right, hit);
            }
            if let Some(hit) = self.hit(self.down[i + width]) {
                f(start + i, Axis::Down, hit);
            }
        }
    }
}
