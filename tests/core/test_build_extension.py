"""tools/build_extension.py: the extension zip from python3 alone, the same bytes every time."""

from __future__ import annotations

import hashlib
import importlib.util
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
_spec = importlib.util.spec_from_file_location("build_extension",
                                               ROOT / "tools" / "build_extension.py")
assert _spec and _spec.loader
build_extension = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(build_extension)
PATTERNS = ["__pycache__/", "*.pyc", ".*", "*.egg-info/", "/*.zip", "/dist/", "/tests/"]


@pytest.mark.parametrize(("rel", "out"), [
    ("core/model.py", False),
    ("core/__pycache__/model.cpython-311.pyc", True),
    ("core/.hidden.py", True),
    ("x.zip", True),
    ("core/x.zip", False),  # "/*.zip": at the root only
    ("tests/test_a.py", True),
    ("core/tests/data.ug", False),  # "/tests/": the root's only
    ("dist", False),  # "/dist/": a directory, not a file of that name
    ("bump.egg-info/PKG-INFO", True),
])
def test_exclude_patterns_read_as_blenders(rel, out):
    assert build_extension.excluded(rel, PATTERNS) is out


def test_an_exclude_pattern_it_cannot_read_is_refused():
    with pytest.raises(SystemExit, match="unsupported exclude pattern"):
        build_extension.excluded("a/b.py", ["a/**/b.py"])


def sources(root: Path, mtime: int) -> dict[str, Path]:
    files = {"__init__.py": b"x = 1\n", "core/a.py": b"a" * 5000, "wheels/w-1-py3-none-any.whl":
             b"PK\x03\x04 not really"}
    out = {}
    for name, data in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
        os.utime(path, (mtime, mtime))
        out[name] = path
    return out


def test_the_zip_depends_on_nothing_but_the_names_and_bytes(tmp_path):
    one = sources(tmp_path / "one", 1_000_000_000)
    old = os.umask(0o077)
    try:
        two = sources(tmp_path / "two", 1_700_000_000)
    finally:
        os.umask(old)
    build_extension.write_zip(one, tmp_path / "one.zip")
    build_extension.write_zip(dict(reversed(two.items())), tmp_path / "two.zip")
    assert (tmp_path / "one.zip").read_bytes() == (tmp_path / "two.zip").read_bytes()
    with zipfile.ZipFile(tmp_path / "one.zip") as zf:
        infos = zf.infolist()
    assert [i.filename for i in infos] == sorted(one)
    assert {(i.date_time, i.external_attr >> 16) for i in infos} == {((1980, 1, 1, 0, 0, 0),
                                                                       0o100644)}
    kinds = {i.filename: i.compress_type for i in infos}
    assert kinds["core/a.py"] == zipfile.ZIP_DEFLATED
    assert kinds["wheels/w-1-py3-none-any.whl"] == zipfile.ZIP_STORED


def test_a_wheel_the_lock_does_not_pin_is_refused():
    pins = build_extension.lock.read_pins(build_extension.lock.lock_named("core").path)
    with pytest.raises(SystemExit, match=r"bundles lark-0\.1-py3-none-any\.whl but "
                                         r"requirements/core\.txt pins \d"):
        build_extension.locked_wheel("./wheels/lark-0.1-py3-none-any.whl", pins)


def test_a_wheel_whose_hash_the_lock_lacks_is_fetched_again_and_then_refused(tmp_path,
                                                                             monkeypatch):
    monkeypatch.setattr(build_extension, "ROOT", tmp_path)
    rel = "./wheels/pyserial-3.5-py2.py3-none-any.whl"
    (tmp_path / "wheels").mkdir()
    (tmp_path / rel).write_bytes(b"tampered")
    fetched = []

    def fetch(path: Path, pin) -> None:  # what a tampered mirror would give
        fetched.append(pin.version)
        path.write_bytes(b"tampered again")

    monkeypatch.setattr(build_extension, "fetch_wheel", fetch)
    with pytest.raises(SystemExit, match=r"its sha256 is none of requirements/core\.txt's"):
        build_extension.wheel_files([rel])
    assert fetched == ["3.5"]


def digest_of_build(out: Path) -> str:
    subprocess.run([sys.executable, str(ROOT / "tools" / "build_extension.py"), "--no-blender",
                    "--output", str(out)], check=True, capture_output=True, text=True)
    return hashlib.sha256(out.read_bytes()).hexdigest()


def test_two_builds_with_python_alone_give_the_same_bytes(tmp_path):
    first = digest_of_build(tmp_path / "first.zip")
    os.utime(ROOT / "bump_blender" / "__init__.py")  # a newer date changes nothing
    assert digest_of_build(tmp_path / "second.zip") == first
    with zipfile.ZipFile(tmp_path / "first.zip") as zf:
        names = zf.namelist()
    assert "__init__.py" in names and "blender_manifest.toml" in names
    assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc")]
