//! `persp compare`: the built-in checkerboard plane textured with affine and with
//! perspective-correct texture coordinates, side by side, and a heatmap of how far apart the two
//! coordinates are, so the cost of skipping the perspective divide is visible and measured.
//!
//! Both images are textured the same way (mip-mapped, level of detail from each mode's own
//! analytic derivatives); only the interpolation differs. The error is `|uv_affine -
//! uv_perspective|` in texture coordinates (one unit: one texture tile of 2 x 2 checker cells),
//! over the pixels the plane covers; the perspective-correct coordinates are exact to float32.

use std::path::PathBuf;

use anyhow::{Result, bail};
use persp_core::texture::{ColorSpace, Filter, Sampler, Texture, linear_to_srgb, sample};
use persp_core::{Attributes, ClipMesh, InterpMode, RasterOptions, Resolution, interpolate_with_derivatives, rasterize};

use crate::demo::parse_size;
use crate::demo_scene::{self, CHANNELS};
use crate::label::{draw_text, text_width};
use crate::output::{Rgb8, write_png};

/// Render a scene with affine and perspective-correct texture coordinates and map the difference.
///
/// Examples: `persp compare -o compare.png --size 480x300`, `persp compare textured.obj -o compare.png`
#[derive(clap::Args)]
pub struct Args {
    /// The scene: "plane", the checkerboard ground plane of `persp demo`, or a mesh file with
    /// texture coordinates (OBJ, PLY, glTF/GLB), framed as `persp render` frames it and textured
    /// with its first material's texture (the checker where it has none).
    #[arg(default_value = "plane")]
    scene: String,
    /// Output PNG.
    #[arg(short, long, default_value = "compare.png")]
    output: PathBuf,
    /// Size of each of the three panels, WIDTHxHEIGHT.
    #[arg(long, default_value = "480x300", value_parser = parse_size)]
    size: (usize, usize),
    /// Texture filter: nearest, bilinear, trilinear or anisotropic.
    #[arg(long, default_value = "anisotropic")]
    filter: String,
    /// Worker threads (default: PERSP_NUM_THREADS, else all cores).
    #[arg(long)]
    threads: Option<usize>,
}

const TITLE_BAND: usize = 32;
const FOOTER_BAND: usize = 36;
const BAR_COLUMN: usize = 120;
const BACKGROUND: [u8; 3] = [24, 24, 28];
const SKY: [u8; 3] = [150, 180, 220];
const NOT_ON_PLANE: [u8; 3] = [60, 60, 66];
/// Channels of the demo scene's vertex attributes used here (see `demo_scene::CHANNELS`).
const WORLD_X: usize = 0;
const WORLD_Z: usize = 2;
const CHECKER_FLAG: usize = 9;
/// Checker cells per texture tile side, and texels per cell.
const CELLS: usize = 2;
const TEXELS_PER_CELL: usize = 64;

pub fn run(args: Args) -> Result<()> {
    let filter = args.filter.parse::<Filter>()?;
    let (width, height) = args.size;
    let res = Resolution::new(height as i64, width as i64)?;
    let Scene { clip, tri, uv, tex } =
        if args.scene == "plane" { plane(width as f32 / height as f32)? } else { mesh_file(&args.scene, res)? };
    let frags = rasterize(&ClipMesh::new(&clip, &tri)?, res, &RasterOptions { threads: args.threads, ..Default::default() })?;
    let sampler = Sampler { filter, ..Default::default() };
    let mut figure = Rgb8::new(3 * width + BAR_COLUMN, TITLE_BAND + height + FOOTER_BAND, BACKGROUND);
    let mut coords = Vec::new();
    for (i, mode) in [InterpMode::Affine, InterpMode::Perspective].into_iter().enumerate() {
        let out = interpolate_with_derivatives(frags.view(), &tri, Attributes::new(&uv, 2)?, mode, args.threads)?;
        let [uv, dx, dy] = [&out.values, &out.d_dx, &out.d_dy].map(|v| pairs(v));
        let rgb = sample(&tex, uv, Some((dx, dy)), &sampler, args.threads)?;
        let mut panel = Rgb8::new(width, height, SKY);
        for (p, texel) in rgb.chunks_exact(tex.channels()).enumerate() {
            if frags.tri_id[p] >= 0 {
                panel.data[p] = srgb8(&texel[..3]);
            }
        }
        figure.blit(&panel, i * width, TITLE_BAND);
        coords.push(out.values);
    }
    let errors: Vec<Option<f64>> = (0..res.pixels())
        .map(|p| {
            (frags.tri_id[p] >= 0).then(|| {
                let d = |k: usize| (coords[0][2 * p + k] - coords[1][2 * p + k]) as f64;
                d(0).hypot(d(1))
            })
        })
        .collect();
    let on_plane: Vec<f64> = errors.iter().flatten().copied().collect();
    if on_plane.is_empty() {
        bail!("the plane covers no pixel at {width}x{height}");
    }
    let max = on_plane.iter().copied().fold(0.0, f64::max);
    let mean = on_plane.iter().sum::<f64>() / on_plane.len() as f64;
    let scale = LinearScale { max };
    let mut heat = Rgb8::new(width, height, NOT_ON_PLANE);
    for (p, e) in errors.iter().enumerate() {
        if let Some(e) = e {
            heat.data[p] = inferno(scale.position(*e));
        }
    }
    figure.blit(&heat, 2 * width, TITLE_BAND);
    let text_scale = if width >= 400 { 2 } else { 1 };
    let titles = ["affine (noperspective)", "perspective-correct", "|uv affine - uv perspective|"];
    for (i, title) in titles.iter().enumerate() {
        let x = i * width + width.saturating_sub(text_width(title, text_scale)) / 2;
        draw_text(&mut figure, title, x, (TITLE_BAND - 8 * text_scale) / 2, text_scale, [235, 235, 235]);
    }
    draw_color_bar(&mut figure, &scale, 3 * width + 12, TITLE_BAND, height, text_scale);
    draw_text(&mut figure, "uv", 3 * width + 12, (TITLE_BAND - 8 * text_scale) / 2, text_scale, [235, 235, 235]);
    let summary = format!("affine uv error: max {max:.3}, mean {mean:.3} (texture coordinates, {} px)", on_plane.len());
    let footer_scale = if text_width(&summary, 2) + 16 <= figure.width { 2 } else { 1 };
    draw_text(&mut figure, &summary, 8, TITLE_BAND + height + (FOOTER_BAND - 8 * footer_scale) / 2, footer_scale, [235, 235, 235]);
    write_png(&args.output, &figure)?;
    println!("{summary}");
    println!("wrote {} ({} x {})", args.output.display(), figure.width, figure.height);
    Ok(())
}

/// What `compare` renders: clip-space vertices, triangles, uv (glTF convention, 2 a vertex) and
/// the texture.
struct Scene {
    clip: Vec<[f32; 4]>,
    tri: Vec<[u32; 3]>,
    uv: Vec<f32>,
    tex: Texture,
}

/// The ground plane of `persp demo`, with its x and z as texture coordinates.
fn plane(aspect: f32) -> Result<Scene> {
    let scene = demo_scene::build(aspect);
    // The ground plane alone: the triangles whose vertices carry the checker flag.
    let tri = scene.tri.iter().copied().filter(|t| scene.attr[t[0] as usize * CHANNELS + CHECKER_FLAG] > 0.5).collect();
    // Texture coordinates: ground x and z, one texture tile per 2 x 2 unit cells (as `persp demo`).
    let uv = scene.attr.chunks_exact(CHANNELS).flat_map(|a| [a[WORLD_X] / CELLS as f32, a[WORLD_Z] / CELLS as f32]).collect();
    Ok(Scene { clip: scene.clip, tri, uv, tex: checker_texture()? })
}

/// A mesh file with uvs, framed from the front as `persp render` does by default.
fn mesh_file(path: &str, res: Resolution) -> Result<Scene> {
    let aspect = res.width() as f64 / res.height() as f64;
    let loaded = persp_io::load_mesh(path)?;
    for w in &loaded.warnings {
        eprintln!("persp: warning: {w}");
    }
    let mesh = loaded.mesh;
    let Some(mesh_uv) = mesh.uvs() else { bail!("{path}: the mesh has no texture coordinates to compare") };
    let camera = persp_io::views::framed(&mesh, None, false, persp_io::views::DEFAULT_FOV, aspect)?;
    let clip = camera.project(mesh.positions(), Some(res))?;
    let tex = match mesh.materials().iter().find_map(|m| m.texture.as_ref()) {
        Some(t) => Texture::from_u8(t.texels.as_flattened(), t.width as usize, t.height as usize, 4, ColorSpace::Srgb)?,
        None => checker_texture()?,
    };
    Ok(Scene { clip, tri: mesh.triangles().to_vec(), uv: mesh_uv.as_flattened().to_vec(), tex })
}

/// `[u, v]` pairs of an interleaved 2-channel buffer.
fn pairs(v: &[f32]) -> &[[f32; 2]] {
    v.as_chunks::<2>().0
}

/// Linear RGB to 8-bit sRGB.
fn srgb8(rgb: &[f32]) -> [u8; 3] {
    [0, 1, 2].map(|k| (linear_to_srgb(rgb[k]) * 255.0 + 0.5) as u8)
}

/// A 2 x 2-cell checker tile in sRGB, 64 texels a cell (the cell edges fall on texel edges).
fn checker_texture() -> Result<Texture> {
    let side = CELLS * TEXELS_PER_CELL;
    let (light, dark) = ([236u8, 232, 220], [38u8, 52, 74]);
    let texels: Vec<u8> = (0..side * side)
        .flat_map(|i| {
            let (row, col) = (i / side, i % side);
            if (row / TEXELS_PER_CELL + col / TEXELS_PER_CELL).is_multiple_of(2) { light } else { dark }
        })
        .collect();
    Ok(Texture::from_u8(&texels, side, side, 3, ColorSpace::Srgb)?)
}

/// A linear scale over `[0, max]` mapped to `[0, 1]`, with round tick values.
struct LinearScale {
    max: f64,
}

impl LinearScale {
    fn position(&self, e: f64) -> f64 {
        if self.max > 0.0 { (e / self.max).clamp(0.0, 1.0) } else { 0.0 }
    }

    /// Four to seven ticks at multiples of 1, 2 or 5 times a power of ten, and their label precision.
    fn ticks(&self) -> (Vec<f64>, usize) {
        if self.max <= 0.0 {
            return (vec![0.0], 0);
        }
        let raw = self.max / 5.0;
        let power = 10f64.powf(raw.log10().floor());
        let step = [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * power).find(|&s| s >= 0.75 * raw).unwrap_or(10.0 * power);
        let decimals = (-step.log10().floor()).max(0.0) as usize;
        let count = (self.max / step + 1e-9).floor() as usize;
        ((0..=count).map(|i| i as f64 * step).collect(), decimals)
    }
}

/// A vertical color bar, bright at the top, with labelled ticks.
fn draw_color_bar(figure: &mut Rgb8, scale: &LinearScale, x: usize, y: usize, height: usize, text_scale: usize) {
    const BAR_WIDTH: usize = 16;
    for row in 0..height {
        let t = 1.0 - row as f64 / (height - 1).max(1) as f64;
        for col in 0..BAR_WIDTH {
            figure.put(x + col, y + row, inferno(t));
        }
    }
    let (ticks, decimals) = scale.ticks();
    for value in ticks {
        let row = y + ((1.0 - scale.position(value)) * (height - 1) as f64).round() as usize;
        for col in 0..6 {
            figure.put(x + BAR_WIDTH + col, row, [235, 235, 235]);
        }
        let label = format!("{value:.decimals$}");
        let ty = row.saturating_sub(4 * text_scale).clamp(y, y + height - 8 * text_scale);
        draw_text(figure, &label, x + BAR_WIDTH + 10, ty, text_scale, [235, 235, 235]);
    }
}

/// The "inferno" color map (perceptually uniform, dark to bright), sampled at nine points.
fn inferno(t: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 9] = [
        [0.0, 0.0, 4.0],
        [31.0, 12.0, 72.0],
        [85.0, 15.0, 109.0],
        [136.0, 34.0, 106.0],
        [186.0, 54.0, 85.0],
        [227.0, 89.0, 51.0],
        [249.0, 140.0, 10.0],
        [249.0, 201.0, 50.0],
        [252.0, 255.0, 164.0],
    ];
    let x = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    [0, 1, 2].map(|k| (STOPS[i][k] * (1.0 - f) + STOPS[i + 1][k] * f).round() as u8)
}
