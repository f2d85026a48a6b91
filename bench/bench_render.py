#!/usr/bin/env python3
"""bump-render's per-frame cost against a plain ``bpy.ops.render.render(write_still=True)``.

Runs in a bpy venv (the bpy module), all in one process::

    .venv-bpy45/bin/python bench/bench_render.py [--frames N] [--repeat N] [--size WxH]
        [--scenes turning_cube,quadrilateral] [--dir D]

Each scene of ``--scenes`` (``examples/NAME.ufo``) is imported once with the extension's
importer and set up by bump-render's own ``_setup`` (Workbench, ``--size``, PNG); then its
``--frames`` frames are rendered two ways on that same scene, into fresh folders:

* **ours**: ``bump_blender.cli.render.render_frames``, bump-render's frame loop as the command
  runs it after the import: the run manifest, and per frame ``frame_set``, the render to a
  temporary name, the whole-file check, the progress line (to /dev/null here), the recorder
  hook (off), and the frames' naming in batches (fsync, manifest, rename: on threads, waited
  for at the end of the run, which is timed too);
* **baseline**: per frame ``scene.frame_set(f)``, ``scene.render.filepath = …/frame_NNNN.png``,
  ``bpy.ops.render.render(write_still=True)``.

The two alternate (which goes first alternates too), ``--repeat`` times; the best run of each
is kept and the ratio ours / baseline is of the per-frame means. Because two busy cores make
the render time itself swing by more than the overhead, the time ours spends *outside*
``bpy.ops.render.render`` is also measured directly (bump-render is handed a ``bpy`` whose
render operator is timed), and the same for the baseline (``frame_set`` and the path): their
difference is the overhead without the render's noise, and ``ratio_direct`` is
(baseline + that overhead) / baseline. It does not see what bump-render's disk work costs the
render itself (an fsync's journal commit can stall Blender's writing of the next frame): the
wall ratio does, through the noise. turning_cube.ufo has F-curves only; quadrilateral.ufo
has a meval def rebuilt by the live handler at every frame (in both ways alike).

``--before DIR`` also times the loop of another commit (a copy of the package as
``DIR/bump_blender_before``), alternating with the two, for a before/after in one process.
Every run's per-frame mean is kept in the JSON (the machine's load swings them by 2×).

The folders go under ``--dir`` (default bench/results/, on the project's disk: fsync on tmpfs
would be free). Writes ``bench/results/bench_render.json``: one entry per Blender version
(a run with another version keeps the other's entry), the one of Blender 4.5 (the README's
row) also at the top.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(HERE))

from bench_common import quiet, require_bpy  # noqa: E402

bpy = require_bpy("bench_render")

from bump_blender.blender import importer  # noqa: E402
from bump_blender.cli import frames as frame_files  # noqa: E402
from bump_blender.cli import render  # noqa: E402
from bump_blender.cli.output import frame_path  # noqa: E402

RESULTS = HERE / "results" / "bench_render.json"
FLOOR, GOAL = 1.10, 1.03
INCREMENT = {"turning_cube": 0.04, "quadrilateral": 0.05}  # the examples' own increments




class TimedRender:
    """A stand-in for the ``bpy`` module handed to bump-render: its render operator is the
    real one, timed."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self.ops = SimpleNamespace(render=SimpleNamespace(render=self.render))

    def render(self, **kw: Any) -> Any:
        start = time.perf_counter()
        try:
            return bpy.ops.render.render(**kw)
        finally:
            self.seconds += time.perf_counter() - start


def bump_args(scene_file: Path, frames: int, size: str) -> argparse.Namespace:
    argv = [str(scene_file), "0", repr(INCREMENT.get(scene_file.stem, 0.04)), str(frames),
            "-o", "unused", "--engine", "workbench", "--resolution", size]
    return render._defaults(render.build_parser().parse_args(argv))


def import_scene(args: argparse.Namespace, width: int, height: int) -> Any:
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    importer.import_ug(args.infile, time_initial=args.initial, time_increment=args.increment,
                       frame_count=args.number, frame_start=args.frame_start, frame_rate="CUSTOM",
                       fps=args.fps)
    scene = bpy.context.scene
    render._setup(scene, bpy, args, width, height)
    return scene


def run_ours(scene: Any, args: argparse.Namespace, out: Path, size: tuple[int, int],
             loop: Any = render) -> tuple[float, float]:
    """(seconds for bump-render's frame loop, seconds of it inside the render operator);
    ``loop``: the module whose ``render_frames`` runs (another commit's, with --before)."""
    paths = {f: frame_path(out, f, "png") for f in range(1, args.number + 1)}
    assert frame_files.unwritable(out) is None  # makes the folder, as bump-render does
    timed = TimedRender()
    start = time.perf_counter()
    with quiet():
        code = loop.render_frames(timed, scene, args, out, size, paths)
    seconds = time.perf_counter() - start
    assert code == 0, code
    return seconds, timed.seconds


def run_baseline(scene: Any, frames: int, out: Path) -> tuple[float, float]:
    """(seconds for the plain loop, seconds of it inside the render operator)."""
    out.mkdir(parents=True)
    inside = 0.0
    start = time.perf_counter()
    with quiet():
        for f in range(1, frames + 1):
            scene.frame_set(f)
            scene.render.filepath = str(out / f"frame_{f:04d}.png")
            t = time.perf_counter()
            result = bpy.ops.render.render(write_still=True)
            inside += time.perf_counter() - t
            assert result == {"FINISHED"}, result
    return time.perf_counter() - start, inside


def check_same_frames(ours: Path, base: Path, frames: int) -> None:
    names = [f"frame_{f:04d}.png" for f in range(1, frames + 1)]
    assert sorted(p.name for p in ours.glob("frame_*.png")) == names
    assert sorted(p.name for p in base.glob("frame_*.png")) == names
    assert not [p for p in ours.iterdir() if ".part" in p.name]


def bench_scene(name: str, frames: int, repeat: int, size: str, work: Path,
                before: Any = None) -> dict[str, Any]:
    width, height = (int(x) for x in size.split("x"))
    args = bump_args(ROOT / "examples" / f"{name}.ufo", frames, size)
    scene = import_scene(args, width, height)
    run_baseline(scene, min(frames, 5), work / f"{name}_warmup")  # GPU context, caches
    best: dict[str, tuple[float, float]] = {}
    every: dict[str, list[float]] = {}
    for rep in range(repeat):
        order = ("ours", "baseline") if rep % 2 == 0 else ("baseline", "ours")
        if before is not None:
            order = ("before", *order) if rep % 2 == 0 else (*order, "before")
        outs = {kind: work / f"{name}_{kind}_{rep}" for kind in order}
        for kind in order:
            if kind == "baseline":
                took = run_baseline(scene, frames, outs[kind])
            else:
                took = run_ours(scene, args, outs[kind], (width, height),
                                before if kind == "before" else render)
            every.setdefault(kind, []).append(round(1000 * took[0] / frames, 2))
            if kind not in best or took[0] < best[kind][0]:
                best[kind] = took
        check_same_frames(outs["ours"], outs["baseline"], frames)
        for out in outs.values():
            shutil.rmtree(out)
    (ours_s, ours_in), (base_s, base_in) = best["ours"], best["baseline"]
    ms = 1000 / frames
    overhead = (ours_s - ours_in) - (base_s - base_in)
    row: dict[str, Any] = {}
    if before is not None:
        before_s, before_in = best["before"]
        row = {"before_ms_per_frame": before_s * ms, "before_ratio": before_s / base_s,
               "before_ratio_direct": (before_s - before_in + base_in) / base_s}
    return {
        **row,
        "scene": f"examples/{name}.ufo",
        "meval": name == "quadrilateral",
        "ours_ms_per_frame": ours_s * ms,
        "baseline_ms_per_frame": base_s * ms,
        "ratio": ours_s / base_s,
        "ours_outside_render_ms_per_frame": (ours_s - ours_in) * ms,
        "baseline_outside_render_ms_per_frame": (base_s - base_in) * ms,
        "overhead_ms_per_frame_direct": overhead * ms,
        "ratio_direct": (base_s + overhead) / base_s,
        # each repetition's ours ÷ its baseline (run next to it): less swayed by one lucky run
        "ratio_paired_median": statistics.median(
            o / b for o, b in zip(every["ours"], every["baseline"], strict=True)),
        "every_run_ms_per_frame": every,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--frames", type=int, default=60)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--size", default="160x120")
    p.add_argument("--scenes", default="turning_cube,quadrilateral")
    p.add_argument("--dir", type=Path, default=HERE / "results",
                   help="where the frame folders go (its file system matters)")
    p.add_argument("--before", type=Path, default=None, metavar="DIR",
                   help="also time DIR/bump_blender_before/cli/render.py's render_frames (a "
                        "copy of the package at an earlier commit, renamed), alternating")
    p.add_argument("--before-label", default="an earlier commit",
                   help="what --before is, for the JSON")
    args = p.parse_args(argv)
    before = None
    if args.before is not None:
        import importlib

        sys.path.insert(0, str(args.before))
        before = importlib.import_module("bump_blender_before.cli.render")

    os.environ.pop("BUMP_CONFIG", None)
    os.environ["XDG_CONFIG_HOME"] = tempfile.mkdtemp(prefix="bench_cfg_")  # no user bumprc
    render._register_extension()  # the live meval handler, as bump-render registers it
    args.dir.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="bench_render_", dir=args.dir))
    try:
        rows = [bench_scene(name.strip(), args.frames, args.repeat, args.size, work, before)
                for name in args.scenes.split(",") if name.strip()]
    finally:
        shutil.rmtree(work, ignore_errors=True)
        shutil.rmtree(os.environ["XDG_CONFIG_HOME"], ignore_errors=True)
    run = {
        "blender": bpy.app.version_string,
        "python": platform.python_version(),
        "frames": args.frames,
        "repeat": args.repeat,
        "size": args.size,
        "engine": "workbench",
        "load_average_1min": os.getloadavg()[0],
        "before": None if args.before is None else args.before_label,
        "results": rows,
    }
    write_results(run)
    print(f"{args.frames} frames, Workbench {args.size}, best of {args.repeat}, Blender "
          f"{run['blender']}, load {run['load_average_1min']:.2f}")
    print(f"{'scene':16} {'ours ms':>8} {'base ms':>8} {'ratio':>6} {'+ms direct':>10} "
          f"{'ratio direct':>12}")
    for r in rows:
        print(f"{Path(r['scene']).stem:16} {r['ours_ms_per_frame']:8.2f} "
              f"{r['baseline_ms_per_frame']:8.2f} {r['ratio']:6.3f} "
              f"{r['overhead_ms_per_frame_direct']:10.3f} {r['ratio_direct']:12.3f}")
        if "before_ratio" in r:
            print(f"{'  before':16} {r['before_ms_per_frame']:8.2f} {'':8} "
                  f"{r['before_ratio']:6.3f} {'':10} {r['before_ratio_direct']:12.3f}")
    print(f"wrote {RESULTS.relative_to(ROOT)}")
    return 0


def write_results(run: dict[str, Any]) -> None:
    """This Blender version's entry, the other versions' kept; 4.5's (the README row) on top."""
    try:
        runs = json.loads(RESULTS.read_text()).get("runs", {})
    except (OSError, ValueError):
        runs = {}
    runs[run["blender"].split(" ")[0]] = run
    readme = next((r for v, r in sorted(runs.items()) if v.startswith("4.5")), run)
    first = readme["results"][0]
    result = {"benchmark": "bench_render", "floor_ratio": FLOOR, "goal_ratio": GOAL,
              **readme, "ratio": first["ratio"], "ratio_direct": first["ratio_direct"],
              "ours_ms_per_frame": first["ours_ms_per_frame"],
              "baseline_ms_per_frame": first["baseline_ms_per_frame"],
              "platform": platform.platform(), "cpus": os.cpu_count(), "runs": runs}
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    sys.exit(main())
