//! # persp-core: clip-space triangles to an exact, deterministic G-buffer
//!
//! The pipeline flows one way; each stage is a module whose doc says what it takes and
//! guarantees (`docs/ARCHITECTURE.md` has the diagram, `docs/conventions.md` the conventions):
//!
//! 1. [`input`]: validate arrays once into [`ClipMesh`] and [`Resolution`].
//! 2. [`clip`]: near and far planes in homogeneous space (guard band for x and y).
//! 3. [`viewport`]: NDC to pixels; pixel centers at half-integers, row 0 on top.
//! 4. [`setup`]: snapped integer edges with the top-left rule ([`edge`], [`fixed`]), culling,
//!    bounding boxes, and f64 planes of `b_i / w` (the paper's eq. 12 and 16).
//! 5. [`binning`]: pieces listed per tile, in triangle order.
//! 6. [`raster`]: per tile, exact row spans and the depth test (tiles in parallel).
//! 7. [`resolve`]: per pixel, the winner's weights, `z/w` and `w` into [`Fragments`].
//! 8. [`interpolate`](mod@interpolate): attributes, perspective / affine / flat.
//!
//! [`pipeline`] is the only module that calls them in order. Built on them:
//! [`derivatives`] (analytic screen-space derivatives of interpolated attributes), [`texture`]
//! (mip-mapped, anisotropic sampling), [`lines`] (segments and points through the same tiles
//! and depth test). Cameras are not the core's business: it takes clip space (`persp_io::camera`
//! has the camera model).
//!
//! ```
//! use persp_core::*;
//! let pos = [[-1.0, -1.0, 0.0, 1.0], [1.0, -1.0, 0.0, 1.0], [0.0, 1.0, 0.0, 1.0]];
//! let tri = [[0u32, 1, 2]];
//! let frags = rasterize(&ClipMesh::new(&pos, &tri)?, Resolution::new(8, 8)?, &RasterOptions::default())?;
//! let covered = frags.tri_id.iter().filter(|&&t| t == 0).count();
//! assert!(covered > 20 && covered < 44);
//! # Ok::<(), persp_core::Error>(())
//! ```

mod alloc;
pub mod antialias;
pub mod bin_entry;
pub mod binning;
pub mod clip;
pub mod derivatives;
pub mod edge;
pub mod error;
pub mod fixed;
pub mod fragments;
pub mod gl_layout;
pub mod grad;
pub mod input;
pub mod interpolate;
pub mod limits;
pub mod lines;
pub mod pipeline;
pub mod raster;
pub mod resolve;
pub mod setup;
pub mod simd;
pub mod store;
pub mod texture;
pub mod threads;
pub mod viewport;

pub use derivatives::{Interpolated, interpolate_with_derivatives, interpolate_with_derivatives_into};
pub use error::{Error, ErrorKind, Result};
pub use fragments::{Fragments, FragmentsRef, GBufferMut, TriangleData};
pub use grad::{
    FragmentGrads, InterpolateGrads, InterpolatedGrads, PixelGrads, TextureGradients, UpstreamGrads, interpolate_backward,
    rasterize_backward, texture_backward,
};
pub use input::{ClipMesh, CullMode, Resolution, VertexIndex};
pub use interpolate::{Attributes, InterpMode, interpolate, interpolate_into, interpolate_rows_into};
pub use lines::{
    ClipSegments, LineOptions, PointOptions, draw_wireframe, mesh_edges, rasterize_lines, rasterize_lines_into, rasterize_lines_over,
    rasterize_points, rasterize_points_into, rasterize_points_over,
};
pub use pipeline::{RasterOptions, rasterize, rasterize_into};
pub use texture::{ColorSpace, Filter, Sampler, Texture, Wrap};
pub use threads::Execution;
