"""persp against Mesa's llvmpipe, side by side on the standard scenes of issue 3.

Run it through ``scripts/bench.sh`` (which sets up bench/.venv), or with that venv's python::

    bench/.venv/bin/python bench/bench.py [--scenes S1,S3] [--frames 10] [--threads 1,2] [--quick] [--markdown]

For each scene case and thread count it starts an llvmpipe worker process (``llvmpipe.py``:
``LP_NUM_THREADS`` is read when the GL context is made), then times persp in this process, so the
two sides run back to back under the same machine load. Each side warms up, then times
``--frames`` frames. It prints:

1. frame times: median and min-max in ms; persp "reused" (``out=`` buffers, the column the ratio
   uses when persp has it) and "fresh" (new outputs each frame); llvmpipe from arrays to arrays
   read back, and without the readback; the ratio persp / llvmpipe; persp's triangles per second
   (triangles submitted) and fragments per second (pixels covered in the final image);
2. the speed-up from the fewest to the most threads, per scene and side;
3. for S1 at 4K, the memory-write floor for the G-buffer's bytes, measured in the same run;
4. the agreement of the two outputs (tri_id maps, barycentrics) and each side's barycentric error
   against float64, so that a bench measuring the wrong thing shows up.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path
from statistics import median

import numpy as np

import check
import floor
import persp_runner
import scenes

HERE = Path(__file__).resolve().parent


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenes", help="comma-separated scenes or cases (S1..S4, S1-4K, S2-cull, ...); default: all")
    p.add_argument("--frames", type=int, default=10, help="timed frames per case and side (default 10)")
    p.add_argument("--warmup", type=int, default=2, help="untimed frames first (default 2)")
    p.add_argument("--threads", default="1,2", help="comma-separated thread counts (default 1,2)")
    p.add_argument("--quick", action="store_true", help="small scenes, for a smoke test")
    p.add_argument("--markdown", action="store_true", help="print the tables as Markdown")
    p.add_argument("--json", type=Path, help="also write every timing here")
    args = p.parse_args(argv)
    try:
        args.threads = [int(t) for t in args.threads.split(",")]
    except ValueError:
        p.error(f"--threads: expected comma-separated integers, got {args.threads!r}")
    if not args.threads or min(args.threads) < 1:
        p.error("--threads: each count must be at least 1")
    if args.frames < 1 or args.warmup < 0:
        p.error("--frames must be at least 1 and --warmup at least 0")
    try:
        args.cases = scenes.select(args.scenes)
    except ValueError as e:
        p.error(str(e))
    return args


def run_llvmpipe(case: str, threads: int, args: argparse.Namespace, tmp: Path, dump: bool) -> dict:
    """One llvmpipe worker process for one case at one thread count."""
    out = tmp / f"gl-{case}-{threads}.json"
    cmd = [sys.executable, str(HERE / "llvmpipe.py"), "--cases", case, "--frames", str(args.frames),
           "--warmup", str(args.warmup), "--json", str(out)]
    cmd += ["--quick"] * args.quick + ["--dump", str(tmp)] * dump
    cmd += ["--textured"] * (persp_runner.sample_texture is not None)
    env = dict(os.environ, LP_NUM_THREADS=str(threads), GALLIUM_DRIVER="llvmpipe")
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"llvmpipe worker failed for {case} at {threads} threads:\n{proc.stderr}")
    result = json.loads(out.read_text())
    return {"renderer": result["renderer"], **result["cases"][case]}


def per_frame(times: dict[str, list[float]], keys: tuple[str, ...]) -> list[float]:
    return [sum(parts) for parts in zip(*(times[k] for k in keys))]


def stat(ms: list[float] | None) -> str:
    if not ms:
        return "n/a"
    return f"{median(ms):.1f} [{min(ms):.1f}-{max(ms):.1f}]"


def table(headers: list[str], rows: list[list[str]], markdown: bool) -> str:
    if markdown:
        lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
        return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])
    widths = [max(len(str(c)) for c in col) for col in zip(headers, *rows)]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    return "\n".join([fmt.format(*headers), fmt.format(*("-" * w for w in widths))] + [fmt.format(*r) for r in rows])


def load_average() -> float:
    """The 1-minute load average (the machine is shared; a busy one slows both sides)."""
    return float(Path("/proc/loadavg").read_text().split()[0])


def machine() -> str:
    cpu = next((ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines()
                if ln.startswith("model name")), platform.processor())
    return (f"{datetime.date.today()}, {cpu}, {os.cpu_count()} cores; "
            f"persp {persp_runner.persp.__version__}, numpy {np.__version__}, Python {platform.python_version()}")


def compare(scene: scenes.Scene, p: dict, gl: dict) -> dict:
    a = check.agreement(p, gl)
    a["persp_f64"] = check.bary_error_f64(scene.pos, scene.tri, p["tri_id"], p["bary"]).get("bary_max")
    a["gl_f64"] = check.bary_error_f64(scene.pos, scene.tri, gl["tri_id"], gl["bary"]).get("bary_max")
    if "attr" in p and "attr" in gl:
        both = (p["tri_id"] == gl["tri_id"]) & (p["tri_id"] >= 0)
        a["attr_max"] = float(np.abs(p["attr"][both] - gl["attr"][both]).max()) if both.any() else None
    return a


def run(args: argparse.Namespace) -> dict:
    results: dict = {"machine": machine(), "cases": {}, "renderers": set()}
    print(results["machine"], file=sys.stderr)
    with tempfile.TemporaryDirectory(prefix="persp-bench-") as tmpdir:
        tmp = Path(tmpdir)
        for case in args.cases:
            scene = scenes.build(case, args.quick)
            res = results["cases"][case] = {"triangles": len(scene.tri), "res": scene.res, "threads": {}}
            for i, t in enumerate(args.threads):
                load = load_average()
                print(f"{case}: {t} thread(s) ...", file=sys.stderr)
                gl = run_llvmpipe(case, t, args, tmp, dump=i == 0)
                results["renderers"].add(gl.pop("renderer"))
                pt, runner = persp_runner.run_case(scene, t, args.frames, args.warmup)
                res["threads"][t] = {"persp": pt, "llvmpipe": gl, "load": load}
                res["reuse"] = runner.reuse
                outs = runner.outputs()
                if i == 0:
                    gl_out = {k: np.load(tmp / f"{case}.{k}.npy") for k in ("tri_id", "bary", "attr") if (tmp / f"{case}.{k}.npy").exists()}
                    res["check"] = compare(scene, outs, gl_out)
                    res["covered"] = int((outs["tri_id"] >= 0).sum())
                    del gl_out
                del runner, outs
        if "S1-4K" in args.cases:
            h, w = scenes.build("S1-4K", args.quick).res
            nbytes = floor.GBUFFER_BYTES_PER_PIXEL * h * w
            results["floor"] = {"bytes": nbytes, "threads": {t: floor.measure(nbytes, t, args.frames) for t in args.threads}}
    results["renderers"] = sorted(results["renderers"])
    return results


def report(results: dict, args: argparse.Namespace) -> str:
    md = args.markdown
    out = [f"Machine: {results['machine']}", f"llvmpipe: {'; '.join(results['renderers'])}", ""]
    rows = []
    for case, res in results["cases"].items():
        for t, r in res["threads"].items():
            p, gl = r["persp"], r["llvmpipe"]
            fresh = per_frame(p["fresh"], ("raster", "interp"))
            reused = per_frame(p["reused"], ("raster", "interp")) if p["reused"] else None
            gl_full = per_frame(gl, ("upload", "draw", "readback"))
            gl_noread = per_frame(gl, ("upload", "draw"))
            best = reused or fresh
            sec = median(best) / 1e3
            raster = median((p["reused"] or p["fresh"])["raster"])
            rows.append([case, str(t), stat(reused), stat(fresh), f"{raster:.1f}", stat(gl_full), stat(gl_noread),
                         f"{median(best) / median(gl_full):.2f}", f"{min(best) / min(gl_full):.2f}",
                         f"{res['triangles'] / sec / 1e6:.3g}",
                         f"{res['covered'] / sec / 1e6:.3g}", f"{r['load']:.1f}"])
    out.append("Frame times in ms, median [min-max]. The ratio uses persp 'reused' (out= buffers) where "
               "persp has it, else 'fresh'; llvmpipe includes upload and readback.")
    out.append("'persp raster' is the rasterize part of the ratio's persp column (the rest is interpolate); "
               "'ratio of mins' is the less load-sensitive ratio of the fastest frames; "
               "'load' is the 1-minute load average when the case started (the bench's own threads included).")
    out.append(table(["scene", "thr", "persp reused", "persp fresh", "persp raster", "llvmpipe", "llvmpipe no readback",
                      "persp/llvmpipe", "ratio of mins", "persp Mtri/s", "persp Mfrag/s", "load"], rows, md))

    lo, hi = min(args.threads), max(args.threads)
    if lo != hi:
        rows = []
        for case, res in results["cases"].items():
            sp = []
            for side in ("persp", "llvmpipe"):
                def frame(t):
                    r = res["threads"][t][side]
                    if side == "llvmpipe":
                        return per_frame(r, ("upload", "draw", "readback"))
                    return per_frame(r["reused"] or r["fresh"], ("raster", "interp"))
                sp.append(f"{median(frame(lo)) / median(frame(hi)):.2f}x")
                sp.append(f"{min(frame(lo)) / min(frame(hi)):.2f}x")
            rows.append([case] + sp)
        out += ["", f"Speed-up from {lo} to {hi} threads:", table(["scene", "persp", "persp by min", "llvmpipe", "llvmpipe by min"], rows, md)]

    if "floor" in results:
        f = results["floor"]
        s1 = results["cases"]["S1-4K"]
        rows = []
        for t, methods in f["threads"].items():
            name, fms = floor.best(methods)
            p = s1["threads"][t]["persp"]
            raster = median((p["reused"] or p["fresh"])["raster"])
            rows.append([str(t), f"{fms:.1f} ({name})", f"{f['bytes'] / fms / 1e6:.1f}", f"{raster:.1f}", f"{raster / fms:.2f}"])
        out += ["", f"Memory-write floor for S1-4K's G-buffer ({f['bytes'] / 1e6:.0f} MB, "
                f"{floor.GBUFFER_BYTES_PER_PIXEL} B/px), pre-faulted, non-zero bytes (floor.py says why):",
                table(["thr", "floor ms", "GB/s", "persp rasterize ms", "persp / floor"], rows, md)]

    rows = []
    for case, res in results["cases"].items():
        c = res["check"]
        fmt = lambda v: "n/a" if v is None else f"{v:.1e}"
        rows.append([case, f"{100 * c['id_agree']:.3f}%", f"{100 * c['covered_persp']:.1f}% / {100 * c['covered_gl']:.1f}%",
                     fmt(c.get("bary_max")), fmt(c.get("bary_p999")), fmt(c["persp_f64"]), fmt(c["gl_f64"]),
                     fmt(c.get("attr_max"))])
    out += ["", "Agreement (first thread count): tri_id equal; barycentrics where both have the same "
            "triangle; each side's max barycentric error against float64 at sampled pixels:",
            table(["scene", "tri_id agree", "covered persp / gl", "bary max", "bary p99.9", "persp vs f64",
                   "llvmpipe vs f64", "attr max"], rows, md)]
    low = [case for case, res in results["cases"].items() if res["check"]["id_agree"] < 0.99]
    if low:
        out.append(f"WARNING: tri_id agreement below 99% on {', '.join(low)}: the two sides may not draw the same thing.")
    reuse = [res["reuse"] for res in results["cases"].values()]
    interp = [r["interpolate"] for r in reuse if "interpolate" in r]
    out.append(f"persp out=: rasterize {'yes' if all(r['rasterize'] for r in reuse) else 'no'}, "
               f"interpolate {'yes' if interp and all(interp) else 'no (a new array each frame)'}.")
    out.append(f"Load average at the end: {load_average():.2f} (it counts the bench itself, up to one per "
               "thread it ran; more than that means something else was running and the numbers are noisy).")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    results = run(args)
    print(report(results, args))
    if args.json:
        tmp = args.json.with_suffix(".tmp")
        tmp.write_text(json.dumps(results, indent=1))
        tmp.rename(args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
