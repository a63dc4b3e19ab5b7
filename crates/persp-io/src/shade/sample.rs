//! Texture lookups, nearest or bilinear, with repeat wrapping (until the texture issue brings
//! mipmaps). `uv` has its origin at the bottom-left; texel `(i, j)` (column, row from the top)
//! covers `u` in `[i, i + 1] / width` and `v` in `[1 - (j + 1) / height, 1 - j / height]`.

use crate::mesh::Texture;

/// How a texture is read between texel centers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Filter {
    Nearest,
    #[default]
    Bilinear,
}

impl std::str::FromStr for Filter {
    type Err = crate::IoError;
    fn from_str(s: &str) -> crate::Result<Self> {
        match s {
            "nearest" => Ok(Filter::Nearest),
            "bilinear" => Ok(Filter::Bilinear),
            _ => Err(crate::IoError::argument(
                "filter",
                format!("expected \"nearest\" or \"bilinear\", got {s:?}"),
            )),
        }
    }
}

/// The texture's RGBA at `uv`, in `0..=1`.
pub fn sample(tex: &Texture, uv: [f32; 2], filter: Filter) -> [f32; 4] {
    let (w, h) = (tex.width as i64, tex.height as i64);
    let x = uv[0] as f64 * w as f64;
    let y = (1.0 - uv[1] as f64) * h as f64;
    let texel = |i: i64, j: i64| {
        tex.texels[(j.rem_euclid(h) * w + i.rem_euclid(w)) as usize].map(|c| c as f32 / 255.0)
    };
    match filter {
        Filter::Nearest => texel(x.floor() as i64, y.floor() as i64),
        Filter::Bilinear => {
            // Texel centers sit at half-integers.
            let (x, y) = (x - 0.5, y - 0.5);
            let (i, j) = (x.floor() as i64, y.floor() as i64);
            let (fx, fy) = ((x - i as f64) as f32, (y - j as f64) as f32);
            let (a, b, c, d) = (
                texel(i, j),
                texel(i + 1, j),
                texel(i, j + 1),
                texel(i + 1, j + 1),
            );
            std::array::from_fn(|k| {
                (a[k] * (1.0 - fx) + b[k] * fx) * (1.0 - fy) + (c[k] * (1.0 - fx) + d[k] * fx) * fy
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 2 x 2: top row red, green; bottom row blue, white.
    fn tex() -> Texture {
        Texture {
            width: 2,
            height: 2,
            texels: vec![
                [255, 0, 0, 255],
                [0, 255, 0, 255],
                [0, 0, 255, 255],
                [255, 255, 255, 255],
            ],
        }
    }

    #[test]
    fn nearest_reads_the_texel_under_uv() {
        let t = tex();
        assert_eq!(
            sample(&t, [0.25, 0.75], Filter::Nearest),
            [1.0, 0.0, 0.0, 1.0]
        ); // top-left
        assert_eq!(
            sample(&t, [0.75, 0.75], Filter::Nearest),
            [0.0, 1.0, 0.0, 1.0]
        );
        assert_eq!(
            sample(&t, [0.25, 0.25], Filter::Nearest),
            [0.0, 0.0, 1.0, 1.0]
        ); // bottom-left
        assert_eq!(
            sample(&t, [1.25, -0.75], Filter::Nearest),
            [0.0, 0.0, 1.0, 1.0]
        ); // repeats
    }

    #[test]
    fn bilinear_is_exact_at_centers_and_averages_between() {
        let t = tex();
        assert_eq!(
            sample(&t, [0.75, 0.25], Filter::Bilinear),
            [1.0, 1.0, 1.0, 1.0]
        );
        let mid = sample(&t, [0.5, 0.5], Filter::Bilinear);
        assert!(
            mid.iter()
                .zip([0.5, 0.5, 0.5, 1.0])
                .all(|(a, b)| (a - b).abs() < 1e-6),
            "{mid:?}"
        );
        // A quarter of the way from the red center toward the green one, on the top row.
        let q = sample(&t, [0.375, 0.75], Filter::Bilinear);
        assert!(
            q.iter()
                .zip([0.75, 0.25, 0.0, 1.0])
                .all(|(a, b)| (a - b).abs() < 1e-6),
            "{q:?}"
        );
    }
}
