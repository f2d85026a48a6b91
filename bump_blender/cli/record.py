"""``bump-record``: send the finished frames of a folder to the frame recorder, in frame order.

    bump-record OUTPUT --record URL [--frames FIRST-LAST] [--format png|exr] [--record-* …]

OUTPUT is what ``bump-render -o`` took (a folder, or a path with a run of ``#``). Each frame
is sent when its file is whole (and, when the folder has bump-render's run manifest, listed in
it), strictly in frame order, waiting for frames that are not there yet: so it can follow a
farm as it renders (``bump-render --scheduler``, ``blender -b FILE.blend -a`` on Flamenco or
any other farm). It keeps the same journal as ``bump-render --record``
(``bump-record.journal`` beside the frames): a frame the recorder confirmed is never sent
again, a resumed run starts at the first unconfirmed frame. ``bump-render --record`` uses the
same loop (:class:`InOrder`). Without ``--frames`` the frames are those of the run manifest.
Exit status: 0 every frame recorded, 1 the recorder failed or a frame did not come within
``--give-up`` seconds, 2 bad input, 130 Ctrl-C.
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

__all__ = ["FrameDidNotCome", "InOrder", "build_parser", "main", "recorder_for_render"]


class FrameDidNotCome(Exception):
    """``--give-up`` seconds passed without the next frame becoming whole."""


class InOrder:
    """Send ``frames`` to ``recorder`` strictly in their order, each once it is ``ready``.

    :meth:`advance` sends every frame from the first unsent one on that is ready and stops at
    the first that is not (bump-render calls it after each frame or task); :meth:`follow`
    waits for the rest (bump-record). Frames the journal lists are skipped by the Recorder
    itself, so a resumed run sends only what the recorder has not confirmed."""

    def __init__(self, recorder, frames: Sequence[int], path_of: Callable[[int], Path],
                 ready: Callable[[int], bool],
                 on_frame: Callable[[int, bool], None] = lambda frame, sent: None) -> None:
        self.recorder = recorder
        self.frames = list(frames)
        self.path_of = path_of
        self.ready = ready
        self.on_frame = on_frame  # (frame, whether it was sent: False, the journal had it)
        self.position = 0

    @property
    def done(self) -> bool:
        return self.position >= len(self.frames)

    def advance(self) -> int:
        """Send what is ready, in order; how many frames went by (sent or already journalled).
        RecordError if the recorder fails."""
        start = self.position
        while not self.done and self.ready(self.frames[self.position]):
            frame = self.frames[self.position]
            sent = self.recorder.record(frame, self.path_of(frame))
            self.position += 1
            self.on_frame(frame, sent)
        return self.position - start

    def follow(self, poll: float = 0.5, give_up: float | None = None,
               refresh: Callable[[], None] = lambda: None) -> None:
        """Wait for every frame and send it; FrameDidNotCome if the next one has not come
        ``give_up`` seconds after the last one went."""
        last = time.monotonic()
        while True:
            refresh()
            before = self.position
            if self.advance():
                last = time.monotonic()
            if self.done:
                return
            if self.position == before and give_up is not None \
                    and time.monotonic() - last > give_up:
                frame = self.frames[self.position]
                raise FrameDidNotCome(f"frame {frame} ({self.path_of(frame).name}) did not "
                                      f"come within {give_up:g} s")
            time.sleep(poll)


def recorder_for_render(args: argparse.Namespace, journal: Path):
    """The Recorder bump-render's ``--record`` options ask for (opened), or None; RecordError
    or ValueError if it cannot be made."""
    if not args.record:
        return None
    from .. import record as rec

    def given(value, default):
        return default if value is None else value

    return rec.Recorder(
        args.record, baud=given(args.record_baud, rec.DEFAULT_BAUD),
        send=rec.parse_bytes(args.record_send) if args.record_send else rec.DEFAULT_SEND,
        ack=rec.parse_bytes(args.record_ack) if args.record_ack else None,
        wait=given(args.record_wait, rec.DEFAULT_WAIT),
        timeout=given(args.record_timeout, rec.DEFAULT_TIMEOUT),
        retries=given(args.record_retries, rec.DEFAULT_RETRIES),
        resume=given(args.record_resume, rec.DEFAULT_RESUME),
        journal=journal)


def build_parser(record_defaults: dict | None = None) -> argparse.ArgumentParser:
    from ..record import add_record_arguments
    from ..version import version_line
    from .output import help_text

    p = argparse.ArgumentParser(
        prog="bump-record", description=help_text(__doc__),
        epilog="Defaults for the --record options come from the [record] section of "
               "bumprc.toml. Exit status: 0 every frame recorded, 1 the recorder failed or a "
               "frame did not come, 2 bad input, 130 Ctrl-C.")
    p.add_argument("output", metavar="OUTPUT",
                   help="the frames' folder, or a path whose # run is the frame number, as "
                        "given to bump-render -o")
    p.add_argument("--frames", metavar="FIRST-LAST", default=None,
                   help="the frames to record (Blender frame numbers; default: those of the "
                        "run manifest bump-render.json in the folder)")
    p.add_argument("--format", choices=("png", "exr"), default=None,
                   help="the frame files' format (default: the manifest's, else png)")
    p.add_argument("--poll", type=float, default=0.5, metavar="SECONDS",
                   help="how often to look for the next frame (default %(default)s)")
    p.add_argument("--give-up", type=float, default=None, metavar="SECONDS",
                   help="stop with status 1 if the next frame has not come this long after "
                        "the last one was sent (default: wait for ever)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--version", action="version", version=version_line("bump-record"))
    add_record_arguments(p, record_defaults)
    return p


def _manifest(folder: Path) -> dict | None:
    """The folder's run manifest, checked (run_manifest.py); None if there is none, or (while
    following) if it is damaged now."""
    from .run_manifest import DamagedManifest, read_manifest

    try:
        return read_manifest(folder)
    except DamagedManifest:
        return None


def _frames(text: str) -> list[int] | None:
    """The frames of ``FIRST-LAST``: Blender frame numbers, at most max_frames of them."""
    from ..core.limits import DEFAULT_LIMITS
    from .run_manifest import MAX_FRAME

    m = re.fullmatch(r"\s*(-?\d{1,8})\s*-\s*(-?\d{1,8})\s*", text)
    if not m:
        return None
    first, last = int(m.group(1)), int(m.group(2))
    if not -MAX_FRAME <= first <= last <= MAX_FRAME \
            or last - first >= DEFAULT_LIMITS.max_frames:
        return None
    return list(range(first, last + 1))


def _bad_numbers(args: argparse.Namespace) -> str | None:
    """The first bad number of the options, as one line naming it (None: all good)."""
    from ..record.values import bad_record_options, bad_seconds

    for name, value in (("--poll", args.poll), ("--give-up", args.give_up)):
        problem = None if value is None else bad_seconds(value, zero=False)
        if problem:
            return f"{name} {problem}"
    return bad_record_options(args)


def main(argv: list[str] | None = None) -> int:
    from .. import record as rec
    from . import frames as frame_files
    from .output import RunTally, frame_path, split_output

    try:
        config = rec.load_config()
    except rec.ConfigError as e:
        print(f"bump-record: {e}", file=sys.stderr)
        return 2
    args = build_parser(config.get("record")).parse_args(argv)
    folder, pattern = split_output(args.output)
    from .run_manifest import DamagedManifest, read_manifest

    try:
        manifest = read_manifest(folder)
    except DamagedManifest as e:
        print(f"bump-record: {e}: re-render it (bump-render --overwrite)", file=sys.stderr)
        return 2
    settings = (manifest or {}).get("settings") or {}
    if args.frames is not None:
        frames = _frames(args.frames)
        if frames is None:
            print(f"bump-record: --frames must be FIRST-LAST, Blender frames within ±1048574, "
                  f"at most 1000000 of them (max_frames), not {args.frames[:40]!r}",
                  file=sys.stderr)
            return 2
    elif isinstance(settings.get("frame_start"), int) and isinstance(settings.get("number"), int):
        frames = [settings["frame_start"] + k for k in range(settings["number"])]
    else:
        print(f"bump-record: {folder} has no run manifest: give --frames FIRST-LAST",
              file=sys.stderr)
        return 2
    fmt = args.format or settings.get("format") or "png"
    if fmt not in ("png", "exr"):
        fmt = "png"
    if not args.record_url:
        print("bump-record: no recorder: give --record URL (or url in bumprc.toml's [record])",
              file=sys.stderr)
        return 2
    problem = _bad_numbers(args)
    if problem:
        print(f"bump-record: {problem}", file=sys.stderr)
        return 2
    listed: dict[str, set[int] | None] = {"frames": None}

    def refresh() -> None:
        if manifest is not None:  # a bump-render folder: only frames it has listed
            now = _manifest(folder) or {}
            listed["frames"] = {f for f in now.get("frames", ()) if isinstance(f, int)}

    def ready(frame: int) -> bool:
        if listed["frames"] is not None and frame not in listed["frames"]:
            return False
        return frame_files.is_whole(frame_path(folder, frame, fmt, pattern), fmt)

    try:
        recorder = rec.recorder_from_args(args, journal=folder / rec.JOURNAL_NAME)
    except (rec.RecordError, ValueError) as e:
        print(f"bump-record: {e}", file=sys.stderr)
        return 1 if isinstance(e, rec.RecordError) else 2
    if recorder is None:  # no --record URL (nor [record] url in bumprc.toml)
        print("bump-record: no recorder: give --record URL", file=sys.stderr)
        return 2
    tally = RunTally("bump-record", len(frames), args.quiet, done="recorded",
                     kept="already recorded (journal)")

    def path_of(frame: int) -> Path:
        return frame_path(folder, frame, fmt, pattern)

    try:
        order = InOrder(recorder, frames, path_of, ready,
                        lambda frame, sent: tally.frame(frame, path_of(frame).name, not sent))
        order.follow(args.poll, args.give_up, refresh)
    except (rec.RecordError, FrameDidNotCome) as e:
        print(f"bump-record: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("bump-record: interrupted; rerun to resume", file=sys.stderr)
        return 130
    finally:
        recorder.close()
        tally.summary()
    return 0


if __name__ == "__main__":
    sys.exit(main())
