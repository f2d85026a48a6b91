#!/usr/bin/env python3
"""Parse benchmark: a 10 MB file of 200,000 vertices and 200,000 triangles.

Measures, in one run and on one file (each best of ``--repeat``, the runs alternating):
- the baseline: read the file and ``str.split()`` it (what any Python reader must at least do);
- ``parse_file``, resolution (``CompiledScene(scene)``: names checked, face arrays built), and
  the two together (issue 14: floor 80 MB/s, goal 150 MB/s; the baseline ran at 82 MB/s there);
- one flattened frame written by ``write_frame`` (what ``bump -p`` writes: floor 50 MB/s of
  output, goal 100), against the statement-at-a-time writer it replaced (its reference).

Prints a table and writes ``bench/results/bench_parse.json`` (with the load average: the machine
is shared, so the ratios to the baseline measured beside them say more than the MB/s). With
``--profile`` it runs cProfile on one parse + resolve and on one write and prints where the time
goes.

    .venv/bin/python bench/bench_parse.py [--vertices N] [--faces N] [--repeat K] [--profile]

The data file is generated deterministically in a temporary folder and removed afterwards
(``--keep DIR`` writes it there instead and leaves it).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import os
import platform
import pstats
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from bench_common import slow_write  # noqa: E402

from bump_blender.core.engine.compiled_scene import CompiledScene  # noqa: E402
from bump_blender.core.engine.frame_writer import write_frame  # noqa: E402
from bump_blender.core.ufo.parser import parse_file  # noqa: E402

FLOOR_MBPS = 80.0  # parse + resolve
GOAL_MBPS = 150.0
WRITE_FLOOR_MBPS = 50.0
WRITE_GOAL_MBPS = 100.0


def mesh(n_vertices: int, n_faces: int):
    """A deterministic mesh: a wavy grid of vertices (x, y, z text) and triangles over
    neighbouring rows (vertex indices); shared with bench_import.py's OBJ copy."""
    cols = 500
    verts = []
    for k in range(n_vertices):
        r, c = divmod(k, cols)
        z = ((k * 7919) % 10007) / 1000.0 - 5.0
        verts.append((c * 2, r * 2, f"{z:.2f}"))
    rows = max(1, n_vertices // cols - 1)
    tris = []
    for j in range(n_faces):
        quad, half = divmod(j, 2)
        r, c = divmod(quad % (rows * (cols - 1)), cols - 1)
        a, b = r * cols + c, r * cols + c + 1
        d, e = a + cols, b + cols
        tris.append((a, b, e) if half == 0 else (a, e, d))
    return verts, tris


def generate(path: Path, n_vertices: int, n_faces: int) -> int:
    """The mesh as UFO, every tenth face coloured; returns its size in bytes."""
    verts, tris = mesh(n_vertices, n_faces)
    lines = ["{ bench_parse: generated mesh }\n", "c_rgb grey 0.5 0.5 0.5;\n"]
    lines += [f"v p{k} {x} {y} {z};\n" for k, (x, y, z) in enumerate(verts)]
    lines += [f"f (p{a} p{b} p{c}){' grey' if j % 10 == 0 else ''};\n"
              for j, (a, b, c) in enumerate(tris)]
    text = "".join(lines)
    path.write_text(text, encoding="latin-1")
    return len(text.encode("latin-1"))


def best_of(k: int, fn):
    times, result = [], None
    for _ in range(k):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return min(times), times, result


def read_split(path: Path) -> int:
    return len(path.read_text(encoding="latin-1").split())


def profile_parse(path: Path, top: int = 25) -> str:
    return profile(lambda: parse_file(path), top)


def profile(fn, top: int = 25) -> str:
    """A cProfile of one call of ``fn``, by cumulative and by own time, as text."""
    prof = cProfile.Profile()
    prof.enable()
    fn()
    prof.disable()
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats("cumulative").print_stats(top)
    out.write("\n--- by own time ---\n")
    pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(top)
    return out.getvalue()


def verdict_of(rate: float, floor: float, goal: float) -> str:
    return ("below the floor" if rate < floor else "at or above the goal" if rate >= goal
            else "floor met, below the goal")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vertices", type=int, default=200_000)
    ap.add_argument("--faces", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--profile", action="store_true", help="print cProfiles of a parse and a write")
    ap.add_argument("--keep", type=Path, help="write the data file into this folder and keep it")
    ap.add_argument("--results", type=Path, default=HERE / "results" / "bench_parse.json")
    args = ap.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="bench_parse_") as tmp:
        folder = args.keep or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / "mesh_200k.ufo"
        t0 = time.perf_counter()
        size = generate(path, args.vertices, args.faces)
        gen_s = time.perf_counter() - t0
        mb = size / 1e6
        runs: dict[str, list[float]] = {"split": [], "parse": [], "resolve": [], "both": []}
        scene = anim = None
        for _ in range(args.repeat):  # alternating, so a change of load hits them all
            runs["split"].append(best_of(1, lambda: read_split(path))[0])
            t0 = time.perf_counter()
            scene = parse_file(path)
            t1 = time.perf_counter()
            anim = CompiledScene(scene)
            t2 = time.perf_counter()
            runs["parse"].append(t1 - t0)
            runs["resolve"].append(t2 - t1)
            runs["both"].append(t2 - t0)
        n_tokens = read_split(path)
        frame = anim.frame(0)
        write_s, write_all, frame_text = best_of(args.repeat, lambda: write_frame(frame))
        slow_s, slow_all, slow_text = best_of(max(1, args.repeat // 2), lambda: slow_write(frame))
        assert slow_text == frame_text, "the two writers disagree"
        faces = frame.face_count()
        vertices = len(anim.root.vertex_names)
        profile_text = None
        if args.profile:
            profile_text = (profile(lambda: CompiledScene(parse_file(path)))
                            + "\n=== write_frame ===\n" + profile(lambda: write_frame(frame)))

    split_s, parse_s, resolve_s, both_s = (min(runs[k]) for k in ("split", "parse", "resolve",
                                                                   "both"))
    out_mb = len(frame_text) / 1e6
    both_mbps, write_mbps = mb / both_s, out_mb / write_s
    rows = [
        ("read + str.split()", split_s, mb / split_s, f"{n_tokens:,} tokens (baseline)"),
        ("parse_file", parse_s, mb / parse_s, f"{parse_s / split_s:.2f}× read+split"),
        ("CompiledScene() (resolve)", resolve_s, mb / resolve_s, f"{vertices:,} v, {faces:,} f"),
        ("parse + resolve", both_s, both_mbps, f"{both_s / split_s:.2f}× read+split"),
        ("write_frame", write_s, write_mbps, f"{out_mb:.1f} MB out"),
        ("  statement-at-a-time", slow_s, out_mb / slow_s, f"{slow_s / write_s:.1f}× slower"),
    ]
    load = os.getloadavg()[0]
    print(f"bench_parse: {mb:.2f} MB, {args.vertices:,} vertices, {args.faces:,} triangles "
          f"(generated in {gen_s:.1f} s); best of {args.repeat}; load average {load:.2f}")
    print(f"{'step':<26}{'seconds':>10}{'MB/s':>10}  note")
    for name, secs, rate, note in rows:
        print(f"{name:<26}{secs:>10.3f}{rate:>10.1f}  {note}")
    verdict = verdict_of(both_mbps, FLOOR_MBPS, GOAL_MBPS)
    write_verdict = verdict_of(write_mbps, WRITE_FLOOR_MBPS, WRITE_GOAL_MBPS)
    print(f"parse + resolve: {both_mbps:.1f} MB/s (floor {FLOOR_MBPS:g}, goal {GOAL_MBPS:g}): "
          f"{verdict}; write_frame: {write_mbps:.1f} MB/s (floor {WRITE_FLOOR_MBPS:g}, goal "
          f"{WRITE_GOAL_MBPS:g}): {write_verdict}")
    if profile_text:
        print(profile_text)

    def spread(xs: list[float]) -> float:
        return max(xs) / min(xs)

    result = {
        "benchmark": "bench_parse",
        "when": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "load_average_1min": round(load, 2),
        "file_mb": round(mb, 3),
        "vertices": args.vertices,
        "faces": args.faces,
        "tokens": n_tokens,
        "repeat": args.repeat,
        "read_split_s": split_s,
        "read_split_all_s": runs["split"],
        "read_split_mbps": mb / split_s,
        "parse_s": parse_s,
        "parse_all_s": runs["parse"],
        "parse_mbps": mb / parse_s,
        "resolve_s": resolve_s,
        "resolve_all_s": runs["resolve"],
        "parse_resolve_s": both_s,
        "parse_resolve_all_s": runs["both"],
        "parse_resolve_spread": spread(runs["both"]),
        "parse_resolve_mbps": both_mbps,
        "parse_resolve_over_read_split": both_s / split_s,
        "write_frame_s": write_s,
        "write_frame_all_s": write_all,
        "write_frame_mb": out_mb,
        "write_frame_mbps": write_mbps,
        "write_statement_at_a_time_s": slow_s,
        "write_statement_at_a_time_all_s": slow_all,
        "write_speedup": slow_s / write_s,
        "floor_mbps": FLOOR_MBPS,
        "goal_mbps": GOAL_MBPS,
        "verdict": verdict,
        "write_floor_mbps": WRITE_FLOOR_MBPS,
        "write_goal_mbps": WRITE_GOAL_MBPS,
        "write_verdict": write_verdict,
    }
    args.results.parent.mkdir(parents=True, exist_ok=True)
    args.results.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.results}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
