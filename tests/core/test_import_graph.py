"""The package's import graph, computed from its sources (tools/import_graph.py): no cycle, the
core in stages (base → ufo → engine → plan, each importing only the ones before it), no Blender
module under the bpy-free parts, and every module short enough to read; and the checker does
find each kind of breach in a package made to have it."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "bump_blender"
_spec = importlib.util.spec_from_file_location("import_graph", ROOT / "tools" / "import_graph.py")
import_graph = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(import_graph)

MAX_MODULE_LINES = 500


def test_the_package_keeps_every_rule():
    g = import_graph.graph(PACKAGE)
    assert import_graph.breaches(g) == []
    assert import_graph.main([str(PACKAGE)]) == 0


def test_the_graph_sees_the_stages():
    """The graph is real: the parser imports the lexer, the engine the model, the plan the
    engine, and the importer the plan (so an empty graph cannot pass the test above)."""
    g = import_graph.graph(PACKAGE)
    assert "core.ufo.lexer" in g["core.ufo.parser"]
    assert "core.ufo.model" in g["core.engine.compiled_scene"]
    assert "core.engine.motion" in g["core.plan.framemap"]
    assert {s for s in g if s.startswith("core.")} >= {"core.ufo.parser", "core.engine.flatten",
                                                        "core.plan.object_plan"}
    assert "ext:bpy" in g["blender.importer"]


@pytest.mark.parametrize("stage", ["ufo", "engine", "plan"])
def test_each_stage_exists_and_holds_modules(stage):
    assert len(list((PACKAGE / "core" / stage).glob("*.py"))) >= 3


def test_no_module_is_over_the_length_limit():
    long = {str(p.relative_to(ROOT)): n for p in PACKAGE.rglob("*.py")
            if (n := len(p.read_text(encoding="utf-8").splitlines())) >= MAX_MODULE_LINES}
    assert long == {}


def _package(tmp_path: Path, files: dict[str, str]) -> Path:
    pkg = tmp_path / "pkg"
    for name, text in {"__init__.py": "", "core/__init__.py": "", "core/ufo/__init__.py": "",
                       "core/engine/__init__.py": "", "core/plan/__init__.py": "",
                       **files}.items():
        (pkg / name).parent.mkdir(parents=True, exist_ok=True)
        (pkg / name).write_text(text)
    return pkg


@pytest.mark.parametrize("files, expected", [
    ({"core/ufo/a.py": "from . import b\n", "core/ufo/b.py": "def f():\n    from .a import x\n"},
     "import cycle: core.ufo.a -> core.ufo.b"),
    ({"core/ufo/a.py": "from ..engine import b\n", "core/engine/b.py": ""},
     "core.ufo.a (core.ufo) imports core.engine.b, a later stage (core.engine)"),
    ({"core/engine/a.py": "from ..plan.b import X\n", "core/plan/b.py": ""},
     "core.engine.a (core.engine) imports core.plan.b, a later stage (core.plan)"),
    ({"core/errors.py": "from .ufo import lexer\n", "core/ufo/lexer.py": ""},
     "core.errors (core.base) imports core.ufo.lexer, a later stage (core.ufo)"),
    ({"core/plan/a.py": "from ... import importer\n", "importer.py": ""},
     "core.plan.a (core) imports importer, which is outside core"),
    ({"core/engine/a.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                          "    import bpy\n"},
     "core.engine.a imports bpy (it must run without Blender)"),
    ({"filters/__init__.py": "", "filters/f.py": "import mathutils\n"},
     "filters.f imports mathutils (it must run without Blender)"),
])
def test_each_breach_is_found(tmp_path, files, expected):
    pkg = _package(tmp_path, files)
    found = import_graph.breaches(import_graph.graph(pkg))
    assert found == [expected]
    assert import_graph.main([str(pkg)]) == 1


def test_allowed_imports_are_not_breaches(tmp_path):
    pkg = _package(tmp_path, {
        "core/errors.py": "", "core/ufo/model.py": "from ..errors import E\n",
        "core/engine/scope.py": "from ..ufo import model as m\nimport numpy\n",
        "core/plan/fcurves.py": "from ..engine.scope import Scope\nfrom ..ufo.model import X\n",
        "importer.py": "import bpy\nfrom .core.plan import fcurves\n",
    })
    g = import_graph.graph(pkg)
    assert import_graph.breaches(g) == []
    assert g["core.engine.scope"] == {"core.ufo.model", "ext:numpy"}
