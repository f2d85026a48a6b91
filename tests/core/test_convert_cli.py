"""bump-convert's command line without Blender: its help and its checks of the arguments,
every one a one-line error with status 2 before Blender starts. What needs Blender (the
conversion, read back) is in tests/blender/test_convert.py."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

from bump_blender.cli import convert

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "platonic.ufo"


def test_every_argument_has_help():
    parser = convert.build_parser()
    missing = [a.dest for a in parser._actions
               if not isinstance(a, argparse._HelpAction) and not a.help]
    assert missing == []
    text = parser.format_help()
    for suffix in (".glb", ".gltf", ".usd", ".usda", ".usdc", ".abc", ".fbx", ".blend"):
        assert suffix in text


@pytest.mark.parametrize(("argv", "message"), [
    ((str(EXAMPLE), "out.obj"), "unknown format '.obj'"),
    ((str(EXAMPLE), "out"), "unknown format '(no suffix)'"),
    (("missing.ufo", "out.glb"), "missing.ufo: no such file"),
    ((str(EXAMPLE), "out.glb", "0", "1"), "three values) or none"),
    ((str(EXAMPLE), "out.glb", "0", "x", "3"), "must be numbers"),
    ((str(EXAMPLE), "out.glb", "0", "0", "3"), "positive number"),
    ((str(EXAMPLE), "out.glb", "nan", "1", "3"), "positive number"),
    ((str(EXAMPLE), "out.glb", "0", "1", "0"), "1 or more"),
    ((str(EXAMPLE), "out.glb", "--fps", "0"), "--fps must be a positive number"),
])
def test_bad_arguments_are_one_line_errors(argv, message):
    problem = convert.bad_arguments(convert.build_parser().parse_args(list(argv)))
    assert problem is not None and message in problem and "\n" not in problem


def test_a_folder_is_not_an_outfile(tmp_path):
    folder = tmp_path / "out.glb"
    folder.mkdir()
    problem = convert.bad_arguments(convert.build_parser().parse_args([str(EXAMPLE),
                                                                       str(folder)]))
    assert problem is not None and "is a folder" in problem


@pytest.mark.parametrize(("times", "want"), [
    ([], (0.0, 0.0, 0)),  # Auto
    (["0", "0.5", "3"], (0.0, 0.5, 3)),
    (["-1", "1/2", "3"], "must be numbers"),
])
def test_times_are_three_or_none(times, want):
    got = convert.parse_times(times)
    assert got == want if isinstance(want, tuple) else want in got


def test_the_command_stops_with_status_2_and_writes_nothing(tmp_path):
    out = tmp_path / "scene.obj"
    proc = subprocess.run([sys.executable, "-m", "bump_blender.cli.convert", str(EXAMPLE),
                           str(out)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.startswith("bump-convert: ") and proc.stderr.count("\n") == 1
    assert not out.exists()
