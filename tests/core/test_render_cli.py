"""bump-render's command line without Blender: its help, its checks of the arguments (every
one an error before anything is read or made) and the frame file names (a folder or Blender's
``#`` pattern). What needs Blender is in tests/blender/test_render_cli.py."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from bump_blender.cli import render
from bump_blender.cli.output import frame_path, split_output


def test_every_argument_has_help():
    parser = render.build_parser()
    missing = [a.dest for a in parser._actions
               if not isinstance(a, argparse._HelpAction) and not a.help]
    assert missing == []
    text = parser.format_help()
    for word in ("infile", "initial", "increment", "number", "130 Ctrl-C"):
        assert word in text


def args(*argv: str) -> argparse.Namespace:
    ns = render.build_parser().parse_args(["scene.ufo", *argv])
    for key, value in {"engine": "workbench", "resolution": "640x480", "samples": 16,
                       "format": "png", "fps": 30.0}.items():
        if getattr(ns, key) is None:
            setattr(ns, key, value)
    return ns


@pytest.mark.parametrize(("argv", "message"), [
    (("0", "1", "3", "-o", "o", "--resolution", "0x0"), "at least 1x1"),
    (("0", "1", "3", "-o", "o", "--resolution", "640"), "must be WxH"),
    (("0", "0", "3", "-o", "o"), "positive number"),
    (("0", "-1", "3", "-o", "o"), "positive number"),
    (("nan", "1", "3", "-o", "o"), "positive number"),
    (("0", "inf", "3", "-o", "o"), "positive number"),
    (("0", "1", "-2", "-o", "o"), "0 or more"),
    (("0", "1", "0", "-o", "o", "--video", "v.mp4"), "at least one frame"),
])
def test_bad_arguments_are_one_line_errors(argv, message):
    problem = render._bad_arguments(args(*argv))
    assert problem is not None and message in problem and "\n" not in problem


def test_good_arguments_pass():
    assert render._bad_arguments(args("0", "0.5", "3", "-o", "o")) is None


@pytest.mark.parametrize(("output", "frame", "fmt", "want"), [
    ("out", 3, "png", "out/frame_0003.png"),
    ("out/shot_###", 3, "png", "out/shot_003.png"),
    ("out/shot_#", 12, "png", "out/shot_12.png"),
    ("out/a#b_##.png", 7, "png", "out/a#b_07.png"),
    ("out/#####", 42, "exr", "out/00042.exr"),
])
def test_frame_names_folder_or_hash_pattern(output, frame, fmt, want):
    folder, pattern = split_output(output)
    assert frame_path(folder, frame, fmt, pattern) == Path(want)


def test_bad_bumprc_value_is_an_error_naming_file_key_and_value(tmp_path, monkeypatch, capsys):
    cfg = tmp_path / "bumprc.toml"
    cfg.write_text('[render]\nsamples = "many"\n')
    monkeypatch.setenv("BUMP_CONFIG", str(cfg))
    assert render.main([str(tmp_path / "none.ufo"), "0", "1", "2", "-o",
                        str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert str(cfg) in err and "samples" in err and "many" in err, err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_leftover_part_files_of_the_run_go_and_nothing_else(tmp_path):
    paths = {f: frame_path(tmp_path, f, "png") for f in (1, 2, 3)}
    keep = ["frame_0001.png", ".frame_0009.part.png", ".frame_0002.part.exr", "notes.txt"]
    for name in [*keep, ".frame_0001.part.png", ".frame_0003.part.png"]:
        (tmp_path / name).write_bytes(b"x")
    render._discard_parts(tmp_path, paths)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(keep)
