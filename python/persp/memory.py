"""The memory of the arrays plain calls return: recycled, within a bound.

``rasterize``, ``rasterize_lines``, ``rasterize_points``, ``interpolate`` (without derivatives),
``texture`` and ``texture_fragments`` called without ``out=`` (or ``over=``) return arrays whose
memory persp lends to numpy, as do ``render``'s planes. When numpy frees an array and every view
of it, that memory goes back to a pool, and the next call that needs a buffer of the same length
renders into it, as ``out=`` would: a loop of plain calls reuses memory already faulted in
instead of paying fresh page faults every frame. A buffer any array or view still refers to is
never reused. The pool holds at most ``DEFAULT_LIMIT`` bytes (512 MiB), the most recently freed
buffers first.

>>> import numpy as np, persp
>>> old = persp.set_buffer_pool_limit(64 << 20)   # returns the previous limit
>>> _ = persp.release_buffers()                     # start from an empty pool
>>> pos = np.array([[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1]], np.float32)
>>> frags = persp.rasterize(pos, [[0, 1, 2]], (32, 32))
>>> del frags                                       # its four planes go to the pool
>>> persp.release_buffers()                         # 32 * 32 pixels * 24 bytes, freed now
24576
>>> _ = persp.set_buffer_pool_limit(old)
"""

from __future__ import annotations

from ._persp import release_buffers as _release_buffers
from ._persp import set_buffer_pool_limit as _set_buffer_pool_limit

__all__ = ["DEFAULT_LIMIT", "set_buffer_pool_limit", "release_buffers"]

#: The pool's limit when the process starts, in bytes.
DEFAULT_LIMIT = 512 << 20


def set_buffer_pool_limit(limit: int) -> int:
    """Set the most bytes the output pool keeps (0: keep none); return the previous limit.

    Buffers beyond the new limit are freed at once, least recently freed first.

    >>> import persp
    >>> old = persp.set_buffer_pool_limit(0)
    >>> persp.set_buffer_pool_limit(old)
    0
    """
    if isinstance(limit, bool) or not isinstance(limit, int):
        raise TypeError(f"limit: expected an int number of bytes, got {type(limit).__name__}")
    if not 0 <= limit < 2**63:
        raise ValueError(f"limit: expected a number of bytes in 0..2**63, got {limit}")
    return _set_buffer_pool_limit(limit)


def release_buffers() -> int:
    """Free every buffer the output pool holds; return how many bytes that released.

    >>> import persp
    >>> persp.release_buffers() >= 0
    True
    """
    return _release_buffers()
