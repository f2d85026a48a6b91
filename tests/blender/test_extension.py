"""The extension zip: strict validation, layout, installation and enabling inside bpy."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy")
import addon_utils  # noqa: E402  (ships with bpy; only importable after it)

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[2]


def blender_ext() -> Path:
    scripts = Path(bpy.utils.system_resource("SCRIPTS"))
    script = scripts / "addons_core" / "bl_pkg" / "cli" / "blender_ext.py"
    assert script.exists(), script
    return script


def valid_tags() -> Path:
    """Blender's own list of tags (the one extensions.blender.org enforces)."""
    path = Path(bpy.utils.system_resource("SCRIPTS")) / "modules/_bpy_internal/extensions/tags.py"
    assert path.exists(), path
    return path


def validate(path: Path) -> subprocess.CompletedProcess:
    """``blender_ext.py validate``, with the tags checked as Blender itself checks them."""
    return subprocess.run(
        [sys.executable, str(blender_ext()), "validate", str(path), "--valid-tags",
         str(valid_tags())], capture_output=True, text=True
    )


def with_manifest(src: Path, dst: Path, pattern: bytes, repl: bytes) -> Path:
    """A copy of the zip ``src`` whose manifest has ``pattern`` replaced by ``repl``."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "blender_manifest.toml":
                data = re.sub(pattern, repl, data)
            zout.writestr(item, data)
    return dst


def test_zip_validates_strictly(extension):
    out = validate(extension.zip_path)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Success" in out.stdout


@pytest.mark.parametrize(("pattern", "repl"), [
    (rb"(?m)^tagline = .*$", b'tagline = "Ends with a full stop."'),
    (rb'"Render"', b'"Rendering"'),  # not one of Blender's tags
    (rb"(?m)^network = .*$", b'network = "Ends with a full stop."'),
    (rb'(?m)^copyright = .*$', b'copyright = ["bump_blender developers"]'),  # no year
])
def test_validator_is_strict(extension, tmp_path, pattern, repl):
    """Each of these must be rejected, so the passing test above means something."""
    bad = with_manifest(extension.zip_path, tmp_path / "bad.zip", pattern, repl)
    with zipfile.ZipFile(bad) as zf:
        assert repl in zf.read("blender_manifest.toml")
    out = validate(bad)
    assert out.returncode != 0, out.stdout


def test_manifest_metadata(extension):
    """What Blender's extension listing shows: tags, copyright, and the network permission the
    recorder needs (it drives a VAS at socket:// and rfc2217:// URLs). No website until the
    project has a public home: a made-up address would send users nowhere."""
    with zipfile.ZipFile(extension.zip_path) as zf:
        manifest = tomllib.loads(zf.read("blender_manifest.toml").decode())
    assert manifest["tags"] == ["Import-Export", "Animation", "Render"]
    assert "website" not in manifest or manifest["website"].startswith("https://")
    assert manifest["copyright"] and all(c.split()[0].isdigit() for c in manifest["copyright"])
    network = manifest["permissions"]["network"]
    assert "socket://" in network and "rfc2217://" in network


def test_zip_layout(extension):
    with zipfile.ZipFile(extension.zip_path) as zf:
        names = zf.namelist()
    assert {
        "__init__.py",
        "blender_manifest.toml",
        "core/__init__.py",
        "blender/action_api.py",
        "blender/operators.py",
        "core/ufo/ufo.lark",
        "record/__init__.py",
        "wheels/lark-1.3.1-py3-none-any.whl",
        "wheels/pyserial-3.5-py2.py3-none-any.whl",
    } <= set(names)
    for name in names:
        assert not name.startswith(
            (
                "bump_blender/",
                "tests/",
                "tools/",
                "bench/",
                "docs/",
                ".venv",
                "dist/",
            )
        ), name
        assert "__pycache__" not in name and not name.endswith(".pyc"), name
    # every file of the package ships (grammar, shapes, modules)
    assert extension.source_files <= set(names), extension.source_files - set(names)


def test_the_installed_zip_is_the_one_python_alone_builds(extension, tmp_path):
    """The zip these tests install (built here, checked by Blender's own builder) has the very
    bytes of the one ``python3 tools/build_extension.py`` makes with no bpy at all: the base
    interpreter of this venv, without Blender's checks."""
    base = Path(sys._base_executable)
    probe = subprocess.run([str(base), "-c", "import importlib.util as u; "
                            "print(u.find_spec('bpy') is None)"], capture_output=True, text=True)
    assert probe.stdout.strip() == "True", (base, probe.stderr)  # a Python without bpy
    plain = tmp_path / "plain.zip"
    subprocess.run([str(base), str(ROOT / "tools" / "build_extension.py"), "--no-blender",
                    "--output", str(plain)], check=True, capture_output=True, text=True)
    assert plain.read_bytes() == extension.zip_path.read_bytes()


def test_installed_and_enabled(extension):
    assert extension.module_name in bpy.context.preferences.addons
    _default, loaded = addon_utils.check(extension.module_name)
    assert loaded
    installed = extension.repo_dir / "bump_blender"
    assert (installed / "__init__.py").is_file()
    assert (installed / "blender_manifest.toml").is_file()


def test_core_importable_from_installed_extension(extension):
    core = extension.module("core")
    assert Path(core.__file__).resolve().is_relative_to(extension.repo_dir.resolve())
    assert core.__name__ == extension.module_name + ".core"


def test_wheels_unpacked_into_isolated_user_resources(extension):
    site = list(extension.user_resources.glob("extensions/.local/lib/python3*/site-packages"))
    assert len(site) == 1, site
    contents = {p.name for p in site[0].iterdir()}
    assert {"lark", "serial"} <= contents, contents


def test_empty_scene_keeps_extension_enabled(extension):
    bpy.data.objects.new("Extra", None)
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    assert not bpy.data.objects
    assert extension.module_name in bpy.context.preferences.addons


def test_disable_and_enable_again(extension):
    name = extension.module_name
    assert bpy.ops.preferences.addon_disable(module=name) == {"FINISHED"}
    assert name not in bpy.context.preferences.addons
    assert bpy.ops.preferences.addon_enable(module=name) == {"FINISHED"}
    assert name in bpy.context.preferences.addons


def test_the_checkout_is_not_importable(extension):
    """Only the installed zip may provide the package here: no editable install, no path to the
    checkout (tools/bpy_env.py, ``python -P``). Otherwise these tests would test the checkout."""
    import importlib.util

    assert importlib.util.find_spec("bump_blender") is None
    assert not any(m == "bump_blender" or m.startswith("bump_blender.") for m in sys.modules)
    assert str(ROOT) not in [os.path.realpath(p or os.getcwd()) for p in sys.path]
    for dependency in ("lark", "serial"):  # from the zip's wheels, not from this venv
        spec = importlib.util.find_spec(dependency)
        assert spec is not None and Path(spec.origin).resolve().is_relative_to(
            extension.user_resources.resolve()), (dependency, spec and spec.origin)


def test_core_never_imports_bpy(extension):
    """Importing every module of the installed zip's core in a fresh interpreter (no bpy
    imported) leaves bpy unloaded."""
    site = next(extension.user_resources.glob("extensions/.local/lib/python3*/site-packages"))
    code = (
        "import importlib, pkgutil, sys\n"
        f"sys.path[:0] = [{str(extension.repo_dir)!r}, {str(site)!r}]\n"
        "import bump_blender.core as core\n"
        f"assert core.__file__.startswith({str(extension.repo_dir)!r}), core.__file__\n"
        "for m in pkgutil.walk_packages(core.__path__, core.__name__ + '.'):\n"
        "    importlib.import_module(m.name)\n"
        "bad = sorted(m for m in sys.modules if m == 'bpy' or m.startswith(('bpy.', '_bpy')))\n"
        "assert not bad, bad\n"
    )
    out = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True,
                         cwd=extension.repo_dir)
    assert out.returncode == 0, out.stderr
