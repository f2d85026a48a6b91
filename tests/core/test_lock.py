"""The locks (tools/lock.py, requirements/*.txt) agree with pyproject.toml's declared ranges."""

from __future__ import annotations

import importlib.util
import re
import shutil
import sys
import tomllib
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
_spec = importlib.util.spec_from_file_location("lock", ROOT / "tools" / "lock.py")
assert _spec and _spec.loader
lock = importlib.util.module_from_spec(_spec)
sys.modules["lock"] = lock
_spec.loader.exec_module(lock)

LOCKS = {one.name: one for one in lock.all_locks()}


def test_the_committed_locks_agree_with_pyproject():
    assert lock.check() is None


@pytest.mark.parametrize("name", sorted(LOCKS))
def test_every_pin_is_inside_the_range_it_was_resolved_from(name):
    pins = lock.read_pins(LOCKS[name].path)
    for text in LOCKS[name].requirements:
        requirement = Requirement(text)
        pin = pins[lock.normalise(requirement.name)]
        assert requirement.specifier.contains(pin.version, prereleases=True), (text, pin)


@pytest.mark.parametrize("name", sorted(LOCKS))
def test_every_pin_has_its_hashes(name):
    pins = lock.read_pins(LOCKS[name].path)
    assert pins
    for pin in pins.values():
        assert pin.hashes and all(re.fullmatch("[0-9a-f]{64}", h) for h in pin.hashes), pin


def test_the_bpy_locks_leave_out_what_the_zip_brings():
    for name in lock.BPY_ENVS:
        pins = lock.read_pins(LOCKS[name].path)
        assert "bpy" in pins and "distributed" in pins
        assert not {"lark", "pyserial", "bump-blender"} & set(pins), name


def test_the_lowest_lock_holds_no_newer_library_than_the_core_lock():
    core, lowest = (lock.read_pins(LOCKS[n].path) for n in ("core", "lowest"))
    for text in lock.pyproject()["project"]["dependencies"]:
        name = lock.normalise(Requirement(text).name)
        assert Version(lowest[name].version) <= Version(core[name].version), name
    assert lowest["numpy"].version != core["numpy"].version  # the point of the run


def test_the_manifests_wheels_are_the_core_locks_pins():
    manifest = tomllib.loads((ROOT / "blender_manifest.toml").read_text(encoding="utf-8"))
    pins = lock.read_pins(LOCKS["core"].path)
    for wheel in manifest["wheels"]:
        name, version = Path(wheel).name.split("-")[:2]
        assert pins[lock.normalise(name)].version == version, wheel


def stale_project(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, old: str, new: str) -> None:
    """pyproject.toml with ``old`` replaced by ``new``, read by the lock module instead."""
    copy = tmp_path / "pyproject.toml"
    text = lock.PYPROJECT.read_text(encoding="utf-8")
    assert old in text
    copy.write_text(text.replace(old, new), encoding="utf-8")
    monkeypatch.setattr(lock, "PYPROJECT", copy)


@pytest.mark.parametrize(("old", "new", "stale"), [
    ('"numpy>=1.24"', '"numpy>=1.25"', "core.txt"),  # a narrowed range
    ('"pyserial>=3.5",', '"pyserial>=3.5", "rich>=13",', "core.txt"),  # a new requirement
    ('"hypothesis>=6.100"', '"hypothesis>=6.101"', "bpy45.txt"),  # a bpy venv's runner
    ('farm = ["distributed>=2024.1"]', 'farm = ["distributed>=2025.1"]', "bpy52.txt"),
])
def test_a_change_of_pyproject_makes_the_check_fail_with_one_message(tmp_path, monkeypatch,
                                                                      old, new, stale):
    stale_project(tmp_path, monkeypatch, old, new)
    message = lock.check()
    assert message is not None and f"requirements/{stale}" in message
    assert "python3 tools/lock.py" in message and "\n" not in message


def test_a_lock_edited_by_hand_is_found(tmp_path, monkeypatch):
    locks = tmp_path / "requirements"
    shutil.copytree(lock.LOCKS, locks)
    monkeypatch.setattr(lock, "LOCKS", locks)
    path = locks / "core.txt"
    text = path.read_text(encoding="utf-8")
    path.write_text(re.sub(r"(?m)^lark==.*\\\n(    --hash=.*\n)+", "", text), encoding="utf-8")
    message = lock.check()
    assert message is not None and "requirements/core.txt was edited by hand" in message


def test_a_pin_moved_by_hand_is_found(tmp_path, monkeypatch):
    locks = tmp_path / "requirements"
    shutil.copytree(lock.LOCKS, locks)
    monkeypatch.setattr(lock, "LOCKS", locks)
    path = locks / "bpy52.txt"
    text = path.read_text(encoding="utf-8")
    assert "\nnumpy==" in text
    path.write_text(text.replace("\nnumpy==", "\nnumpy==1.20.0\nold-numpy=="), encoding="utf-8")
    message = lock.check()
    assert message is not None and "requirements/bpy52.txt was edited by hand" in message


def test_the_check_command_exits_2_with_its_message(tmp_path, monkeypatch, capsys):
    stale_project(tmp_path, monkeypatch, '"numpy>=1.24"', '"numpy>=1.26"')
    assert lock.main(["--check"]) == 2
    assert "requirements/core.txt was not locked from" in capsys.readouterr().out


def test_the_test_command_stops_first_with_that_one_message(tmp_path, monkeypatch, capsys):
    stale_project(tmp_path, monkeypatch, '"lark>=1.2,<2"', '"lark>=1.2.2,<2"')
    spec = importlib.util.spec_from_file_location("test_all", ROOT / "tools" / "test_all.py")
    assert spec and spec.loader
    test_all = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(test_all)
    monkeypatch.setattr(test_all, "run", lambda *a, **k: pytest.fail(f"ran {a}"))
    assert test_all.main(["--core"]) == 2
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1 and out[0].startswith("[test_all] FAILED: the locks disagree")
    assert "requirements/core.txt" in out[0] and "requirements/lowest.txt" in out[0]
