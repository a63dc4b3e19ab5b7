"""Array-likes to the exact arrays the native module takes, with errors that name the argument.

dtype problems raise TypeError (complex numbers, strings, objects, fractional indices); shape
problems raise ValueError. Arrays that already have the right dtype and layout are not copied.

The layers' split, so that each check is made once: this module checks types, shapes and what
cannot cross to Rust at all (an int beyond 64 bits, a negative count); every range (resolution
limits, thread counts, line sizes, anisotropy, index bounds) is the Rust side's to check, and its
message is the one the user sees.
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np


def native(arr: Any, dtype: Any = None) -> np.ndarray:
    """``arr`` as the native module reads arrays: C-contiguous and aligned to its dtype (a view
    into a byte buffer at an odd offset is copied), of ``dtype`` if given; no copy otherwise."""
    return np.require(arr, dtype=dtype, requirements=["C_CONTIGUOUS", "ALIGNED"])


def _asarray(value: Any, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value)
    except Exception as e:  # ragged lists and the like
        raise ValueError(f"{name}: cannot be read as an array ({e})") from None
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"{name}: expected real numbers, got an array of dtype {arr.dtype}")
    return arr


def float_rows(value: Any, name: str, columns: int | None) -> np.ndarray:
    """A C-contiguous float32 (N, columns) array; columns=None accepts any (N, C) or (N,)."""
    arr = _asarray(value, name)
    if columns is None:
        if arr.ndim == 1:
            arr = arr[:, None]
        if arr.ndim != 2:
            raise ValueError(f"{name}: expected an (N, C) or (N,) array, got shape {arr.shape}")
    elif arr.ndim != 2 or arr.shape[1] != columns:
        raise ValueError(f"{name}: expected an (N, {columns}) array, got shape {arr.shape}")
    return native(arr, np.float32)


def index_rows(value: Any, name: str, columns: int) -> np.ndarray:
    """A C-contiguous int32 or int64 (M, columns) array of indices."""
    arr = _asarray(value, name)
    if arr.ndim == 1 and arr.size == 0:
        arr = arr.reshape(0, columns)
    if arr.ndim != 2 or arr.shape[1] != columns:
        raise ValueError(f"{name}: expected an (M, {columns}) array, got shape {arr.shape}")
    if arr.dtype.kind == "b":
        raise TypeError(f"{name}: expected integer indices, got booleans")
    if arr.dtype.kind == "f":
        if not np.all(np.isfinite(arr)) or np.any(arr != np.round(arr)):
            raise TypeError(f"{name}: expected integer indices, got fractional values (dtype {arr.dtype})")
        if arr.size and np.abs(arr).max() >= 2.0**62:
            row = int(np.abs(arr).argmax()) // columns
            raise IndexError(f"{name}: triangle {row} refers to vertex {arr.flat[np.abs(arr).argmax()]:g}, which is out of range")
        arr = arr.astype(np.int64)
    if arr.dtype == np.int32:
        return native(arr)
    if arr.dtype.kind == "u" and arr.dtype.itemsize >= 8 and arr.size and arr.max() > np.iinfo(np.int64).max:
        raise IndexError(f"{name}: index {int(arr.max())} is out of range")
    return native(arr, np.int64)


def resolution(value: Any, name: str = "resolution") -> tuple[int, int]:
    """(height, width) as Python ints; the native side checks the limits (those beyond int64,
    which cannot reach it, are refused here)."""
    try:
        height, width = value
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected (height, width), got {value!r}") from None
    out = []
    for part, v in (("height", height), ("width", width)):
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Integral):
            raise TypeError(f"{name}: {part} must be an integer, got {v!r}")
        v = int(v)
        if not -(2**62) < v < 2**62:
            raise ValueError(f"{name}: {part} {v} is out of range")
        out.append(v)
    return out[0], out[1]


def unsigned(value: Any, name: str, bits: int = 64) -> int:
    """A Python int that fits the native side's unsigned integer of ``bits`` bits; the native
    side checks the range (only what cannot reach it is refused here)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name}: expected an integer, got {value!r}")
    value = int(value)
    if not 0 <= value < 2**bits:
        raise ValueError(f"{name}: expected a non-negative integer below 2**{bits}, got {value}")
    return value


def number(value: Any, name: str) -> float:
    """A real number as a Python float (the native side checks its range)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name}: expected a number, got {value!r}")
    return float(value)


def threads(value: Any) -> int | None:
    """A thread count, or None for the default (the native side checks 1..MAX_THREADS)."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"threads: expected a positive integer or None, got {value!r}")
    return unsigned(value, "threads")


def choice(value: Any, name: str, options: tuple[str, ...]) -> str:
    if not isinstance(value, str):
        raise TypeError(f"{name}: expected one of {', '.join(map(repr, options))}, got {value!r}")
    return value
