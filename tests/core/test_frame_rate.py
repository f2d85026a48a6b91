"""Reading 24 (semantics §24) in the options: the Frame Rate choice and what it asks Blender
for; a UNIGRAFIX file holds no frame rate, so the default is the scene's own."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bump_blender.core.plan.options import FRAME_RATES, ImportOptions, StoredImport


def test_the_default_keeps_the_scenes_rate():
    assert ImportOptions().frame_rate == "SCENE"
    assert ImportOptions().scene_rate() is None
    assert ImportOptions(fps=24.0).scene_rate() is None  # fps counts only with CUSTOM


@pytest.mark.parametrize(("frame_rate", "fps", "want"), [
    ("24", 30.0, (24, 1.0)), ("23.98", 30.0, (24, 1.001)), ("29.97", 30.0, (30, 1.001)),
    ("59.94", 30.0, (60, 1.001)), ("CUSTOM", 30.0, (30, 1.0)), ("CUSTOM", 12.5, (12, 0.96)),
    ("CUSTOM", 0.5, (1, 2.0)),
])
def test_a_chosen_rate(frame_rate, fps, want):
    got = ImportOptions(frame_rate=frame_rate, fps=fps).scene_rate()
    assert got == pytest.approx(want)
    assert got is not None and got[0] / got[1] == pytest.approx(
        fps if frame_rate == "CUSTOM" else float(frame_rate), rel=1e-3)


def test_every_preset_is_a_choice_and_a_bad_one_is_named():
    assert FRAME_RATES[0] == "SCENE" and FRAME_RATES[-1] == "CUSTOM"
    for choice in FRAME_RATES:
        ImportOptions(frame_rate=choice).check((0, 1000))
    with pytest.raises(ValueError, match=r"Frame Rate \(frame_rate\) must be one of"):
        ImportOptions(frame_rate="NTSC").check((0, 1000))


def test_a_blend_saved_before_the_choice_reads_as_the_scenes():
    """Stored options from before reading 24 (fps alone) read back with frame_rate SCENE."""
    old = json.dumps({"fps": 30.0, "time_increment": 1.0, "filename": "a.ufo", "folder": "."})
    stored = StoredImport.from_json(old, "root")
    assert stored.options.frame_rate == "SCENE"
    assert json.loads(ImportOptions(frame_rate="25").stored(Path("a.ufo")))["frame_rate"] == "25"
