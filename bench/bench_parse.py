#!/usr/bin/env python3
"""Parse benchmark: a 10 MB file of 200,000 vertices and 200,000 triangles.

Measures, in one run and on one file:
- the baseline: read the file and ``str.split()`` it (what any Python reader must at least do);
- ``parse_file`` (best of 3);
- resolution: ``CompiledScene(scene)`` construction (names checked, face arrays built), best of 3;
- for information, one flattened frame and ``write_frame``.

Prints a table and writes ``bench/results/bench_parse.json``. Floor 15 MB/s, goal 40 MB/s for
``parse_file``. Below the floor (or with ``--profile``) it runs cProfile on one parse and prints
where the time goes.

    .venv/bin/python bench/bench_parse.py [--vertices N] [--faces N] [--repeat K] [--profile]

The data file is generated deterministically in a temporary folder and removed afterwards
(``--keep DIR`` writes it there instead and leaves it).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import platform
import pstats
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from bump_blender.core.engine.compiled_scene import CompiledScene  # noqa: E402
from bump_blender.core.engine.frame_writer import write_frame  # noqa: E402
from bump_blender.core.ufo.parser import parse_file  # noqa: E402

FLOOR_MBPS = 15.0
GOAL_MBPS = 40.0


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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vertices", type=int, default=200_000)
    ap.add_argument("--faces", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--profile", action="store_true", help="always print a cProfile of a parse")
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

        split_s, split_all, n_tokens = best_of(args.repeat, lambda: read_split(path))
        parse_s, parse_all, scene = best_of(args.repeat, lambda: parse_file(path))
        resolve_s, resolve_all, anim = best_of(args.repeat, lambda: CompiledScene(scene))
        t0 = time.perf_counter()
        frame = anim.frame(0)
        flatten_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        frame_text = write_frame(frame)
        write_s = time.perf_counter() - t0
        faces = frame.face_count()
        vertices = len(anim.root.vertex_names)
        profile = profile_parse(path) if args.profile or mb / parse_s < FLOOR_MBPS else None

    split_mbps, parse_mbps = mb / split_s, mb / parse_s
    rows = [
        ("read + str.split()", split_s, split_mbps, f"{n_tokens:,} tokens"),
        ("parse_file", parse_s, parse_mbps, f"{parse_s / split_s:.2f}× read+split"),
        ("CompiledScene() (resolve)", resolve_s, mb / resolve_s, f"{vertices:,} v, {faces:,} f"),
        ("parse + resolve", parse_s + resolve_s, mb / (parse_s + resolve_s), ""),
        ("frame(0) (flatten)", flatten_s, mb / flatten_s, "1 run"),
        ("write_frame", write_s, mb / write_s, f"{len(frame_text) / 1e6:.1f} MB out, 1 run"),
    ]
    print(f"bench_parse: {mb:.2f} MB, {args.vertices:,} vertices, {args.faces:,} triangles "
          f"(generated in {gen_s:.1f} s); best of {args.repeat}")
    print(f"{'step':<24}{'seconds':>10}{'MB/s':>10}  note")
    for name, secs, rate, note in rows:
        print(f"{name:<24}{secs:>10.3f}{rate:>10.1f}  {note}")
    verdict = ("below the floor" if parse_mbps < FLOOR_MBPS else
               "at or above the goal" if parse_mbps >= GOAL_MBPS else "above the floor, "
               "below the goal")
    print(f"parse_file: {parse_mbps:.1f} MB/s; floor {FLOOR_MBPS:g}, goal {GOAL_MBPS:g}: "
          f"{verdict}")
    if profile:
        print(profile)

    result = {
        "benchmark": "bench_parse",
        "when": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "python": platform.python_version(),
        "machine": platform.machine(),
        "file_mb": round(mb, 3),
        "vertices": args.vertices,
        "faces": args.faces,
        "tokens": n_tokens,
        "repeat": args.repeat,
        "read_split_s": split_s,
        "read_split_all_s": split_all,
        "read_split_mbps": split_mbps,
        "parse_s": parse_s,
        "parse_all_s": parse_all,
        "parse_mbps": parse_mbps,
        "parse_over_split": parse_s / split_s,
        "resolve_s": resolve_s,
        "resolve_all_s": resolve_all,
        "parse_resolve_mbps": mb / (parse_s + resolve_s),
        "flatten_s": flatten_s,
        "write_frame_s": write_s,
        "floor_mbps": FLOOR_MBPS,
        "goal_mbps": GOAL_MBPS,
        "verdict": verdict,
    }
    args.results.parent.mkdir(parents=True, exist_ok=True)
    args.results.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.results}")
    return 0 if parse_mbps >= FLOOR_MBPS else 1


if __name__ == "__main__":
    sys.exit(main())
