#!/usr/bin/env python3
"""The farm on this machine: ``bump-render --workers 2`` against ``--workers 1``, and what a
task costs besides its frames.

    .venv-bpy45/bin/python bench/bench_farm.py [--frames N] [--task-frames K]
        [--resolution WxH] [--scene FILE] [--engine E] [--samples N] [--repeat R]
        [--out FILE.json]

Builds the extension zip and installs it into a user folder of its own (as the tests do,
tools/run_installed.py), then renders the same frames (default: examples/platonic.ufo, 24
frames at 320x240, Workbench) into fresh folders:

* ``local``: plain bump-render, one process, one frame after another (the baseline);
* ``workers 1`` and ``workers 2``: a LocalCluster of 1 or 2 worker processes, tasks of
  ``--task-frames`` frames; the ratio of their wall times is the speed-up of a second worker;
* ``one task a frame`` / ``one task``: ``--workers 1`` with tasks of 1 frame and of all the
  frames: the difference of their times over the difference of their task counts is the cost
  of one task end to end (Dask's scheduling, a fresh bpy process, the scene's import); the
  client's own summary line (each task's wall time less its rendering) is kept beside it.

A worker keeps its renderer (a bpy process with the scene imported) across the tasks of a
run, so a task costs Dask's round trip and a line of JSON each way. Goals (issue 21, item 5):
a task's overhead end to end at most 0.5 s; ``--workers 2`` within 1.3x of the local run's
wall time (they share the same cores). Each is printed met or not, with the load average.

The local run is bump-render in a bpy process with the extension enabled; the farm
runs' client is bump-render as its console script runs (``--workers`` imports no bpy in
the client: the renderers do). Every run's frames are checked: the farm's equal the local
ones pixel for pixel (read with bpy). Wall times include each command's start (bpy import,
the scene's import and, for the farm, the cluster's start); each is the best of ``--repeat``
rounds (default 3, the runs of a round one after another), every run's time kept too.
Prints a table and writes
``bench/results/bench_farm.json``. The machine has 2 cores, shared: expect noise of ±20 %.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = HERE / "results" / "bench_farm.json"
sys.path.insert(0, str(ROOT / "tools"))
import run_installed  # noqa: E402

try:
    import bpy
    import numpy as np
except ImportError:
    raise SystemExit("bench_farm needs the bpy module: run it with .venv-bpy45/bin/python or "
                     ".venv-bpy52/bin/python") from None

SUMMARY = re.compile(r"(\d+) tasks, ([\d.]+) s overhead a task")


def pixels(path: Path) -> np.ndarray:
    """A frame's pixels, read with Blender (the PNG bytes differ between runs; they do not)."""
    img = bpy.data.images.load(str(path), check_existing=False)
    try:
        data = np.empty(img.size[0] * img.size[1] * img.channels, dtype=np.float32)
        img.pixels.foreach_get(data)
        return data
    finally:
        bpy.data.images.remove(img)


def run(cmd: list[str], env: dict, cwd: Path) -> tuple[float, str]:
    start = time.monotonic()
    proc = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True, timeout=1800)
    took = time.monotonic() - start
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[-12:])} failed ({proc.returncode}):\n"
                         f"{proc.stderr[-3000:]}")
    return took, proc.stderr


def console_script(package: Path, args: tuple[str, ...]) -> list[str]:
    """``bump-render ARGS`` as the console script of a pip install runs it (the installed
    files as a top-level package, their wheels on sys.path): a farm client imports no bpy."""
    boot = ("import glob, os, sys; d = sys.argv[1]; sys.path[:0] = [os.path.dirname(d), "
            "*sorted(glob.glob(os.path.join(d, 'wheels', '*.whl')))]; "
            "from bump_blender.cli.render import main; sys.exit(main(sys.argv[2:]))")
    return [sys.executable, "-P", "-c", boot, str(package), *args]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=24)
    ap.add_argument("--task-frames", type=int, default=3)
    ap.add_argument("--resolution", default="320x240")
    ap.add_argument("--scene", default=str(ROOT / "examples" / "platonic.ufo"))
    ap.add_argument("--engine", default="workbench", choices=("workbench", "cycles", "eevee"))
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=3, help="rounds; each run's best is kept")
    ap.add_argument("--out", default=str(RESULTS), help="the JSON file (default %(default)s)")
    ns = ap.parse_args()
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise SystemExit("bench_farm needs distributed in this venv (tools/bpy_env.py)") from None
    work = Path(tempfile.mkdtemp(prefix="bench_farm_", suffix=".tmp", dir=HERE / "results"))
    zip_path = work / "bump_blender.zip"
    subprocess.run([sys.executable, str(ROOT / "tools" / "build_extension.py"), "--output",
                    str(zip_path)], check=True, capture_output=True)
    user = work / "user"
    env = run_installed.child_env(work / "config", BLENDER_USER_RESOURCES=str(user))
    install = [sys.executable, "-P", str(ROOT / "tools" / "run_installed.py"), "--repo",
               str(user / "repo"), "--zip", str(zip_path), "--exec", "pass"]
    subprocess.run(install, env=env, check=True, capture_output=True, timeout=600)

    def render(name: str, *extra: str) -> tuple[float, str]:
        args = (ns.scene, "0", "1", str(ns.frames), "-o", str(work / name), "--resolution",
                ns.resolution, "--engine", ns.engine, "--samples", str(ns.samples), *extra)
        cmd = (console_script(user / "repo" / "bump_blender", args) if extra else
               run_installed.command(user / "repo", run="cli.render", args=args))
        took, err = run(cmd, env, work)
        print(f"  {name}: {took:.1f} s", flush=True)
        return took, err

    k = str(ns.task_frames)
    load_before = os.getloadavg()[0]
    summaries: dict[str, str] = {}
    print(f"{ns.frames} frames of {Path(ns.scene).name} at {ns.resolution}, {ns.engine} "
          f"({ns.samples} samples):")
    runs = (("local", ()),
            ("workers 1", ("--workers", "1", "--task-frames", k)),
            ("workers 2", ("--workers", "2", "--task-frames", k)),
            ("one task a frame", ("--workers", "1", "--task-frames", "1")),
            ("one task", ("--workers", "1", "--task-frames", str(ns.frames))))
    every: dict[str, list[float]] = {name: [] for name, _ in runs}
    for _ in range(ns.repeat):  # rounds interleaved, so that a burst of load hits all alike
        for name, extra in runs:
            took, err = render(name.replace(" ", "_"), "--overwrite", *extra)
            every[name].append(took)
            if took <= min(every[name]):
                summaries[name] = next((ln for ln in err.splitlines() if "overhead" in ln), "")
    times = {name: min(seconds) for name, seconds in every.items()}
    names = [f"frame_{f:04d}.png" for f in range(1, ns.frames + 1)]
    local = {n: pixels(work / "local" / n) for n in names}
    for name in times:
        folder = work / name.replace(" ", "_")
        differ = [n for n in names if not np.array_equal(pixels(folder / n), local[n])]
        if differ:
            raise SystemExit(f"{name}: {differ[0]} differs from the local run's")
    per_task = ((times["one task a frame"] - times["one task"]) / (ns.frames - 1))
    reported = {name: float(m.group(2)) for name, line in summaries.items()
                if (m := SUMMARY.search(line))}
    result = {
        "scene": Path(ns.scene).name, "frames": ns.frames, "resolution": ns.resolution,
        "task_frames": ns.task_frames, "engine": ns.engine,
        "samples": ns.samples,
        "seconds": {name: round(t, 2) for name, t in times.items()},
        "repeat": ns.repeat,
        "every_run_s": {name: [round(t, 2) for t in seconds] for name, seconds in every.items()},
        "speedup_2_vs_1_workers": round(times["workers 1"] / times["workers 2"], 3),
        "workers_2_vs_local": round(times["local"] / times["workers 2"], 3),
        "per_task_overhead_end_to_end_s": round(per_task, 3),
        "per_task_overhead_reported_s": reported,
        "cpus": os.cpu_count(), "python": platform.python_version(),
        "machine": platform.machine(),
        "when": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    result["workers_2_over_local"] = round(times["workers 2"] / times["local"], 3)
    result["goals"] = {
        "per-task overhead <= 0.5 s": "met" if per_task <= 0.5 else "not met",
        "workers 2 within 1.3x of local": ("met" if result["workers_2_over_local"] <= 1.3
                                           else "not met")}
    result["load_average_1min"] = {"before": load_before, "after": os.getloadavg()[0]}
    print(json.dumps(result, indent=1))
    Path(ns.out).write_text(json.dumps(result, indent=1) + "\n")
    import shutil

    shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
