"""``bump``: animate a UNIGRAFIX file (the report's Appendix D man page, semantics §18).

    bump infile initial increment number [-p prefix] [-r renderfile] [-d] [--allow-exec]

Frame k is at T = initial + k·increment. ``-p`` writes flattened frames ``prefix.0`` …
``prefix.(number−1)``; ``-r`` pipes each frame through the command line that ``renderfile``
holds when that frame is ready (read again every frame); ``-p`` overrides ``-r``. ``-d`` keeps
definitions and instances (unflattened) and reports progress; more ``-d``, more talk.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
from pathlib import Path

from ..core.engine.compiled_scene import CompiledScene
from ..core.engine.execute import ExecPolicy, skipped_warning
from ..core.engine.frame_writer import num, tforms, write_frame, write_unflattened
from ..core.engine.launchers import module_command
from ..core.errors import LimitError, UfoError
from ..core.limits import DEFAULT_LIMITS
from ..core.ufo.files import read_capped
from ..core.ufo.parser import parse_file
from ..core.ufo.typos import typo_warnings
from ..filters import inprocess  # noqa: F401 - mexecute runs the project's filters in process
from ..version import version_line

EXIT_INPUT = 2  # bad input or arguments: file:line:col: message
EXIT_RUN = 1  # a renderer or the file system failed


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="bump",
        description="Animate an extended-UFO UNIGRAFIX file: write or render one flattened "
        "frame per time step.",
    )
    p.add_argument("infile", help="extended-UFO input file")
    p.add_argument("initial", type=_time, help="time at the first frame")
    p.add_argument("increment", type=_time, help="time step per frame")
    p.add_argument("number", type=_count, help="number of frames")
    p.add_argument("-p", dest="prefix", help="write frames to PREFIX.0 … PREFIX.(number-1)")
    p.add_argument("-r", dest="renderfile",
                   help="pipe each frame through the shell command line this file holds "
                        "(read again for every frame)")
    p.add_argument("-d", dest="debug", action="count", default=0,
                   help="unflattened output and a running commentary (repeat for more)")
    p.add_argument("--allow-exec", action="store_true",
                   help="let mexecute statements run their shell commands")
    p.add_argument("--limit", action="append", default=[], metavar="NAME=VALUE",
                   help="raise a safety limit, e.g. max_faces=50000000 "
                        f"(limits: {', '.join(vars(DEFAULT_LIMITS))})")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument("--version", action="version", version=version_line("bump"))
    return p


def _time(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, not {text!r}")
    return value


def _count(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"the number of frames must be a whole number, not {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError("number of frames must be ≥ 0")
    return n


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        limits = DEFAULT_LIMITS.with_overrides(args.limit)
    except ValueError as e:
        print(f"bump: {e}", file=sys.stderr)
        return EXIT_INPUT
    if args.number > limits.max_frames:
        print(f"bump: {args.number} frames were asked for, over the limit of "
              f"{limits.max_frames} frames (max_frames)", file=sys.stderr)
        return EXIT_INPUT
    last_time = args.initial + max(args.number - 1, 0) * args.increment
    if not math.isfinite(last_time):  # before any frame is written: nothing half-done
        print(f"bump: the last frame's time, {args.initial!r} + {args.number - 1} x "
              f"{args.increment!r}, is not a finite number", file=sys.stderr)
        return EXIT_INPUT
    if not args.prefix and not args.renderfile:
        return render_with_blender(args)
    say = _Talker(args.debug)
    try:
        t0 = time.perf_counter()
        scene = parse_file(args.infile, limits=limits)
        for warning in typo_warnings(scene):  # semantics §25: never an error
            print(warning, file=sys.stderr)
        policy = ExecPolicy.allowing(args.allow_exec)
        anim = CompiledScene(scene, limits=limits, exec_policy=policy)
        say(1, f"parsed {args.infile} in {time.perf_counter() - t0:.3f} s: "
               f"{len(anim.uses)} moving instances")
        progress = _Progress(args.number, enabled=not args.no_progress and not args.debug
                             and sys.stderr.isatty())
        warned = 0
        for k in range(args.number):
            T = args.initial + k * args.increment
            frame = anim.frame(T, k)
            if args.debug:
                text = write_unflattened(anim, frame)
            else:
                text = write_frame(frame, header=f"bump frame {k}, T={T:g}")
            say(1, f"frame {k}: T={T:g}, {frame.face_count()} faces in {len(frame.pieces)} "
                   "placed defs")
            if args.debug >= 2:
                for inst, st in frame.states.items():
                    if inst in anim.uses:
                        what = "hidden" if not st.visible else tforms(
                            st.increment if inst.is_array else st.transforms, num)
                        say(2, f"  {inst.name or inst.def_name}: {what}")
            if args.prefix:
                _write_atomic(Path(f"{args.prefix}.{k}"), text)
            else:
                _render(args.renderfile, text, k, T, limits.max_text_bytes)
            warned = _warn_skipped(anim, warned)
            progress.step(k + 1)
        progress.done()
    except UfoError as e:
        print(str(e), file=sys.stderr)
        return EXIT_INPUT
    except _InputError as e:
        print(f"bump: {e}", file=sys.stderr)
        return EXIT_INPUT
    except _RunError as e:
        print(f"bump: {e}", file=sys.stderr)
        return EXIT_RUN
    except MemoryError:  # the limits keep memory near the file's size; a small machine may
        # still run out: say so, without a traceback
        print(f"bump: {args.infile}: out of memory; lower a limit (--limit NAME=VALUE, e.g. "
              "max_text_bytes or max_faces) or free memory", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("bump: interrupted", file=sys.stderr)
        return 130
    return 0


def _warn_skipped(anim: CompiledScene, warned: int) -> int:
    """Warn of each mexecute skipped since the last call (ExecPolicy.SKIP); how many now."""
    for node in anim.skipped_exec[warned:]:
        print(skipped_warning(node), file=sys.stderr)
    return len(anim.skipped_exec)


class _RunError(Exception):
    """A renderer or the file system failed (exit status 1)."""


class _InputError(Exception):
    """Bad input that has no place in a scene file, e.g. the render file (exit status 2)."""


def render_with_blender(args: argparse.Namespace) -> int:
    """The default of 1987 (render each frame and record it) done today: bump-render, with
    Blender, into ``./bump-frames`` (or ``$BUMP_FRAMES``), recording if bumprc.toml says so."""
    out = os.environ.get("BUMP_FRAMES", "bump-frames")
    argv = [args.infile, repr(args.initial), repr(args.increment), str(args.number), "-o", out]
    if args.allow_exec:
        argv.append("--allow-exec")
    runner = find_blender()
    if runner is None:
        print("bump: no -p or -r, so the frames are rendered with Blender, but none was found: "
              "install the bpy module (pip install 'bpy==4.5.*'), put blender on PATH or set "
              "BUMP_BLENDER; or give -p PREFIX / -r RENDERFILE", file=sys.stderr)
        return EXIT_INPUT
    if runner == "in-process":
        from . import render

        return render.main(argv)
    # this copy of the package, with its pure-Python dependencies, in that interpreter
    if Path(runner).name.startswith("python"):
        cmd = module_command("cli.render", argv, python=runner)
    else:
        cmd = module_command("cli.render", argv, blender=runner)
    print(f"bump: rendering with {runner} into {out}/", file=sys.stderr)
    return subprocess.call(cmd)


def find_blender() -> str | None:
    """How to run Blender: in this process (bpy importable), $BUMP_BLENDER (a blender binary or
    a python with bpy), a bpy venv of this checkout, or blender on PATH."""
    import importlib.util
    import shutil

    if importlib.util.find_spec("bpy") is not None:
        return "in-process"
    env = os.environ.get("BUMP_BLENDER")
    if env:
        return env
    root = Path(__file__).resolve().parents[2]  # a checkout: its bpy venvs
    for venv in (".venv-bpy45", ".venv-bpy52"):
        py = root / venv / "bin" / "python"
        if py.exists():
            return str(py)
    return shutil.which("blender")


def _write_atomic(path: Path, text: str) -> None:
    """Write a frame so that a failed run never leaves a half-written file behind."""
    tmp = path.with_name(path.name + ".part")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_text(text, encoding="latin-1")
        os.replace(tmp, path)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise _RunError(f"cannot write {path}: {e.strerror}") from None


def _render(renderfile: str, text: str, k: int, T: float, cap: int) -> None:
    """Cat the frame through the command line the render file holds now (report §4.2); the
    file is read up to ``cap`` bytes (max_text_bytes), whatever its size says."""
    try:
        data = read_capped(renderfile, cap)
    except OSError as e:
        raise _InputError(f"frame {k}: cannot read the render file (-r) {renderfile}: "
                          f"{e.strerror}") from None
    if data is None:
        raise LimitError(f"render file {renderfile} is over the limit of {cap} bytes "
                         "(max_text_bytes)", renderfile)
    command = data.decode("latin-1").strip()
    if not command:
        raise _InputError(f"frame {k}: the render file (-r) {renderfile} is empty")
    proc = subprocess.run(["/bin/sh", "-c", command], input=text.encode("latin-1"),
                          stderr=subprocess.PIPE, check=False)
    if proc.returncode != 0:
        err = proc.stderr.decode("latin-1", "replace").strip()
        raise _RunError(f"frame {k} (T={T:g}): render command exited with {proc.returncode}: "
                        f"{command}{'; stderr: ' + err[-2000:] if err else ''}")


class _Talker:
    def __init__(self, level: int) -> None:
        self.level = level

    def __call__(self, level: int, message: str) -> None:
        if self.level >= level:
            print(f"bump: {message}", file=sys.stderr)


class _Progress:
    """A one-line progress bar with an estimate of the time left (only on a terminal)."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.enabled = total, enabled and total > 0
        self.start = time.perf_counter()

    def step(self, done: int) -> None:
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.start
        left = elapsed / done * (self.total - done)
        width = 30
        filled = int(width * done / self.total)
        sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{self.total} "
                         f"frames, {left:5.1f} s left ")
        sys.stderr.flush()

    def done(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


if __name__ == "__main__":
    sys.exit(main())
