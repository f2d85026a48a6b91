"""``bump-render --quiet`` (cli/quiet.py) in a real process: what is written on descriptor 1
goes, the EGL probe's lines on descriptor 2 go, every other line of descriptor 2 and
Python's own stderr stay (issue 23, item 6)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from bump_blender.cli.quiet import is_noise

CHILD = textwrap.dedent("""
    import os, sys
    from bump_blender.cli.quiet import quiet_blender
    with quiet_blender({quiet}):
        os.write(1, b"Saved: frame_0001.png\\n")
        print("color_management | Using OCIO=/x/config.ocio")
        sys.stdout.flush()
        os.write(2, b"EGL Error (0x3009): EGL_BAD_MATCH: Arguments are inconsistent.\\n")
        print("bump-render: warning: ours", file=sys.stderr)
        os.write(2, b"Error: real trouble\\nEGL Error (0x3001): EGL_NOT_INITIALIZED: x\\n")
        os.write(2, b"no newline at the end")
    print("after", flush=True)
    print("after on stderr", file=sys.stderr)
""")


def run_child(quiet: bool) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", CHILD.format(quiet=quiet)],
                          capture_output=True, text=True, timeout=60, check=True)


def test_quiet_drops_blenders_noise_and_keeps_real_errors():
    proc = run_child(True)
    assert proc.stdout == "after\n"
    # (the unfinished last line is passed on when the quiet part ends, before what follows)
    assert proc.stderr.splitlines() == [
        "bump-render: warning: ours", "Error: real trouble",
        "no newline at the endafter on stderr"]
    assert "EGL" not in proc.stderr


def test_without_quiet_everything_passes():
    proc = run_child(False)
    assert "Saved: frame_0001.png" in proc.stdout and "Using OCIO" in proc.stdout
    assert proc.stderr.count("EGL Error") == 2 and "real trouble" in proc.stderr


@pytest.mark.parametrize(("line", "noise"), [
    (b"EGL Error (0x3009): EGL_BAD_MATCH: Arguments are inconsistent", True),
    (b"EGL Error (0x300C): EGL_BAD_PARAMETER: x", True),
    (b"Error: EGL Error (0x3009): EGL_BAD_MATCH: quoted", False),
    (b"Error: Cannot read file", False),
    (b"", False),
])
def test_what_is_noise(line, noise):
    assert is_noise(line) is noise
