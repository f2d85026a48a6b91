"""``bump-render``: render a bump scene's frames with Blender, headless, frame by frame.

    blender -b -P bump_blender/cli/render.py -- infile initial increment number -o OUTPUT [options]
    bump-render infile initial increment number -o OUTPUT [options]      (the bpy module)

It imports the scene with the extension's importer (motions as F-curves, meval/mexecute
geometry rebuilt per frame), then renders frame k at T = initial + k·increment into
``OUTPUT/frame_NNNN.png`` (Blender frame numbers, frame_start + k), showing progress with an
estimate of the time left. Each file is written under a temporary name and checked whole; the
frames rendered within ``BATCH_SECONDS`` of each other are then fsync'd, listed in the run
manifest and renamed together, on a thread of their own while the next frames render
(:class:`.frames.FrameBatch`; each frame on its own with ``--record`` or on a nearly full
disk). So Ctrl-C loses at most the frame in flight, a crash at most that and the last batch,
no frame is ever torn under its name, and a frame Blender could not write whole (a full disk)
stops the run with status 1, naming it, and leaves nothing of it.
A re-run keeps a frame only if the run manifest in OUTPUT (:mod:`.frames`) has the same scene
and settings and lists it, and its file is whole; the rest is rendered again (all of it with
``--overwrite``). An OUTPUT that is a file or cannot be written into is an error (status 2).
``--video`` encodes the frames as an MP4 with Blender's FFmpeg; ``--record``
hands each finished frame to a recorder on a serial line (``bump_blender.record``), in frame
order (:class:`.record.InOrder`, shared with ``bump-record``). ``--workers N`` and
``--scheduler`` render the frames on Dask (:mod:`.farm`); ``--save-blend`` writes a baked
.blend for any farm instead of rendering (:mod:`.farm_blend`).
Defaults can come from ``~/.config/bump/bumprc.toml`` (section ``[render]``); the command line
wins.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
from pathlib import Path

from ..version import version_line
from .output import RunTally, frame_path, help_text, run_settings, split_output
from .quiet import quiet_blender

ENGINES = {"eevee": None, "cycles": "CYCLES", "workbench": "BLENDER_WORKBENCH"}
# frames rendered within this long of the last batch get their names together (one manifest
# write, one folder fsync): what a crash can cost besides the frame in flight
BATCH_SECONDS = 0.25


def _eevee_id(bpy) -> str:
    items = bpy.types.RenderSettings.bl_rna.properties["engine"].enum_items.keys()
    return "BLENDER_EEVEE_NEXT" if "BLENDER_EEVEE_NEXT" in items else "BLENDER_EEVEE"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="bump-render", description=help_text(__doc__),
        epilog="Defaults come from the [render] and [record] sections of bumprc.toml "
               "(~/.config/bump/bumprc.toml or $BUMP_CONFIG); the command line wins. Exit "
               "status: 0 done, 1 a frame or the recorder failed, 2 bad input, 130 Ctrl-C.")
    p.add_argument("infile", help="the UFO scene (.ufo or .ug) to render")
    p.add_argument("initial", type=float, help="T at the first frame")
    p.add_argument("increment", type=float,
                   help="T added per frame: frame k shows T = initial + k·increment")
    p.add_argument("number", type=int, help="how many frames")
    p.add_argument("-o", "--output", required=True, metavar="OUTPUT",
                   help="a folder (frames frame_0001.png …), or a Blender-style path whose # "
                        "run is the frame number: out/shot_### → out/shot_001.png …")
    p.add_argument("--engine", choices=sorted(ENGINES), default=None,
                   help="render engine (default workbench)")
    p.add_argument("--resolution", default=None, metavar="WxH",
                   help="image size in pixels, e.g. 640x480 (the default)")
    p.add_argument("--samples", type=int, default=None,
                   help="samples per pixel for cycles and eevee (default 16)")
    p.add_argument("--format", choices=("png", "exr"), default=None,
                   help="frame file format (default png)")
    p.add_argument("--video", default=None, metavar="FILE.mp4",
                   help="also encode the frames as this video, with Blender's FFmpeg, in the "
                        "container its suffix names: .mp4, .mov, .mkv, .avi (H.264) or .webm "
                        "(VP9)")
    # default None, not False: bumprc.toml's [render] overwrite / allow_exec fill them in
    p.add_argument("--overwrite", action="store_true", default=None,
                   help="render frames that exist again")
    p.add_argument("--allow-exec", action="store_true", default=None,
                   help="let mexecute run shell commands")
    p.add_argument("--frame-start", type=int, default=1,
                   help="the Blender frame number of the first frame (default 1)")
    p.add_argument("--fps", type=float, default=None,
                   help="frames per second of the scene and the video (default 30)")
    p.add_argument("--quiet", action="store_true",
                   help="no progress lines, and none of Blender's own output")
    p.add_argument("--version", action="version", version=version_line("bump-render"))
    farm = p.add_argument_group("farm (Dask: pip install 'bump-blender[farm]')")
    farm.add_argument("--workers", type=int, default=None, metavar="N",
                      help="render on a local Dask cluster of N worker processes")
    farm.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                      help="render on the Dask cluster of this scheduler (dask scheduler / "
                           "dask worker, each worker with the project and bpy)")
    farm.add_argument("--task-frames", type=int, default=4, metavar="K",
                      help="frames per task; each task imports the scene once (default 4)")
    farm.add_argument("--task-retries", type=int, default=2, metavar="N",
                      help="run a failed task again up to N times (default 2; a lost "
                           "worker's tasks always run again elsewhere)")
    farm.add_argument("--save-blend", default=None, metavar="FILE.blend",
                      help="render nothing: write the scene baked, with its output, frame "
                           "range, engine and resolution set, for 'blender -b FILE.blend -a' "
                           "on any farm (no extension, no shell command runs from it)")
    rec = p.add_argument_group("recording (a frame recorder on a serial line)")
    rec.add_argument("--record", metavar="URL", default=None,
                     help="pyserial URL: /dev/ttyUSB0, loop://, socket://host:port, rfc2217://…")
    rec.add_argument("--record-baud", type=int, default=None,
                     help="serial speed (default 9600)")
    rec.add_argument("--record-send", default=None,
                     help="bytes to send per frame (escapes like \\n; {frame} is the frame)")
    rec.add_argument("--record-ack", default=None, help="wait until the recorder sends these")
    rec.add_argument("--record-wait", type=float, default=None,
                     help="without --record-ack, wait this long per frame (s, default 6)")
    rec.add_argument("--record-timeout", type=float, default=None,
                     help="give up on an answer after this long (s, default 30)")
    rec.add_argument("--record-retries", type=int, default=None,
                     help="send a frame's command again this often before failing (default 0)")
    rec.add_argument("--record-resume", choices=("resend", "skip"), default=None,
                     help="on resume, the frame sent but never confirmed (a kill during the "
                          "acknowledgement): send it again, so it may be recorded twice "
                          "(resend, the default), or take it as recorded (skip)")
    return p


def _defaults(args: argparse.Namespace) -> argparse.Namespace:
    """Fill what the command line left out from bumprc.toml, then from built-in defaults."""
    from ..record import load_config

    cfg = load_config()  # a bad file, key or value: ConfigError naming them (exit 2)
    render = cfg.get("render", {}) if isinstance(cfg, dict) else {}
    record = cfg.get("record", {}) if isinstance(cfg, dict) else {}
    builtin = {"engine": "workbench", "resolution": "640x480", "samples": 16, "format": "png",
               "fps": 30.0, "overwrite": False, "allow_exec": False}
    for key, value in builtin.items():
        if getattr(args, key) is None:
            setattr(args, key, render.get(key, value))
    for key in ("baud", "send", "ack", "wait", "timeout", "retries", "resume"):
        attr = f"record_{key}"
        if getattr(args, attr) is None and key in record:
            setattr(args, attr, record[key])
    if args.record is None and record.get("url"):
        args.record = record["url"]
    return args




def main(argv: list[str] | None = None) -> int:
    if argv is None:
        argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    from ..record import ConfigError

    try:
        args = _defaults(build_parser().parse_args(argv))
    except ConfigError as e:
        print(f"bump-render: {e}", file=sys.stderr)
        return 2
    problem = _bad_arguments(args)
    if problem:
        print(f"bump-render: {problem}", file=sys.stderr)
        return 2
    if args.workers or args.scheduler:
        from .farm import run_farm

        return run_farm(args)
    with quiet_blender(args.quiet):  # bpy itself may print when imported
        try:
            import bpy
        except ImportError:
            print("bump-render: needs Blender: run it as `blender -b -P "
                  "bump_blender/cli/render.py -- …` or with the bpy module installed",
                  file=sys.stderr)
            return 2
        return _run(bpy, args)


def _bad_arguments(args: argparse.Namespace) -> str | None:
    """What is wrong with the arguments, before anything is read or made (None: nothing)."""
    from .numbers import bad_render_numbers

    problem = bad_render_numbers(args)
    if problem:
        return problem
    if args.video and args.number < 1:
        return "--video needs at least one frame"
    if args.video:
        from .video import video_problem

        problem = video_problem(args.video)
        if problem:
            return problem
    from .farm import bad_farm_arguments

    return bad_farm_arguments(args)


def _run(bpy, args: argparse.Namespace) -> int:
    from ..blender import importer
    from ..core.errors import UfoError
    from ..record import JOURNAL_NAME, RecordError
    from . import frames as frame_files
    from .record import recorder_for_render

    width, height = (int(x) for x in str(args.resolution).lower().split("x"))
    _register_extension()
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    scene = bpy.context.scene
    try:  # the scene first: a bad input leaves nothing made on disk
        root = importer.import_ug(args.infile, time_initial=args.initial,
                                  time_increment=args.increment, frame_count=args.number,
                                  frame_start=args.frame_start, frame_rate="CUSTOM",
                                  fps=args.fps,
                                  allow_exec=args.allow_exec,
                                  bake_geometry=bool(args.save_blend))
    except (UfoError, OSError, ValueError) as e:
        print(str(e), file=sys.stderr)
        return 2
    output, pattern = split_output(args.output)
    problem = frame_files.unwritable(output)
    if problem:
        print(f"bump-render: -o {args.output}: {problem}", file=sys.stderr)
        return 2
    _setup(scene, bpy, args, width, height)
    if args.save_blend:
        from .farm_blend import save_farm_blend

        return save_farm_blend(bpy, root, args, output, pattern)
    try:
        recorder = recorder_for_render(args, output / JOURNAL_NAME)
    except (RecordError, ValueError) as e:  # the port (1); a value, a damaged journal (2)
        print(f"bump-render: {e}", file=sys.stderr)
        return 1 if isinstance(e, RecordError) else 2
    frames = [args.frame_start + k for k in range(args.number)]
    paths = {f: frame_path(output, f, args.format, pattern) for f in frames}
    try:
        code = render_frames(bpy, scene, args, output, (width, height), paths, recorder)
    finally:
        if recorder is not None:
            recorder.close()
    if code:
        return code
    if args.video:
        from .video import encode_video

        encode_video(bpy, list(paths.values()), Path(args.video), args.fps, width, height)
    return 0


def render_frames(bpy, scene, args: argparse.Namespace, output: Path, size: tuple[int, int],
                  paths: dict[int, Path], recorder=None) -> int:
    """bump-render's frames of the imported, set-up ``scene``: the run manifest, then each frame
    of ``paths`` (frame → file) the manifest does not keep, in order, named in batches
    (:class:`.frames.FrameBatch`), with progress and the recorder; the exit status (0, 1 a
    frame or the recorder failed, 130 Ctrl-C). bench/bench_render.py times it."""
    from ..record import RecordError
    from . import frames as frame_files
    from .record import InOrder

    frames = list(paths)
    tally = RunTally("bump-render", len(frames), args.quiet)
    try:
        with _interrupt_between_frames() as interrupted:
            manifest = _start_manifest(output, args, *size, paths)
            # with a recorder each frame is named (and recorded) as soon as it is rendered
            seconds = 0.0 if recorder is not None else BATCH_SECONDS
            batch = frame_files.FrameBatch(manifest, seconds)
            order = InOrder(recorder, frames, paths.__getitem__, batch.named.__contains__)
            with batch:
                for frame in frames:
                    path = paths[frame]
                    kept = manifest.keeps(frame, path, args.format)
                    if kept:
                        batch.named.add(frame)
                    else:
                        _render_frame(bpy, scene, frame, path, args.format, batch,
                                      interrupted)
                    if interrupted():
                        raise KeyboardInterrupt
                    if recorder is not None:
                        order.advance()
                    tally.frame(frame, path.name, kept)
    except KeyboardInterrupt:
        print("bump-render: interrupted; rerun to resume", file=sys.stderr)
        return 130
    except frame_files.FrameWriteError as e:
        print(f"bump-render: {e}", file=sys.stderr)
        return 1
    except RecordError as e:
        print(f"bump-render: {e}", file=sys.stderr)
        return 1
    finally:
        tally.summary()
    return 0


@contextlib.contextmanager
def _interrupt_between_frames():
    """Ctrl-C (SIGINT) noted, not raised: Blender's frame-change handlers and render engines
    swallow a KeyboardInterrupt raised inside them, so the run would go on to the end. The
    loop asks between frames; the frame in flight is discarded."""
    hit: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield lambda: False
        return
    previous = signal.signal(signal.SIGINT, lambda signum, frame: hit.append(signum))
    try:
        yield lambda: bool(hit)
    finally:
        signal.signal(signal.SIGINT, previous)


def _register_extension() -> None:
    """Register the package (the live meval/mexecute handler among it) when it is not enabled as
    an extension already; a no-op when it is, and unregistered again at exit."""
    from .. import register

    register()


def _setup(scene, bpy, args, width: int, height: int) -> None:
    engine = ENGINES[args.engine] or _eevee_id(bpy)
    scene.render.engine = engine
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    scene.render.use_lock_interface = True  # handlers edit meshes while frames render
    settings = scene.render.image_settings
    settings.file_format = "PNG" if args.format == "png" else "OPEN_EXR"
    if engine == "CYCLES":
        scene.cycles.samples = args.samples
        scene.cycles.device = "CPU"
    elif engine != "BLENDER_WORKBENCH" and hasattr(scene, "eevee"):
        scene.eevee.taa_render_samples = args.samples


def _part_path(path: Path) -> Path:
    """Where a frame is written before it is renamed to ``path``."""
    return path.with_name(f".{path.stem}.part{path.suffix}")


def _start_manifest(output: Path, args: argparse.Namespace, width: int, height: int,
                    paths: dict[int, Path]):
    """The run's manifest, written before any frame: the frames it keeps from an earlier run
    with the same settings (none with --overwrite). Leftover temporary files go."""
    from . import frames as frame_files

    manifest = frame_files.Manifest.resume(output, run_settings(args, width, height))
    if args.overwrite:
        manifest.forget(list(paths))
    _discard_parts(output, paths)
    try:
        manifest.save()
    except OSError as e:
        why = frame_files.why(output, e)
        raise frame_files.FrameWriteError(
            f"cannot write the run manifest into {output}: {why}") from None
    return manifest


def _discard_parts(output: Path, paths: dict[int, Path]) -> None:
    """A run killed while saving leaves its frames in flight half-written: those go (the
    folder read once, not a removal tried per frame)."""
    from . import frames as frame_files

    parts = {_part_path(path).name for path in paths.values()}
    try:
        with os.scandir(output) as entries:
            leftovers = [entry.name for entry in entries if entry.name in parts]
    except OSError:  # a folder we may write into but not read: try each
        leftovers = sorted(parts)
    for name in leftovers:
        frame_files.discard(output / name)


def _render_frame(bpy, scene, frame: int, path: Path, fmt: str, batch,
                  interrupted=lambda: False, tmp: Path | None = None) -> bool:
    """Render one frame for ``path`` to a temporary name and check it whole; ``batch`` (a
    :class:`.frames.FrameBatch`) then gives it its name with the others of its batch: fsync'd,
    listed in the manifest, renamed, so a kill at any point leaves either no listed frame or
    a whole one. Interrupted while it rendered, the frame is discarded (KeyboardInterrupt).

    A farm task (``batch`` None, the client keeps the manifest) writes through a temporary
    name of its own (``tmp``), fsyncs it and renames it over ``path`` in one atomic step,
    unless another attempt of its task made ``path`` whole meanwhile: then nothing is
    replaced and the result is False (True: the frame was written)."""
    from . import frames as frame_files

    tmp = tmp or _part_path(path)
    _render_whole(bpy, scene, frame, path, tmp, fmt, interrupted)
    if batch is not None:
        batch.add(frame, tmp, path)
        return True
    try:
        frame_files.fsync_file(tmp)
        if frame_files.is_whole(path, fmt):
            frame_files.discard(tmp)
            return False
        frame_files.rename(tmp, path)
    except OSError as e:
        frame_files.discard(tmp)
        why = frame_files.why(path.parent, e)
        raise frame_files.FrameWriteError(
            f"frame {frame}: writing {path.name} failed: {why}") from None
    return True


def _render_whole(bpy, scene, frame: int, path: Path, tmp: Path, fmt: str,
                  interrupted) -> None:
    """Render frame ``frame`` to ``tmp``, whole (else FrameWriteError, nothing of it kept)."""
    from . import frames as frame_files

    scene.frame_set(frame)
    scene.render.filepath = str(tmp)
    try:
        bpy.ops.render.render(write_still=True)
    except RuntimeError as e:
        frame_files.discard(tmp)
        raise frame_files.FrameWriteError(f"frame {frame}: Blender failed: {e}") from None
    if interrupted():
        frame_files.discard(tmp)
        raise KeyboardInterrupt
    if not frame_files.is_whole(tmp, fmt):
        frame_files.discard(tmp)
        why = frame_files.why(path.parent)
        raise frame_files.FrameWriteError(
            f"frame {frame}: Blender did not write {path.name} whole ({why}); nothing of it "
            f"is kept")


def _script_main() -> int:
    """Run as a script (``blender -b -P …/cli/render.py -- …``): through the extension if
    Blender has it enabled (one copy of the package in the process), else through the package
    this file belongs to."""
    import importlib

    for name in list(sys.modules):
        if name.startswith("bl_ext.") and name.endswith(".bump_blender"):
            return importlib.import_module(name + ".cli.render").main()
    package_dir = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(package_dir.parent))
    return importlib.import_module(f"{package_dir.name}.cli.render").main()


if __name__ == "__main__":
    sys.exit(_script_main())
