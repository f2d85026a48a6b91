"""The commands' messages and conventions (issue 23, item 6): a missing file named as itself,
bad numbers and limits named by their argument, bad input exiting 2, ``--version`` from the
package's one version, help text without reST markup, and ``bump -d`` writing numbers as the
flattened frames do."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

from bump_blender.cli import bump, record, render
from bump_blender.version import __version__

ROOT = Path(__file__).resolve().parents[2]
MOVING = ("def cube;\n  v a 0 0 0;\n  v b 1 0 0;\n  v c 0 1 0;\n  f (a b c);\nend;\n"
          "i box (cube);\n(move box 0 1 (linear -tx (0 0) (1 -10.2)))\n")


def run_bump(capsys, *args) -> tuple[int, str]:
    try:
        code = bump.main([str(a) for a in args])
    except SystemExit as e:  # argparse's own errors
        code = int(e.code or 0)
    return code, capsys.readouterr().err


def test_a_missing_infile_is_named_as_itself(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, err = run_bump(capsys, "nope.ufo", 0, 1, 2, "-p", "x")
    assert code == 2
    assert err.startswith("nope.ufo: cannot read this file: "), err
    assert "<input>" not in err


def test_a_fractional_number_of_frames_is_named(tmp_path, capsys):
    code, err = run_bump(capsys, tmp_path / "s.ug", 0, 1, 2.5, "-p", tmp_path / "x")
    assert code == 2
    assert "argument number: the number of frames must be a whole number, not '2.5'" in err
    assert "_count" not in err


@pytest.mark.parametrize(("pair", "message"), [
    ("max_faces=abc", "--limit max_faces: the value must be a whole number, not 'abc'"),
    ("exec_timeout=soon", "--limit exec_timeout: the value must be a number of seconds, "
                          "not 'soon'"),
])
def test_a_bad_limit_value_names_the_limit(tmp_path, capsys, pair, message):
    (tmp_path / "s.ug").write_text(MOVING)
    code, err = run_bump(capsys, tmp_path / "s.ug", 0, 1, 2, "-p", tmp_path / "x",
                         "--limit", pair)
    assert (code, err.strip()) == (2, f"bump: {message}")


@pytest.mark.parametrize("content", [None, ""])
def test_a_missing_or_empty_render_file_is_bad_input(tmp_path, capsys, content):
    (tmp_path / "s.ug").write_text(MOVING)
    renderfile = tmp_path / "renderfile"
    if content is not None:
        renderfile.write_text(content)
    code, err = run_bump(capsys, tmp_path / "s.ug", 0, 1, 2, "-r", renderfile)
    assert code == 2, err
    assert f"render file (-r) {renderfile}" in err


def test_the_one_version():
    """pyproject.toml reads the version from bump_blender/version.py; the Blender manifest
    says the same."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" in project["project"]["dynamic"]
    assert project["tool"]["setuptools"]["dynamic"]["version"] == {
        "attr": "bump_blender.version.__version__"}
    manifest = tomllib.loads((ROOT / "blender_manifest.toml").read_text())
    assert manifest["version"] == __version__
    assert re.fullmatch(r"\d+\.\d+\.\d+", __version__)


@pytest.mark.parametrize(("prog", "main"), [("bump", bump.main), ("bump-render", render.main),
                                            ("bump-record", record.main)])
def test_version_on_every_command(capsys, prog, main):
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip() == f"{prog} (bump_blender) {__version__}"


@pytest.mark.parametrize("parser", [bump.build_parser, render.build_parser,
                                    record.build_parser])
def test_help_has_no_markup(parser):
    text = parser().format_help()
    assert "``" not in text and ":class:" not in text and ":mod:" not in text


def test_debug_output_writes_numbers_as_frames_do(tmp_path, capsys):
    """-d writes what the motions computed with %.9g, as -p does: -10.2, never
    -10.200000000000001 (0.2 · -10.2 summed in doubles)."""
    (tmp_path / "s.ug").write_text(MOVING)
    code, err = run_bump(capsys, tmp_path / "s.ug", 0, 0.1, 11, "-p", tmp_path / "d", "-dd")
    assert code == 0
    text = "".join((tmp_path / f"d.{k}").read_text() for k in range(11)) + err
    numbers = re.findall(r"-tx (\S+?)[);\s]", text)
    assert numbers and all(n == f"{float(n):.9g}" for n in numbers), numbers
    assert "-tx -10.2" in (tmp_path / "d.10").read_text()


@pytest.mark.parametrize("video", ["v.avi.txt", "v.gif", "v", "v.mp4"])
def test_bump_render_video_suffix_names_the_container(video):
    ns = render.build_parser().parse_args(["s.ufo", "0", "1", "3", "-o", "o", "--video", video])
    ns.resolution, ns.fps = "64x48", 30.0
    problem = render._bad_arguments(ns)
    if video == "v.mp4":
        assert problem is None
    else:
        assert problem == (f"--video {video}: the suffix must name the container, one of "
                           ".mp4, .mov, .mkv, .avi, .webm")
