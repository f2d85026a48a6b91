#!/usr/bin/env python3
"""Record-hook benchmark: what ``Recorder.record`` adds to each frame.

The loop stands in for a renderer whose frames cost nothing: it writes a small frame file
(``--size`` bytes, default 64 KiB, about a small PNG) per frame.  It is timed three ways:

* ``no hook``: just the file writes;
* ``hook, ack``: each frame is also recorded on a simulated recorder
  (tests/fixtures/recorder_sim.py, another process on a pty) that acknowledges at once, so the
  time is the hook's own: two journal lines with an fsync each, the command out over the pty,
  and the acknowledgement back;
* ``hook, no ack``: the 1987 mode (send, then wait ``wait`` seconds) with ``wait=0``, which
  leaves the sending and the journal;
* ``journal only``: the two journal lines per frame without any port, to split the cost.

Each variant runs ``--repeat`` times on fresh directories (the journal would otherwise make a
rerun skip every frame); the best run is reported, as the least disturbed by other load.  The
journal's fsync dominates and depends on the file system of ``--dir`` (default: a temporary
directory under bench/results/, i.e. on the project's disk; tmpfs would make fsync free).
Prints a table and writes ``bench/results/record.json``.

    .venv/bin/python bench/bench_record.py [--frames N] [--size BYTES] [--repeat N] [--dir D]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import select
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))

from bump_blender.record import Journal, Recorder, journal_for  # noqa: E402

SIM = ROOT / "tests" / "fixtures" / "recorder_sim.py"
RESULTS = HERE / "results" / "record.json"


def start_simulator(log: Path, *options: str, timeout: float = 10.0
                    ) -> tuple[subprocess.Popen[str], str]:
    """Start the simulated recorder; returns the process and the pty's slave name."""
    proc = subprocess.Popen([sys.executable, str(SIM), "--log", str(log), *options],
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    ready, _, _ = select.select([proc.stdout], [], [], timeout)
    if not ready:
        proc.kill()
        raise SystemExit("the simulated recorder did not start")
    word, tty = proc.stdout.readline().split()
    assert word == "READY"
    return proc, tty


def run(frames: int, data: bytes, out: Path, hook: Callable[[int, Path], object] | None
        ) -> float:
    """Seconds for ``frames`` frames: write each frame file, then call ``hook`` on it."""
    out.mkdir(parents=True)
    start = time.perf_counter()
    for frame in range(frames):
        path = out / f"frame_{frame:04d}.png"
        path.write_bytes(data)
        if hook is not None:
            hook(frame, path)
    return time.perf_counter() - start


def journal_only(frame: int, path: Path) -> None:
    """The journal's share of the hook: the two lines ``record`` writes, and no port."""
    journal = JOURNALS.get(path.parent)
    if journal is None:
        journal = JOURNALS[path.parent] = Journal.read(journal_for(path))
    journal.mark_sent(frame, path.name)
    journal.mark_confirmed(frame, path.name)


JOURNALS: dict[Path, Journal] = {}


def filesystem_of(path: Path) -> str:
    """The file system type holding ``path`` (Linux /proc/mounts), or "?"."""
    best, kind = "", "?"
    try:
        with open("/proc/mounts") as f:
            for line in f:
                _dev, mount, fstype, *_ = line.split()
                if str(path).startswith(mount) and len(mount) > len(best):
                    best, kind = mount, fstype
    except OSError:
        pass
    return kind


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--frames", type=int, default=500)
    p.add_argument("--size", type=int, default=64 * 1024, help="bytes per frame file")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--dir", type=Path, default=HERE / "results",
                   help="where the temporary frame directories go (its file system matters)")
    args = p.parse_args(argv)

    data = os.urandom(args.size)
    args.dir.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="bench_record_", dir=args.dir))
    sims: list[subprocess.Popen[str]] = []
    try:
        sim_ack, tty_ack = start_simulator(work / "sim_ack.jsonl")
        sim_quiet, tty_quiet = start_simulator(work / "sim_quiet.jsonl", "--then", "silent")
        sims += [sim_ack, sim_quiet]
        with Recorder(tty_ack, send=b"REC {frame}\n", ack=b"OK\n", timeout=5) as with_ack, \
                Recorder(tty_quiet, wait=0) as without_ack:
            variants: dict[str, Callable[[int, Path], object] | None] = {
                "no hook": None,
                "hook, ack": with_ack.record,
                "hook, no ack (wait=0)": without_ack.record,
                "journal only": journal_only,
            }
            best: dict[str, float] = {}
            for rep in range(args.repeat):
                for index, (name, hook) in enumerate(variants.items()):
                    out = work / f"variant{index}_run{rep}"
                    seconds = run(args.frames, data, out, hook)
                    best[name] = min(best.get(name, seconds), seconds)
        # every recorded frame reached the simulator exactly once per run
        received = len((work / "sim_ack.jsonl").read_text().splitlines())
        assert received == args.frames * args.repeat, received
    finally:
        for proc in sims:
            proc.terminate()
            proc.wait(5)
        fstype = filesystem_of(work.resolve())
        shutil.rmtree(work, ignore_errors=True)

    base = best["no hook"]
    rows = []
    for name, seconds in best.items():
        rows.append({
            "loop": name,
            "frames_per_s": args.frames / seconds,
            "ms_per_frame": 1000 * seconds / args.frames,
            "overhead_ms_per_frame": 1000 * (seconds - base) / args.frames,
            "ratio_to_no_hook": seconds / base,
        })
    result = {
        "benchmark": "bench_record",
        "frames": args.frames,
        "frame_file_bytes": args.size,
        "repeat": args.repeat,
        "filesystem": fstype,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "results": rows,
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=2) + "\n")

    print(f"{args.frames} frames of {args.size} bytes, best of {args.repeat}, "
          f"journal on {fstype}")
    print(f"{'loop':24} {'frames/s':>10} {'ms/frame':>10} {'+ms/frame':>10} {'ratio':>7}")
    for row in rows:
        print(f"{row['loop']:24} {row['frames_per_s']:10.0f} {row['ms_per_frame']:10.3f} "
              f"{row['overhead_ms_per_frame']:10.3f} {row['ratio_to_no_hook']:7.2f}")
    print(f"wrote {RESULTS.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
