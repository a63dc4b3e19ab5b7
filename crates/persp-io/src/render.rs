//! A mesh and a camera to a shaded image and its G-buffer: project, rasterize, interpolate,
//! shade, composite over the background. What the CLI and the Python `persp.render` call.

use persp_core::{
    Attributes, ClipMesh, CullMode, Fragments, FragmentsRef, GBufferMut, InterpMode, RasterOptions, Resolution, TriangleData,
    antialias::{Silhouettes, Topology, antialias_in_place},
    gl_layout::RowOrder,
    interpolate, interpolate_into,
    lines::{LineOptions, draw_wireframe},
    rasterize, rasterize_into,
};

use crate::array::{Array, ArrayData};
use crate::buffers::{self, Buffers, NoPool};
use crate::camera::Camera;
use crate::error::{IoError, Result};
use crate::mesh::Mesh;
use crate::par;
use crate::prepared::Derived;
use crate::shade::legend::Canvas;
use crate::shade::sample::Filter;
use crate::shade::{self, Colormap, Shade, Surface, Textures};

pub mod outputs;
pub use outputs::Outputs;

/// What is behind the mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Background {
    /// An opaque color (the image is RGB, or gray for gray depth).
    Color([f32; 3]),
    /// Nothing: the image gets an alpha channel (RGBA, or gray + alpha).
    Transparent,
}

impl Default for Background {
    fn default() -> Self {
        Background::Color([1.0; 3])
    }
}

impl std::str::FromStr for Background {
    type Err = IoError;
    /// `white`, `black`, `transparent`, `#rrggbb`, or `r,g,b` in `0..=1`.
    ///
    /// ```
    /// use persp_io::Background;
    /// assert_eq!("#ff8000".parse::<Background>().unwrap(), Background::Color([1.0, 128.0 / 255.0, 0.0]));
    /// assert_eq!("0,0.5,1".parse::<Background>().unwrap(), Background::Color([0.0, 0.5, 1.0]));
    /// assert!("purple".parse::<Background>().is_err());
    /// ```
    fn from_str(s: &str) -> Result<Self> {
        let bad = || IoError::argument("background", format!("expected white, black, transparent, #rrggbb or r,g,b (0 to 1), got {s:?}"));
        match s {
            "white" => return Ok(Background::Color([1.0; 3])),
            "black" => return Ok(Background::Color([0.0; 3])),
            "transparent" | "none" => return Ok(Background::Transparent),
            _ => {}
        }
        if let Some(hex) = s.strip_prefix('#') {
            let v = u32::from_str_radix(hex, 16).map_err(|_| bad())?;
            if hex.len() != 6 {
                return Err(bad());
            }
            return Ok(Background::Color([(v >> 16) as f32 / 255.0, ((v >> 8) & 255) as f32 / 255.0, (v & 255) as f32 / 255.0]));
        }
        let parts: Vec<f32> = s.split(',').map(|p| p.trim().parse::<f32>()).collect::<std::result::Result<_, _>>().map_err(|_| bad())?;
        match parts[..] {
            [r, g, b] if parts.iter().all(|c| (0.0..=1.0).contains(c)) => Ok(Background::Color([r, g, b])),
            _ => Err(bad()),
        }
    }
}

/// Options of [`render`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    pub shade: Shade,
    pub filter: Filter,
    pub colormap: Colormap,
    /// Draw the depth range legend into `depth` images.
    pub legend: bool,
    pub cull: CullMode,
    pub background: Background,
    pub threads: Option<usize>,
    /// Draw the mesh's edges over the image in this RGB color (`persp_core::lines::draw_wireframe`:
    /// depth-tested against the surface with a per-triangle slope bias, so edges on the visible
    /// surface show and edges behind it stay hidden).
    pub wireframe: Option<[f32; 3]>,
    /// Antialias the image's silhouette edges (`persp_core::antialias`; on by default, since an
    /// image is for looking at). The G-buffer arrays are never antialiased.
    pub antialias: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            shade: Shade::default(),
            filter: Filter::default(),
            colormap: Colormap::default(),
            legend: false,
            cull: CullMode::default(),
            background: Background::default(),
            threads: None,
            wireframe: None,
            antialias: true,
        }
    }
}

/// A shaded image and the G-buffer behind it.
#[derive(Debug, Clone)]
pub struct Rendered {
    /// `(H, W, C)` f32 in `0..=1`: RGB, RGBA (transparent background), or for gray depth one
    /// channel (two with alpha).
    pub image: Array,
    /// The arrays asked for ([`Outputs`]; [`render`] asks for all), in [`outputs::NAMES`]'
    /// order: `tri_id` `(H, W)` i32 (-1 empty), `bary` `(H, W, 3)`, `depth` (NDC z/w, +inf
    /// empty), `w`, `view_depth` (distance along the view axis, 0 empty), `position` and
    /// `normal` (world, `(H, W, 3)`), `uv` `(H, W, 2)` if the mesh has uvs, and `image`; all f32
    /// but `tri_id`.
    pub gbuffer: Vec<Array>,
    /// Nearest and farthest view depth over covered pixels (`None`: nothing covered, or a render
    /// that computed no view depth: neither asked for `view_depth` nor shaded `depth`).
    pub depth_range: Option<(f32, f32)>,
}

/// Renders `mesh` seen by `camera` at `res`.
///
/// ```
/// use persp_io::{Mesh, MeshData, RenderOptions, render};
/// use persp_io::{Camera, Projection, glam::DVec3};
/// use persp_core::Resolution;
/// let mesh = Mesh::new(MeshData {
///     positions: vec![[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]],
///     triangles: vec![[0, 1, 2]],
///     ..Default::default()
/// }).unwrap();
/// let cam = Camera::look_at(DVec3::new(0.0, 0.0, 3.0), DVec3::ZERO, DVec3::Y,
///                           Projection::perspective(60.0, 0.1, 10.0).unwrap()).unwrap();
/// let out = render(&mesh, &cam, Resolution::new(32, 32).unwrap(), &RenderOptions::default()).unwrap();
/// assert_eq!(out.image.shape(), &[32, 32, 3]);
/// ```
///
/// Each call rebuilds what a [`Prepared`](crate::Prepared) mesh keeps (the textures' mip chains
/// above all): render a mesh from many cameras through one.
pub fn render(mesh: &Mesh, camera: &Camera, res: Resolution, opts: &RenderOptions) -> Result<Rendered> {
    draw(mesh, &Derived::new(mesh), camera, res, opts, Outputs::ALL, &NoPool)
}

/// A rasterized G-buffer, its planes flat (`bary` 3 values a pixel).
struct Planes {
    res: Resolution,
    tri_id: Vec<i32>,
    bary: Vec<f32>,
    depth: Vec<f32>,
    w: Vec<f32>,
    triangles: TriangleData,
}

impl Planes {
    /// `mesh` rasterized into planes from `pool` where it has all four (already faulted in,
    /// written as `out=` is), else into new ones.
    fn rasterize(mesh: &ClipMesh, res: Resolution, opts: &RasterOptions, pool: &dyn Buffers) -> Result<Planes> {
        let n = res.pixels();
        match (pool.take_i32(n), pool.take_f32(3 * n), pool.take_f32(n), pool.take_f32(n)) {
            (Some(tri_id), Some(bary), Some(depth), Some(w)) => {
                let mut p = Planes { res, tri_id, bary, depth, w, triangles: TriangleData::empty(res) };
                let out = GBufferMut { tri_id: &mut p.tri_id, bary: p.bary.as_chunks_mut::<3>().0, depth: &mut p.depth, w: &mut p.w };
                rasterize_into(mesh, res, opts, out, &mut p.triangles)?;
                Ok(p)
            }
            (tri_id, bary, depth, w) => {
                tri_id.into_iter().for_each(|v| pool.give_i32(v));
                [bary, depth, w].into_iter().flatten().for_each(|v| pool.give_f32(v));
                let f = rasterize(mesh, res, opts)?;
                Ok(Planes { res, tri_id: f.tri_id, bary: f.bary.into_flattened(), depth: f.depth, w: f.w, triangles: f.triangles })
            }
        }
    }

    fn view(&self) -> FragmentsRef<'_> {
        FragmentsRef { res: self.res, tri_id: &self.tri_id, bary: self.bary.as_chunks::<3>().0, triangles: &self.triangles }
    }
}

/// [`render`] with the derived parts of `mesh` taken from (and kept in) `derived`, computing the
/// arrays `outputs` asks for and those the shade reads, in buffers from `pool` where it has them
/// (every intermediate goes back to it).
pub(crate) fn draw(
    mesh: &Mesh,
    derived: &Derived,
    camera: &Camera,
    res: Resolution,
    opts: &RenderOptions,
    outputs: Outputs,
    pool: &dyn Buffers,
) -> Result<Rendered> {
    shade::check(opts.shade, mesh)?;
    let clip = camera.project_named("mesh.positions", mesh.positions(), Some(res))?;
    let tri = mesh.triangles();
    let raster = RasterOptions { cull: opts.cull, threads: opts.threads, ..RasterOptions::default() };
    let clip_mesh = ClipMesh::new(&clip, tri)?;
    let planes = Planes::rasterize(&clip_mesh, res, &raster, pool)?;
    let frags = planes.view();
    let n = res.pixels();
    // Into a recycled buffer where the pool has one (every value written), else a new one.
    let interp = |values: &[f32], channels: usize| -> Result<Vec<f32>> {
        let attr = Attributes::new(values, channels)?;
        Ok(match pool.take_f32(n * channels) {
            Some(mut out) => {
                interpolate_into(frags, tri, attr, InterpMode::Perspective, opts.threads, &mut out)?;
                out
            }
            None => interpolate(frags, tri, attr, InterpMode::Perspective, opts.threads)?,
        })
    };
    // Shading blends the per-vertex values it reads at each pixel itself: these images are
    // computed only when asked for.
    let position = outputs.contains("position").then(|| interp(mesh.positions().as_flattened(), 3)).transpose()?;
    let normal = outputs.contains("normal").then(|| shading_normals(mesh, derived, &frags, opts, pool, &interp)).transpose()?;
    let uv = match mesh.uvs() {
        Some(u) if outputs.contains("uv") => Some(interp(u.as_flattened(), 2)?),
        _ => None,
    };
    let face_normals = if mesh.normals().is_none() && shade::needs_normal(opts.shade) { derived.face_normals(mesh) } else { &[] };
    let surface = Surface { frags, mesh, face_normals };
    // Only the lit shades read texels: the others skip sampling (and the mip chains).
    let textures = match mesh.uvs() {
        Some(uv) if shade::reads_texels(opts.shade) => Some(Textures {
            per_material: (0..mesh.materials().len()).map(|k| derived.texture(mesh, k)).collect::<Result<_>>()?,
            uv,
            filter: opts.filter,
        }),
        _ => None,
    };
    let shows_depth = opts.shade == Shade::Depth || outputs.contains("view_depth");
    let (view_depth, depth_range) = if shows_depth {
        let mut d = buffers::f32s(pool, "view_depth", n)?;
        let range = shade::view_depth(&surface, camera, opts.threads, &mut d)?;
        (Some(d), range)
    } else {
        (None, None)
    };
    let (h, w) = (res.height(), res.width());
    let mut rgba = match &view_depth {
        Some(d) if opts.shade == Shade::Depth => {
            let mut out = buffers::f32s(pool, "image", n * shade::depth_channels(opts.colormap))?;
            shade::depth_image(&planes.tri_id, d, depth_range, opts.colormap, opts.threads, &mut out)?;
            out
        }
        _ => {
            let mut out = buffers::f32s(pool, "image", 4 * n)?;
            shade::shade(&surface, camera, opts.shade, textures.as_ref(), opts.threads, pool, &mut out)?;
            out
        }
    };
    if opts.shade == Shade::Depth
        && opts.colormap == Colormap::Viridis
        && opts.legend
        && let Some((near, far)) = depth_range
    {
        Canvas { rgba: &mut rgba, width: w, height: h }.depth_legend(near, far, shade::color::viridis);
    }
    // Antialiased, the image is premultiplied until it is composited.
    let mut premultiplied = false;
    if opts.antialias {
        antialias_premultiplied(&frags, &planes.depth, &clip, tri, derived.topology(mesh)?, &mut rgba, opts.threads)?;
        premultiplied = true;
    }
    if let Some(color) = opts.wireframe {
        if premultiplied {
            unpremultiply(&mut rgba, res.pixels(), opts.threads)?;
            premultiplied = false;
        }
        let mut wire = Fragments {
            res,
            tri_id: planes.tri_id.clone(),
            bary: frags.bary.to_vec(),
            depth: planes.depth.clone(),
            w: planes.w.clone(),
            triangles: planes.triangles.clone(),
        };
        let (out, prims) = wire.split_mut();
        let lines = LineOptions { threads: opts.threads, ..LineOptions::default() };
        draw_wireframe(&clip_mesh, res, &lines, out, prims)?;
        let triangles = tri.len() as i32;
        for (px, &id) in rgba.chunks_exact_mut(4).zip(&wire.tri_id) {
            if id >= triangles {
                px.copy_from_slice(&[color[0], color[1], color[2], 1.0]);
            }
        }
    }
    let image = composite(rgba, premultiplied, h, w, opts.background, opts.threads, pool)?;
    // The planes asked for move into the arrays (no copies); the others go back to the pool.
    let mut gbuffer = Vec::new();
    let mut f32s = |name: &'static str, c: usize, v: Option<Vec<f32>>| -> Result<()> {
        match v {
            Some(v) if outputs.contains(name) => {
                gbuffer.push(Array::new(name, if c == 1 { vec![h, w] } else { vec![h, w, c] }, ArrayData::F32(v))?);
            }
            Some(v) => pool.give_f32(v),
            None => {}
        }
        Ok(())
    };
    let Planes { tri_id, bary, depth, w: clip_w, .. } = planes;
    let tri_id = if outputs.contains("tri_id") {
        Some(Array::new("tri_id", vec![h, w], ArrayData::I32(tri_id))?)
    } else {
        pool.give_i32(tri_id);
        None
    };
    f32s("bary", 3, Some(bary))?;
    f32s("depth", 1, Some(depth))?;
    f32s("w", 1, Some(clip_w))?;
    f32s("view_depth", 1, view_depth)?;
    f32s("position", 3, position)?;
    f32s("normal", 3, normal)?;
    f32s("uv", 2, uv)?;
    gbuffer.splice(0..0, tri_id);
    if outputs.contains("image") {
        gbuffer.push(image.clone());
    }
    Ok(Rendered { image, gbuffer, depth_range })
}
/// Per-vertex values (`values`, `channels` a vertex) interpolated at every pixel.
type Interpolator<'a> = dyn Fn(&[f32], usize) -> Result<Vec<f32>> + 'a;

/// The unit shading normal of every pixel: the interpolated vertex normals where the mesh has
/// them, else the face normals.
fn shading_normals(
    mesh: &Mesh,
    derived: &Derived,
    frags: &FragmentsRef,
    opts: &RenderOptions,
    pool: &dyn Buffers,
    interp: &Interpolator,
) -> Result<Vec<f32>> {
    match mesh.normals() {
        Some(n) => {
            let mut v = interp(n.as_flattened(), 3)?;
            par::pixels(opts.threads, &mut v, 3, |_, chunk| chunk.chunks_exact_mut(3).for_each(shade::normalize))?;
            Ok(v)
        }
        None => {
            let faces = derived.face_normals(mesh);
            let mut v = buffers::f32s(pool, "normal", 3 * frags.res.pixels())?;
            par::pixels(opts.threads, &mut v, 3, |first, chunk| {
                for (i, px) in chunk.chunks_exact_mut(3).enumerate() {
                    let t = frags.tri_id[first + i];
                    px.copy_from_slice(if t < 0 { &[0.0; 3] } else { &faces[t as usize] });
                }
            })?;
            Ok(v)
        }
    }
}

/// `pixels` (straight alpha, the last channel coverage) antialiased at silhouettes in place, in
/// premultiplied form, where a mix of a covered and an empty pixel is the mix of their colours
/// weighted by coverage. The shaded image is opaque where covered and zero elsewhere (`shade`,
/// `depth_image` and the legend write whole pixels of alpha 1, or 0), so it is its own
/// premultiplied form.
fn antialias_premultiplied(
    frags: &FragmentsRef,
    depth: &[f32],
    clip: &[[f32; 4]],
    tri: &[[u32; 3]],
    topology: &Topology,
    pixels: &mut [f32],
    threads: Option<usize>,
) -> Result<()> {
    let c = pixels.len() / frags.res.pixels();
    let input = Silhouettes { frags: *frags, depth, pos: clip, tri, topology: Some(topology), image_rows: RowOrder::TopDown };
    Ok(antialias_in_place(input, pixels, c, threads)?)
}

/// A premultiplied pixel (its last value the coverage) made straight, in place.
#[inline]
fn make_straight(px: &mut [f32]) {
    let (color, a) = px.split_at_mut(px.len() - 1);
    if a[0] > 0.0 {
        let inv = 1.0 / a[0];
        color.iter_mut().for_each(|v| *v = (*v * inv).min(1.0));
    }
}

/// Premultiplied pixels (`pixels` of them, the last channel coverage) made straight, in place.
fn unpremultiply(values: &mut [f32], pixels: usize, threads: Option<usize>) -> Result<()> {
    let c = values.len() / pixels;
    par::pixels(threads, values, c, |_, chunk| chunk.chunks_exact_mut(c).for_each(make_straight))
}

/// Puts pixels (4 or 2 channels, the last being coverage; straight alpha, or premultiplied if
/// `premultiplied`) over the background, into a buffer from `pool` (which takes `pixels` back);
/// with a transparent background they are returned straight.
fn composite(
    mut pixels: Vec<f32>,
    premultiplied: bool,
    h: usize,
    w: usize,
    bg: Background,
    threads: Option<usize>,
    pool: &dyn Buffers,
) -> Result<Array> {
    let c = pixels.len() / (h * w);
    match bg {
        Background::Transparent => {
            if premultiplied {
                unpremultiply(&mut pixels, h * w, threads)?;
            }
            Array::new("image", vec![h, w, c], ArrayData::F32(pixels))
        }
        Background::Color(rgb) => {
            let mut out = buffers::f32s(pool, "image", h * w * (c - 1))?;
            if c == 4 {
                over::<4>(&pixels, premultiplied, &rgb, threads, &mut out)?;
            } else {
                over::<2>(&pixels, premultiplied, &[(rgb[0] + rgb[1] + rgb[2]) / 3.0], threads, &mut out)?;
            }
            pool.give_f32(pixels);
            let shape = if c == 4 { vec![h, w, 3] } else { vec![h, w] };
            Array::new("image", shape, ArrayData::F32(out))
        }
    }
}

/// `pixels` (`C` values a pixel, the last coverage) over the background colour `bg` into `out`
/// (`C - 1` values a pixel): `v a + bg (1 - a)` of the straight values.
fn over<const C: usize>(pixels: &[f32], premultiplied: bool, bg: &[f32], threads: Option<usize>, out: &mut [f32]) -> Result<()> {
    par::pixels(threads, out, C - 1, |first, chunk| {
        for (px, src) in chunk.chunks_exact_mut(C - 1).zip(pixels[first * C..].chunks_exact(C)) {
            let mut src: [f32; C] = src.try_into().expect("C values");
            if premultiplied {
                make_straight(&mut src);
            }
            let a = src[C - 1];
            for k in 0..C - 1 {
                px[k] = src[k] * a + bg[k] * (1.0 - a);
            }
        }
    })
}
