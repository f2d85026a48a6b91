#!/usr/bin/env python3
"""Frame benchmark: 200 moving instances through ``bump … -p`` for 2,000 frames.

The scene (generated, deterministic): three shape defs (cube, tetra, octa from the shipped
library), 200 instances in a ring, each with its own motion: tracks in all four styles (step,
linear, cspline, bspline), nested motions with repetitions through ``mapply``, ``move``
statements with ``appear``/``disappear``, arrays, and a moving camera. Every repetition is
over by T = 26 (frame 520 at the default step), so from then on each frame is the same amount of
work: a completed repetition appends its list to the instance's list (semantics §10), so frame
cost grows with the number of completed repetitions, which is not what this benchmark measures.

The run is the real command, in process: ``bump_blender.cli.bump.main([file, 0, 0.05, 2000,
-p …])``.
Its frame writer is wrapped (the frame is still written, atomically, by bump's own code) to time
each frame and to sample memory after frames 100, 1000 and 2000: the process's peak RSS
(``resource.getrusage``), its current RSS (``/proc/self/statm``), the number of objects the
garbage collector tracks and, in a second, shorter run (tracemalloc makes it ~10x slower; it
starts at T = 30, when every repetition is over), the Python heap (``tracemalloc``). Frames are
deleted once written (they would fill ~150 MB), except the last few, which are parsed back as a
check.

Memory must not grow with frames: the current RSS and traced heap at frame 2000 must be within
a few MB of frame 100. Prints a table and writes ``bench/results/bench_frames.json``.

    .venv/bin/python bench/bench_frames.py [--frames N] [--instances N] [--traced-frames N]
"""

from __future__ import annotations

import argparse
import gc
import os
import platform
import resource
import statistics
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from bench_common import write_results  # noqa: E402

from bump_blender.cli import bump  # noqa: E402
from bump_blender.core.ufo import model as m  # noqa: E402
from bump_blender.core.ufo.parser import parse_file  # noqa: E402

SAMPLES = (100, 1000, 2000)
GROWTH_LIMIT_MB = 8.0  # RSS or traced heap, frame 2000 against frame 100
STEADY_T = 30.0  # every repetition is over: the traced run starts here


def scene_text(n: int) -> str:
    shapes = ["cube", "tetra", "octa"]
    out = ["{ bench_frames: generated scene }\n",
           "c red 1 0 1;\nc green 0.8 120 1;\nc blue 0.9 240 0.8;\nc_rgb grey 0.5 0.5 0.5;\n",
           "l sun 0.7 -1 1 -1;\nl glow 0.2;\n",
           "cam view -ep 0 20 60 -vc 0 0 0 -ud 0 1 0 -va 45;\n"]
    out += [f"def {s};\n  include {s};\nend;\n" for s in shapes]
    out.append("def pair;\n  i (cube -sa 0.5);\n  i (tetra -tx 2 -sa 0.5);\nend;\n")
    out += [
        "(mdef spin 0 1 (linear -ry (0 0) (1 360)))\n",
        "(mdef hop 0 1 (cspline -ty (0 0) (0.25 1) (0.5 2) (0.75 1) (1 0)))\n",
        "(mdef wobble 0 4 (bspline -rz (0 0) (1 20) (2 -20) (3 20) (4 0))"
        " (step -sa (0 1) (2 1.2) (3 0.9)))\n",
        "(mdef orbit 0 10 (spin 0 2 5) (hop 0 1 10) (linear -tx (0 0) (10 3)))\n",
        "(mdef blink 0 2 (disappear 1 0.5))\n",
    ]
    styles = ["step", "linear", "cspline", "bspline"]
    for k in range(n):
        shape = (*shapes, "pair")[k % 4]
        color = ["red", "green", "blue", "grey"][k % 4]
        angle = 360.0 * k / n
        radius = 10 + (k % 5) * 3
        word = "a" if k % 10 == 7 else "i"
        tail = " 3 -ty 1.5" if word == "a" else ""
        out.append(f"{word} o{k} ({shape} {color} -tx {radius} -ry {angle:.3f}){tail};\n")
        style = styles[k % 4]
        kind = k % 5
        if kind == 0:
            out.append(f"(mapply o{k} (orbit {k % 7} 5 {1 + k % 4}) (blink 0 4 5))\n")
        elif kind == 1:
            out.append(f"(mapply o{k} (spin 0 {2 + k % 3} 5) (wobble 5 8 2))\n")
        elif kind == 2:
            out.append(f"(move o{k} 0 100 ({style} -tz (0 0) (25 5) (50 -5) (75 5) (100 0))"
                       f" (hop 0 2 10) (disappear {k % 40} 5) (appear {k % 40 + 2} 1))\n")
        elif kind == 3:
            out.append(f"(move o{k} 0 100 ({style} -rx (0 0) (30 90) (60 180) (100 360))"
                       f" ({style} -sa (0 1) (50 1.5) (100 1)))\n")
        else:
            out.append(f"(mapply o{k} (hop 0 1 20) (wobble 0 4 5) (orbit 10 5 2))\n")
    out.append("(move -ep 0 100 (cspline -tx (0 -20) (50 20) (100 -20)))\n")
    return "".join(out)


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def max_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # kB on Linux


def run_bump(src: Path, out_dir: Path, frames: int, step: float, traced: bool,
             initial: float = 0.0):
    """Run bump -p in process; return per-frame seconds and the memory samples."""
    samples: dict[int, dict[str, float]] = {}
    stamps: list[float] = []
    real_write = bump._write_atomic
    keep_from = frames - 3
    wanted = {s for s in SAMPLES if s <= frames} | {frames}

    def write(path: Path, text: str) -> None:
        real_write(path, text)
        k = int(path.name.rsplit(".", 1)[1])
        stamps.append(time.perf_counter())
        if k < keep_from:
            path.unlink()
        done = k + 1
        if done in wanted:
            s = {"rss_mb": rss_mb(), "max_rss_mb": max_rss_mb(),
                 "gc_objects": len(gc.get_objects())}
            if traced:
                cur, peak = tracemalloc.get_traced_memory()
                s |= {"traced_mb": cur / 2**20, "traced_peak_mb": peak / 2**20}
            samples[done] = s

    bump._write_atomic = write
    if traced:
        tracemalloc.start()
    try:
        t0 = time.perf_counter()
        rc = bump.main([str(src), str(initial), str(step), str(frames),
                        "-p", str(out_dir / "frame"), "--no-progress"])
        total = time.perf_counter() - t0
    finally:
        bump._write_atomic = real_write
        if traced:
            tracemalloc.stop()
    if rc != 0:
        raise SystemExit(f"bump exited with {rc}")
    per_frame = [b - a for a, b in zip([t0, *stamps[:-1]], stamps, strict=True)]
    return total, per_frame, samples


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=2000)
    ap.add_argument("--instances", type=int, default=200)
    ap.add_argument("--step", type=float, default=0.05, help="time increment per frame")
    ap.add_argument("--traced-frames", type=int, default=300,
                    help="frames of the tracemalloc run, which is ~10x slower (0: skip it)")
    ap.add_argument("--results", type=Path, default=HERE / "results" / "bench_frames.json")
    args = ap.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="bench_frames_") as tmp:
        tmp = Path(tmp)
        src = tmp / "scene.ufo"
        src.write_text(scene_text(args.instances))
        t0 = time.perf_counter()
        scene = parse_file(src)
        from bump_blender.core.engine.compiled_scene import CompiledScene

        anim = CompiledScene(scene)
        setup_s = time.perf_counter() - t0
        moving = len(anim.uses)
        faces0 = anim.frame(0).face_count()

        total, per_frame, samples = run_bump(src, tmp / "plain", args.frames, args.step,
                                             traced=False)
        last = parse_file(tmp / "plain" / f"frame.{args.frames - 1}")
        last_faces = sum(len(s.names) for s in last.block.walk(m.FaceChunk) if s.kind == "f")
        last_bytes = (tmp / "plain" / f"frame.{args.frames - 1}").stat().st_size
        traced_total, traced_samples = None, {}
        if args.traced_frames:
            traced_total, _, traced_samples = run_bump(src, tmp / "traced", args.traced_frames,
                                                       args.step, traced=True,
                                                       initial=STEADY_T)

    ms = [x * 1000 for x in per_frame]
    first_k = min(SAMPLES[0], len(ms))
    stats = {
        "mean_ms": statistics.fmean(ms), "median_ms": statistics.median(ms),
        "p95_ms": sorted(ms)[int(0.95 * (len(ms) - 1))], "max_ms": max(ms),
        "first_100_mean_ms": statistics.fmean(ms[:first_k]),
        "last_100_mean_ms": statistics.fmean(ms[-first_k:]),
    }
    keys = sorted(samples)
    growth_rss = samples[keys[-1]]["rss_mb"] - samples[keys[0]]["rss_mb"]
    steady_rss = (samples[keys[-1]]["rss_mb"] - samples[keys[-2]]["rss_mb"]
                  if len(keys) > 2 else None)
    growth_traced = (traced_samples[max(traced_samples)]["traced_mb"]
                     - traced_samples[min(traced_samples)]["traced_mb"]) if traced_samples else None
    flat = growth_rss < GROWTH_LIMIT_MB and (growth_traced is None
                                             or growth_traced < GROWTH_LIMIT_MB)

    print(f"bench_frames: {args.instances} instances ({moving} moving), {faces0} faces at T=0, "
          f"{args.frames} frames at step {args.step:g}; parse + resolve {setup_s:.3f} s")
    print(f"bump -p total {total:.2f} s = {total / args.frames * 1000:.2f} ms/frame "
          f"({args.frames / total:.0f} frames/s); last frame {last_faces} faces, "
          f"{last_bytes / 1e3:.0f} kB")
    print("per frame (ms): " + ", ".join(f"{k} {v:.2f}" for k, v in stats.items()))
    print(f"{'after frame':>12}{'RSS MB':>10}{'max RSS MB':>12}{'gc objects':>12}"
          f"{'traced MB':>11}{'traced peak':>13}")
    for k in keys:
        t = traced_samples.get(k, {})
        traced_cur = f"{t['traced_mb']:>11.2f}" if t else f"{'-':>11}"
        traced_peak = f"{t['traced_peak_mb']:>13.2f}" if t else f"{'-':>13}"
        print(f"{k:>12}{samples[k]['rss_mb']:>10.1f}{samples[k]['max_rss_mb']:>12.1f}"
              f"{samples[k]['gc_objects']:>12,}{traced_cur}{traced_peak}")
    for k in sorted(set(traced_samples) - set(keys)):
        t = traced_samples[k]
        print(f"{k:>12}{'-':>10}{'-':>12}{'-':>12}{t['traced_mb']:>11.2f}"
              f"{t['traced_peak_mb']:>13.2f}  (traced run)")
    gt = "n/a" if growth_traced is None else f"{growth_traced:+.2f} MB"
    print(f"growth frame {keys[0]} -> {keys[-1]}: RSS {growth_rss:+.2f} MB"
          + (f" ({keys[-2]} -> {keys[-1]}: {steady_rss:+.2f} MB)" if steady_rss is not None else "")
          + f"; traced heap (run from T={STEADY_T:g}) {gt}: "
          f"{'flat' if flat else 'GROWS'} (limit {GROWTH_LIMIT_MB:g} MB)")
    if traced_total is not None:
        print(f"(traced run: {traced_total:.2f} s, tracemalloc slows it down)")

    result = {
        "benchmark": "bench_frames",
        "when": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "python": platform.python_version(),
        "machine": platform.machine(),
        "instances": args.instances,
        "moving": moving,
        "frames": args.frames,
        "step": args.step,
        "faces_at_T0": faces0,
        "setup_s": setup_s,
        "total_s": total,
        "ms_per_frame": total / args.frames * 1000,
        "per_frame": stats,
        "memory": {str(k): v for k, v in samples.items()},
        "memory_traced_run": {str(k): v for k, v in traced_samples.items()},
        "growth_rss_mb": growth_rss,
        "growth_rss_steady_mb": steady_rss,
        "traced_run_initial_T": STEADY_T,
        "growth_traced_mb": growth_traced,
        "memory_flat": flat,
        "traced_total_s": traced_total,
    }
    write_results(args.results, result)
    return 0 if flat else 1


if __name__ == "__main__":
    sys.exit(main())
