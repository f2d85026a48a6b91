"""The examples' README table (issue 23): each file's import settings show the same frames as
its bump-render line, and every example is in the table. Read from README.md itself, so the
table and the importer cannot drift apart."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from bump_blender.core.plan.import_plan import prepare_all
from bump_blender.core.plan.options import ImportOptions

ROOT = Path(__file__).resolve().parents[2]
ROW = re.compile(r"^\| `(?P<file>[\w.]+\.ufo)` \|.*?\| `bump-render examples/(?P=file) "
                 r"(?P<initial>\S+) (?P<increment>\S+) (?P<number>\d+)[^`]*` \| (?P<import>.+) \|$")
BLENDER_RANGE = (0, 1_048_574)


def table() -> dict[str, re.Match[str]]:
    rows = [ROW.match(line) for line in (ROOT / "README.md").read_text().splitlines()]
    return {m["file"]: m for m in rows if m is not None}


def keywords(cell: str) -> dict[str, object]:
    """``defaults`` → {}; `` `allow_exec=True, time_end=100` `` → its keywords."""
    if cell.strip() == "defaults":
        return {}
    call = ast.parse(f"f({cell.strip().strip('`')})", mode="eval").body
    assert isinstance(call, ast.Call) and not call.args
    return {k.arg: ast.literal_eval(k.value) for k in call.keywords if k.arg}


def fan(contours):
    n = sum(len(c) for c in contours)
    return [(0, k, k + 1) for k in range(1, n - 1)]


def test_every_example_is_in_the_table():
    assert set(table()) == {p.name for p in (ROOT / "examples").glob("*.ufo")}


@pytest.mark.parametrize("name", sorted(table()))
def test_the_import_settings_show_the_commands_frames(name):
    row = table()[name]
    options = ImportOptions.from_any(keywords(row["import"]))
    plans, opts = prepare_all([ROOT / "examples" / name], options, fan, BLENDER_RANGE)
    assert (opts.time_initial, opts.time_increment, plans[0].frame_count) == (
        float(row["initial"]), float(row["increment"]), int(row["number"]))
