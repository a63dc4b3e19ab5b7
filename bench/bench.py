"""persp against Mesa's llvmpipe, side by side on the standard scenes of issue 3.

Run it through ``scripts/bench.sh`` (which sets up bench/.venv), or with that venv's python::

    bench/.venv/bin/python bench/bench.py [--scenes S1,S3] [--frames 10] [--threads 1,2] [--quick] [--markdown]

It keeps one llvmpipe worker process per thread count (``llvmpipe.py``: ``LP_NUM_THREADS`` is read
when the GL context is made) and times persp in this process. Each case's ``--frames`` frames are
taken in ``--rounds`` rounds; a round asks every thread count of each side, in turn, for its share
(after one warm-up frame; the first round warms up ``--warmup``). So the two sides and the thread
counts sample the same moments of a shared machine, whose speed changes from second to second,
instead of one side running in a slow spell and the other in a fast one. It prints:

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
    p.add_argument("--rounds", type=int, default=5, help="rounds the frames are taken in, in turn over the sides and thread counts (default 5)")
    p.add_argument("--threads", default="1,2", help="comma-separated thread counts (default 1,2)")
    p.add_argument("--quick", action="store_true", help="small scenes, for a smoke test")
    p.add_argument("--markdown", action="store_true", help="print the tables as Markdown")
    p.add_argument("--json", type=Path, help="also write every timing here")
    p.add_argument("--mitsuba-python", type=Path, default=HERE / ".venv-mitsuba" / "bin" / "python",
                   help="the python with Mitsuba 3 installed (default: bench/.venv-mitsuba, which scripts/bench.sh makes)")
    p.add_argument("--no-mitsuba", action="store_true", help="leave Mitsuba out")
    args = p.parse_args(argv)
    try:
        args.threads = [int(t) for t in args.threads.split(",")]
    except ValueError:
        p.error(f"--threads: expected comma-separated integers, got {args.threads!r}")
    if not args.threads or min(args.threads) < 1:
        p.error("--threads: each count must be at least 1")
    if args.frames < 1 or args.warmup < 0 or args.rounds < 1:
        p.error("--frames and --rounds must be at least 1, --warmup at least 0")
    try:
        args.cases = scenes.select(args.scenes)
    except ValueError as e:
        p.error(str(e))
    return args


class PeerWorker:
    """A peer's worker process (``llvmpipe.py``, ``mitsuba_rays.py``; ``worker.py`` has the
    protocol) at one thread count, for the whole run."""

    def __init__(self, side: str, threads: int, cmd: list[str], env: dict[str, str], tmp: Path) -> None:
        self.side, self.threads, self.log = side, threads, tmp / f"{side}-{threads}.log"
        with self.log.open("w") as log:
            self.proc = subprocess.Popen(cmd, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log, text=True)
        self.renderer = self._reply()["renderer"]

    def _reply(self) -> dict:
        line = self.proc.stdout.readline()
        reply = json.loads(line) if line else {"error": f"the worker exited:\n{self.log.read_text()}"}
        if "error" in reply:
            raise RuntimeError(f"{self.side} worker at {self.threads} threads failed:\n{reply['error']}")
        return reply

    def request(self, **cmd) -> dict:
        self.proc.stdin.write(json.dumps(cmd) + "\n")
        self.proc.stdin.flush()
        return self._reply()

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


def peer_workers(args: argparse.Namespace, tmp: Path) -> dict[str, dict[int, PeerWorker]]:
    """The peers' workers per side and thread count: llvmpipe always, Mitsuba unless left out
    (``--no-mitsuba``, or its python missing: then a note on stderr)."""
    quick = ["--quick"] * args.quick
    gl_cmd = [sys.executable, str(HERE / "llvmpipe.py")] + quick + ["--textured"] * (persp_runner.sample_texture is not None)
    peers = {"llvmpipe": {t: PeerWorker("llvmpipe", t, gl_cmd, dict(os.environ, LP_NUM_THREADS=str(t), GALLIUM_DRIVER="llvmpipe"), tmp)
                          for t in args.threads}}
    if args.no_mitsuba:
        return peers
    if not args.mitsuba_python.exists():
        print(f"bench: Mitsuba left out: no {args.mitsuba_python} (scripts/bench.sh makes it; --no-mitsuba hides this)", file=sys.stderr)
        return peers
    mi_cmd = [str(args.mitsuba_python), str(HERE / "mitsuba_rays.py")] + quick
    peers["mitsuba"] = {t: PeerWorker("mitsuba", t, mi_cmd + ["--threads", str(t)], dict(os.environ), tmp) for t in args.threads}
    return peers


def extend(into: dict, times: dict) -> None:
    """Appends each list of ``times`` to the same key of ``into``."""
    for k, v in times.items():
        into.setdefault(k, []).extend(v)


def time_case(case: str, scene: scenes.Scene, peers: dict, args: argparse.Namespace) -> tuple[dict, dict]:
    """The case's frames, in rounds over every side and thread count (module doc); returns the
    times per thread count (with each peer's setup time, Mitsuba's BVH build) and the persp
    runners (for their last outputs)."""
    runners = {t: persp_runner.PerspRunner(scene, t) for t in args.threads}
    times = {t: {"persp": {}, "load": load_average(), "setup_ms": {}} | {side: {} for side in peers} for t in args.threads}
    rounds = min(args.rounds, args.frames)
    for i in range(rounds):
        n = args.frames // rounds + (i < args.frames % rounds)
        warmup = args.warmup if i == 0 else min(args.warmup, 1)
        for t in args.threads:
            for side, workers in peers.items():
                reply = workers[t].request(op="frames", case=case, frames=n, warmup=warmup)
                extend(times[t][side], reply["times"])
                times[t]["setup_ms"][side] = reply["setup_ms"]
            extend(times[t].setdefault("persp_first", {}), {k: [v] for k, v in runners[t].first_call().items()})
            for mode, m in runners[t].time(n, warmup).items():
                if m is None:  # persp has no out= for this mode: the report prints n/a
                    times[t]["persp"][mode] = None
                else:
                    extend(times[t]["persp"].setdefault(mode, {}), m)
    return times, runners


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


def load_dump(worker: PeerWorker, case: str, tmp: Path) -> dict[str, np.ndarray]:
    """The peer's last frame of ``case``, saved by the worker and loaded here."""
    worker.request(op="dump", case=case, dir=str(tmp))
    out = {k: np.load(tmp / f"{case}.{k}.npy") for k in ("tri_id", "bary", "attr") if (tmp / f"{case}.{k}.npy").exists()}
    for f in tmp.glob(f"{case}.*.npy"):
        f.unlink()
    return out


def compare_rays(scene: scenes.Scene, p: dict, mi: dict) -> dict:
    """persp against Mitsuba's pixel-centre rays: the same checks as :func:`compare`, no attributes."""
    a = check.agreement(p, mi)
    a["mi_f64"] = check.bary_error_f64(scene.pos, scene.tri, mi["tri_id"], mi["bary"]).get("bary_max")
    return a


def compare(scene: scenes.Scene, p: dict, gl: dict) -> dict:
    a = check.agreement(p, gl)
    a["persp_f64"] = check.bary_error_f64(scene.pos, scene.tri, p["tri_id"], p["bary"]).get("bary_max")
    a["gl_f64"] = check.bary_error_f64(scene.pos, scene.tri, gl["tri_id"], gl["bary"]).get("bary_max")
    if "attr" in p and "attr" in gl:
        both = (p["tri_id"] == gl["tri_id"]) & (p["tri_id"] >= 0)
        a["attr_max"] = float(np.abs(p["attr"][both] - gl["attr"][both]).max()) if both.any() else None
    return a


def run(args: argparse.Namespace) -> dict:
    results: dict = {"machine": machine(), "cases": {}, "renderers": {}}
    print(results["machine"], file=sys.stderr)
    with tempfile.TemporaryDirectory(prefix="persp-bench-") as tmpdir:
        tmp = Path(tmpdir)
        peers = peer_workers(args, tmp)
        try:
            results["renderers"] = {side: sorted({w.renderer for w in ws.values()}) for side, ws in peers.items()}
            for case in args.cases:
                print(f"{case} ...", file=sys.stderr)
                scene = scenes.build(case, args.quick)
                times, runners = time_case(case, scene, peers, args)
                res = results["cases"][case] = {"triangles": len(scene.tri), "res": scene.res, "threads": times}
                first = args.threads[0]
                res["reuse"] = runners[first].reuse
                outs = runners[first].outputs()
                # persp promises the same bytes at every thread count; the last frames show it.
                res["same_bytes"] = all(np.array_equal(outs[k].view(np.uint8), runners[t].outputs()[k].view(np.uint8))
                                        for t in args.threads[1:] for k in outs)
                res["check"] = compare(scene, outs, load_dump(peers["llvmpipe"][first], case, tmp))
                if "mitsuba" in peers:
                    res["check_mitsuba"] = compare_rays(scene, outs, load_dump(peers["mitsuba"][first], case, tmp))
                res["covered"] = int((outs["tri_id"] >= 0).sum())
                res["output_bytes"] = runners[first].output_bytes()
                del outs, runners
                res["fresh_floor"] = {t: floor.measure(res["output_bytes"], t, args.rounds, fresh=True) for t in args.threads}
        finally:
            for ws in peers.values():
                for w in ws.values():
                    w.close()
        if "S1-4K" in args.cases:
            h, w = scenes.build("S1-4K", args.quick).res
            nbytes = floor.GBUFFER_BYTES_PER_PIXEL * h * w
            results["floor"] = {"bytes": nbytes, "threads": {t: floor.measure(nbytes, t, args.frames) for t in args.threads}}
    return results


def frames(res: dict, t: int, side: str) -> list[float]:
    """Frame times (ms) of one side of a case at ``t`` threads, as the ratio takes them: persp
    into reused outputs where it has ``out=`` (else fresh), llvmpipe with upload and readback,
    Mitsuba's rays traced and handed over as numpy arrays."""
    r = res["threads"][t][side]
    if side == "llvmpipe":
        return per_frame(r, ("upload", "draw", "readback"))
    if side == "mitsuba":
        return per_frame(r, ("trace", "numpy"))
    return per_frame(r["reused"] or r["fresh"], ("raster", "interp"))


def raster_ms(res: dict, t: int) -> float:
    """The median rasterize part (ms) of persp's frames in :func:`frames`."""
    p = res["threads"][t]["persp"]
    return median((p["reused"] or p["fresh"])["raster"])


# Issue 3's targets: frame-time ratio at 2 threads, S1-4K's G-buffer against the memory floor at
# 2 threads, and the 1 -> 2 thread speed-up on S1-S3.
RATIO_TARGET, FLOOR_TARGET, SCALING_TARGET = 0.5, 2.0, 1.7
# Issue 17's: a loop of plain calls against the out= frame, the first plain call against the
# fresh-memory floor for its bytes, and the plain call against Mitsuba, all at 2 threads.
PLAIN_TARGET, FIRST_TARGET, MITSUBA_TARGET = 1.2, 1.5, 0.5
SCALING_SCENES = ("S1-4K", "S1-1080", "S2", "S2-cull", "S3")


def targets(results: dict, args: argparse.Namespace) -> list[list[str]]:
    """Rows ``[target, scene, measured, met]`` for the targets this run measured (medians)."""
    rows, cases = [], results["cases"]
    verdict = lambda ok: "yes" if ok else "NO"
    if 2 in args.threads:
        for case, res in cases.items():
            ratio = median(frames(res, 2, "persp")) / median(frames(res, 2, "llvmpipe"))
            rows.append([f"persp / llvmpipe <= {RATIO_TARGET}", case, f"{ratio:.2f}", verdict(ratio <= RATIO_TARGET)])
        if "floor" in results and 2 in results["floor"]["threads"]:
            _, fms = floor.best(results["floor"]["threads"][2])
            x = raster_ms(cases["S1-4K"], 2) / fms
            rows.append([f"G-buffer / memory floor <= {FLOOR_TARGET}x", "S1-4K", f"{x:.2f}x", verdict(x <= FLOOR_TARGET)])
    if 2 in args.threads:
        for case, res in cases.items():
            r = res["threads"][2]
            plain = median(per_frame(r["persp"]["fresh"], ("raster", "interp")))
            if r["persp"]["reused"]:
                x = plain / median(per_frame(r["persp"]["reused"], ("raster", "interp")))
                rows.append([f"plain / out= <= {PLAIN_TARGET}", case, f"{x:.2f}", verdict(x <= PLAIN_TARGET)])
            x = median(per_frame(r["persp_first"], ("raster", "interp"))) / floor.best(res["fresh_floor"][2])[1]
            rows.append([f"first call / fresh floor <= {FIRST_TARGET}", case, f"{x:.2f}", verdict(x <= FIRST_TARGET)])
            if "mitsuba" in r:
                x = plain / median(frames(res, 2, "mitsuba"))
                rows.append([f"plain / mitsuba <= {MITSUBA_TARGET}", case, f"{x:.2f}", verdict(x <= MITSUBA_TARGET)])
    if 1 in args.threads and 2 in args.threads:
        for case in (c for c in SCALING_SCENES if c in cases):
            x = median(frames(cases[case], 1, "persp")) / median(frames(cases[case], 2, "persp"))
            rows.append([f"1 -> 2 threads >= {SCALING_TARGET}x", case, f"{x:.2f}x", verdict(x >= SCALING_TARGET)])
    return rows


def report(results: dict, args: argparse.Namespace) -> str:
    md = args.markdown
    out = [f"Machine: {results['machine']}"] + [f"{side}: {'; '.join(r)}" for side, r in results["renderers"].items()] + [""]
    with_mi = "mitsuba" in results["renderers"]
    rows = []
    for case, res in results["cases"].items():
        for t, r in res["threads"].items():
            p, gl = r["persp"], r["llvmpipe"]
            fresh = per_frame(p["fresh"], ("raster", "interp"))
            reused = per_frame(p["reused"], ("raster", "interp")) if p["reused"] else None
            gl_full, gl_noread = frames(res, t, "llvmpipe"), per_frame(gl, ("upload", "draw"))
            best = frames(res, t, "persp")
            sec = median(best) / 1e3
            raster = raster_ms(res, t)
            plain = median(fresh)
            rows.append([case, str(t), stat(fresh), stat(reused), f"{plain / median(best):.2f}", f"{raster:.1f}", stat(gl_full),
                         stat(gl_noread), f"{plain / median(gl_full):.2f}", f"{median(best) / median(gl_full):.2f}",
                         f"{plain / median(gl_noread):.2f}", f"{min(best) / min(gl_full):.2f}",
                         f"{res['triangles'] / sec / 1e6:.3g}",
                         f"{res['covered'] / sec / 1e6:.3g}", f"{r['load']:.1f}"])
            if with_mi:
                mi = frames(res, t, "mitsuba")
                rows[-1][-1:-1] = [stat(mi), f"{r['setup_ms']['mitsuba']:.0f}", f"{plain / median(mi):.2f}", f"{median(best) / median(mi):.2f}"]
    out.append("Frame times in ms, median [min-max]. 'plain' is persp.rasterize returning new arrays (what a "
               "loop of plain calls gets), 'out=' reuses the previous frame's buffers; llvmpipe includes "
               "upload and readback, 'no readback' leaves the frame in its framebuffer (the strict comparison).")
    out.append("'persp raster' is the rasterize part of the out= column (the rest is interpolate); "
               "'ratio of mins' is the less load-sensitive out= / llvmpipe ratio of the fastest frames; "
               "'load' is the 1-minute load average when the case started (the bench's own threads included).")
    if with_mi:
        out.append("'mitsuba' is Mitsuba 3's frame (a ray per pixel centre: rays, trace, ids and barycentrics into numpy "
                   "arrays); 'mitsuba BVH' its BVH build for the case, once, outside the frames.")
    mi_heads = ["mitsuba", "mitsuba BVH", "plain / mitsuba", "out= / mitsuba"] if with_mi else []
    out.append(table(["scene", "thr", "persp plain", "persp out=", "plain / out=", "persp raster", "llvmpipe", "llvmpipe no readback",
                      "plain / llvmpipe", "out= / llvmpipe", "plain / no readback", "ratio of mins", "persp Mtri/s",
                      "persp Mfrag/s"] + mi_heads + ["load"], rows, md))

    lo, hi = min(args.threads), max(args.threads)
    if lo != hi:
        rows = []
        for case, res in results["cases"].items():
            sp = []
            for side in ("persp", "llvmpipe"):
                few, many = frames(res, lo, side), frames(res, hi, side)
                sp.append(f"{median(few) / median(many):.2f}x")
                sp.append(f"{min(few) / min(many):.2f}x")
            rows.append([case] + sp)
        out += ["", f"Speed-up from {lo} to {hi} threads:", table(["scene", "persp", "persp by min", "llvmpipe", "llvmpipe by min"], rows, md)]

    if "floor" in results:
        f = results["floor"]
        s1 = results["cases"]["S1-4K"]
        rows = []
        for t, methods in f["threads"].items():
            name, fms = floor.best(methods)
            raster = raster_ms(s1, t)
            rows.append([str(t), f"{fms:.1f} ({name})", f"{f['bytes'] / fms / 1e6:.1f}", f"{raster:.1f}", f"{raster / fms:.2f}"])
        out += ["", f"Memory-write floor for S1-4K's G-buffer ({f['bytes'] / 1e6:.0f} MB, "
                f"{floor.GBUFFER_BYTES_PER_PIXEL} B/px), pre-faulted, non-zero bytes (floor.py says why):",
                table(["thr", "floor ms", "GB/s", "persp rasterize ms", "persp / floor"], rows, md)]

    rows = []
    for case, res in results["cases"].items():
        for t, r in res["threads"].items():
            first = per_frame(r["persp_first"], ("raster", "interp"))
            name, fms = floor.best(res["fresh_floor"][t])
            pages = res["output_bytes"] / 4096
            rows.append([case, str(t), stat(first), f"{res['output_bytes'] / 1e6:.0f}", f"{median(r['persp_first']['faults']) / pages:.2f}",
                         f"{fms:.1f} ({name})", f"{median(first) / fms:.2f}"])
    out += ["", f"First plain call: every output in fresh memory (the pool emptied first), one per round, against the "
            f"fresh-memory floor for its bytes (a new numpy array written once, floor.py), measured after the case; "
            f"'faults / 4K page' counts the call's minor page faults (huge pages fault once per 512):",
            table(["scene", "thr", "first call ms", "MB", "faults / 4K page", "fresh floor ms", "first / floor"], rows, md)]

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
    if with_mi:
        rows = [[case, f"{100 * c['id_agree']:.3f}%", f"{100 * c['covered_gl']:.1f}%", fmt(c.get("bary_max")), fmt(c.get("bary_p999")),
                 fmt(c["mi_f64"])] for case, c in ((case, res["check_mitsuba"]) for case, res in results["cases"].items())]
        out += ["", "Agreement with Mitsuba (first thread count), the same checks:",
                table(["scene", "tri_id agree", "covered mitsuba", "bary max", "bary p99.9", "mitsuba vs f64"], rows, md)]
    low = [f"{case} ({name})" for case, res in results["cases"].items() for name, key in (("llvmpipe", "check"), ("mitsuba", "check_mitsuba"))
           if key in res and res[key]["id_agree"] < 0.99]
    if low:
        out.append(f"WARNING: tri_id agreement below 99% on {', '.join(low)}: the sides may not draw the same thing.")
    differ = [case for case, res in results["cases"].items() if not res["same_bytes"]]
    out.append(f"persp's outputs at {', '.join(map(str, args.threads))} threads: "
               + (f"DIFFERENT on {', '.join(differ)}" if differ else "the same bytes on every scene") + ".")
    reuse = [res["reuse"] for res in results["cases"].values()]
    interp = [r["interpolate"] for r in reuse if "interpolate" in r]
    out.append(f"persp out=: rasterize {'yes' if all(r['rasterize'] for r in reuse) else 'no'}, "
               f"interpolate {'yes' if interp and all(interp) else 'no (a new array each frame)'}.")
    out.append(f"Load average at the end: {load_average():.2f} (it counts the bench itself, up to one per "
               "thread it ran; more than that means something else was running and the numbers are noisy).")
    # The quick scenes are small stand-ins: the targets are for the standard ones.
    rows = [] if args.quick else targets(results, args)
    if rows:
        missed = [f"{r[1]} ({r[0]}: {r[2]})" for r in rows if r[3] != "yes"]
        out += ["", "Issues 3's and 17's targets in this run (medians):", table(["target", "scene", "measured", "met"], rows, md),
                f"Met {len(rows) - len(missed)} of {len(rows)}" + (f"; missed: {'; '.join(missed)}." if missed else ".")]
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
