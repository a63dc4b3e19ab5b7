"""The reference side of the bench: Mesa's llvmpipe through a surfaceless EGL context (moderngl).

It renders the same scenes to the same G-buffer as persp:

| target | format  | holds                                             |
|--------|---------|---------------------------------------------------|
| 0      | R32I    | ``gl_PrimitiveID`` (the triangle's index), -1 empty |
| 1      | RGBA32F | perspective-correct barycentrics, NDC depth z/w   |
| 2      | R32F    | clip-space w (``1 / gl_FragCoord.w``)              |
| 3      | RGxx32F | the interpolated attributes (S1: 4, S4: the UVs)  |

Core GL has no barycentric built-in, so a geometry shader gives corner i of each indexed
triangle the weight e_i (as nvdiffrast's GL rasterizer does); GL's default, perspective-correct
interpolation then yields the barycentrics of the original triangle even after clipping, and
``gl_PrimitiveID`` counts triangles in submission order as persp's ``tri_id`` does. (Measured on S2:
this is as fast as drawing without barycentrics at all, and faster than de-indexing the mesh.)
Each timed frame writes the arrays persp receives (positions, triangles, attributes) into buffers
made once ("upload"), clears, draws, waits for ``ctx.finish()`` ("draw") and reads every target back
into reused numpy arrays ("readback"). Depth is the default 24-bit buffer with ``GL_LESS``: on
equal depth the triangle drawn first wins, as in persp.

llvmpipe reads ``LP_NUM_THREADS`` when the context is created, so each thread count runs in its own
process: ``bench.py`` starts this file as a worker per thread count for the whole run and asks it
for a few frames at a time, in turn with persp (``python llvmpipe.py``, one JSON request a line:
``worker.py``).
"""

from __future__ import annotations

import argparse
import ctypes
import os
import sys
import time

import numpy as np

import scenes
import worker

GL_COLOR, GL_DEPTH = 0x1800, 0x1801

VERTEX_SHADER = """
#version 330
in vec4 in_pos;
#if N_ATTR > 0
in ATTR_T in_attr;
out ATTR_T vs_attr;
#endif
void main() {
    gl_Position = in_pos;
#if N_ATTR > 0
    vs_attr = in_attr;
#endif
}
"""

# nvdiffrast's way to barycentrics on indexed meshes: corner i of each triangle gets weight e_i.
GEOMETRY_SHADER = """
#version 330
layout(triangles) in;
layout(triangle_strip, max_vertices = 3) out;
#if N_ATTR > 0
in ATTR_T vs_attr[];
out ATTR_T v_attr;
#endif
out vec3 v_bary;
void main() {
    for (int i = 0; i < 3; i++) {
        gl_Position = gl_in[i].gl_Position;
        gl_PrimitiveID = gl_PrimitiveIDIn;
        v_bary = vec3(i == 0, i == 1, i == 2);
#if N_ATTR > 0
        v_attr = vs_attr[i];
#endif
        EmitVertex();
    }
    EndPrimitive();
}
"""

FRAGMENT_SHADER = """
#version 330
in vec3 v_bary;
#if N_ATTR > 0
in ATTR_T v_attr;
layout(location = 3) out vec4 o_attr;
#endif
#if TEXTURED
uniform sampler2D u_tex;
#endif
layout(location = 0) out int o_id;
layout(location = 1) out vec4 o_bary_depth;
layout(location = 2) out float o_w;
void main() {
    o_id = gl_PrimitiveID;
    o_bary_depth = vec4(v_bary, gl_FragCoord.z * 2.0 - 1.0);
    o_w = 1.0 / gl_FragCoord.w;
#if TEXTURED
    o_attr = texture(u_tex, v_attr.xy);
#elif N_ATTR > 0
    o_attr = vec4(v_attr ATTR_PAD);
#endif
}
"""


class ClearBuffers:
    """``glClearBufferiv`` / ``glClearBufferfv``, which moderngl does not expose: its
    ``Framebuffer.clear`` writes float bits into integer targets, and persp's empty pixel is
    ``tri_id = -1`` with ``depth = w = +inf``."""

    def __init__(self) -> None:
        egl = ctypes.CDLL("libEGL.so.1")
        egl.eglGetProcAddress.restype = ctypes.c_void_p
        egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]

        def load(name: bytes, elem):
            addr = egl.eglGetProcAddress(name)
            if not addr:
                raise OSError(f"eglGetProcAddress found no {name.decode()}")
            return ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.c_int, ctypes.POINTER(elem))(addr)

        self._iv = load(b"glClearBufferiv", ctypes.c_int)
        self._fv = load(b"glClearBufferfv", ctypes.c_float)

    def int(self, draw_buffer: int, value: int) -> None:
        self._iv(GL_COLOR, draw_buffer, (ctypes.c_int * 4)(value, 0, 0, 0))

    def float(self, draw_buffer: int, rgba: tuple[float, float, float, float]) -> None:
        self._fv(GL_COLOR, draw_buffer, (ctypes.c_float * 4)(*rgba))

    def depth(self, value: float) -> None:
        self._fv(GL_DEPTH, 0, (ctypes.c_float * 1)(value))


def create_context():
    """A surfaceless EGL context; raises RuntimeError unless its renderer is llvmpipe."""
    import moderngl

    ctx = moderngl.create_standalone_context(backend="egl")
    renderer = ctx.info["GL_RENDERER"]
    if "llvmpipe" not in renderer:
        raise RuntimeError(f"the EGL context renders with {renderer!r}, not llvmpipe")
    return ctx


def describe(ctx) -> str:
    return f"{ctx.info['GL_RENDERER']}, {ctx.info['GL_VERSION']}, LP_NUM_THREADS={os.environ.get('LP_NUM_THREADS', 'unset')}"


class Renderer:
    """One scene's GL objects, made once; :meth:`frame` renders one timed frame."""

    def __init__(self, ctx, scene: scenes.Scene, textured: bool = False) -> None:
        import moderngl

        self.ctx, self.scene = ctx, scene
        self.clear = ClearBuffers()
        h, w = scene.res
        n_attr = 0 if scene.attr is None else scene.attr.shape[1]
        if n_attr > 4:
            raise ValueError(f"scene {scene.name}: at most 4 attributes, got {n_attr}")
        self.textured = textured and scene.texture is not None
        defines = {
            "N_ATTR": str(n_attr),
            "ATTR_T": {0: "float", 1: "float", 2: "vec2", 3: "vec3", 4: "vec4"}[n_attr],
            "ATTR_PAD": {0: "", 1: ", 0, 0, 0", 2: ", 0, 0", 3: ", 0", 4: ""}[n_attr],
            "TEXTURED": "1" if self.textured else "0",
        }
        self.prog = ctx.program(
            vertex_shader=_with_defines(VERTEX_SHADER, defines),
            geometry_shader=_with_defines(GEOMETRY_SHADER, defines),
            fragment_shader=_with_defines(FRAGMENT_SHADER, defines),
        )
        # The arrays persp receives, uploaded every frame into buffers made once.
        self.streams = [scene.pos, scene.tri]
        content = [(0, "4f", "in_pos")]
        if n_attr:
            self.streams.append(scene.attr)
            content.append((2, f"{n_attr}f", "in_attr"))
        self.vbos = [ctx.buffer(reserve=s.nbytes) for s in self.streams]
        self.vao = ctx.vertex_array(
            self.prog,
            [(self.vbos[i], fmt, name) for i, fmt, name in content],
            index_buffer=self.vbos[1],
            index_element_size=4,
        )
        if self.textured:
            tex = ctx.texture(scene.texture.shape[1::-1], 4, np.ascontiguousarray(scene.texture[::-1]))
            tex.build_mipmaps()
            tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
            tex.repeat_x = tex.repeat_y = True
            tex.use(0)
            self.prog["u_tex"].value = 0
            self.texture = tex

        size = (w, h)
        targets = [ctx.renderbuffer(size, 1, dtype="i4"), ctx.renderbuffer(size, 4, dtype="f4"), ctx.renderbuffer(size, 1, dtype="f4")]
        # GL reads rows bottom-up; persp's row 0 is the top, so the outputs are flipped views.
        self.tri_id_raw = np.empty((h, w), np.int32)
        self.bary_depth_raw = np.empty((h, w, 4), np.float32)
        self.w_raw = np.empty((h, w), np.float32)
        self.reads = [(self.tri_id_raw, 1, 0, "i4"), (self.bary_depth_raw, 4, 1, "f4"), (self.w_raw, 1, 2, "f4")]
        self.attr_raw = None
        if n_attr or self.textured:
            targets.append(ctx.renderbuffer(size, 4, dtype="f4"))
            self.attr_raw = np.empty((h, w, 4), np.float32)
            self.reads.append((self.attr_raw, 4, 3, "f4"))
        self.fbo = ctx.framebuffer(targets, ctx.depth_renderbuffer(size))
        for arr, *_ in self.reads:
            arr.fill(0)  # fault the pages in before the first timed frame

        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = "<"
        ctx.front_face = "ccw"
        if scene.cull == "none":
            ctx.disable(moderngl.CULL_FACE)
        else:
            ctx.enable(moderngl.CULL_FACE)
            ctx.cull_face = scene.cull

    def frame(self) -> dict[str, float]:
        """Upload, clear, draw, finish, read back; returns the three phase times in ms."""
        t0 = time.perf_counter()
        for vbo, stream in zip(self.vbos, self.streams):
            vbo.write(stream)
        self.fbo.use()
        self.clear.int(0, -1)
        self.clear.float(1, (0.0, 0.0, 0.0, float("inf")))
        self.clear.float(2, (float("inf"),) * 4)
        if self.attr_raw is not None:
            self.clear.float(3, (0.0,) * 4)
        self.clear.depth(1.0)
        t1 = time.perf_counter()
        self.vao.render()
        self.ctx.finish()
        t2 = time.perf_counter()
        for arr, comps, attachment, dtype in self.reads:
            self.fbo.read_into(arr, components=comps, attachment=attachment, dtype=dtype)
        t3 = time.perf_counter()
        return {"upload": 1e3 * (t1 - t0), "draw": 1e3 * (t2 - t1), "readback": 1e3 * (t3 - t2)}

    def release(self) -> None:
        self.vao.release()
        self.fbo.release()

    def outputs(self) -> dict[str, np.ndarray]:
        """The last frame's G-buffer, row 0 on top, as persp lays it out."""
        out = {
            "tri_id": self.tri_id_raw[::-1],
            "bary": self.bary_depth_raw[::-1, :, :3],
            "depth": self.bary_depth_raw[::-1, :, 3],
            "w": self.w_raw[::-1],
        }
        if self.attr_raw is not None:
            c = 4 if self.textured else self.scene.attr.shape[1]
            out["attr"] = self.attr_raw[::-1, :, :c]
        return out


def _with_defines(src: str, defines: dict[str, str]) -> str:
    head, rest = src.strip().split("\n", 1)
    return "\n".join([head] + [f"#define {k} {v}" for k, v in defines.items()] + [rest])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="llvmpipe worker of the persp bench (one thread count per process): "
                                "reads one JSON request a line on stdin, answers one JSON line on stdout")
    p.add_argument("--quick", action="store_true")
    p.add_argument("--textured", action="store_true", help="sample S4's texture (only when persp can too)")
    args = p.parse_args(argv)
    ctx = create_context()
    return worker.serve(worker.Worker(lambda scene: Renderer(ctx, scene, args.textured), args.quick), describe(ctx))


if __name__ == "__main__":
    sys.exit(main())
