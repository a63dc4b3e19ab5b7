//! Color maps for data that is not color: depth (viridis) and triangle ids (distinct hues).

/// Matplotlib's viridis at `t` in `0..=1` (clamped), as the degree-6 polynomial fit by Matt Zucker
/// (shadertoy "viridis approximation", CC0): within about 0.01 of the table everywhere.
pub fn viridis(t: f32) -> [f32; 3] {
    const C: [[f32; 3]; 7] = [
        [0.277_727_33, 0.005_407_344_5, 0.334_099_8],
        [0.105_093_04, 1.404_613_5, 1.384_590_2],
        [-0.330_861_83, 0.214_847_56, 0.095_095_16],
        [-4.634_230_6, -5.799_101, -19.332_441],
        [6.228_27, 14.179_933, 56.690_55],
        [4.776_385, -13.745_145, -65.353_03],
        [-5.435_456, 4.645_852_6, 26.312_435],
    ];
    let t = t.clamp(0.0, 1.0);
    std::array::from_fn(|k| C.iter().rev().fold(0.0, |acc, c| acc * t + c[k]).clamp(0.0, 1.0))
}

/// A color for triangle `id`: hues spaced by the golden angle, so that consecutive ids (which
/// are usually neighbors) differ by at least a third of the hue circle.
pub fn id_color(id: u32) -> [f32; 3] {
    const GOLDEN: f64 = 0.618_033_988_749_895;
    let hue = (id as f64 * GOLDEN).fract() as f32;
    // Alternate value too, so that hues that come back close stay apart in brightness.
    let value = [0.95, 0.75, 0.85][(id % 3) as usize];
    hsv(hue, 0.7, value)
}

/// HSV (all in `0..=1`) to RGB.
fn hsv(h: f32, s: f32, v: f32) -> [f32; 3] {
    let h6 = h * 6.0;
    let f = h6 - h6.floor();
    let (p, q, t) = (v * (1.0 - s), v * (1.0 - s * f), v * (1.0 - s * (1.0 - f)));
    match h6.floor() as i32 % 6 {
        0 => [v, t, p],
        1 => [q, v, p],
        2 => [p, v, t],
        3 => [p, q, v],
        4 => [t, p, v],
        _ => [v, p, q],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_matches_matplotlib_endpoints_and_middle() {
        // matplotlib's table: #440154, #21918c, #fde725.
        let hex = |h: u32| [(h >> 16) as f32 / 255.0, ((h >> 8) & 255) as f32 / 255.0, (h & 255) as f32 / 255.0];
        for (t, want) in [(0.0, hex(0x440154)), (0.5, hex(0x21918c)), (1.0, hex(0xfde725))] {
            let got = viridis(t);
            assert!(got.iter().zip(want).all(|(g, w)| (g - w).abs() < 0.02), "{t}: {got:?} vs {want:?}");
        }
    }

    #[test]
    fn consecutive_ids_get_distinct_colors() {
        let dist = |a: [f32; 3], b: [f32; 3]| a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f32>().sqrt();
        for id in 0..1000 {
            assert!(dist(id_color(id), id_color(id + 1)) > 0.2, "{id}");
        }
        assert_eq!(hsv(0.0, 1.0, 1.0), [1.0, 0.0, 0.0]);
        assert_eq!(hsv(1.0 / 3.0, 1.0, 1.0).map(|c| c.round()), [0.0, 1.0, 0.0]);
    }
}
