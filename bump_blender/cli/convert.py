"""``bump-convert``: a bump scene to glTF, USD, Alembic, FBX or a farm-ready .blend, through
Blender's own exporters.

    bump-convert INFILE OUTFILE [initial increment number] [--allow-exec] [--fps F] …
    blender -b -P bump_blender/cli/convert.py -- INFILE OUTFILE [initial increment number] …

It imports the scene with the extension's importer (motions as F-curves, meval/mexecute
geometry baked over the frames: shape keys, or one mesh per frame), makes it export-ready
(:func:`..blender.export_prep.prepare_for_export`: appear/disappear become zero scale, which
every format carries), and writes OUTFILE with the exporter its suffix names
(:mod:`..blender.exporters`): ``.glb``/``.gltf``, ``.usd``/``.usda``/``.usdc``, ``.abc``,
``.fbx``; ``.blend`` is what ``bump-render --save-blend`` writes (:mod:`.farm_blend`). Without
the three times, the import's Auto chooses them (T from 0, the increment that gives the
motions at least 24 frames). OUTFILE is written under a temporary name beside it and renamed,
so a failed run leaves nothing. Blender is found as ``bump`` finds it: the bpy module in this
Python, ``$BUMP_BLENDER``, this checkout's bpy venvs, or ``blender`` on PATH. Exit status: 0
done, 1 the exporter failed, 2 bad input, 130 Ctrl-C.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# OUTFILE's suffix → the format (its exporter in blender/exporters.py; "blend": farm_blend)
FORMATS = {".glb": "gltf", ".gltf": "gltf", ".usd": "usd", ".usda": "usd", ".usdc": "usd",
           ".abc": "abc", ".fbx": "fbx", ".blend": "blend"}
PROG = "bump-convert"
SIZE = (640, 480)  # bump-render's default resolution: the camera's aspect


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG, description=__doc__.split("\n\n")[0],
        epilog="Exit status: 0 done, 1 the exporter failed, 2 bad input, 130 Ctrl-C.")
    p.add_argument("infile", help="the UFO scene (.ufo or .ug)")
    p.add_argument("outfile", help="the file to write: " + ", ".join(FORMATS))
    p.add_argument("times", nargs="*", metavar="initial increment number",
                   help="T at the first frame, T added per frame, how many frames (all three, "
                        "or none: the import's Auto)")
    p.add_argument("--allow-exec", action="store_true", help="let mexecute run shell commands")
    p.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    p.add_argument("--frame-start", type=int, default=1,
                   help="the Blender frame number of the first frame (default 1)")
    p.add_argument("--quiet", action="store_true",
                   help="no progress lines, and none of Blender's own output")
    return p


def parse_times(times: list[str]) -> tuple[float, float, int] | str:
    """(initial, increment, number) from the positional times ((0, 0, 0): Auto), or what is
    wrong with them."""
    if not times:
        return 0.0, 0.0, 0
    if len(times) != 3:
        return f"give initial increment number (three values) or none, not {' '.join(times)}"
    try:
        initial, increment, number = float(times[0]), float(times[1]), int(times[2])
    except ValueError:
        return f"initial increment number must be numbers, not {' '.join(times)}"
    if not (math.isfinite(initial) and math.isfinite(increment) and increment > 0):
        return ("initial must be a number and increment a positive number, not "
                f"{times[0]} and {times[1]}")
    if number < 1:
        return f"number must be 1 or more, not {number}"
    return initial, increment, number


def bad_arguments(args: argparse.Namespace) -> str | None:
    """What is wrong with the arguments, before Blender starts (None: nothing)."""
    suffix = Path(args.outfile).suffix.lower()
    if suffix not in FORMATS:
        return (f"{args.outfile}: unknown format {suffix or '(no suffix)'!r}; OUTFILE ends "
                f"with one of {', '.join(FORMATS)}")
    if Path(args.outfile).is_dir():
        return f"{args.outfile}: is a folder"
    if not Path(args.infile).is_file():
        return f"{args.infile}: no such file"
    if not (math.isfinite(args.fps) and args.fps > 0):
        return f"--fps must be a positive number, not {args.fps}"
    times = parse_times(args.times)
    return times if isinstance(times, str) else None


def main(argv: list[str] | None = None) -> int:
    if argv is None:
        argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    args = build_parser().parse_args(argv)
    problem = bad_arguments(args)
    if problem:
        print(f"{PROG}: {problem}", file=sys.stderr)
        return 2
    try:
        import bpy
    except ImportError:
        return _in_blender(argv)
    from .quiet import quiet_blender

    try:
        with quiet_blender(args.quiet):
            return _run(bpy, args)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted; nothing written", file=sys.stderr)
        return 130


def _in_blender(argv: list[str]) -> int:
    """This Python has no bpy: run the command in the Blender ``bump`` would use."""
    from ..core.engine.launchers import module_command
    from .bump import find_blender

    runner = find_blender()
    if runner is None or runner == "in-process":
        print(f"{PROG}: needs Blender, and none was found: install the bpy module (pip "
              "install 'bpy==4.5.*'), put blender on PATH or set BUMP_BLENDER",
              file=sys.stderr)
        return 2
    if Path(runner).name.startswith("python"):
        cmd = module_command("cli.convert", argv, python=runner)
    else:
        cmd = module_command("cli.convert", argv, blender=runner)
    try:
        return subprocess.call(cmd)
    except KeyboardInterrupt:
        return 130


def _say(args: argparse.Namespace, message: str) -> None:
    if not args.quiet:
        print(f"{PROG}: {message}", file=sys.stderr, flush=True)


def _run(bpy, args: argparse.Namespace) -> int:
    from ..blender import importer
    from ..core.errors import UfoError
    from .render import _register_extension, _setup

    times = parse_times(args.times)
    assert not isinstance(times, str)  # bad_arguments has said so already
    initial, increment, number = times
    # the exporters get a two-sided face as its two faces, each with its own colour's material:
    # merged into one polygon its two-sided material (a Mix Shader on Backfacing) reads back
    # as neither colour, and USD and Alembic would lose the twin (the .blend renders as
    # bump-render's, merged)
    fmt = FORMATS[Path(args.outfile).suffix.lower()]
    start = time.monotonic()
    _register_extension()
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    scene = bpy.context.scene
    try:
        root = importer.import_ug(args.infile, time_initial=initial, time_increment=increment,
                                  frame_count=number, frame_start=args.frame_start,
                                  frame_rate="CUSTOM", fps=args.fps,  # chosen (§24)
                                  merge_two_sided=fmt == "blend",  # else both faces (below)
                                  allow_exec=args.allow_exec, bake_geometry=True)
    except (UfoError, OSError, ValueError) as e:
        print(str(e), file=sys.stderr)
        return 2
    for where in root.get("bump_skipped_exec", ()):
        print(f"{PROG}: warning: {where}: mexecute not run (no --allow-exec): its geometry "
              "stays empty", file=sys.stderr)
    fps = scene.render.fps / scene.render.fps_base
    _say(args, f"imported {args.infile}: frames {scene.frame_start}–{scene.frame_end} at "
               f"{fps:g} fps, {time.monotonic() - start:.1f} s")
    settings = _render_settings(args, scene)
    _setup(scene, bpy, settings, *SIZE)  # glTF keeps the camera's aspect from it
    if fmt == "blend":
        return _save_blend(bpy, args, settings, root)
    return _export(bpy, args, scene, fmt, start)


def _render_settings(args: argparse.Namespace, scene) -> argparse.Namespace:
    """bump-render's defaults (Workbench, 640×480), as ``--save-blend`` reads them."""
    return argparse.Namespace(
        engine="workbench", samples=16, format="png", quiet=args.quiet,
        save_blend=args.outfile, frame_start=scene.frame_start,
        number=scene.frame_end - scene.frame_start + 1)


def _export(bpy, args: argparse.Namespace, scene, fmt: str, start: float) -> int:
    """Make the scene export-ready, write it beside OUTFILE under a temporary name, rename."""
    from ..blender import exporters
    from ..blender.export_prep import PrepareError, prepare_for_export

    try:
        prepare_for_export(scene)
    except PrepareError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return 2
    out = Path(args.outfile).resolve()
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    except OSError as e:
        print(f"{PROG}: {args.outfile}: cannot write there: {e.strerror}", file=sys.stderr)
        return 2
    try:
        exporters.export(fmt, str(tmp / out.name), scene)
        _move_out(tmp, out)
    except (RuntimeError, OSError) as e:
        print(f"{PROG}: {args.outfile}: {e}", file=sys.stderr)
        return 1
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    _say(args, f"wrote {args.outfile} ({out.stat().st_size:,} bytes) in "
               f"{time.monotonic() - start:.1f} s")
    return 0


def _move_out(tmp: Path, out: Path) -> None:
    """Every file the exporter wrote into ``tmp`` (a .gltf's .bin beside it) to OUTFILE's
    folder, OUTFILE itself last: once it is there, so is everything it refers to. (Folders an
    exporter makes for textures stay empty: the scenes have none.)"""
    for path in sorted(tmp.iterdir()):
        if path.is_file() and path.name != out.name:
            os.replace(path, out.parent / path.name)
    os.replace(tmp / out.name, out)


def _save_blend(bpy, args: argparse.Namespace, settings: argparse.Namespace, root) -> int:
    """What ``bump-render --save-blend`` writes (baked, stripped, Workbench 640×480), its
    frames going to ``OUTFILE-frames/frame_####``."""
    from .farm_blend import save_farm_blend

    output = Path(args.outfile).with_name(Path(args.outfile).stem + "-frames")
    return save_farm_blend(bpy, root, settings, output, "frame_####")


def _script_main() -> int:
    """Run as a script (``blender -b -P …/cli/convert.py -- …``): through the extension if
    Blender has it enabled, else through the package this file belongs to."""
    import importlib

    for name in list(sys.modules):
        if name.startswith("bl_ext.") and name.endswith(".bump_blender"):
            return importlib.import_module(name + ".cli.convert").main()
    package_dir = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(package_dir.parent))
    return importlib.import_module(f"{package_dir.name}.cli.convert").main()


if __name__ == "__main__":
    sys.exit(_script_main())
