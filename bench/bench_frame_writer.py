#!/usr/bin/env python3
"""Frame writer benchmark: one flattened frame (what ``bump -p`` writes) of bench_parse.py's mesh.

Two frames of the same mesh (200,000 vertices, 200,000 triangles, every tenth coloured):
- ``plain``: the mesh as the file has it (whole x and y, z with two decimals; the issue's row);
- ``rotated``: the mesh in a def placed by ``-rz 33 -tx 0.1``, so that every coordinate is a
  9-digit fraction (the formatter's hard case).

For each, best of ``--repeat`` with the runs alternating, in one process:
- ``write_frame`` (the vectorised writer);
- the baseline: read the frame's own text back from a file and ``str.split()`` it (what any
  reader of that output must at least do; bench_parse.py's baseline, on this output);
- the statement-at-a-time writer (``_FAST_WRITER = False``, the reference; fewer runs).

Issue 14: floor 50 MB/s of output, goal 100 MB/s (on the ``plain`` frame). Prints a table and
writes ``bench/results/bench_frame_writer.json`` with the 1-minute load average (the machine is
shared: the ratio to the baseline measured beside it says more than the MB/s). ``--profile``
prints a cProfile of one write of each frame.

    .venv/bin/python bench/bench_frame_writer.py [--vertices N] [--faces N] [--repeat K] [--profile]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from bench_common import slow_write, write_results  # noqa: E402
from bench_parse import generate, profile  # noqa: E402

from bump_blender.core.engine.compiled_scene import CompiledScene  # noqa: E402
from bump_blender.core.engine.frame_writer import write_frame  # noqa: E402
from bump_blender.core.ufo.parser import parse_file  # noqa: E402

FLOOR_MBPS = 50.0
GOAL_MBPS = 100.0


def rotated_copy(plain: Path, path: Path) -> None:
    """The same mesh inside a def, placed turned and moved."""
    text = plain.read_text(encoding="latin-1")
    head, _, body = text.partition("\nv ")
    path.write_text(f"{head}\ndef mesh;\nv {body}end;\ni (mesh -rz 33 -tx 0.1);\n",
                    encoding="latin-1")


def read_split(path: Path) -> int:
    return len(path.read_text(encoding="latin-1").split())


def timed(fn) -> tuple[float, object]:
    t0 = time.perf_counter()
    result = fn()
    return time.perf_counter() - t0, result


def measure(frame, folder: Path, name: str, repeat: int) -> dict:
    """Best of ``repeat`` of the writer and of the baseline (alternating), and of the slow one."""
    text = write_frame(frame)
    out = folder / f"{name}_frame.ufo"
    out.write_text(text, encoding="latin-1")
    runs: dict[str, list[float]] = {"write": [], "baseline": [], "slow": []}
    for k in range(repeat):
        runs["write"].append(timed(lambda: write_frame(frame))[0])
        runs["baseline"].append(timed(lambda: read_split(out))[0])
        if k < max(1, repeat // 3):
            secs, slow_text = timed(lambda: slow_write(frame))
            assert slow_text == text, "the two writers disagree"
            runs["slow"].append(secs)
    mb = len(text.encode("latin-1")) / 1e6
    best = {k: min(v) for k, v in runs.items()}
    return {"mb": mb, "write_s": best["write"], "write_all_s": runs["write"],
            "write_mbps": mb / best["write"], "baseline_s": best["baseline"],
            "baseline_all_s": runs["baseline"], "baseline_mbps": mb / best["baseline"],
            "ratio_write_over_baseline": best["write"] / best["baseline"],
            "slow_s": best["slow"], "slow_all_s": runs["slow"], "slow_mbps": mb / best["slow"],
            "speedup_over_slow": best["slow"] / best["write"]}


def verdict_of(rate: float) -> str:
    return ("below the floor" if rate < FLOOR_MBPS else "at or above the goal"
            if rate >= GOAL_MBPS else "floor met, below the goal")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vertices", type=int, default=200_000)
    ap.add_argument("--faces", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--profile", action="store_true", help="print a cProfile of each write")
    ap.add_argument("--results", type=Path,
                    default=HERE / "results" / "bench_frame_writer.json")
    args = ap.parse_args(argv)

    cases: dict[str, dict] = {}
    profiles = []
    with tempfile.TemporaryDirectory(prefix="bench_frame_writer_") as tmp:
        folder = Path(tmp)
        plain = folder / "mesh.ufo"
        generate(plain, args.vertices, args.faces)
        rotated_copy(plain, folder / "rotated.ufo")
        for name in ("plain", "rotated"):
            frame = CompiledScene(parse_file(folder / f"{name}.ufo"
                                             if name != "plain" else plain)).frame(0)
            cases[name] = measure(frame, folder, name, args.repeat)
            if args.profile:
                profiles.append(f"=== write_frame, {name} ===\n"
                                + profile(lambda frame=frame: write_frame(frame)))

    load = os.getloadavg()[0]
    print(f"bench_frame_writer: {args.vertices:,} vertices, {args.faces:,} triangles; best of "
          f"{args.repeat}; load average {load:.2f}")
    print(f"{'frame':<9}{'MB':>6}{'write MB/s':>12}{'read+split MB/s':>17}{'ratio':>8}"
          f"{'slow MB/s':>11}{'speedup':>9}")
    for name, c in cases.items():
        print(f"{name:<9}{c['mb']:>6.2f}{c['write_mbps']:>12.1f}{c['baseline_mbps']:>17.1f}"
              f"{c['ratio_write_over_baseline']:>7.2f}×{c['slow_mbps']:>11.1f}"
              f"{c['speedup_over_slow']:>8.1f}×")
    verdict = verdict_of(cases["plain"]["write_mbps"])
    print(f"write_frame (plain): {cases['plain']['write_mbps']:.1f} MB/s (floor {FLOOR_MBPS:g}, "
          f"goal {GOAL_MBPS:g}): {verdict}; ratio = write time ÷ read+split time of its output")
    for text in profiles:
        print(text)
    result = {
        "benchmark": "bench_frame_writer",
        "when": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "load_average_1min": round(load, 2),
        "vertices": args.vertices,
        "faces": args.faces,
        "repeat": args.repeat,
        "baseline": "read the frame's text from a file + str.split()",
        "cases": cases,
        "floor_mbps": FLOOR_MBPS,
        "goal_mbps": GOAL_MBPS,
        "verdict": verdict,
    }
    write_results(args.results, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
