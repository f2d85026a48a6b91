#!/usr/bin/env python3
"""Parse memory benchmark: peak memory of ``parse_file`` ÷ file size, per statement kind.

For each statement kind (v, f, w, c, c_rgb, l, i, a, cam, def, mdef, move keys, mapply, faces
with holes, free-standing meval) it
generates a file of about 20 MB of that statement alone, plus one file of 1,000,000 motion
keys, and parses each in a fresh subprocess. Ours is the child's peak RSS
(``resource.getrusage(RUSAGE_SELF).ru_maxrss``) minus the baseline, the peak of a child that only
imports the parser (and loads its tables); the ratio is ours ÷ file size. The issue's bound is
30× for every kind, the goal 10×. Prints a table and writes
``bench/results/bench_parse_memory.json``.

    .venv/bin/python bench/bench_parse_memory.py [--mb 20] [--keys 1000000] [--only v,f]
        [--profile KIND]

``--profile KIND`` runs one parse of that kind under tracemalloc in this process and prints the
biggest allocation sites.
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(HERE))

from bench_common import write_results  # noqa: E402

BOUND = 30.0
GOAL = 10.0

# one statement of each kind, numbered (k); a file repeats it with k = 0, 1, 2, …
STATEMENTS: dict[str, Callable[[int], str]] = {
    "v": lambda k: f"v p{k} {k % 977}.5 {k % 13}.25 -{k % 31}.125;\n",
    "f": lambda k: f"f (p{k} p{k + 1} p{k + 2}){' grey' if k % 10 == 0 else ''};\n",
    "w": lambda k: f"w (p{k} p{k + 1} p{k + 2});\n",
    "c": lambda k: f"c col{k} 0.5 {k % 360} 0.8;\n",
    "c_rgb": lambda k: f"c_rgb col{k} 0.5 0.25 0.75;\n",
    "l": lambda k: f"l l{k} 0.5 1 {k % 7} 1;\n",
    "i": lambda k: f"i (cube -tx {k % 1000} -ry 30);\n",
    "a": lambda k: f"a (cube -tx 1) 3 -tx {k % 100};\n",
    "cam": lambda k: f"cam c{k} -ep 1 2 {k % 100} -vc 0 0 0 -va 30;\n",
    "def": lambda k: f"def d{k}; end;\n",
    "mdef": lambda k: f"(mdef m{k} 0 1 (linear -tx (0 0) (1 {k % 10})));\n",
    "mapply": lambda k: f"(mapply obj{k} (spin 0 1));\n",
    # faces with holes (the ordinary path, not the bulk one) and free-standing meval
    "holes": lambda k: f"f (a{k} b{k} c{k}) (a{k} b{k} c{k});\n",
    "meval": lambda k: f"(meval v A{k} $T$ 0 0;)\n",
}


def key_file(target_bytes: int | None = None, keys: int | None = None) -> str:
    """One move whose one component has many (time value) keys."""
    head = "(move obj 0 1 (linear -tx"
    parts = [head]
    size, k = len(head), 0
    while (keys is not None and k < keys) or (target_bytes is not None and size < target_bytes):
        piece = f" ({k} {k % 97})"
        parts.append(piece)
        size += len(piece)
        k += 1
    parts.append("));\n")
    return "".join(parts)


def generate(kind: str, path: Path, target_bytes: int, keys: int) -> int:
    if kind == "move_keys":
        text = key_file(target_bytes=target_bytes)
    elif kind == "keys_1M":
        text = key_file(keys=keys)
    else:
        make = STATEMENTS[kind]
        parts, size, k = [], 0, 0
        while size < target_bytes:
            s = make(k)
            parts.append(s)
            size += len(s)
            k += 1
        text = "".join(parts)
    path.write_text(text, encoding="latin-1")
    return len(text)


CHILD = r"""
import resource, sys
sys.path.insert(0, sys.argv[1])
from bump_blender.core.limits import Limits
from bump_blender.core.ufo.parser import _lark, parse_file
_lark()
if len(sys.argv) > 2:
    big = Limits(max_keys=10**9, max_text_bytes=10**10) if hasattr(Limits(), "max_keys") \
        else Limits(max_text_bytes=10**10)
    scene = parse_file(sys.argv[2], limits=big)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)
"""


def child_peak(path: Path | None) -> tuple[int, float]:
    """Peak RSS in bytes of a child that parses ``path`` (or only imports), and its seconds."""
    argv = [sys.executable, "-c", CHILD, str(ROOT)] + ([str(path)] if path else [])
    t0 = time.perf_counter()
    out = subprocess.run(argv, capture_output=True, text=True, check=False)
    secs = time.perf_counter() - t0
    if out.returncode != 0:
        raise RuntimeError(f"child failed on {path}: {out.stderr[-2000:]}")
    return int(out.stdout.split()[-1]), secs


def profile(kind: str, mb: float, keys: int) -> None:
    import tracemalloc

    from bump_blender.core.limits import Limits
    from bump_blender.core.ufo.parser import parse_file

    with tempfile.TemporaryDirectory(prefix="bench_mem_") as tmp:
        path = Path(tmp) / f"{kind}.ufo"
        size = generate(kind, path, int(mb * 1e6), keys)
        tracemalloc.start(12)
        scene = parse_file(path, limits=Limits(max_text_bytes=10**10))
        snap = tracemalloc.take_snapshot()
        cur, peak = tracemalloc.get_traced_memory()
        print(f"{kind}: {size / 1e6:.1f} MB, traced peak {peak / size:.1f}×, kept "
              f"{cur / size:.1f}×")
        for stat in snap.statistics("lineno")[:15]:
            print(stat)
        del scene


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mb", type=float, default=20.0, help="size of each file (MB)")
    ap.add_argument("--keys", type=int, default=1_000_000, help="keys of the keys file")
    ap.add_argument("--only", help="comma-separated kinds to run")
    ap.add_argument("--profile", help="tracemalloc one parse of this kind and stop")
    ap.add_argument("--results", type=Path, default=HERE / "results" / "bench_parse_memory.json")
    args = ap.parse_args(argv)
    if args.profile:
        profile(args.profile, args.mb, args.keys)
        return 0
    kinds = [*STATEMENTS, "move_keys", "keys_1M"]
    if args.only:
        kinds = [k for k in kinds if k in args.only.split(",")]
    base, _ = child_peak(None)
    print(f"bench_parse_memory: baseline (import the parser) {base / 1e6:.1f} MB peak RSS; "
          f"bound {BOUND:g}×, goal {GOAL:g}×")
    print(f"{'kind':<10}{'file MB':>9}{'peak MB':>9}{'ours MB':>9}{'ratio':>8}{'s':>7}  verdict")
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_mem_") as tmp:
        for kind in kinds:
            path = Path(tmp) / f"{kind}.ufo"
            size = generate(kind, path, int(args.mb * 1e6), args.keys)
            peak, secs = child_peak(path)
            path.unlink()
            ours = max(peak - base, 0)
            ratio = ours / size
            verdict = "goal" if ratio <= GOAL else "ok" if ratio <= BOUND else "OVER"
            rows.append({"kind": kind, "file_bytes": size, "peak_rss": peak, "ours": ours,
                         "ratio": round(ratio, 2), "seconds": round(secs, 2),
                         "verdict": verdict})
            print(f"{kind:<10}{size / 1e6:>9.1f}{peak / 1e6:>9.1f}{ours / 1e6:>9.1f}"
                  f"{ratio:>7.1f}×{secs:>7.1f}  {verdict}", flush=True)
    worst = max(r["ratio"] for r in rows)
    print(f"worst ratio {worst:.1f}× (bound {BOUND:g}×, goal {GOAL:g}×)")
    result = {
        "benchmark": "bench_parse_memory",
        "when": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "python": platform.python_version(),
        "machine": platform.machine(),
        "baseline_rss": base,
        "bound": BOUND,
        "goal": GOAL,
        "rows": rows,
        "worst_ratio": worst,
    }
    write_results(args.results, result)
    return 0 if worst <= BOUND else 1


if __name__ == "__main__":
    sys.exit(main())
