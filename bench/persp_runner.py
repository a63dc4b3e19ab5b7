"""The persp side of the bench: the same scenes through ``persp.rasterize`` and ``persp.interpolate``
(``persp.texture_fragments`` for S4's texture).

A frame is what a user waits for: from the scene's numpy arrays to finished numpy arrays (the
G-buffer, plus the interpolated attributes or the sampled texture where the scene has them).
Two ways:

* **fresh**: every frame allocates new outputs (and pays their page faults);
* **reused**: ``rasterize(..., out=frags)`` renders into the previous frame's ``Fragments`` (and
  ``interpolate(..., out=array)`` into the previous attribute array, if persp accepts it).

Each reuse is detected once with a try; where persp has no ``out=``, :attr:`PerspRunner.reuse`
says so and the bench prints ``n/a``. Plain calls recycle the memory of freed outputs
(``persp.memory``), so a loop of them runs on memory already faulted in;
:meth:`PerspRunner.first_call` times one with every output in fresh memory, as a process's first
call gets it.
"""

from __future__ import annotations

import gc
import resource
import time

import numpy as np
import persp

import scenes

def sample_texture(runner: "PerspRunner", frags: persp.Fragments) -> np.ndarray:
    """S4's texturing: ``persp.texture_fragments``, which interpolates uv with its analytic
    derivatives per covered pixel and samples the texture trilinearly with repeat wrap, as
    llvmpipe's GL_LINEAR_MIPMAP_LINEAR (the same values, bit for bit, as
    ``persp.interpolate(..., derivatives=True)`` then ``persp.texture``; empty pixels are 0, as
    the GL side clears them). Returns ``(H, W, 4) float32`` RGBA in [0, 1].

    The GL side uploads the texture bottom row first (GL's ``v = 0`` is the image's last row);
    persp's ``v`` runs down from the top row, so the runner samples at ``(u, 1 - v)``, flipped
    once per vertex (interpolation commutes with that affine map), and the checker is linear
    RGBA8 on both sides (``value / 255``). In reused frames (``rasterize(..., out=frags)`` gave
    back the previous frame's Fragments) the previous frame's color array is written over.
    """
    reuse = frags is runner.frags and runner.attr_out is not None
    out = runner.attr_out if reuse else None
    return persp.texture_fragments(runner.texture, runner.uv_persp, frags, runner.scene.tri, "trilinear", "repeat", threads=runner.threads, out=out)


class PerspRunner:
    """One scene at one thread count; :meth:`frame` renders one timed frame."""

    def __init__(self, scene: scenes.Scene, threads: int) -> None:
        self.scene, self.threads = scene, threads
        self.textured = scene.texture is not None
        if self.textured:
            # Made once, as llvmpipe uploads the texture and builds its mipmaps once.
            self.texture = persp.Texture(scene.texture, color_space="linear")
            # A copy (np.array): flipping a view would flip the scene's own UVs for the next runner.
            self.uv_persp = np.array(scene.attr[:, :2], np.float32)
            self.uv_persp[:, 1] = 1.0 - self.uv_persp[:, 1]
        self.frags = None
        self.attr_out = None
        self.reuse = {"rasterize": self._supports_out_raster()}
        if scene.attr is not None:
            self.reuse["interpolate"] = self._supports_out_interp()

    def _rasterize(self, out=None):
        s = self.scene
        kw = {"out": out} if out is not None else {}
        return persp.rasterize(s.pos, s.tri, s.res, cull=s.cull, threads=self.threads, **kw)

    def _interpolate(self, frags, out=None):
        kw = {"out": out} if out is not None else {}
        return persp.interpolate(self.scene.attr, frags, self.scene.tri, threads=self.threads, **kw)

    def _supports_out_raster(self) -> bool:
        first = self._rasterize()
        try:
            self._rasterize(out=first)
        except TypeError:
            return False
        return True

    def _supports_out_interp(self) -> bool:
        frags = self._rasterize()
        first = self._interpolate(frags)
        try:
            self._interpolate(frags, out=first)
        except TypeError:
            return False
        return True

    def frame(self, reused: bool) -> dict[str, float]:
        """One frame; returns the rasterize and interpolate (attributes, texture) times in ms."""
        t0 = time.perf_counter()
        frags = self._rasterize(self.frags if reused and self.reuse["rasterize"] else None)
        t1 = time.perf_counter()
        attr = None
        if self.textured:
            attr = sample_texture(self, frags)
        elif self.scene.attr is not None:
            attr = self._interpolate(frags, self.attr_out if reused and self.reuse.get("interpolate") else None)
        t2 = time.perf_counter()
        self.frags, self.attr_out = frags, attr
        return {"raster": 1e3 * (t1 - t0), "interp": 1e3 * (t2 - t1)}

    def first_call(self) -> dict[str, float]:
        """One plain frame into fresh memory: the previous frame's outputs dropped and the output
        pool emptied first (``persp.release_buffers``). Returns its phase times (ms) and the
        minor page faults it took ("faults")."""
        self.frags = self.attr_out = None
        gc.collect()
        persp.release_buffers()
        faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        times = self.frame(False)
        times["faults"] = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - faults
        return times

    def output_bytes(self) -> int:
        """The bytes of the last frame's outputs (the G-buffer, and the attributes or colors)."""
        return sum(a.nbytes for a in self.outputs().values())

    def outputs(self) -> dict[str, np.ndarray]:
        """The last frame's outputs, named as ``llvmpipe.Renderer.outputs`` names them."""
        f = self.frags
        out = {"tri_id": np.asarray(f.tri_id), "bary": np.asarray(f.bary), "depth": np.asarray(f.depth), "w": np.asarray(f.w)}
        if self.attr_out is not None:
            out["attr"] = self.attr_out
        return out

    def time(self, frames: int, warmup: int) -> dict:
        """``warmup`` untimed then ``frames`` timed frames, fresh then (where persp allows) reused:
        ``{"fresh": {"raster": [ms], "interp": [ms]}, "reused": {...} | None}``."""
        result = {}
        for mode in ("fresh", "reused"):
            if mode == "reused" and not self.reuse["rasterize"]:
                result[mode] = None
                continue
            for _ in range(warmup):
                self.frame(mode == "reused")
            times = [self.frame(mode == "reused") for _ in range(frames)]
            result[mode] = {k: [t[k] for t in times] for k in times[0]}
        return result
