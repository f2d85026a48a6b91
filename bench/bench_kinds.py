#!/usr/bin/env python3
"""Every statement kind through ``bump FILE 0 1 1 -p OUT``, as a user runs it (issue 21).

Measures, each as a real ``bump`` process (wall time, and its CPU time and peak RSS from
``wait4``), the runs alternating so that a change of load hits them all:
- the baseline: ``bump`` on an empty scene (the start-up every run pays; subtracted);
- about ``--mb`` MB (default 1) of each statement kind: MB/s = size / (time - baseline);
- the shapes of item 2: 16,000 instances with a mapply (one frame), an array of 10,000
  copies and 10,000 instances (3 frames each), an array of 100,000 copies (3 frames);
- with ``--memory-mb`` (default 20), the peak RSS of ``bump`` on that many MB of each kind,
  over the file's size (item 4).

Prints a table and writes ``bench/results/bench_kinds.json`` with the load average (the
machine is shared: the baseline measured beside each row says more than the seconds).

    .venv/bin/python bench/bench_kinds.py [--mb 1] [--memory-mb 20] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_common import write_results  # noqa: E402

FLOOR_MBPS, GOAL_MBPS = 5.0, 20.0
MEMORY_BOUND, MEMORY_GOAL = 30.0, 10.0
CUBE = ("def cube;\nv a 0 0 0;\nv b 1 0 0;\nv c 0 1 0;\nv d 0 0 1;\n"
        "f (a b c);\nf (a b d);\nf (a c d);\nf (b c d);\nend;\n")
SPIN = "(mdef sp 0 1 (linear -ry (0 0) (1 90)))\n"
BIG = ["--limit", "max_copies=100000000", "--limit", "max_faces=100000000"]

KINDS: dict[str, tuple[str, Callable[[int], str]]] = {
    "colours": ("", lambda k: f"c c{k} 0.5 {k % 360} 0.8;\n"),
    "lights": ("", lambda k: f"l l{k} 0.5 {k % 7} 1 {k % 5};\n"),
    "cameras": ("", lambda k: f"cam -ep {k % 9} 2 3 -vc 0 0 {k % 4} -va 30;\n"),
    "instances": (CUBE, lambda k: f"i (cube -tx {k} -ry 30);\n"),
    "arrays": (CUBE, lambda k: f"a (cube -tx {k}) 2 -ty 2;\n"),
    "defs": ("", lambda k: f"def d{k}; end;\n"),
    "mdefs": ("", lambda k: f"(mdef m{k} 0 1 (linear -tx (0 0) (1 {k})))\n"),
    "moves": (CUBE, lambda k: f"i o{k} (cube); (move o{k} 0 4 (linear -tx (0 0) (4 {k})))\n"),
    "mapplys": (CUBE + SPIN, lambda k: f"i o{k} (cube); (mapply o{k} (sp 0 1));\n"),
    "wires": ("", lambda k: f"v p{k} {k} 0 0;\n" if k % 2 == 0
              else f"w (p{k - 1} p{k - 1});\n"),
}
SHAPES: dict[str, tuple[str, int]] = {  # text, frames
    "16,000 instances with a mapply": (CUBE + SPIN + "".join(
        f"i o{k} (cube -tx {k}); (mapply o{k} (sp 0 1));\n" for k in range(16_000)), 1),
    "array of 10,000 copies": (CUBE + "a (cube -ry 30) 10000 -tx 1.5;\n", 3),
    "10,000 instances": (CUBE + "".join(f"i (cube -tx {k} -ry 30);\n" for k in range(10_000)),
                         3),
    "array of 100,000 copies": (CUBE + "a (cube -ry 30) 100000 -tx 1.5;\n", 3),
}
SHAPE_BOUNDS = {"16,000 instances with a mapply": 2.0, "array of 10,000 copies": 0.3,
                "10,000 instances": 0.3, "array of 100,000 copies": 10.0 / 3}


def kind_text(kind: str, size: int) -> str:
    head, make = KINDS[kind]
    parts, n, k = [head], len(head), 0
    while n < size:
        s = make(k)
        parts.append(s)
        n += len(s)
        k += 1
    return "".join(parts)


def bump_command() -> list[str]:
    exe = shutil.which("bump", path=str(Path(sys.executable).parent))
    return [exe] if exe else [sys.executable, "-m", "bump_blender.cli.bump"]


def run_bump(path: Path, out: Path, frames: int = 1) -> dict[str, float]:
    """One ``bump path 0 1 frames -p out``: wall and CPU seconds, peak RSS in MB."""
    cmd = [*bump_command(), str(path), "0", "1", str(frames), "-p", str(out), "--no-progress",
           *BIG]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode() if proc.stderr else ""
    if proc.returncode:
        raise SystemExit(f"bump failed on {path.name}: {err.strip()}")
    return {"wall_s": wall, "cpu_s": usage.ru_utime + usage.ru_stime,
            "peak_rss_mb": usage.ru_maxrss / 1024}


MIN_WORK_S = 0.01  # less time than this over the empty scene's is not measured


def rate(mb: float, seconds: float) -> float | None:
    """MB/s, or None where the time over the start-up is below what can be measured."""
    return mb / seconds if seconds >= MIN_WORK_S else None


def best(runs: list[dict[str, float]], key: str) -> float:
    return min(r[key] for r in runs)


def measure_kinds(folder: Path, size: int, repeat: int) -> tuple[dict, dict]:
    empty = folder / "empty.ufo"
    empty.write_text("c x 1;\n")
    files = {}
    for kind in KINDS:
        files[kind] = folder / f"{kind}.ufo"
        files[kind].write_text(kind_text(kind, size), encoding="latin-1")
    runs: dict[str, list[dict[str, float]]] = {k: [] for k in ("empty", *KINDS)}
    for _ in range(repeat):
        for kind in runs:
            path = empty if kind == "empty" else files[kind]
            runs[kind].append(run_bump(path, folder / "out" / kind))
    base = {"wall_s": best(runs["empty"], "wall_s"), "cpu_s": best(runs["empty"], "cpu_s")}
    rows = {}
    for kind in KINDS:
        mb = files[kind].stat().st_size / 1e6
        wall, cpu = best(runs[kind], "wall_s"), best(runs[kind], "cpu_s")
        rows[kind] = {"mb": round(mb, 3), "wall_s": wall, "cpu_s": cpu,
                      "mbps_wall": rate(mb, wall - base["wall_s"]),
                      "mbps_cpu": rate(mb, cpu - base["cpu_s"]),
                      "all_wall_s": [r["wall_s"] for r in runs[kind]]}
    return base, rows


def measure_shapes(folder: Path, repeat: int, base_wall: float) -> dict:
    rows = {}
    for name, (text, frames) in SHAPES.items():
        path = folder / "shape.ufo"
        path.write_text(text)
        runs = [run_bump(path, folder / "out" / "shape", frames) for _ in range(repeat)]
        wall, cpu = best(runs, "wall_s"), best(runs, "cpu_s")
        per_frame = (wall - base_wall) / frames
        rows[name] = {"frames": frames, "wall_s": wall, "cpu_s": cpu,
                      "seconds_per_frame": per_frame, "bound_s_per_frame": SHAPE_BOUNDS[name],
                      "met": per_frame <= SHAPE_BOUNDS[name]}
    return rows


def measure_memory(folder: Path, size: int) -> dict:
    rows = {}
    for kind in KINDS:
        path = folder / "memory.ufo"
        path.write_text(kind_text(kind, size), encoding="latin-1")
        mb = path.stat().st_size / 1e6
        got = run_bump(path, folder / "out" / "memory")
        rows[kind] = {"mb": round(mb, 3), "peak_rss_mb": got["peak_rss_mb"],
                      "ratio": got["peak_rss_mb"] / mb, "wall_s": got["wall_s"]}
        for f in (folder / "out").glob("memory.*"):
            f.unlink()
    return rows


def shown(mbps: float | None) -> str:
    return "start-up" if mbps is None else f"{mbps:.1f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mb", type=float, default=1.0, help="size of each kind's file (speed)")
    ap.add_argument("--memory-mb", type=float, default=20.0, help="size for peak memory (0: skip)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--results", type=Path, default=HERE / "results" / "bench_kinds.json")
    args = ap.parse_args(argv)
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="bench_kinds_") as tmp:
        folder = Path(tmp)
        (folder / "out").mkdir()
        base, kinds = measure_kinds(folder, int(args.mb * 1e6), args.repeat)
        shapes = measure_shapes(folder, args.repeat, base["wall_s"])
        memory = measure_memory(folder, int(args.memory_mb * 1e6)) if args.memory_mb else {}
    load = os.getloadavg()[0]
    print(f"bench_kinds: bump -p on {args.mb:g} MB of each kind, best of {args.repeat}; "
          f"empty scene {base['wall_s']:.3f} s wall, {base['cpu_s']:.3f} s CPU (subtracted); "
          f"load average {load_before:.1f} -> {load:.1f}")
    print(f"{'kind':<12}{'MB':>6}{'wall s':>9}{'MB/s wall':>11}{'MB/s CPU':>10}")
    for kind, r in kinds.items():
        print(f"{kind:<12}{r['mb']:>6.2f}{r['wall_s']:>9.3f}{shown(r['mbps_wall']):>11}"
              f"{shown(r['mbps_cpu']):>10}")
    for name, r in shapes.items():
        print(f"{name}: {r['seconds_per_frame']:.3f} s a frame (bound {r['bound_s_per_frame']:g} "
              f"s): {'met' if r['met'] else 'NOT met'}")
    for kind, r in memory.items():
        print(f"memory {kind:<10} {r['mb']:.1f} MB: peak RSS {r['peak_rss_mb']:.0f} MB = "
              f"{r['ratio']:.1f}x the file")
    measured = {k: r["mbps_wall"] for k, r in kinds.items() if r["mbps_wall"] is not None}
    worst = min(measured.values())
    result = {
        "benchmark": "bench_kinds", "when": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "python": platform.python_version(), "cpus": os.cpu_count(),
        "load_average_1min": round(load, 2), "load_average_before": round(load_before, 2),
        "repeat": args.repeat, "floor_mbps": FLOOR_MBPS, "goal_mbps": GOAL_MBPS,
        "empty_scene": base, "kinds": kinds, "worst_mbps_wall": worst,
        "worst_kind": min(measured, key=measured.__getitem__), "shapes": shapes,
        "memory_bound": MEMORY_BOUND, "memory_goal": MEMORY_GOAL, "memory": memory,
        "worst_memory_ratio": max((r["ratio"] for r in memory.values()), default=None),
    }
    write_results(args.results, result)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
