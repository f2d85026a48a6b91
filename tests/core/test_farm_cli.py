"""The farm's command line without Blender or Dask: the checks of ``--workers``,
``--scheduler``, ``--task-frames``, ``--task-retries`` and ``--save-blend`` (each a one-line
error, status 2, before anything is made), the tasks' split, and the message a machine
without the ``[farm]`` extra gets. The farm itself runs in tests/blender/test_farm.py."""

from __future__ import annotations

import importlib.util

import pytest

from bump_blender.cli import farm, render


def args(*argv: str):
    ns = render.build_parser().parse_args(["scene.ufo", "0", "1", "3", "-o", "o", *argv])
    for key, value in {"engine": "workbench", "resolution": "640x480", "samples": 16,
                       "format": "png", "fps": 30.0}.items():
        if getattr(ns, key) is None:
            setattr(ns, key, value)
    return ns


@pytest.mark.parametrize(("argv", "message"), [
    (("--workers", "0"), "1 or more"),
    (("--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"), "exclude each other"),
    (("--scheduler", "127.0.0.1:8786"), "tcp://HOST:PORT"),
    (("--workers", "2", "--task-frames", "0"), "--task-frames must be 1 or more"),
    (("--workers", "2", "--task-retries", "-1"), "--task-retries must be 0 or more"),
    (("--save-blend", "shot.txt"), "must name a .blend"),
    (("--save-blend", "a.blend", "--workers", "2"), "excludes --workers"),
    (("--save-blend", "a.blend", "--video", "v.mp4"), "excludes --video"),
])
def test_bad_farm_arguments_are_one_line(argv, message):
    problem = render._bad_arguments(args(*argv))
    assert problem is not None and message in problem and "\n" not in problem


@pytest.mark.parametrize("argv", [(), ("--workers", "2"), ("--scheduler", "tcp://h:1"),
                                  ("--save-blend", "x.blend")])
def test_good_farm_arguments_pass(argv):
    assert render._bad_arguments(args(*argv)) is None


def test_chunks_cover_the_frames_in_order():
    frames = [3, 4, 5, 9, 10, 11, 12]
    parts = farm.chunks(frames, 3)
    assert parts == [[3, 4, 5], [9, 10, 11], [12]]
    assert [f for part in parts for f in part] == frames
    assert farm.chunks([], 4) == []


@pytest.mark.skipif(importlib.util.find_spec("distributed") is not None,
                    reason="distributed is installed here")
def test_without_the_farm_extra_the_message_says_what_to_install(tmp_path, monkeypatch,
                                                                  capsys):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    monkeypatch.delenv("BUMP_CONFIG", raising=False)
    monkeypatch.chdir(tmp_path)
    code = render.main(["scene.ufo", "0", "1", "3", "-o", "out", "--workers", "2"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.strip() == ("bump-render: --workers and --scheduler need Dask's distributed "
                           "package: pip install 'bump-blender[farm]'")
    assert not (tmp_path / "out").exists()  # nothing made
