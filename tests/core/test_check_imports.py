"""The lint that keeps every import of the package inside it relative (tools/check_imports.py):
the package passes it, and it does fail on each absolute form."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("check_imports", ROOT / "tools" / "check_imports.py")
check_imports = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(check_imports)


def test_the_package_has_no_absolute_self_import():
    assert check_imports.findings(ROOT / "bump_blender") == []


@pytest.mark.parametrize("line", [
    "import bump_blender",
    "import bump_blender.core.errors",
    "import os, bump_blender.core as c",
    "from bump_blender import core",
    "from bump_blender.core.errors import UfoError",
    "def f():\n    from bump_blender.cli import render",
])
def test_each_absolute_form_is_found(tmp_path, line):
    (tmp_path / "mod.py").write_text(line + "\n")
    found = check_imports.findings(tmp_path)
    assert len(found) == 1 and "mod.py:" in found[0] and "absolute import" in found[0]
    assert check_imports.main([str(tmp_path)]) == 1


@pytest.mark.parametrize("line", [
    "from . import core",
    "from ..core.errors import UfoError",
    "import bump_blender_extra",
    "from bump_blenderish import x",
])
def test_relative_and_other_packages_pass(tmp_path, line):
    (tmp_path / "mod.py").write_text(line + "\n")
    assert check_imports.findings(tmp_path) == []
