//! Wrap modes: which texel an integer texel index outside `0..n` reads (OpenGL 4.6, section
//! 8.14.2, table 8.20, applied to the indices `i = floor(u n)` or `floor(u n - 1/2)` and `i + 1`).

use crate::error::{Error, Result};

/// What a texture coordinate outside `[0, 1]` reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Wrap {
    /// `GL_REPEAT`: the image tiles the plane.
    #[default]
    Repeat,
    /// `GL_CLAMP_TO_EDGE`: the nearest edge texel.
    ClampToEdge,
    /// `GL_MIRRORED_REPEAT`: tiles alternately mirrored, so the pattern is continuous.
    Mirror,
    /// `GL_CLAMP_TO_BORDER`: the sampler's border color outside the image.
    Border,
}

impl std::str::FromStr for Wrap {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "repeat" => Ok(Wrap::Repeat),
            "clamp" | "clamp_to_edge" => Ok(Wrap::ClampToEdge),
            "mirror" | "mirrored_repeat" => Ok(Wrap::Mirror),
            "border" | "clamp_to_border" => Ok(Wrap::Border),
            _ => Err(Error::argument("wrap", format!("expected \"repeat\", \"clamp\", \"mirror\" or \"border\", got {s:?}"))),
        }
    }
}

impl Wrap {
    /// Every mode, in the order the sampler's compile-time settings number them.
    pub const ALL: [Wrap; 4] = [Wrap::Repeat, Wrap::ClampToEdge, Wrap::Mirror, Wrap::Border];

    /// The texel that index `i` reads on a side of `n >= 1` texels, or `None` for the border
    /// color. A returned index is always below `n`: the sampler reads texels unchecked on that.
    ///
    /// ```
    /// use persp_core::texture::Wrap;
    /// assert_eq!(Wrap::Repeat.index(-1, 4), Some(3));
    /// assert_eq!(Wrap::ClampToEdge.index(9, 4), Some(3));
    /// assert_eq!(Wrap::Mirror.index(4, 4), Some(3)); // 0 1 2 3 | 3 2 1 0 | 0 1 ...
    /// assert_eq!(Wrap::Mirror.index(-1, 4), Some(0));
    /// assert_eq!(Wrap::Border.index(4, 4), None);
    /// ```
    #[inline(always)]
    pub fn index(self, i: i64, n: usize) -> Option<usize> {
        let n = n as i64;
        match self {
            // Indices of a `reduce`d coordinate are at most one period out: a select then, no
            // division (and no branch to mispredict on small levels, which wrap all the time).
            Wrap::Repeat => Some(within_periods(i, n) as usize),
            Wrap::ClampToEdge => Some(i.clamp(0, n - 1) as usize),
            Wrap::Mirror => {
                let m = within_periods(i, 2 * n);
                Some(if m < n { m } else { 2 * n - 1 - m } as usize)
            }
            Wrap::Border => (0..n).contains(&i).then_some(i as usize),
        }
    }

    /// The texture coordinate moved by whole periods of the mode into `[0, period)` (1 for
    /// repeat, 2 for mirror; unchanged otherwise), which reads the same texels. For an f32
    /// coordinate in f64 the shift is exact, and so is `u * size` after it (24 + 14 bits), so
    /// the texel indices and filter weights are those of the unreduced coordinate.
    ///
    /// ```
    /// use persp_core::texture::Wrap;
    /// assert_eq!(Wrap::Repeat.reduce(-2.25), 0.75);
    /// assert_eq!(Wrap::Mirror.reduce(-0.5), 1.5);
    /// assert_eq!(Wrap::ClampToEdge.reduce(-0.5), -0.5);
    /// ```
    #[inline(always)]
    pub fn reduce(self, u: f64) -> f64 {
        match self {
            Wrap::Repeat => u - u.floor(),
            Wrap::Mirror => u - 2.0 * (0.5 * u).floor(),
            Wrap::ClampToEdge | Wrap::Border => u,
        }
    }
}

/// `i mod period` in `0..period`.
#[inline(always)]
fn within_periods(i: i64, period: i64) -> i64 {
    if period & (period - 1) == 0 {
        // A power of two (most textures, and every small level): the low bits of i in two's
        // complement are i mod period, for every i.
        return i & (period - 1);
    }
    let near = if i < 0 {
        i + period
    } else if i >= period {
        i - period
    } else {
        i
    };
    if (0..period).contains(&near) { near } else { i.rem_euclid(period) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeat_and_mirror_indices_match_euclidean_remainders() {
        // Every period from 1 to 70 (powers of two take the bit-mask path), indices far out.
        for n in 1..=70usize {
            let p = n as i64;
            for i in -5 * p - 3..5 * p + 3 {
                assert_eq!(Wrap::Repeat.index(i, n), Some(i.rem_euclid(p) as usize), "repeat {i} of {n}");
                let m = i.rem_euclid(2 * p);
                let mirror = if m < p { m } else { 2 * p - 1 - m };
                assert_eq!(Wrap::Mirror.index(i, n), Some(mirror as usize), "mirror {i} of {n}");
            }
        }
    }
}
