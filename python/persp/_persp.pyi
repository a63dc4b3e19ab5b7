"""Type stubs of the native module persp._persp (use the documented wrappers in `persp`)."""

from typing import Optional, Tuple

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
) -> npt.NDArray[np.float32]: ...
def cli_main(argv: list[str]) -> int: ...
def stream_fill(buf: npt.NDArray[np.uint8], value: int, threads: int) -> None: ...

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
