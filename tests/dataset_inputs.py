"""The generated input set of the dataset tests: OBJ+MTL with textures, PLY, STL, GLB and glTF
meshes in nested folders, and one broken file."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import meshgen


def write_inputs(root: Path, copies: int = 2) -> Path:
    """``copies`` of each kind (each copy a little different, so files differ) and ``broken.ply``."""
    root = Path(root)
    sp, sn, _suv, st = meshgen.uv_sphere(10, 20)
    tp, tc, tt = meshgen.torus(24, 12)
    for sub in ("ply", "stl", "gltf"):
        (root / sub).mkdir(parents=True, exist_ok=True)
    for k in range(copies):
        s = 1.0 + 0.25 * k
        meshgen.write_obj_sphere(root / "obj" / f"sphere{k}")
        meshgen.write_ply(root / "ply" / f"torus{k}.ply", tp * s, tt, colors=tc, fmt="binary_little_endian")
        meshgen.write_stl(root / "stl" / f"ball{k}.stl", sp * s, st)
        meshgen.write_gltf(root / "gltf" / f"scene{k}.glb", glb=True)
        (root / "obj" / f"cube{k}").mkdir(parents=True, exist_ok=True)
        meshgen.write_obj_cube_quads(root / "obj" / f"cube{k}" / "cube.obj")
    (root / "broken.ply").write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n")
    (root / "readme.txt").write_text("not a mesh")
    return root


def front_vertices(positions: np.ndarray, normals: np.ndarray, eye: np.ndarray) -> np.ndarray:
    """The vertices of a convex mesh that face ``eye`` clearly (so they are visible)."""
    to_eye = eye - positions
    to_eye /= np.linalg.norm(to_eye, axis=1, keepdims=True)
    return positions[(normals * to_eye).sum(1) > 0.3]
