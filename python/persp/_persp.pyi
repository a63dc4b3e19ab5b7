"""Type stubs of the native module persp._persp (use the documented wrappers in `persp`)."""

from typing import Any, Optional, Tuple

import numpy as np
import numpy.typing as npt

__version__: str
MAX_THREADS: int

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

def rasterize(
    pos: npt.NDArray[np.float32],
    tri: npt.NDArray[np.integer],
    height: int,
    width: int,
    cull: str,
    threads: Optional[int],
    simd: bool,
    out: Optional[Fragments],
) -> Fragments: ...
def interpolate(
    attr: npt.NDArray[np.float32],
    frags: Fragments,
    tri: npt.NDArray[np.integer],
    mode: str,
    threads: Optional[int],
    out: Optional[npt.NDArray[np.float32]],
    derivatives: bool = False,
) -> Any: ...
def cli_main(argv: list[str]) -> int: ...
def stream_fill(buf: npt.NDArray[np.uint8], value: int, threads: int) -> None: ...

# --- meshes, cameras, rendering, saving (wrapped by persp/mesh.py) ---
from typing import Any, Dict, List

class Camera:
    """World to clip; see `persp.Camera` for the documented wrapper."""

    @staticmethod
    def look_at(eye: Tuple[float, float, float], target: Tuple[float, float, float], up: Tuple[float, float, float], fov: float, ortho: Optional[float], aspect: Optional[float], near: Optional[float], far: Optional[float]) -> "Camera": ...
    @staticmethod
    def from_view(view: List[List[float]], fov: float, ortho: Optional[float], aspect: Optional[float], near: Optional[float], far: Optional[float]) -> "Camera": ...
    @staticmethod
    def from_intrinsics(fx: float, fy: float, cx: float, cy: float, width: int, height: int, extrinsics: List[List[float]], near: Optional[float], far: Optional[float]) -> "Camera": ...
    @staticmethod
    def fit(points: npt.NDArray[np.float32], direction: Optional[Tuple[float, float, float]], fov: float, ortho: bool, aspect: float) -> "Camera": ...
    def project(self, points: npt.NDArray[np.float32], height: Optional[int], width: Optional[int]) -> npt.NDArray[np.float32]: ...
    def clip_from_world(self, height: Optional[int], width: Optional[int], points: Optional[npt.NDArray[np.float32]]) -> npt.NDArray[np.float64]: ...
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

def load_mesh(path: str) -> Dict[str, Any]: ...
def render(
    positions: npt.NDArray[np.float32],
    triangles: npt.NDArray[np.int64],
    normals: Optional[npt.NDArray[np.float32]],
    uvs: Optional[npt.NDArray[np.float32]],
    colors: Optional[npt.NDArray[np.float32]],
    material_ids: Optional[npt.NDArray[np.int64]],
    materials: List[Tuple[str, Tuple[float, float, float, float], Optional[npt.NDArray[np.uint8]]]],
    camera: Camera,
    height: int,
    width: int,
    shade: str,
    filter: str,
    colormap: str,
    legend: bool,
    cull: str,
    background: str,
    threads: Optional[int],
) -> Tuple[Dict[str, np.ndarray], Optional[Tuple[float, float]]]: ...
def save(path: str, arrays: Dict[str, np.ndarray], several: bool) -> None: ...

MAX_LINE_SIZE: float

def rasterize_lines(
    pos: npt.NDArray[np.float32],
    seg: npt.NDArray[np.integer],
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
    tri: npt.NDArray[np.integer],
    frags: Fragments,
    line_width: float,
    depth_bias: float,
    threads: Optional[int],
    simd: bool,
) -> Fragments: ...
def mesh_edges(tri: npt.NDArray[np.integer]) -> npt.NDArray[np.int64]: ...

# --- textures (wrapped by persp/texture.py) ---

class Texture:
    """A texture with its mip chain (`persp.Texture` wraps it)."""

    def __init__(self, image: npt.NDArray[Any], color_space: str) -> None: ...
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
) -> npt.NDArray[np.float32]: ...
def texture_fragments(
    tex: Texture,
    uv: npt.NDArray[np.float32],
    frags: Fragments,
    tri: npt.NDArray[np.integer],
    filter: str,
    wrap_u: str,
    wrap_v: str,
    border: Tuple[float, float, float, float],
    max_anisotropy: int,
    threads: Optional[int],
    out: Optional[npt.NDArray[np.float32]],
) -> npt.NDArray[np.float32]: ...
