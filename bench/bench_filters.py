#!/usr/bin/env python3
"""Filter benchmark: the report's octastar (its mexecute pipes the octahedron through ugstar every
frame) and one filter call.

Measures, in one process, each best of ``--repeat`` with the runs alternating:
- **octastar, whole run**: every frame of ``examples/octastar.ufo`` (T = 0 … 125, each frame
  realizing its two meval-free mexecute defs: 252 ugstar calls) through ``CompiledScene`` with
  the project's filters run in process (ours) and through ``/bin/sh`` as before (the baseline);
- **one filter call**: ``cat octa | ugstar -h 1`` through ``run_command``, in process and
  through the shell; and the start of a bare ``python -c pass`` beside it (what no subprocess
  can beat).

Prints a table and writes ``bench/results/bench_filters.json``. Floor (issue 14): a filter call
costs at most 60 ms; goal: the project's own filters in process.

    .venv/bin/python bench/bench_filters.py [--repeat K] [--frames N]
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from bench_common import write_results  # noqa: E402

from bump_blender.core.engine import execute  # noqa: E402
from bump_blender.core.engine.compiled_scene import CompiledScene  # noqa: E402
from bump_blender.core.engine.execute import ExecPolicy  # noqa: E402
from bump_blender.core.ufo import model as m  # noqa: E402
from bump_blender.core.ufo.parser import parse_file  # noqa: E402
from bump_blender.filters import inprocess  # noqa: E402, F401 - registers the filters

EXAMPLES = HERE.parent / "examples"
FLOOR_MS = 60.0


def octastar(frames: int, in_process: bool) -> tuple[float, int]:
    execute.IN_PROCESS_ON = in_process
    try:
        anim = CompiledScene(parse_file(EXAMPLES / "octastar.ufo"), exec_policy=ExecPolicy.RUN)
        calls = 0
        t0 = time.perf_counter()
        for k in range(frames):
            anim.realize_all(float(k))
            calls += 2
        return time.perf_counter() - t0, calls
    finally:
        execute.IN_PROCESS_ON = True


def one_call(in_process: bool) -> float:
    execute.IN_PROCESS_ON = in_process
    node = m.Node(m.Source("x", "bench"), 0)
    try:
        t0 = time.perf_counter()
        execute.run_command(node, "cat octa | ugstar -h 1", T=0.0, cwd=str(EXAMPLES),
                            timeout=30, max_output=1 << 20)
        return time.perf_counter() - t0
    finally:
        execute.IN_PROCESS_ON = True


def bare_python() -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "pass"], check=True)
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--frames", type=int, default=126)
    ap.add_argument("--results", type=Path, default=HERE / "results" / "bench_filters.json")
    args = ap.parse_args(argv)

    runs: dict[str, list[float]] = {k: [] for k in ("ours", "shell", "call_here", "call_shell",
                                                    "python")}
    calls = 0
    one_call(True), one_call(False)  # warm-up: the launcher folder, the page cache
    for _ in range(args.repeat):
        t, calls = octastar(args.frames, True)
        runs["ours"].append(t)
        runs["shell"].append(octastar(args.frames, False)[0])
        runs["call_here"].append(one_call(True))
        runs["call_shell"].append(one_call(False))
        runs["python"].append(bare_python())
    best = {k: min(v) for k, v in runs.items()}
    load = os.getloadavg()[0]
    per_call_ms = 1000 * best["ours"] / calls
    per_call_shell_ms = 1000 * best["shell"] / calls
    print(f"bench_filters: octastar, {args.frames} frames, {calls} ugstar calls; best of "
          f"{args.repeat}; load average {load:.2f}")
    print(f"{'what':<40}{'seconds':>10}  all runs")
    for key, name in (("ours", "octastar, filters in process (ours)"),
                      ("shell", "octastar, through /bin/sh (baseline)"),
                      ("call_here", "one call, in process"),
                      ("call_shell", "one call, through /bin/sh"),
                      ("python", "python -c pass")):
        print(f"{name:<40}{best[key]:>10.4f}  {', '.join(f'{t:.4f}' for t in runs[key])}")
    ratio = best["shell"] / best["ours"]
    verdict = "floor met" if per_call_ms <= FLOOR_MS else "below the floor"
    print(f"per call: {per_call_ms:.1f} ms in process, {per_call_shell_ms:.1f} ms through the "
          f"shell ({ratio:.1f}×); floor {FLOOR_MS:g} ms: {verdict}; goal (in process): met")
    result = {
        "benchmark": "bench_filters",
        "when": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "load_average_1min": round(load, 2),
        "frames": args.frames,
        "filter_calls": calls,
        "repeat": args.repeat,
        "octastar_in_process_s": best["ours"],
        "octastar_in_process_all_s": runs["ours"],
        "octastar_shell_s": best["shell"],
        "octastar_shell_all_s": runs["shell"],
        "ratio_shell_over_in_process": ratio,
        "per_call_in_process_ms": per_call_ms,
        "per_call_shell_ms": per_call_shell_ms,
        "one_call_in_process_s": best["call_here"],
        "one_call_shell_s": best["call_shell"],
        "python_start_s": best["python"],
        "floor_ms": FLOOR_MS,
        "verdict": verdict,
    }
    write_results(args.results, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
