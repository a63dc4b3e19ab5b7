"""Textures: images with a mip chain, sampled as OpenGL does at interpolated coordinates.

Conventions (docs/textures.md):

- ``uv = (0, 0)`` is the **top-left** corner of the image (its first row), ``u`` to the right,
  ``v`` down, as glTF, and as every uv ``persp.load_mesh`` hands out (it flips OBJ's and PLY's
  bottom-left ``v`` at load). Coordinates from elsewhere with ``v = 0`` at the bottom (OpenGL's
  ``glTexImage2D``, nvdiffrast): convert them with :func:`flip_v`.
- Texel ``(row j, col i)`` of a ``W x H`` image has its center at ``((i + 0.5)/W, (j + 0.5)/H)``.
- Values are linear light, float32. uint8 images are sRGB-decoded by default (alpha, the last of
  2 or 4 channels, stays linear); pass ``color_space="linear"`` for data textures.
- Derivatives are ``uv`` change per pixel, as ``persp.interpolate(..., derivatives=True)``
  returns them.

Example, a 4 x 4 image over a 4 x 4 view, one texel per pixel:

>>> import numpy as np, persp
>>> pos = np.array([[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1]], np.float32)
>>> tri = np.array([[0, 1, 2]])
>>> frags = persp.rasterize(pos, tri, (4, 4))  # one triangle over the whole view
>>> uv_per_vertex = np.array([[0, 1], [2, 1], [0, -1]], np.float32)  # u = (x + 1) / 2, v = (1 - y) / 2
>>> image_uint8 = (np.arange(16, dtype=np.uint8) * 16).reshape(4, 4)
>>> uv, uv_dx, uv_dy = persp.interpolate(uv_per_vertex, frags, tri, derivatives=True)
>>> tex = persp.Texture(image_uint8, color_space="linear")  # the default for uint8 is "srgb"
>>> rgb = persp.texture(tex, uv, uv_dx, uv_dy, filter="anisotropic")
>>> bool(np.allclose(rgb[..., 0] * 255, image_uint8, atol=1e-3))  # each pixel reads its texel
True
>>> # The same in one pass over the G-buffer (no uv/derivative arrays; empty pixels are 0):
>>> fused = persp.texture_fragments(tex, uv_per_vertex, frags, tri, filter="anisotropic")
>>> bool(np.array_equal(fused, rgb))
True
"""

from __future__ import annotations

import numbers
from typing import Any, Optional, Sequence, Tuple, Union

import numpy as np

from . import _convert, batch
from .batch import FragmentsBatch
from ._persp import Texture as _NativeTexture
from ._persp import Fragments as _Fragments
from ._persp import texture as _texture
from ._persp import texture_fragments as _texture_fragments

__all__ = ["Texture", "texture", "texture_fragments", "flip_v"]

_FILTERS = ("nearest", "bilinear", "trilinear", "anisotropic")
_COLOR_SPACES = ("srgb", "linear")


def _image(value: Any, name: str, float_only: bool = False) -> np.ndarray:
    """An (H, W, C) C-contiguous uint8 or float32 array."""
    try:
        arr = np.asarray(value)
    except Exception as e:  # ragged lists and the like
        raise ValueError(f"{name}: cannot be read as an array ({e})") from None
    if arr.ndim == 2:
        arr = arr[:, :, None]
    if arr.ndim != 3:
        raise ValueError(f"{name}: expected an (H, W) or (H, W, C) image, got shape {arr.shape}")
    if arr.dtype == np.uint8 and not float_only:
        return _convert.native(arr)
    if arr.dtype.kind != "f":
        wanted = "float32" if float_only else "uint8 or float32"
        raise TypeError(f"{name}: expected a {wanted} image, got dtype {arr.dtype}")
    return _convert.native(arr, dtype=np.float32)


class Texture:
    """An image with its mip chain, built once and sampled by :func:`texture`.

    Args:
        image: (H, W) or (H, W, C) with 1 to 4 channels, uint8 or float (float64 is converted
            to float32); any size (not only powers of two) up to 16384 a side and 2**26 texels
            in all (8192 x 8192, or 16384 x 4096: the resolution limits of ``rasterize``). Row 0
            is the top of the image (``v = 0``).
        color_space: for uint8 images, "srgb" (default: decoded to linear) or "linear"
            (``value / 255``). Float images are linear.

    The mip chain follows OpenGL's sizes (each level ``max(1, floor(size / 2))``) and is
    filtered by exact area averaging in linear light, so odd sizes are handled without
    skipping texels. Building releases the GIL.

    Raises:
        ValueError: a bad shape, size, channel count, a non-finite texel, or "srgb" with a
            float image.
        TypeError: a dtype that is neither uint8 nor float.

    >>> import numpy as np, persp
    >>> persp.Texture(np.zeros((3, 5), np.uint8))  # one channel; levels 5 x 3, 2 x 1, 1 x 1
    Texture(3 x 5, channels=1, levels=3)
    >>> persp.Texture(np.zeros((16385, 1), np.uint8))
    Traceback (most recent call last):
    ValueError: image: height must be between 1 and 16384 texels, got 16385
    >>> persp.Texture(np.zeros((8193, 8192), np.uint8))  # refused before any texel is read
    Traceback (most recent call last):
    ValueError: image: 8192 x 8193 texels is more than the limit of 67108864
    """

    __slots__ = ("_native",)

    def __init__(self, image: Any, color_space: Optional[str] = None) -> None:
        arr = _image(image, "image")
        if color_space is None:
            color_space = "srgb" if arr.dtype == np.uint8 else "linear"
        color_space = _convert.choice(color_space, "color_space", _COLOR_SPACES)
        self._native = _NativeTexture(arr, color_space)

    @classmethod
    def from_levels(cls, levels: Sequence[Any]) -> "Texture":
        """A texture from a complete, pre-filtered mip chain (as uploading each level in OpenGL).

        ``levels[0]`` is the full image; each next level must be ``max(1, floor(size / 2))`` a
        side, down to 1 x 1; all linear float, with the same channel count.
        """
        if isinstance(levels, (str, bytes)) or not isinstance(levels, Sequence):
            raise TypeError(f"levels: expected a list of images, got {type(levels).__name__}")
        arrays = [_image(level, f"levels[{i}]", float_only=True) for i, level in enumerate(levels)]
        channels = {a.shape[2] for a in arrays}
        if len(channels) > 1:
            raise ValueError(f"levels: every level needs the same channel count, got {sorted(channels)}")
        tex = cls.__new__(cls)
        tex._native = _NativeTexture.from_levels(arrays)
        return tex

    @property
    def width(self) -> int:
        return self._native.width

    @property
    def height(self) -> int:
        return self._native.height

    @property
    def channels(self) -> int:
        return self._native.channels

    @property
    def level_count(self) -> int:
        """The number of mip levels, the full image included."""
        return self._native.level_count

    def level(self, i: int) -> np.ndarray:
        """A copy of mip level ``i`` (0 is the full image) as an (H, W, C) float32 array."""
        if isinstance(i, bool) or not isinstance(i, numbers.Integral):
            raise TypeError(f"level: expected an integer, got {i!r}")
        if not 0 <= i < 2**64:  # out of any texture's range, and of the native index type's
            raise IndexError(f"level: {i} is out of range, the texture has {self.level_count} levels")
        return self._native.level(int(i))

    def __repr__(self) -> str:
        return f"Texture({self.height} x {self.width}, channels={self.channels}, levels={self.level_count})"


def _coords(value: Any, name: str) -> np.ndarray:
    arr = np.asarray(value) if value is not None else None
    if arr is None or arr.dtype.kind not in "biuf":
        raise TypeError(f"{name}: expected real numbers, got {type(value).__name__ if arr is None else arr.dtype}")
    if arr.ndim < 1 or arr.shape[-1] != 2:
        raise ValueError(f"{name}: expected a (..., 2) array of (u, v), got shape {arr.shape}")
    return arr


def _wrap(value: Union[str, Tuple[str, str]]) -> Tuple[str, str]:
    if isinstance(value, str):
        return value, value
    if isinstance(value, (tuple, list)) and len(value) == 2 and all(isinstance(v, str) for v in value):
        return value[0], value[1]
    raise TypeError(f"wrap: expected a mode name or a (wrap_u, wrap_v) pair of names, got {value!r}")


def _border(value: Any) -> Tuple[float, float, float, float]:
    vals = np.atleast_1d(np.asarray(value))
    if vals.dtype.kind not in "biuf" or vals.ndim != 1 or not 1 <= vals.size <= 4:
        raise TypeError(f"border: expected a number or 1 to 4 numbers (linear RGBA), got {value!r}")
    vals = [float(v) for v in vals]
    if len(vals) == 1:
        vals *= 4
    return tuple(vals + [0.0] * (4 - len(vals)))  # type: ignore[return-value]


def texture(
    tex: Union[Texture, Any],
    uv: Any,
    uv_dx: Any = None,
    uv_dy: Any = None,
    filter: str = "trilinear",
    wrap: Union[str, Tuple[str, str]] = "repeat",
    *,
    border: Any = 0.0,
    max_anisotropy: int = 16,
    threads: Optional[int] = None,
    simd: bool = True,
) -> np.ndarray:
    """Sample a texture at texture coordinates, with mip mapping from analytic derivatives.

    Args:
        tex: a :class:`Texture`, or an image (then a Texture is built from it each call).
        uv: (..., 2) texture coordinates (u right, v down from the top-left; see the module doc).
        uv_dx, uv_dy: (..., 2) derivatives of ``uv`` per pixel along x and y, as
            ``persp.interpolate(..., derivatives=True)`` returns them; both or neither. Without
            them every filter reads the full-size level (like GLSL ``textureLod(t, uv, 0)``).
        filter: "nearest" (GL_NEAREST), "bilinear" (GL_LINEAR, full-size level), "trilinear"
            (GL_LINEAR_MIPMAP_LINEAR) or "anisotropic" (trilinear probes along the footprint's
            major axis, EXT_texture_filter_anisotropic). Level of detail as the OpenGL spec:
            ``lambda = log2(max(|duv/dx|, |duv/dy|))`` in texels.
        wrap: "repeat", "clamp" (to edge), "mirror" (mirrored repeat) or "border", or a
            ``(wrap_u, wrap_v)`` pair.
        border: the border color (linear; a number or up to 4 components, RGBA).
        max_anisotropy: the most probes per sample for "anisotropic", 1 to 16.
        threads: worker threads (default: PERSP_NUM_THREADS, else all cores).
        simd: use the AVX2 build of the hot loops where the CPU has it (identical bytes).

    Returns:
        ``uv.shape[:-1] + (C,)`` float32 linear values (C: the texture's channels).

    Raises:
        ValueError: shapes that do not match, non-finite coordinates, an unknown filter or wrap
            name, ``max_anisotropy`` out of range.
        TypeError: non-numeric arrays or arguments of the wrong type.

    The GIL is released while sampling; no sample allocates.
    """
    if not isinstance(tex, Texture):
        tex = Texture(tex)
    uv = _coords(uv, "uv")
    shape = uv.shape[:-1]
    if (uv_dx is None) != (uv_dy is None):
        raise ValueError("uv_dx, uv_dy: give both derivatives or neither")
    flat = []
    for name, d in (("uv_dx", uv_dx), ("uv_dy", uv_dy)):
        if d is None:
            flat.append(None)
            continue
        d = _coords(d, name)
        if d.shape != uv.shape:
            raise ValueError(f"{name}: expected the shape of uv {uv.shape}, got {d.shape}")
        flat.append(_convert.native(d.reshape(-1, 2), np.float32))
    out = _texture(
        tex._native,
        _convert.native(uv.reshape(-1, 2), np.float32),
        flat[0],
        flat[1],
        *_sampler(filter, wrap, border, max_anisotropy),
        _convert.threads(threads),
        bool(simd),
    )
    return out.reshape(shape + (tex.channels,))


def _sampler(filter: str, wrap: Any, border: Any, max_anisotropy: Any) -> tuple:
    """The checked sampler arguments of the native calls: filter, wrap_u, wrap_v, border, N."""
    filter = _convert.choice(filter, "filter", _FILTERS)
    wrap_u, wrap_v = _wrap(wrap)
    return filter, wrap_u, wrap_v, _border(border), _convert.unsigned(max_anisotropy, "max_anisotropy", 32)


def texture_fragments(
    tex: Union[Texture, Any],
    uv: Any,
    frags: Any,
    tri: Any,
    filter: str = "trilinear",
    wrap: Union[str, Tuple[str, str]] = "repeat",
    *,
    border: Any = 0.0,
    max_anisotropy: int = 16,
    threads: Optional[int] = None,
    simd: bool = True,
    out: Optional[np.ndarray] = None,
) -> np.ndarray:
    """Texture a G-buffer in one pass: per covered pixel, interpolate the per-vertex ``uv``
    (perspective-correct) with its analytic derivatives and sample ``tex`` there.

    The same values, bit for bit, as
    ``texture(tex, *interpolate(uv, frags, tri, derivatives=True), filter, wrap)`` on covered
    pixels, without writing and reading back the three coordinate arrays; empty pixels
    (``tri_id == -1``) are 0 and cost nothing to sample.

    Args:
        tex: a :class:`Texture`, or an image (then a Texture is built from it each call).
        uv: (N, 2) texture coordinates per vertex (u right, v down from the top-left).
        frags: the result of ``persp.rasterize``.
        tri: the (M, 3) triangles given to ``rasterize``.
        filter, wrap, border, max_anisotropy: as in :func:`texture`.
        threads: worker threads (default: PERSP_NUM_THREADS, else all cores).
        simd: use the AVX2 build of the hot loops where the CPU has it (identical bytes).
        out: a float32 C-contiguous (H, W, C) array to write into (every value is written), so
            that repeated frames reuse memory; it is returned.

    Returns:
        (H, W, C) float32 linear values (C: the texture's channels), 0 where no triangle covers
        the pixel.

    Raises:
        ValueError: shapes that do not match the fragments, non-finite coordinates, unknown
            filter or wrap names.
        IndexError: a triangle refers to a vertex beyond ``uv``, or ``frags.tri_id`` names a
            triangle that does not exist.
        TypeError: arguments of the wrong type.

    The GIL is released while sampling.

    >>> import numpy as np, persp
    >>> pos = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [4, 0, 0.9, 4], [-4, 0, 0.9, 4]], np.float32)
    >>> tri = np.array([[0, 1, 2], [0, 2, 3]])
    >>> frags = persp.rasterize(pos, tri, (8, 8))
    >>> uv = np.array([[0, 0], [4, 0], [4, 4], [0, 4]], np.float32)
    >>> tex = persp.Texture(np.array([[0, 255], [255, 0]], np.uint8), color_space="linear")
    >>> rgb = persp.texture_fragments(tex, uv, frags, tri)
    >>> rgb.shape, float(rgb[:4].max())  # the upper half of the image is empty
    ((8, 8, 1), 0.0)
    >>> uvs, dx, dy = persp.interpolate(uv, frags, tri, derivatives=True)
    >>> two_steps = persp.texture(tex, uvs, dx, dy)
    >>> bool(np.array_equal(rgb[4:], two_steps[4:]))
    True
    """
    if not isinstance(tex, Texture):
        tex = Texture(tex)
    if isinstance(frags, FragmentsBatch):
        if out is not None:
            raise TypeError("out: a batch is textured into new arrays; out= takes one image's")
        tri = _convert.index_rows(tri, "tri", 3)
        return batch.stack([
            texture_fragments(tex, batch.image_arg(uv, b, frags, "uv", 3), frags[b], frags.triangles(tri, b), filter, wrap,
                              border=border, max_anisotropy=max_anisotropy, threads=threads, simd=simd)
            for b in range(len(frags))
        ])
    if not isinstance(frags, _Fragments):
        raise TypeError(f"frags: expected a persp.Fragments, got {type(frags).__name__}")
    uv = _convert.float_rows(uv, "uv", 2)
    tri = _convert.index_rows(tri, "tri", 3)
    if out is not None and (not isinstance(out, np.ndarray) or out.dtype != np.float32):
        got = f"dtype {out.dtype}" if isinstance(out, np.ndarray) else type(out).__name__
        raise TypeError(f"out: expected a float32 numpy array, got {got}")
    return _texture_fragments(
        tex._native, uv, frags, tri, *_sampler(filter, wrap, border, max_anisotropy), _convert.threads(threads), bool(simd), out
    )


def flip_v(uv: Any) -> np.ndarray:
    """Convert (..., 2) texture coordinates between persp/glTF (``v`` down from the top) and
    OBJ/OpenGL (``v`` up from the bottom): ``(u, v) -> (u, 1 - v)``. Its own inverse."""
    arr = _coords(uv, "uv")
    out = np.array(arr, dtype=np.result_type(arr.dtype, np.float32))
    out[..., 1] = 1.0 - out[..., 1]
    return out
