"""The second peer of the bench: Mitsuba 3's LLVM CPU backend (Dr.Jit over an Embree BVH),
casting one ray per pixel centre and returning the triangle id and barycentrics there.

The scenes give clip-space positions, so the rays are cast in a space where the scene's
projection is a plain pinhole: each vertex ``(x, y, z, w)`` becomes the 3D point
``(x, y, w) / s`` with ``s = a w - z`` (the inverse of the projection ``x' = X, y' = Y,
w' = Z, z' = a Z - 1``), and the ray through the pixel centre at NDC ``(u, v)`` starts at the
origin along ``(u, v, 1)``. Along such a ray NDC depth ``a - 1 / t`` grows with the distance
``t``, so the first hit is the triangle of least depth, as in a rasterizer's depth test, and the
mapping sends every triangle to the one drawn in clip space. ``a`` is any value with ``s > 0`` at
every vertex (vertices behind the camera included); :func:`lift` picks one. Mitsuba's barycentrics
``c`` are those of the lifted triangle; the clip-space (perspective-correct) ones are
``c_i / s_i`` normalized, computed in the same kernel. Mitsuba does not cull back faces: on the
closed S2 sphere the nearest hit is a front face anyway, so S2-cull draws the same triangles.

A frame (every phase timed, in ms): "trace" builds the rays for every pixel centre, traces them
and writes the triangle id (``-1`` where nothing is hit) and the three barycentrics, all in one
Dr.Jit kernel (``dr.eval``, waited for); "numpy" hands them over as numpy arrays (views, no copy):
``tri_id (H, W)`` and the barycentrics as three planes ``(3, H, W)``, Dr.Jit's own layout
(interleaving them as persp's ``(H, W, 3)`` would add a pass over the output, a scatter in the
kernel or a transposing copy, that Mitsuba itself never makes). The BVH (the scene's Embree build, with the vertex upload) is made once per case, before
the timed frames, and reported as the worker's ``setup_ms``.

``DRJIT`` threads: the worker's ``--threads`` (``dr.set_thread_count``). Run by ``bench.py`` in
``bench/.venv-mitsuba`` (``scripts/bench.sh`` makes it), one process per thread count, serving
requests as ``worker.py`` describes.

>>> pos = np.array([[0, 0, 0.5, 1], [1, 0, -2, -1]], np.float32)
>>> a, s = lift(pos)
>>> bool((s > 0).all())
True
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

import scenes
import worker

VARIANTS = ("llvm_ad_rgb", "scalar_rgb")


def lift(pos: np.ndarray) -> tuple[float, np.ndarray]:
    """``a`` and the per-vertex ``s = a w - z > 0`` of the module doc. Where ``w > 0``, ``s > 0``
    wants ``a > z / w``, where ``w < 0`` it wants ``a < z / w`` (a true perspective's ``a`` lies
    between); raises ValueError when no ``a`` fits."""
    p = pos.astype(np.float64)
    z, w = p[:, 2], p[:, 3]
    front, back = w > 0, w < 0
    if ((w == 0) & (z >= 0)).any():
        raise ValueError("a vertex at w = 0 with z >= 0 has no lift")
    lo = (z[front] / w[front]).max() if front.any() else -1.0
    hi = (z[back] / w[back]).min() if back.any() else lo + 2.0
    if not lo < hi:
        raise ValueError(f"no depth lift for this scene: z / w reaches {lo} in front of the camera and {hi} behind it")
    a = 0.5 * (lo + hi)
    return a, a * w - z


class Renderer:
    """One scene's Mitsuba mesh and BVH, made once; :meth:`frame` renders one timed frame."""

    def __init__(self, mi, dr, scene: scenes.Scene) -> None:
        self.mi, self.dr, self.scene = mi, dr, scene
        _, s = lift(scene.pos)
        p = scene.pos.astype(np.float64)
        lifted = (p[:, [0, 1, 3]] / s[:, None]).astype(np.float32)
        mesh = mi.Mesh("scene", len(lifted), len(scene.tri), has_vertex_normals=False, has_vertex_texcoords=False)
        params = mi.traverse(mesh)
        params["vertex_positions"] = dr.ravel(mi.Point3f(lifted.T))
        params["faces"] = dr.ravel(mi.Vector3u(scene.tri.astype(np.uint32).T))
        params.update()
        self.bvh = mi.load_dict({"type": "scene", "mesh": mesh})
        # Each triangle's 1 / s at its corners, gathered once per hit.
        self.inv_s = mi.Vector3f((1.0 / s[scene.tri]).astype(np.float32).T)
        self.tri_id = self.bary = None

    def trace(self):
        """The kernel of the module doc, unevaluated: ``(tri_id, barycentrics)``, the latter a
        ``Vector3f`` (three planes)."""
        mi, dr = self.mi, self.dr
        h, w = self.scene.res
        idx = dr.arange(mi.UInt32, h * w)
        row = idx // w
        col = idx - row * w
        u = 2.0 * (mi.Float(col) + 0.5) / w - 1.0
        v = 1.0 - 2.0 * (mi.Float(row) + 0.5) / h
        hit = self.bvh.ray_intersect_preliminary(mi.Ray3f(mi.Point3f(0.0), mi.Vector3f(u, v, 1.0)), coherent=True)
        valid = hit.is_valid()
        c1, c2 = hit.prim_uv.x, hit.prim_uv.y
        k = dr.gather(mi.Vector3f, self.inv_s, hit.prim_index, valid)
        q0, q1, q2 = (1.0 - c1 - c2) * k.x, c1 * k.y, c2 * k.z
        norm = dr.rcp(q0 + q1 + q2)
        bary = dr.select(valid, mi.Vector3f(q0 * norm, q1 * norm, q2 * norm), 0.0)
        return dr.select(valid, mi.Int32(hit.prim_index), -1), bary

    def frame(self) -> dict[str, float]:
        t0 = time.perf_counter()
        tri_id, bary = self.trace()
        self.dr.eval(tri_id, bary)
        self.dr.sync_thread()  # kernels launch asynchronously
        t1 = time.perf_counter()
        h, w = self.scene.res
        self.tri_id, self.bary = tri_id.numpy().reshape(h, w), bary.numpy().reshape(3, h, w)
        t2 = time.perf_counter()
        return {"trace": 1e3 * (t1 - t0), "numpy": 1e3 * (t2 - t1)}

    def outputs(self) -> dict[str, np.ndarray]:
        """The last frame's outputs, laid out as persp's (``bary`` a view, ``(H, W, 3)``)."""
        return {"tri_id": self.tri_id, "bary": np.moveaxis(self.bary, 0, -1)}

    def release(self) -> None:
        self.bvh = self.inv_s = None


def load_mitsuba():
    """``(mitsuba, drjit, variant)`` with the first of :data:`VARIANTS` that works here."""
    import drjit as dr
    import mitsuba as mi

    errors = []
    for variant in VARIANTS:
        try:
            mi.set_variant(variant)
            mi.Float(1.0) + 1.0  # the LLVM backend loads libLLVM on first use
            return mi, dr, variant
        except Exception as e:  # noqa: BLE001 - the next variant, or the message below
            errors.append(f"{variant}: {e}")
    raise RuntimeError("no Mitsuba variant works here: " + "; ".join(errors))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Mitsuba 3 worker of the persp bench (one thread count per process): "
                                "reads one JSON request a line on stdin, answers one JSON line on stdout")
    p.add_argument("--quick", action="store_true")
    p.add_argument("--threads", type=int, required=True)
    args = p.parse_args(argv)
    mi, dr, variant = load_mitsuba()
    dr.set_thread_count(args.threads)
    about = f"Mitsuba {mi.__version__} ({variant}), Dr.Jit {dr.__version__}, {dr.thread_count()} threads"
    return worker.serve(worker.Worker(lambda scene: Renderer(mi, dr, scene), args.quick), about)
if __name__ == "__main__":
    sys.exit(main())
