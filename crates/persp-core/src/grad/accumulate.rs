//! Deterministic, atomics-free scatter of per-pixel contributions into per-triangle and then
//! per-vertex `f64` sums, the same bits for every thread count and every run.
//!
//! ## The order rule
//! 1. The work is cut into **units** fixed by the data alone (for image passes, bands of
//!    [`UNIT_ROWS`] rows, see [`row_units`]), never by the thread count.
//! 2. A unit runs sequentially and adds into a [`Partial`]: one slot of `width` values per run of
//!    contributions to the same triangle, added to in the order the unit makes them. When the unit
//!    ends, its slots are summed per triangle in slot order.
//! 3. The units' per-triangle sums are merged in **unit order** into [`TriangleSums`] (touched
//!    triangles only, by increasing index).
//! 4. [`TriangleSums::to_vertices`] splits each triangle's values into its three corners and sums
//!    them per vertex through a CSR adjacency, each vertex taking its triangles by increasing
//!    index (and corners in order), in parallel over vertices.
//!
//! Every float addition therefore happens in an order that is a function of the data only, so
//! the result is bit-identical for any `threads`. Memory is the slots (at most one a unit and
//! triangle run), the merged sums and the adjacency: O(pixels + vertices); nothing is allocated
//! per pixel.

use rayon::prelude::*;

/// Rows of an image one work unit covers (a fixed constant, so that units, and with them the
/// order of additions, do not depend on the thread count).
pub const UNIT_ROWS: usize = 16;

/// The row ranges of the work units of an image `height` rows tall, in unit order.
pub fn row_units(height: usize) -> Vec<std::ops::Range<usize>> {
    (0..height.div_ceil(UNIT_ROWS)).map(|u| u * UNIT_ROWS..((u + 1) * UNIT_ROWS).min(height)).collect()
}

/// One unit's sparse sums: slots of `width` values, each tagged with a triangle.
#[derive(Debug)]
pub struct Partial {
    width: usize,
    ids: Vec<u32>,
    values: Vec<f64>,
}

impl Partial {
    fn new(width: usize) -> Self {
        Partial { width, ids: Vec::new(), values: Vec::new() }
    }

    /// The slot to add triangle `t`'s contributions into: the last slot if it is `t`'s (a run of
    /// pixels of one triangle shares it), else a new zeroed one.
    #[inline]
    pub fn slot(&mut self, t: u32) -> &mut [f64] {
        if self.ids.last() != Some(&t) {
            self.ids.push(t);
            self.values.resize(self.values.len() + self.width, 0.0);
        }
        let start = self.values.len() - self.width;
        &mut self.values[start..]
    }

    /// The unit's sums per triangle, by increasing triangle, each the sum of its slots in slot
    /// order.
    fn finish(self) -> UnitSums {
        let width = self.width;
        let mut order: Vec<u32> = (0..self.ids.len() as u32).collect();
        order.sort_unstable_by_key(|&i| (self.ids[i as usize], i));
        let mut out = UnitSums { ids: Vec::new(), values: Vec::new() };
        for i in order {
            let (t, v) = (self.ids[i as usize], &self.values[i as usize * width..][..width]);
            if out.ids.last() == Some(&t) {
                let start = out.values.len() - width;
                add(&mut out.values[start..], v);
            } else {
                out.ids.push(t);
                out.values.extend_from_slice(v);
            }
        }
        out
    }
}

struct UnitSums {
    ids: Vec<u32>,
    values: Vec<f64>,
}

/// Sums of `width` values per touched triangle, by increasing triangle index.
#[derive(Debug, Clone, PartialEq)]
pub struct TriangleSums {
    pub width: usize,
    pub ids: Vec<u32>,
    pub values: Vec<f64>,
}

/// Runs `body(unit, data, partial)` for every unit (in parallel on the current rayon pool; `data`
/// is the unit's own, e.g. its slices of per-pixel outputs) and merges the units' sums in unit
/// order (module doc). `width` values per triangle.
pub fn per_triangle<D: Send>(width: usize, units: Vec<D>, body: impl Fn(usize, D, &mut Partial) + Sync) -> TriangleSums {
    let sums: Vec<UnitSums> = units
        .into_par_iter()
        .enumerate()
        .map(|(u, data)| {
            let mut partial = Partial::new(width);
            body(u, data, &mut partial);
            partial.finish()
        })
        .collect();
    merge(width, &sums)
}

/// Merges per-unit sums: for each triangle, its units' sums added in unit order.
fn merge(width: usize, sums: &[UnitSums]) -> TriangleSums {
    let mut keys: Vec<(u32, u32, u32)> =
        sums.iter().enumerate().flat_map(|(u, s)| s.ids.iter().enumerate().map(move |(i, &t)| (t, u as u32, i as u32))).collect();
    keys.par_sort_unstable();
    let mut out = TriangleSums { width, ids: Vec::with_capacity(keys.len()), values: Vec::with_capacity(keys.len() * width) };
    for (t, u, i) in keys {
        let v = &sums[u as usize].values[i as usize * width..][..width];
        if out.ids.last() == Some(&t) {
            let start = out.values.len() - width;
            add(&mut out.values[start..], v);
        } else {
            out.ids.push(t);
            out.values.extend_from_slice(v);
        }
    }
    out
}

impl TriangleSums {
    /// Per-vertex sums, `vertices * width / 3` values: each triangle's values are three corners of
    /// `width / 3`, corner `k` added to vertex `tri[t][k]`; each vertex takes its triangles by
    /// increasing index, corners in order (module doc). Runs on the current rayon pool.
    pub fn to_vertices(&self, tri: &[[u32; 3]], vertices: usize) -> Vec<f64> {
        let c = self.width / 3;
        let mut offsets = vec![0usize; vertices + 1];
        for &t in &self.ids {
            for v in tri[t as usize] {
                offsets[v as usize + 1] += 1;
            }
        }
        for v in 0..vertices {
            offsets[v + 1] += offsets[v];
        }
        // Corners `3 * entry + k`, listed per vertex in entry (so triangle) order.
        let mut corners = vec![0usize; offsets[vertices]];
        let mut cursor = offsets[..vertices].to_vec();
        for (e, &t) in self.ids.iter().enumerate() {
            for (k, v) in tri[t as usize].into_iter().enumerate() {
                corners[cursor[v as usize]] = 3 * e + k;
                cursor[v as usize] += 1;
            }
        }
        let mut out = vec![0.0f64; vertices * c];
        if c == 0 {
            return out;
        }
        out.par_chunks_mut(c).enumerate().with_min_len(1024).for_each(|(v, dst)| {
            for &corner in &corners[offsets[v]..offsets[v + 1]] {
                add(dst, &self.values[corner * c..][..c]);
            }
        });
        out
    }
}

#[inline(always)]
fn add(dst: &mut [f64], v: &[f64]) {
    for (d, v) in dst.iter_mut().zip(v) {
        *d += v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::threads;

    /// A pseudo-random image of triangle ids (runs of varied length, some empty) and per-pixel
    /// values with a wide dynamic range, so that a different order of additions changes bits.
    fn scene(height: usize, width: usize, triangles: u32) -> (Vec<i32>, Vec<f64>) {
        let mut state = 12345u64;
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            state >> 33
        };
        let mut ids = Vec::with_capacity(height * width);
        while ids.len() < height * width {
            let (len, t) = (next() % 9 + 1, (next() % (triangles as u64 + 1)) as i32 - 1);
            ids.extend(std::iter::repeat_n(t, len as usize));
        }
        ids.truncate(height * width);
        let values = (0..height * width).map(|_| (next() as f64 / 7.0).sin() * 10f64.powi((next() % 12) as i32 - 6)).collect();
        (ids, values)
    }

    fn scatter(ids: &[i32], values: &[f64], width: usize, tri: &[[u32; 3]], vertices: usize, threads: usize) -> (TriangleSums, Vec<f64>) {
        let pool = threads::pool(threads).unwrap();
        pool.install(|| {
            let sums = per_triangle(6, row_units(ids.len() / width), |_, rows: std::ops::Range<usize>, partial| {
                for p in rows.start * width..rows.end * width {
                    if ids[p] >= 0 {
                        let slot = partial.slot(ids[p] as u32);
                        for (k, s) in slot.iter_mut().enumerate() {
                            *s += values[p] * (k + 1) as f64;
                        }
                    }
                }
            });
            let per_vertex = sums.to_vertices(tri, vertices);
            (sums, per_vertex)
        })
    }

    /// Threads 1, 2 and 3 give the same bits; the sums equal a plain sequential f64 reference
    /// (pixel order) within rounding.
    #[test]
    fn sums_are_the_same_bits_for_any_thread_count_and_match_a_sequential_reference() {
        let (height, width, triangles, vertices) = (53, 37, 40u32, 30usize);
        let (ids, values) = scene(height, width, triangles);
        let tri: Vec<[u32; 3]> = (0..triangles).map(|t| [t % 30, (t * 7 + 1) % 30, (t * 13 + 2) % 30]).collect();
        let (sums, per_vertex) = scatter(&ids, &values, width, &tri, vertices, 1);
        for threads in [2, 3] {
            let (s, v) = scatter(&ids, &values, width, &tri, vertices, threads);
            assert_eq!(s.ids, sums.ids);
            assert!(s.values.iter().zip(&sums.values).all(|(a, b)| a.to_bits() == b.to_bits()), "{threads} threads");
            assert!(v.iter().zip(&per_vertex).all(|(a, b)| a.to_bits() == b.to_bits()), "{threads} threads");
        }
        let mut reference = vec![0.0f64; vertices * 2];
        let mut magnitude = vec![0.0f64; vertices * 2];
        for (p, &t) in ids.iter().enumerate() {
            if t >= 0 {
                for (k, &v) in tri[t as usize].iter().enumerate() {
                    for c in 0..2 {
                        let x = values[p] * (2 * k + c + 1) as f64;
                        reference[v as usize * 2 + c] += x;
                        magnitude[v as usize * 2 + c] += x.abs();
                    }
                }
            }
        }
        for i in 0..reference.len() {
            assert!((per_vertex[i] - reference[i]).abs() <= 1e-14 * magnitude[i], "{i}: {} vs {}", per_vertex[i], reference[i]);
        }
        let touched: Vec<u32> = (0..triangles).filter(|&t| ids.contains(&(t as i32))).collect();
        assert_eq!(sums.ids, touched);
    }
}
