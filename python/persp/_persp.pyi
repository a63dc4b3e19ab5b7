"""Type stubs of the native module persp._persp (use the documented wrappers in `persp`)."""

from typing import Any, List, Optional, Tuple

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
    derivatives: bool = False,
) -> Any: ...
def cli_main(argv: list[str]) -> int: ...
def stream_fill(buf: npt.NDArray[np.uint8], value: int, threads: int) -> None: ...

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
