"""Hashes of every output plane on the bench scenes: a refactoring aid that shows outputs stayed
byte-identical (not a test: the reference is the output of an earlier build).

    python bench/output_hashes.py OUT.json [REFERENCE.json]

with the python of an environment persp is installed in. Scenes: bench/scenes.py at full size
(triangles at 1 and 2 threads, SIMD on and off, interpolation), and on S2 and S3 segments (widths
1 and 3), points (sizes 1 and 4), lines and points over a G-buffer, and a wireframe.
`bench/output_hashes.json` holds the hashes of the build before the issue 13 restructure;
given a reference, the script lists the keys whose hashes differ and exits 1 if any do.
"""
import hashlib, json, os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import numpy as np, persp, scenes

def h(*arrays):
    m = hashlib.sha256()
    for a in arrays:
        m.update(np.ascontiguousarray(a).tobytes())
    return m.hexdigest()[:16]

def planes(f):
    return h(f.tri_id, f.bary, f.depth, f.w)

out = {}
for name in scenes.CASES:
    s = scenes.build(name)
    for threads in (1, 2):
        for simd in (True, False):
            f = persp.rasterize(s.pos, s.tri, s.res, cull=s.cull, threads=threads, simd=simd)
            out[f"{name}/tri/t{threads}/simd{simd}"] = planes(f)
            if s.attr is not None and threads == 2:
                out[f"{name}/interp/simd{simd}"] = h(persp.interpolate(s.attr, f, s.tri))
    if name in ("S2", "S3"):
        f = persp.rasterize(s.pos, s.tri, s.res, cull=s.cull)
        seg = np.concatenate([s.tri[:, :2], s.tri[:, 1:]])[:200000]
        for width in (1.0, 3.0):
            for threads in (1, 2):
                g = persp.rasterize_lines(s.pos, seg, s.res, width=width, threads=threads)
                out[f"{name}/lines/w{width}/t{threads}"] = planes(g)
        for size in (1.0, 4.0):
            g = persp.rasterize_points(s.pos[:300000], s.res, size=size)
            out[f"{name}/points/s{size}"] = planes(g)
        g = persp.rasterize(s.pos, s.tri, s.res, cull=s.cull)
        persp.rasterize_lines(s.pos, seg[:50000], s.res, over=g, depth_bias=1e-4)
        persp.rasterize_points(s.pos[:50000], s.res, size=2.0, over=g)
        out[f"{name}/over"] = planes(g)
        f = persp.rasterize(s.pos, s.tri[:50000], s.res)
        persp.draw_wireframe(s.pos, s.tri[:50000], f)
        out[f"{name}/wireframe"] = planes(f)
json.dump(out, open(sys.argv[1], "w"), indent=1, sort_keys=True)
print(len(out), "hashes")
if len(sys.argv) > 2:
    reference = json.load(open(sys.argv[2]))
    differ = sorted(k for k in reference if reference[k] != out.get(k))
    print("differ:", differ or "none")
    sys.exit(1 if differ else 0)
