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
