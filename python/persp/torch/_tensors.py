"""Tensors to and from persp's numpy arrays, and what persp keeps beside a tensor it returned.

- CPU tensors of persp's dtypes go to numpy without a copy (``Tensor.numpy()``); results come
  back with ``torch.from_numpy``, so a tensor shares the array's memory (arrays from persp's
  buffer pool stay lent while any tensor refers to them: the tensor holds the array).
- CUDA (or any non-CPU) tensors are refused with an error saying to call ``.cpu()``: persp runs
  on the CPU, and a silent copy would hide a transfer every call.
- ``keep``/``find``: the G-buffer (``persp.Fragments``) behind a ``rast`` tensor, which the later
  ops (``interpolate``, ``antialias``) and the backward passes need, is found from the tensor's
  memory (its data pointer, while the array it came from is alive), since operator schemas only
  carry tensors.
"""

from __future__ import annotations

import weakref
from typing import Any, Dict, Optional, Tuple

import numpy as np
import torch

_KEPT: Dict[int, Tuple["weakref.ref[np.ndarray]", Any]] = {}


def array(t: Optional[torch.Tensor], name: str, dtype: Optional[torch.dtype] = None) -> Optional[np.ndarray]:
    """``t`` as a numpy array sharing its memory (a contiguous copy only if ``t`` is not
    contiguous, or of ``dtype`` if given and different); None stays None."""
    if t is None:
        return None
    if not isinstance(t, torch.Tensor):
        raise TypeError(f"{name}: expected a torch.Tensor, got {type(t).__name__}")
    on_cpu(**{name: t})
    t = t.detach()
    if dtype is not None and t.dtype != dtype:
        t = t.to(dtype)
    return t.contiguous().numpy()


def on_cpu(**tensors: Any) -> None:
    """Refuse non-CPU tensors by name, before any op is dispatched (module doc)."""
    for name, t in tensors.items():
        if isinstance(t, torch.Tensor) and t.device.type != "cpu":
            raise ValueError(f"{name}: is on {t.device}; persp runs on the CPU: pass {name}.cpu() (or drop the .cuda() call)")


def float_dtype(*tensors: Optional[torch.Tensor]) -> torch.dtype:
    """float64 if any of the floating ``tensors`` is float64, else float32 (persp's rule)."""
    wide = any(t is not None and t.dtype == torch.float64 for t in tensors)
    return torch.float64 if wide else torch.float32


def np_dtype(t: torch.Tensor) -> type:
    """The numpy float type matching ``t``'s (float64 stays float64, else float32)."""
    return np.float64 if t.dtype == torch.float64 else np.float32


def tensor(arr: np.ndarray, dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """``arr`` as a tensor of ``dtype``, sharing its memory when it already has that dtype."""
    t = torch.from_numpy(np.ascontiguousarray(arr))
    return t if t.dtype == dtype else t.to(dtype)


def threads() -> int:
    """The worker threads of every call: torch's own setting (``torch.set_num_threads``)."""
    return torch.get_num_threads()


def keep(arr: np.ndarray, value: Any) -> torch.Tensor:
    """``arr`` as a tensor (no copy), with ``value`` kept for :func:`find` while ``arr`` lives."""
    key = arr.__array_interface__["data"][0]

    def forget(ref: "weakref.ref[np.ndarray]", key: int = key, kept: dict = _KEPT) -> None:  # kept: still bound at exit
        if key in kept and kept[key][0] is ref:
            del kept[key]

    _KEPT[key] = (weakref.ref(arr, forget), value)
    return torch.from_numpy(arr)


def find(t: torch.Tensor, name: str, made_by: str) -> Any:
    """The value :func:`keep` stored with the memory of ``t``; a ValueError naming ``name`` if
    ``t`` is not (a tensor sharing the memory of) what ``made_by`` returned."""
    entry = _KEPT.get(t.data_ptr()) if isinstance(t, torch.Tensor) and t.device.type == "cpu" else None
    if entry is None or entry[0]() is None:
        raise ValueError(f"{name}: expected the tensor {made_by} returned (persp keeps its G-buffer beside it), not a copy or another tensor")
    return entry[1]
