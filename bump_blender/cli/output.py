"""Where a run's frames go and what they depend on: ``-o`` as a folder and a name pattern,
the file of each frame (Blender's ``#`` rule), and the settings the run manifest records.
Shared by bump-render, its farm and bump-record; no bpy."""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

DEFAULT_PATTERN = "frame_####"


def help_text(doc: str) -> str:
    """A module docstring's first paragraph as ``--help`` shows it: without reST markup
    (````x```` and ``:role:`x``` become x)."""
    first = doc.strip().split("\n\n")[0]
    first = re.sub(r":[a-z]+:`\.*([^`]+)`", r"\1", first)
    return " ".join(first.replace("``", "").split())


def split_output(output: str) -> tuple[Path, str]:
    """-o as (folder, name pattern): a folder takes ``frame_####``; a path with a run of ``#``
    in its last part is Blender's frame pattern (``out/shot_###`` → folder out, shot_###)."""
    path = Path(output)
    if "#" in path.name:
        return path.parent, path.name
    return path, DEFAULT_PATTERN


def frame_path(output: Path, frame: int, fmt: str, pattern: str = DEFAULT_PATTERN) -> Path:
    """The file of a frame: the last run of ``#`` in the pattern is the frame number, padded
    to its length (Blender's rule); the format's extension follows unless the pattern has it."""
    head, hashes, tail = _hash_run(pattern)
    name = f"{head}{frame:0{len(hashes)}d}{tail}"
    if not name.lower().endswith(f".{fmt}"):
        name += f".{fmt}"
    return output / name


def _hash_run(pattern: str) -> tuple[str, str, str]:
    end = pattern.rindex("#") + 1
    start = end
    while start > 0 and pattern[start - 1] == "#":
        start -= 1
    return pattern[:start], pattern[start:end], pattern[end:]


def run_settings(args: argparse.Namespace, width: int, height: int) -> dict:
    """What the frames depend on, for the run manifest: the scene's text with its includes,
    the times and the render settings."""
    from ..core.ufo import parser
    from . import frames as frame_files

    scene = parser.parse_file(args.infile)
    return {"scene": frame_files.scene_digest(s.text for s in scene.sources),
            "initial": args.initial, "increment": args.increment, "number": args.number,
            "frame_start": args.frame_start, "engine": args.engine,
            "resolution": [width, height], "samples": args.samples, "format": args.format,
            "allow_exec": bool(args.allow_exec)}


class RunTally:
    """The progress lines and the closing summary of a run of ``prog`` (bump-render,
    bump-record) over ``total`` frames: a frame done (rendered, recorded) and a frame kept
    (from the last run, or confirmed in the journal) each say so, and the summary counts
    both, with the time. Silent with ``quiet``."""

    def __init__(self, prog: str, total: int, quiet: bool, done: str = "rendered",
                 kept: str = "kept from the last run") -> None:
        self.prog, self.total, self.quiet = prog, total, quiet
        self.words = {True: kept, False: done}
        self.counts = {True: 0, False: 0}
        self.start = time.monotonic()

    def frame(self, frame: int, name: str, kept: bool) -> None:
        """Count ``frame`` (file ``name``) and say what became of it."""
        self.counts[kept] += 1
        n = sum(self.counts.values())
        line = f"{self.prog}: frame {frame} ({n}/{self.total}) {name} {self.words[kept]}"
        if not kept:
            line += f", {self.seconds_left(n):.0f} s left"
        self._say(line)

    def seconds_left(self, n: int) -> float:
        """The time left at the pace of the frames done so far (kept ones cost nothing)."""
        done = self.counts[False]
        return (time.monotonic() - self.start) / done * (self.total - n) if done else 0.0

    def summary(self) -> None:
        """The closing line: ``rendered 7, kept from the last run 3, of 10 frames, in 4.2 s``."""
        self._say(f"{self.prog}: {self.words[False]} {self.counts[False]}, "
                  f"{self.words[True]} {self.counts[True]}, of {self.total} frames, in "
                  f"{time.monotonic() - self.start:.1f} s")

    def _say(self, line: str) -> None:
        if not self.quiet:
            print(line, file=sys.stderr, flush=True)
