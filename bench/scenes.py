"""The standard benchmark scenes of issue 3, deterministic and seeded; used by the bench only.

Every scene is a :class:`Scene`: clip-space positions ``(N, 4) float32`` in OpenGL's convention
(visible where ``-w <= x, y, z <= w``), triangles ``(M, 3) int32``, a resolution ``(H, W)``,
optional per-vertex attributes ``(N, C) float32`` to interpolate, a cull mode and an optional
texture. Front faces are counter-clockwise in NDC, as in persp and OpenGL's default.

| case      | what                                                   | resolution  |
|-----------|--------------------------------------------------------|-------------|
| S1-4K     | fill: two triangles covering the image, 4 attributes   | 3840 x 2160 |
| S1-1080   | the same                                               | 1920 x 1080 |
| S2        | dense mesh: a ~1M-triangle cube-sphere in perspective  | 1920 x 1080 |
| S2-cull   | the same with back-face culling                        | 1920 x 1080 |
| S3        | soup: 100k random triangles, depth complexity ~10      | 1920 x 1080 |
| S4        | ground plane to the horizon, textured (trilinear)      | 1920 x 1080 |

``quick=True`` shrinks every scene (resolution and triangle count) for a smoke test.

>>> s = build("S1-1080", quick=True)
>>> s.pos.shape, s.tri.shape, s.pos.dtype, s.tri.dtype, s.attr.shape
((4, 4), (2, 3), dtype('float32'), dtype('int32'), (4, 4))
>>> bool(np.array_equal(build("S3", quick=True).pos, build("S3", quick=True).pos))
True
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

#: Every case in table order; a ``--scenes`` group name (``S2``) selects all cases starting with it.
CASES = ("S1-4K", "S1-1080", "S2", "S2-cull", "S3", "S4")


@dataclasses.dataclass(frozen=True)
class Scene:
    name: str
    pos: np.ndarray  # (N, 4) float32 clip space
    tri: np.ndarray  # (M, 3) int32
    res: tuple[int, int]  # (H, W)
    attr: np.ndarray | None  # (N, C) float32, interpolated perspective-correct; None: G-buffer only
    cull: str  # "none" | "back"
    # S4: a (T, T, 4) uint8 RGBA checker that both sides sample trilinearly at the interpolated
    # UVs (attr[:, :2]); the bench's frame includes the sampling.
    texture: np.ndarray | None
    about: str


def select(spec: str | None) -> list[str]:
    """Cases named by a ``--scenes`` value such as ``"S1,S3"`` (a group) or ``"S1-4K"`` (a case).

    >>> select("S1,S3")
    ['S1-4K', 'S1-1080', 'S3']
    >>> select(None) == list(CASES)
    True
    """
    if not spec:
        return list(CASES)
    out: list[str] = []
    for word in (w.strip() for w in spec.split(",") if w.strip()):
        hits = [c for c in CASES if c == word or c.split("-")[0] == word]
        if not hits:
            raise ValueError(f"--scenes: unknown scene {word!r}; choose from {', '.join(CASES)} or S1..S4")
        out += [c for c in hits if c not in out]
    return out


def build(name: str, quick: bool = False) -> Scene:
    """The scene called ``name`` (one of :data:`CASES`)."""
    makers = {
        "S1-4K": lambda: fill(name, (540, 960) if quick else (2160, 3840)),
        "S1-1080": lambda: fill(name, (270, 480) if quick else (1080, 1920)),
        "S2": lambda: dense_sphere(name, quick, cull="none"),
        "S2-cull": lambda: dense_sphere(name, quick, cull="back"),
        "S3": lambda: soup(name, quick),
        "S4": lambda: ground_plane(name, quick),
    }
    if name not in makers:
        raise ValueError(f"unknown scene {name!r}; choose from {', '.join(CASES)}")
    return makers[name]()


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL's projection matrix (gluPerspective), for column vectors in a right-handed view."""
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    return np.array(
        [
            [f / aspect, 0, 0, 0],
            [0, f, 0, 0],
            [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)],
            [0, 0, -1, 0],
        ]
    )


def to_clip(world: np.ndarray, view_proj: np.ndarray) -> np.ndarray:
    """World points ``(N, 3)`` to clip space ``(N, 4) float32`` (math in float64)."""
    homo = np.concatenate([world, np.ones((len(world), 1))], axis=1)
    return np.ascontiguousarray((homo @ view_proj.T).astype(np.float32))


def fill(name: str, res: tuple[int, int]) -> Scene:
    """S1: two CCW triangles whose NDC corners are the image corners, with a different w and z at
    each corner so perspective correction matters, and 4 random attributes per vertex."""
    rng = np.random.default_rng(1)
    ndc = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64)
    w = np.array([1.0, 2.0, 4.0, 3.0])
    z = np.array([0.1, 0.3, 0.5, 0.2])
    pos = np.column_stack([ndc * w[:, None], z * w, w]).astype(np.float32)
    tri = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int32)
    attr = rng.uniform(0.0, 1.0, (4, 4)).astype(np.float32)
    return Scene(name, pos, tri, res, attr, "none", None, "2 triangles covering the image, G-buffer + 4 attributes")


def cube_sphere(n: int) -> tuple[np.ndarray, np.ndarray]:
    """A unit sphere made of the 6 faces of a cube, each an n x n grid of quads pushed onto the
    sphere: ``12 n^2`` triangles of nearly even size, wound CCW seen from outside."""
    u = np.linspace(-1.0, 1.0, n + 1)
    uu, vv = np.meshgrid(u, u, indexing="ij")
    verts, tris = [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            p = np.empty((n + 1, n + 1, 3))
            p[..., axis] = sign
            p[..., (axis + 1) % 3] = uu
            p[..., (axis + 2) % 3] = vv
            base = sum(len(v) for v in verts)
            verts.append((p / np.linalg.norm(p, axis=-1, keepdims=True)).reshape(-1, 3))
            i = np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]
            a, b, c, d = i, i + (n + 1), i + (n + 1) + 1, i + 1
            quads = np.stack([np.stack([a, b, c], -1), np.stack([a, c, d], -1)], axis=2)
            tris.append(quads.reshape(-1, 3) + base)
    v = np.concatenate(verts)
    t = np.concatenate(tris)
    # Wind outward: the right-hand normal must point away from the center.
    e = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    flip = np.einsum("ij,ij->i", e, v[t].sum(axis=1)) < 0
    t[flip] = t[flip][:, ::-1]
    return v, t.astype(np.int32)


def dense_sphere(name: str, quick: bool, cull: str) -> Scene:
    """S2: a cube-sphere of ~1M triangles (n = 289 per face side) filling most of a 1080p view;
    about a quarter of the triangles face the camera, a few pixels each."""
    h, w = (270, 480) if quick else (1080, 1920)
    v, t = cube_sphere(30 if quick else 289)
    # A fixed tilt so that no cube seam lines up with the pixel grid.
    a, b = math.radians(25.0), math.radians(35.0)
    rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    world = v @ (ry @ rx).T + np.array([0.0, 0.0, -2.2])  # camera at the origin looking down -z
    pos = to_clip(world, perspective(60.0, w / h, 0.1, 10.0))
    return Scene(name, pos, t, (h, w), None, cull, None, f"cube-sphere, {len(t)} triangles, cull {cull}")


def soup(name: str, quick: bool) -> Scene:
    """S3: random triangles of log-uniform size, scaled so that their areas add up to ~10 times
    the image (depth complexity ~10, before the border clips some), random per-vertex w in [1, 5]
    and a random depth per triangle; random winding, no culling."""
    rng = np.random.default_rng(3)
    h, w = (270, 480) if quick else (1080, 1920)
    m = 5000 if quick else 100_000
    center = rng.uniform(0.0, 1.0, (m, 1, 2)) * np.array([w, h])
    size = np.exp(rng.uniform(math.log(1.0), math.log(64.0), (m, 1, 1)))
    offset = rng.uniform(-1.0, 1.0, (m, 3, 2))
    e1, e2 = offset[:, 1] - offset[:, 0], offset[:, 2] - offset[:, 0]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]) * size[:, 0, 0] ** 2
    size *= math.sqrt(10.0 * h * w / area.sum())
    px = center + size * offset  # pixel coordinates, x right, y down
    ndc_x = 2.0 * px[..., 0] / w - 1.0
    ndc_y = 1.0 - 2.0 * px[..., 1] / h
    ndc_z = np.clip(rng.uniform(-0.9, 0.9, (m, 1)) + rng.uniform(-0.05, 0.05, (m, 3)), -0.99, 0.99)
    cw = rng.uniform(1.0, 5.0, (m, 3))
    pos = np.stack([ndc_x * cw, ndc_y * cw, ndc_z * cw, cw], axis=-1).reshape(-1, 4).astype(np.float32)
    tri = np.arange(3 * m, dtype=np.int32).reshape(m, 3)
    return Scene(name, pos, tri, (h, w), None, "none", None, f"{m} random triangles, depth complexity ~10")


def checker_texture(size: int = 1024, checks: int = 16) -> np.ndarray:
    """A ``(size, size, 4) uint8`` RGBA checkerboard of ``checks x checks`` squares (S4's texture)."""
    i = np.arange(size) * checks // size
    on = (i[:, None] + i[None, :]) % 2 == 1
    tex = np.where(on[..., None], np.array([230, 230, 230, 255]), np.array([25, 25, 25, 255]))
    return tex.astype(np.uint8)


def ground_plane(name: str, quick: bool) -> Scene:
    """S4: a 64 x 64-quad ground plane from behind the camera (so the near plane clips it) to 400
    units ahead, seen from 1.5 units up, pitched down 8 degrees, so the horizon crosses the image;
    UVs are world x and z over 4 (one checker texture repeat per 4 x 4 units)."""
    h, w = (270, 480) if quick else (1080, 1920)
    n = 64
    xs = np.linspace(-200.0, 200.0, n + 1)
    zs = np.linspace(5.0, -400.0, n + 1)
    gx, gz = np.meshgrid(xs, zs, indexing="ij")
    world = np.column_stack([gx.ravel(), np.full(gx.size, -1.5), gz.ravel()])
    pitch = math.radians(8.0)
    view = np.array([[1, 0, 0], [0, math.cos(pitch), math.sin(pitch)], [0, -math.sin(pitch), math.cos(pitch)]])
    pos = to_clip(world @ view.T, perspective(60.0, w / h, 0.1, 1000.0))
    i = np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]
    a, b, c, d = i, i + (n + 1), i + (n + 1) + 1, i + 1
    tri = np.stack([np.stack([a, b, c], -1), np.stack([a, c, d], -1)], axis=2).reshape(-1, 3).astype(np.int32)
    uv = (np.column_stack([gx.ravel(), gz.ravel()]) / 4.0).astype(np.float32)
    return Scene(name, pos, tri, (h, w), uv, "none", checker_texture(), f"ground plane, {len(tri)} triangles, 1024^2 checker, trilinear")
