//! `persp demo`: the built-in scene rendered twice, affine on the left and perspective-correct
//! on the right, labelled, so that one command shows what the project is about.

use std::path::PathBuf;

use anyhow::Result;
use glam::Vec3;
use persp_core::{Attributes, ClipMesh, InterpMode, RasterOptions, Resolution, interpolate, rasterize};

use crate::demo_scene::{self, CHANNELS};
use crate::label::{draw_text, text_width};
use crate::output::{Rgb8, write_png};

/// Render the built-in scene (checkerboard ground + objects), affine vs perspective-correct.
///
/// Example: `persp demo -o demo.png --size 640x400`
#[derive(clap::Args)]
pub struct Args {
    /// Output PNG.
    #[arg(short, long, default_value = "demo.png")]
    output: PathBuf,
    /// Size of each of the two panels, WIDTHxHEIGHT.
    #[arg(long, default_value = "640x400", value_parser = parse_size)]
    size: (usize, usize),
    /// Worker threads (default: PERSP_NUM_THREADS, else all cores).
    #[arg(long)]
    threads: Option<usize>,
}

/// Parses `WIDTHxHEIGHT`.
pub fn parse_size(s: &str) -> Result<(usize, usize), String> {
    let (w, h) = s.split_once('x').ok_or_else(|| format!("expected WIDTHxHEIGHT, like 640x400, got {s:?}"))?;
    let parse = |v: &str| v.trim().parse::<usize>().map_err(|_| format!("expected WIDTHxHEIGHT, got {s:?}"));
    Ok((parse(w)?, parse(h)?))
}

const LABEL_BAND: usize = 32;

pub fn run(args: Args) -> Result<()> {
    let (width, height) = args.size;
    let res = Resolution::new(height as i64, width as i64)?;
    let scene = demo_scene::build(width as f32 / height as f32);
    let mesh = ClipMesh::new(&scene.clip, &scene.tri)?;
    let opts = RasterOptions { threads: args.threads, ..Default::default() };
    let frags = rasterize(&mesh, res, &opts)?;
    let attr = Attributes::new(&scene.attr, CHANNELS)?;
    let mut figure = Rgb8::new(2 * width, height + LABEL_BAND, [24, 24, 28]);
    let panels = [(InterpMode::Affine, "affine (noperspective)"), (InterpMode::Perspective, "perspective-correct")];
    for (i, (mode, title)) in panels.into_iter().enumerate() {
        let values = interpolate(frags.view(), &scene.tri, attr, mode, args.threads)?;
        let panel = shade(&frags.tri_id, &values, width, height);
        figure.blit(&panel, i * width, LABEL_BAND);
        let scale = if width >= 480 { 2 } else { 1 };
        let x = i * width + (width.saturating_sub(text_width(title, scale))) / 2;
        draw_text(&mut figure, title, x, (LABEL_BAND - 8 * scale) / 2, scale, [235, 235, 235]);
    }
    write_png(&args.output, &figure)?;
    println!("wrote {} ({} x {})", args.output.display(), figure.width, figure.height);
    Ok(())
}

/// Sky where empty; a unit checkerboard from the interpolated world x and z on the ground; Lambert
/// shading with a fixed sun on the objects.
fn shade(tri_id: &[i32], values: &[f32], width: usize, height: usize) -> Rgb8 {
    let sun = Vec3::new(-0.4, 0.8, 0.45).normalize();
    let mut image = Rgb8::new(width, height, [0, 0, 0]);
    for row in 0..height {
        for col in 0..width {
            let p = row * width + col;
            let rgb = if tri_id[p] < 0 {
                let t = row as f32 / height as f32;
                Vec3::new(0.45, 0.62, 0.9).lerp(Vec3::new(0.85, 0.9, 0.97), t)
            } else {
                let v = &values[p * CHANNELS..][..CHANNELS];
                if v[9] > 0.5 {
                    let odd = (v[0].floor() + v[2].floor()).rem_euclid(2.0) > 0.5;
                    if odd { Vec3::splat(0.12) } else { Vec3::splat(0.92) }
                } else {
                    let n = Vec3::new(v[3], v[4], v[5]).normalize_or_zero();
                    Vec3::new(v[6], v[7], v[8]) * (0.25 + 0.75 * n.dot(sun).max(0.0))
                }
            };
            image.put(col, row, (rgb.clamp(Vec3::ZERO, Vec3::ONE) * 255.0 + 0.5).to_array().map(|c| c as u8));
        }
    }
    image
}
