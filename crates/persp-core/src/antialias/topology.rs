//! The edge table of a triangle list, built once and reused across [`antialias`](super) calls.
//!
//! Every triangle contributes its three edges `(tri[t][k], tri[t][k + 1])` (indices mod 3). The
//! table lists each distinct undirected edge once, sorted by `(min, max)` vertex id, with the
//! triangles that have it in increasing triangle index, each with its opposite vertex. A sort on
//! unique keys is the only construction step, so the table is the same for every thread count and
//! every run (no hashing, no races).

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::input::{VertexIndex, validate_indices};
use crate::limits::MAX_VERTICES;

/// One triangle that has an edge, and its vertex that is not on the edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EdgeFace {
    pub tri: u32,
    pub opposite: u32,
}

/// The edge table: distinct edges, the faces of each, and each triangle's three edges.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Topology {
    /// Distinct edges as `[min, max]` vertex ids, sorted.
    edges: Vec<[u32; 2]>,
    /// `faces[first[e]..first[e + 1]]` are edge `e`'s faces, in increasing triangle index.
    first: Vec<u32>,
    faces: Vec<EdgeFace>,
    /// `tri_edges[t][k]` is the edge from corner `k` to corner `k + 1` of triangle `t`.
    tri_edges: Vec<[u32; 3]>,
}

impl Topology {
    /// The edge table of `tri` (indices must be non-negative and fit in `u32`; which vertex array
    /// they index is checked when the table is used).
    /// Built on the default pool ([`crate::threads::thread_count`] of `None`), as the call takes
    /// no thread count.
    pub fn new<I: VertexIndex>(tri: &[[I; 3]]) -> Result<Self> {
        crate::threads::pool(crate::threads::thread_count(None)?)?.install(|| Self::build(tri))
    }

    fn build<I: VertexIndex>(tri: &[[I; 3]]) -> Result<Self> {
        let tri = validate_indices("tri", "triangle", tri, MAX_VERTICES)?;
        // Keys (min, max, triangle, corner) are unique, so the unstable sort is deterministic.
        let mut keys: Vec<(u32, u32, u32, u8)> = Vec::with_capacity(tri.len() * 3);
        keys.par_extend(tri.par_iter().enumerate().flat_map_iter(|(t, c)| {
            (0..3u8).map(move |k| {
                let (a, b) = (c[k as usize], c[(k as usize + 1) % 3]);
                (a.min(b), a.max(b), t as u32, k)
            })
        }));
        keys.par_sort_unstable();
        let mut edges = Vec::new();
        let mut first = Vec::new();
        let mut faces = Vec::with_capacity(keys.len());
        let mut tri_edges = vec![[0u32; 3]; tri.len()];
        for (i, &(a, b, t, k)) in keys.iter().enumerate() {
            if i == 0 || (keys[i - 1].0, keys[i - 1].1) != (a, b) {
                first.push(faces.len() as u32);
                edges.push([a, b]);
            }
            tri_edges[t as usize][k as usize] = (edges.len() - 1) as u32;
            faces.push(EdgeFace { tri: t, opposite: tri[t as usize][(k as usize + 2) % 3] });
        }
        first.push(faces.len() as u32);
        Ok(Topology { edges, first, faces, tri_edges })
    }

    /// The number of triangles the table was built from.
    pub fn triangle_count(&self) -> usize {
        self.tri_edges.len()
    }

    /// The number of distinct edges.
    pub fn edge_count(&self) -> usize {
        self.edges.len()
    }

    /// The edge from corner `k` to corner `k + 1` of triangle `t`.
    pub fn edge_of(&self, t: u32, k: usize) -> usize {
        self.tri_edges[t as usize][k] as usize
    }

    /// Edge `e` as `[min, max]` vertex ids.
    pub fn edge(&self, e: usize) -> [u32; 2] {
        self.edges[e]
    }

    /// The triangles that have edge `e`, in increasing triangle index.
    pub fn faces(&self, e: usize) -> &[EdgeFace] {
        &self.faces[self.first[e] as usize..self.first[e + 1] as usize]
    }

    /// Checks that this is the table of `tri`: every triangle's three edges are the ones listed
    /// for it (which fixes each triangle's vertex set, hence every face and opposite vertex).
    pub fn check(&self, tri: &[[u32; 3]]) -> Result<()> {
        if tri.len() != self.triangle_count() {
            return Err(Error::Shape {
                arg: "topology",
                expected: format!("a Topology of the {} triangles of tri", tri.len()),
                got: format!("one of {} triangles", self.triangle_count()),
            });
        }
        let differs = |t: usize, c: &[u32; 3]| {
            (0..3).any(|k| {
                let (a, b) = (c[k], c[(k + 1) % 3]);
                self.edges[self.tri_edges[t][k] as usize] != [a.min(b), a.max(b)]
            })
        };
        match crate::threads::position_first(tri, differs) {
            None => Ok(()),
            Some(t) => Err(Error::argument("topology", format!("was not built from this tri (triangle {t} differs)"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_triangles_share_one_edge() {
        let topo = Topology::new(&[[0u32, 1, 2], [2, 1, 3]]).unwrap();
        assert_eq!(topo.edge_count(), 5);
        let shared = topo.edge_of(0, 1);
        assert_eq!(topo.edge(shared), [1, 2]);
        assert_eq!(topo.edge_of(1, 0), shared);
        assert_eq!(topo.faces(shared), &[EdgeFace { tri: 0, opposite: 0 }, EdgeFace { tri: 1, opposite: 3 }]);
        assert_eq!(topo.faces(topo.edge_of(1, 2)), &[EdgeFace { tri: 1, opposite: 1 }]);
        let edges: Vec<_> = (0..topo.edge_count()).map(|e| topo.edge(e)).collect();
        assert_eq!(edges, vec![[0, 1], [0, 2], [1, 2], [1, 3], [2, 3]]);
        assert!(topo.check(&[[0, 1, 2], [2, 1, 3]]).is_ok());
        assert!(topo.check(&[[0, 1, 2], [2, 1, 4]]).is_err());
        assert!(topo.check(&[[0, 1, 2]]).is_err());
    }

    #[test]
    fn negative_indices_are_refused() {
        let err = Topology::new(&[[0i64, -1, 2]]).unwrap_err();
        assert!(err.to_string().contains("triangle 0"), "{err}");
    }
}
