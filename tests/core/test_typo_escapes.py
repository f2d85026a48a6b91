"""Reading 25 (semantics §25): an escape whose first word is within two edits of a bump
statement's is reported with its file:line:col, and is never an error."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from bump_blender.cli.bump import main as bump
from bump_blender.core.errors import UfoError
from bump_blender.core.ufo.parser import parse_file, parse_text
from bump_blender.core.ufo.typos import BUMP_WORDS, edits, meant, typo_warnings

ROOT = Path(__file__).resolve().parents[2]
CUBE = ("def cube;\n  v a 0 0 0;\n  v b 1 0 0;\n  v c 0 1 0;\n  f (a b c);\nend;\n"
        "i box (cube);\n(mdef spin 0 1 (linear -ry (0 0) (1 360)))\n")


@pytest.mark.parametrize(("word", "want"), [
    ("maply", "mapply"), ("mapplly", "mapply"), ("mpaply", "mapply"), ("MAPPLY", "mapply"),
    ("mdeff", "mdef"), ("mov", "move"), ("mvoe", "move"), ("mevl", "meval"),
    ("mexcute", "mexecute"), ("mexecut", "mexecute"),
    ("ugplot", None), ("camera", None), ("render", None), ("mapplyyyy", None),
])
def test_the_bump_word_a_first_word_misspells(word, want):
    assert meant(word) == want


def test_bump_words_are_not_misspellings():
    assert [meant(w) for w in BUMP_WORDS] == [None] * len(BUMP_WORDS)


@given(st.text("mapvely", max_size=8), st.text("mapvely", max_size=8))
def test_edits_is_a_distance(a, b):
    assert edits(a, b) == edits(b, a)
    assert (edits(a, b) == 0) == (a == b)
    assert abs(len(a) - len(b)) <= edits(a, b) <= max(len(a), len(b))


def test_warnings_name_the_place_in_defs_and_includes(tmp_path):
    (tmp_path / "part.ug").write_text("v p 0 0 0;\n  (mexcute cat cube)\n")
    (tmp_path / "s.ug").write_text(CUBE + "(maply box (spin 0 1))\ndef d;\n  include part;\n"
                                   "  ( mdfe turn 0 1 (linear -rz (0 0) (1 90)))\nend;\n"
                                   "(ugplot -v 3)\n")
    warnings = typo_warnings(parse_file(tmp_path / "s.ug"))
    assert [w.split(": warning: ")[0] for w in warnings] == [
        f"{tmp_path / 's.ug'}:9:1", f"{tmp_path / 'part.ug'}:2:3", f"{tmp_path / 's.ug'}:12:3"]
    assert warnings[0].endswith("(maply …) is not a bump statement and is skipped as another "
                                "program's; did you mean (mapply …)?")
    assert "(mexecute …)" in warnings[1] and "(mdef …)" in warnings[2]


def test_no_warning_for_the_examples_and_the_real_corpus():
    files = [*sorted((ROOT / "examples").glob("*.ufo")),
             *sorted((ROOT / "tests" / "fixtures").rglob("*.ug"))]
    noisy = {}
    for path in files:
        try:
            warnings = typo_warnings(parse_file(path))
        except UfoError:  # the broken fixtures: not this test's business
            continue
        if warnings:
            noisy[path.name] = warnings
    assert noisy == {}


def test_bump_warns_and_goes_on(tmp_path, capsys):
    (tmp_path / "s.ug").write_text(CUBE + "(maply box (spin 0 1))\n")
    code = bump([str(tmp_path / "s.ug"), "0", "0.5", "2", "-p", str(tmp_path / "f")])
    err = capsys.readouterr().err
    assert code == 0
    assert err.startswith(f"{tmp_path / 's.ug'}:9:1: warning: (maply …)"), err
    assert len(err.splitlines()) == 1  # once, not per frame
    assert (tmp_path / "f.1").exists()


def test_a_typo_is_no_error_and_changes_nothing():
    good = parse_text(CUBE + "(ugplot -v 3)\n", "g.ug")
    typo = parse_text(CUBE + "(maply box (spin 0 1))\n", "t.ug")
    assert typo_warnings(good) == [] and len(typo_warnings(typo)) == 1
    assert [type(s).__name__ for s in good.block.statements] == [
        type(s).__name__ for s in typo.block.statements]
