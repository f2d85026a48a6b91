"""Fixtures for the tests that need ``bpy`` (the Blender-as-a-module wheel from PyPI).

Run them with ``python tools/run_blender_tests.py`` (one pytest per ``.venv-bpy*``); in a venv
without bpy every test here is skipped.

* ``BLENDER_USER_RESOURCES`` is pointed at a fresh temporary directory *before* bpy is
  imported, so preferences, extension repositories and the unpacked wheels stay out of ~/.
* ``extension`` (session): builds the zip with tools/build_extension.py (checked by Blender's
  own builder here; byte for byte the zip python3 alone builds, test_extension.py), adds a
  local extension repository and installs + enables the zip into it.
* The checkout is not importable here (``python -P``, no editable install: tools/bpy_env.py);
  every test reaches the package as ``bl_ext.<repo>.bump_blender``, and child processes run
  it from the same installed files through ``tools/run_installed.py`` (fixture ``installed_run``).
* ``empty_scene`` (every test, autouse): ``wm.read_homefile(use_empty=True,
  use_factory_startup=True)``.  Not ``wm.read_factory_settings``: that also resets the
  preferences, which drops our repository, disables the extension and deletes its wheels.
"""

from __future__ import annotations

import importlib
import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import pytest

_USER_RESOURCES = tempfile.mkdtemp(prefix="bump_blender_user_")
os.environ["BLENDER_USER_RESOURCES"] = _USER_RESOURCES  # must precede `import bpy`

try:
    import bpy
except ImportError:  # core venv: every test module here skips itself with importorskip
    bpy = None  # (a skip raised in a conftest aborts `pytest tests/blender`, so none here)

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))  # run_installed.py: child processes of the installed zip
sys.path.insert(0, str(ROOT / "tests"))  # scenegen.py: random scenes, as text (no bump_blender)
EXTENSION_ID = "bump_blender"
REPO_NAME = "bump_test_repo"


@dataclass(frozen=True)
class InstalledExtension:
    zip_path: Path
    repo_module: str  # e.g. "repo_ab12cd34", chosen by Blender
    repo_dir: Path
    user_resources: Path
    source_files: frozenset[str]  # bump_blender/ files (relative) when the zip was built

    @property
    def module_name(self) -> str:
        """The add-on's Python package inside Blender: bl_ext.<repo>.<id>."""
        return f"bl_ext.{self.repo_module}.{EXTENSION_ID}"

    def module(self, submodule: str = "") -> ModuleType:
        """Import the installed add-on (or one of its submodules, e.g. "core")."""
        name = self.module_name + (f".{submodule}" if submodule else "")
        return importlib.import_module(name)


@pytest.fixture(scope="session")
def extension(tmp_path_factory: pytest.TempPathFactory) -> InstalledExtension:
    """Build the extension zip and install + enable it in an isolated local repository."""
    build_dir = tmp_path_factory.mktemp("build")
    zip_path = build_dir / f"{EXTENSION_ID}.zip"
    package = ROOT / "bump_blender"
    source_files = frozenset(
        p.relative_to(package).as_posix()
        for p in package.rglob("*")
        if p.is_file()
        and p.suffix != ".pyc"
        and not any(part == "__pycache__" or part.startswith(".") for part in p.parts)
    )
    subprocess.run(
        [sys.executable, str(ROOT / "tools" / "build_extension.py"), "--output", str(zip_path)],
        check=True,
    )
    repo_dir = tmp_path_factory.mktemp("extension_repo")
    result = bpy.ops.preferences.extension_repo_add(
        name=REPO_NAME,
        type="LOCAL",
        use_custom_directory=True,
        custom_directory=str(repo_dir),
    )
    assert result == {"FINISHED"}, result
    repo = next(r for r in bpy.context.preferences.extensions.repos if r.name == REPO_NAME)
    result = bpy.ops.extensions.package_install_files(
        filepath=str(zip_path),
        repo=repo.module,
        enable_on_install=True,
    )
    assert result == {"FINISHED"}, result
    return InstalledExtension(zip_path, repo.module, repo_dir, Path(_USER_RESOURCES), source_files)


@pytest.fixture(autouse=True)
def empty_scene() -> None:
    """Start every test from an empty file, keeping preferences (and the extension)."""
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    assert not bpy.data.objects and not bpy.data.actions


@pytest.fixture(scope="session")
def installed_run(extension: InstalledExtension):
    """Run ``<package>.MODULE.main(ARGS)`` (e.g. ``cli.render``) in a child bpy process that has
    only the installed extension; returns the CompletedProcess (text output captured)."""
    import run_installed

    def run(module: str, *args: str | os.PathLike, env: dict[str, str] | None = None,
            timeout: float = 300, cwd: str | os.PathLike | None = None,
            check: bool = False) -> subprocess.CompletedProcess[str]:
        cmd = run_installed.command(extension.repo_dir, run=module, args=tuple(map(str, args)))
        proc = subprocess.run(cmd, env=env, cwd=cwd or tempfile.gettempdir(),
                              capture_output=True, text=True, timeout=timeout)
        if check:
            assert proc.returncode == 0, f"{module} exited {proc.returncode}:\n{proc.stderr}"
        return proc

    return run


@pytest.fixture
def bump_render(installed_run):
    """Run bump-render (``cli.render`` of the installed extension) in a child process, in
    ``tmp_path`` with no bumprc.toml unless ``tmp_path/config/bump`` has one."""
    import run_installed

    def run(tmp_path: Path, *args: str | os.PathLike, check: bool = True,
            timeout: float = 300) -> subprocess.CompletedProcess[str]:
        proc = installed_run("cli.render", *args, env=run_installed.child_env(
            tmp_path / "config"), cwd=tmp_path, timeout=timeout)
        if check:
            assert proc.returncode == 0, f"bump-render failed ({proc.returncode}):\n{proc.stderr}"
        return proc

    return run


@pytest.fixture(scope="session")
def action_api(extension: InstalledExtension) -> ModuleType:
    """bump_blender.blender.action_api as installed from the zip (exercises the relative
    imports)."""
    return extension.module("blender.action_api")


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    shutil.rmtree(_USER_RESOURCES, ignore_errors=True)


def pytest_report_header() -> str:
    version = bpy.app.version_string if bpy else "not installed: tests/blender is skipped"
    return f"bpy {version}, python {sys.version.split()[0]}"
