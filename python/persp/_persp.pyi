"""Type stubs of the native module persp._persp (use the documented wrappers in `persp`).

Checked against the built module by `python -m mypy.stubtest persp._persp` (scripts/test.sh);
the arrays arrive already converted by `persp._convert` (dtype, C order).
"""

from typing import Any, Dict, List, Optional, Tuple, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "__version__",
    "Camera",
    "Fragments",
    "Lent",
    "set_buffer_pool_limit",
    "release_buffers",
    "rasterize",
    "interpolate",
    "rasterize_backward",
    "interpolate_backward",
    "gl_rast",
    "gl_rasterize_backward",
    "gl_interpolate_backward",
    "rasterize_lines",
    "rasterize_points",
    "draw_wireframe",
    "mesh_edges",
    "Texture",
    "texture",
    "texture_fragments",
    "texture_backward",
    "Topology",
    "antialias",
    "antialias_backward",
    "Mesh",
    "RenderOptions",
    "load_mesh",
    "render",
    "render_views",
    "save",
    "cli_main",
    "stream_fill",
]

__version__: str

# --- fragments and the pipeline (wrapped by persp/raster.py) ---

@final
class Fragments:
    """The per-pixel output of `persp.rasterize`."""

    @property
    def tri_id(self) -> npt.NDArray[np.int32]: ...
    @property
    def bary(self) -> npt.NDArray[np.float32]: ...
    @property
    def depth(self) -> npt.NDArray[np.float32]: ...
    @property
    def w(self) -> npt.NDArray[np.float32]: ...
    @property
    def resolution(self) -> Tuple[int, int]: ...
    @property
    def triangle_count(self) -> int: ...

@final
class Lent:
    """The base object of an array whose memory persp lent numpy (returned to the pool on free)."""

def set_buffer_pool_limit(limit: int) -> int: ...
def release_buffers() -> int: ...
def rasterize(
    pos: npt.NDArray[np.float32],
    tri: npt.NDArray[np.integer[Any]],
    height: int,
    width: int,
    cull: str,
    threads: Optional[int],
    simd: bool,
    out: Optional[Fragments],
) -> Fragments: ...

# --- interpolation (wrapped by persp/interpolation.py) ---

def interpolate(
    attr: npt.NDArray[np.float32],
    frags: Fragments,
    tri: npt.NDArray[np.integer[Any]],
    mode: str,
    threads: Optional[int],
    simd: bool,
    out: Optional[npt.NDArray[np.float32]],
    derivatives: bool,
    rows: str,
) -> Any: ...


# --- gradients (wrapped by persp/gradients.py) ---

def rasterize_backward(
    frags: Fragments,
    pos: npt.NDArray[np.float32],
    tri: npt.NDArray[np.integer[Any]],
    grad_bary: Optional[npt.NDArray[np.floating[Any]]],
    grad_depth: Optional[npt.NDArray[np.floating[Any]]],
    grad_w: Optional[npt.NDArray[np.floating[Any]]],
    grad_dbary_dx: Optional[npt.NDArray[np.floating[Any]]],
    grad_dbary_dy: Optional[npt.NDArray[np.floating[Any]]],
    threads: Optional[int],
) -> npt.NDArray[np.float64]: ...
def interpolate_backward(
    grad_out: npt.NDArray[np.floating[Any]],
    frags: Fragments,
    attr: npt.NDArray[np.floating[Any]],
    tri: npt.NDArray[np.integer[Any]],
    mode: str,
    grad_d_dx: Optional[npt.NDArray[np.floating[Any]]],
    grad_d_dy: Optional[npt.NDArray[np.floating[Any]]],
    threads: Optional[int],
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], Optional[npt.NDArray[np.float64]], Optional[npt.NDArray[np.float64]]]: ...

# --- nvdiffrast's layout (wrapped by persp/torch/nvdiffrast.py) ---

def gl_rast(
    images: List[Fragments], id_offsets: List[int], with_db: bool, threads: Optional[int]
) -> Tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...
def gl_rasterize_backward(
    frags: Fragments,
    pos: npt.NDArray[np.float32],
    tri: npt.NDArray[np.integer[Any]],
    grad_rast: Optional[npt.NDArray[np.floating[Any]]],
    grad_db: Optional[npt.NDArray[np.floating[Any]]],
    threads: Optional[int],
) -> npt.NDArray[np.float64]: ...
def gl_interpolate_backward(
    grad_out: npt.NDArray[np.floating[Any]],
    frags: Fragments,
    attr: npt.NDArray[np.floating[Any]],
    tri: npt.NDArray[np.integer[Any]],
    grad_d_dx: Optional[npt.NDArray[np.floating[Any]]],
    grad_d_dy: Optional[npt.NDArray[np.floating[Any]]],
    wide_rast: bool,
    threads: Optional[int],
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[Any], Optional[npt.NDArray[Any]]]: ...

# --- lines and points (wrapped by persp/lines.py) ---

def rasterize_lines(
    pos: npt.NDArray[np.float32],
    seg: npt.NDArray[np.integer[Any]],
    height: int,
    width: int,
    line_width: float,
    depth_bias: float,
    threads: Optional[int],
    simd: bool,
    over: Optional[Fragments],
) -> Fragments: ...
def rasterize_points(
    pos: npt.NDArray[np.float32],
    height: int,
    width: int,
    size: float,
    depth_bias: float,
    threads: Optional[int],
    simd: bool,
    over: Optional[Fragments],
) -> Fragments: ...
def draw_wireframe(
    pos: npt.NDArray[np.float32],
    tri: npt.NDArray[np.integer[Any]],
    frags: Fragments,
    line_width: float,
    depth_bias: float,
    threads: Optional[int],
    simd: bool,
) -> Fragments: ...
def mesh_edges(tri: npt.NDArray[np.integer[Any]]) -> npt.NDArray[np.int64]: ...

# --- textures (wrapped by persp/texture.py) ---

@final
class Texture:
    """A texture with its mip chain (`persp.Texture` wraps it)."""

    def __new__(cls, image: npt.NDArray[Any], color_space: str) -> "Texture": ...
    @staticmethod
    def from_levels(levels: List[npt.NDArray[np.float32]]) -> "Texture": ...
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def channels(self) -> int: ...
    @property
    def level_count(self) -> int: ...
    def level(self, i: int) -> npt.NDArray[np.float32]: ...

def texture(
    tex: Texture,
    uv: npt.NDArray[np.float32],
    uv_dx: Optional[npt.NDArray[np.float32]],
    uv_dy: Optional[npt.NDArray[np.float32]],
    filter: str,
    wrap_u: str,
    wrap_v: str,
    border: Tuple[float, float, float, float],
    max_anisotropy: int,
    threads: Optional[int],
    simd: bool,
) -> npt.NDArray[np.float32]: ...
def texture_fragments(
    tex: Texture,
    uv: npt.NDArray[np.float32],
    frags: Fragments,
    tri: npt.NDArray[np.integer[Any]],
    filter: str,
    wrap_u: str,
    wrap_v: str,
    border: Tuple[float, float, float, float],
    max_anisotropy: int,
    threads: Optional[int],
    simd: bool,
    out: Optional[npt.NDArray[np.float32]],
) -> npt.NDArray[np.float32]: ...

# --- cameras (wrapped by persp/camera.py) ---

@final
class Camera:
    """World to clip; see `persp.Camera` for the documented wrapper."""

    @staticmethod
    def look_at(
        eye: Tuple[float, float, float],
        target: Tuple[float, float, float],
        up: Tuple[float, float, float],
        fov: float,
        ortho: Optional[float],
        aspect: Optional[float],
        near: Optional[float],
        far: Optional[float],
    ) -> "Camera": ...
    @staticmethod
    def from_view(
        view: List[List[float]], fov: float, ortho: Optional[float], aspect: Optional[float], near: Optional[float], far: Optional[float]
    ) -> "Camera": ...
    @staticmethod
    def from_intrinsics(
        fx: float,
        fy: float,
        cx: float,
        cy: float,
        width: int,
        height: int,
        extrinsics: List[List[float]],
        near: Optional[float],
        far: Optional[float],
    ) -> "Camera": ...
    @staticmethod
    def fit(
        points: npt.NDArray[np.float32], direction: Optional[Tuple[float, float, float]], fov: float, ortho: bool, aspect: float
    ) -> "Camera": ...
    @staticmethod
    def orbit(
        points: npt.NDArray[np.float32], n: int, direction: Optional[Tuple[float, float, float]], fov: float, ortho: bool, aspect: float
    ) -> List["Camera"]: ...
    @staticmethod
    def sphere(points: npt.NDArray[np.float32], n: int, seed: int, fov: float, ortho: bool, aspect: float) -> List["Camera"]: ...
    @staticmethod
    def load(path: str, points: npt.NDArray[np.float32]) -> List["Camera"]: ...
    def project(self, points: npt.NDArray[np.float32], height: Optional[int], width: Optional[int]) -> npt.NDArray[np.float32]: ...
    def clip_from_world(
        self, height: Optional[int], width: Optional[int], points: Optional[npt.NDArray[np.float32]]
    ) -> npt.NDArray[np.float64]: ...
    @property
    def view_matrix(self) -> npt.NDArray[np.float64]: ...
    @property
    def eye(self) -> Tuple[float, float, float]: ...
    @property
    def forward(self) -> Tuple[float, float, float]: ...
    @property
    def near(self) -> Optional[float]: ...
    @property
    def far(self) -> Optional[float]: ...
    @property
    def kind(self) -> str: ...
    @property
    def image_size(self) -> Optional[Tuple[int, int]]: ...

# --- meshes, rendering, files (wrapped by persp/mesh.py, rendering.py, files.py) ---

@final
class Mesh:
    """A checked mesh (`persp.mesh.native` builds it from a `persp.Mesh`)."""

    def __new__(
        cls,
        positions: npt.NDArray[np.float32],
        triangles: npt.NDArray[np.int64],
        *,
        normals: Optional[npt.NDArray[np.float32]],
        uvs: Optional[npt.NDArray[np.float32]],
        colors: Optional[npt.NDArray[np.float32]],
        material_ids: Optional[npt.NDArray[np.int64]],
        materials: List[Tuple[str, Tuple[float, float, float, float], Optional[npt.NDArray[np.uint8]]]],
    ) -> "Mesh": ...

@final
class RenderOptions:
    """The options of `render`, each checked where it is given."""

    def __new__(
        cls,
        height: int,
        width: int,
        *,
        shade: str,
        filter: str,
        colormap: str,
        legend: bool,
        cull: str,
        background: str,
        threads: Optional[int],
        antialias: bool,
    ) -> "RenderOptions": ...

def render(
    mesh: Mesh, camera: Camera, options: RenderOptions, keep: Optional[List[str]]
) -> Tuple[Dict[str, npt.NDArray[Any]], Optional[Tuple[float, float]]]: ...
def render_views(
    mesh: Mesh, cameras: List[Camera], options: RenderOptions, keep: Optional[List[str]]
) -> Tuple[Dict[str, npt.NDArray[Any]], List[Optional[Tuple[float, float]]]]: ...
def load_mesh(path: str, *, allow_outside_paths: bool = False) -> Dict[str, Any]: ...
def save(path: str, arrays: Dict[str, npt.NDArray[Any]], several: bool) -> None: ...

# --- tools ---

def cli_main(argv: List[str]) -> int: ...
def stream_fill(buf: npt.NDArray[np.uint8], value: int, threads: int) -> None: ...

# --- texture gradients (wrapped by persp/texture_grad.py) ---

def texture_backward(
    grad_out: npt.NDArray[np.float64],
    tex: Texture,
    uv: npt.NDArray[np.float64],
    d_dx: Optional[npt.NDArray[np.float64]],
    d_dy: Optional[npt.NDArray[np.float64]],
    filter: str,
    wrap_u: str,
    wrap_v: str,
    border: Tuple[float, float, float, float],
    max_anisotropy: int,
    threads: Optional[int],
) -> Tuple[
    npt.NDArray[np.float64],
    npt.NDArray[np.float64],
    Optional[npt.NDArray[np.float64]],
    Optional[npt.NDArray[np.float64]],
]: ...

# --- antialiasing (wrapped by persp/antialias.py) ---

@final
class Topology:
    """The edge table of a triangle list (`persp.Topology` wraps it)."""

    def __new__(cls, tri: npt.NDArray[np.integer[Any]]) -> "Topology": ...
    @property
    def triangle_count(self) -> int: ...
    @property
    def edge_count(self) -> int: ...
    def edges(self) -> npt.NDArray[np.int64]: ...

def antialias(
    color: npt.NDArray[np.floating[Any]],
    frags: Fragments,
    pos: npt.NDArray[np.floating[Any]],
    tri: npt.NDArray[np.integer[Any]],
    topology: Optional[Topology],
    rows: str,
    threads: Optional[int],
) -> npt.NDArray[np.floating[Any]]: ...
def antialias_backward(
    grad_out: npt.NDArray[np.floating[Any]],
    color: npt.NDArray[np.floating[Any]],
    frags: Fragments,
    pos: npt.NDArray[np.floating[Any]],
    tri: npt.NDArray[np.integer[Any]],
    topology: Optional[Topology],
    rows: str,
    threads: Optional[int],
) -> Tuple[npt.NDArray[np.floating[Any]], npt.NDArray[np.floating[Any]]]: ...
