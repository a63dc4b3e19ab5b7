"""``OUT/manifest.parquet``: one row per view (and one per mesh that failed to load), sorted by
mesh key and view, so the same dataset gives the same file whichever engine made it.

Columns: ``mesh`` (the path as found), ``key`` (its output folder), ``view`` (null for a mesh
that failed to load), ``width``, ``height``, ``K`` (9 float64, row-major OpenCV intrinsics; null
for orthographic cameras), ``world_to_camera`` (16 float64, row-major, OpenCV frame),
``projection`` (16 float64, row-major OpenGL projection), one string column per output (the
file's path relative to ``OUT``; null when not written), ``status`` ("ok" or "error") and
``error`` (the message, null when ok). Readable by pandas, polars, Ray Data and Hugging Face
``datasets``.

The file is rewritten whole, to a temporary name then renamed, so a reader (or a run killed
while writing) never sees a partial manifest.
"""

from __future__ import annotations

import os
from typing import Any, Dict, Iterable, List, Sequence

__all__ = ["MANIFEST", "read", "schema", "write"]

MANIFEST = "manifest.parquet"


def _pa() -> Any:
    try:
        import pyarrow  # type: ignore[import-untyped]
        import pyarrow.parquet  # type: ignore[import-untyped]  # noqa: F401  (loads the submodule)
    except ImportError:
        raise ImportError("persp.dataset needs pyarrow: pip install 'persp[dataset]'") from None
    return pyarrow


def schema(outputs: Sequence[str]) -> Any:
    """The manifest's Arrow schema for these outputs."""
    pa = _pa()
    f64s = pa.list_(pa.float64())
    fields = [
        ("mesh", pa.string()), ("key", pa.string()), ("view", pa.int32()), ("width", pa.int32()), ("height", pa.int32()),
        ("K", f64s), ("world_to_camera", f64s), ("projection", f64s),
    ]
    fields += [(o, pa.string()) for o in outputs]
    fields += [("status", pa.string()), ("error", pa.string())]
    return pa.schema(fields)


def _order(row: Dict[str, Any]) -> Any:
    return (row["key"], -1 if row["view"] is None else row["view"])


def write(root: str, rows: Iterable[Dict[str, Any]], outputs: Sequence[str]) -> None:
    """Writes ``rows`` (dicts with the schema's columns), sorted, to ``root/manifest.parquet``
    atomically."""
    pa = _pa()
    s = schema(outputs)
    ordered = sorted(rows, key=_order)
    table = pa.Table.from_pylist([{name: r.get(name) for name in s.names} for r in ordered], schema=s)
    path = os.path.join(root, MANIFEST)
    tmp = os.path.join(root, f".{MANIFEST}.{os.getpid()}.tmp")
    pa.parquet.write_table(table, tmp)
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, path)


def read(root: str) -> List[Dict[str, Any]]:
    """The rows of ``root/manifest.parquet`` (none if there is no manifest yet)."""
    path = os.path.join(root, MANIFEST)
    if not os.path.exists(path):
        return []
    return _pa().parquet.read_table(path).to_pylist()
