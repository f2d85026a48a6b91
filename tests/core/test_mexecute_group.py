"""mexecute's process group (the trust issue): a command's background children neither outlive
it nor keep its pipes open past the timeout. Each test failed before the fix (the first two ran
60 s, the sleep holding the pipes; the sleeps were left running after bump ended).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bump_blender.core.engine.compiled_scene import CompiledScene
from bump_blender.core.engine.execute import ExecPolicy
from bump_blender.core.errors import UfoError
from bump_blender.core.limits import Limits
from bump_blender.core.ufo.parser import parse_file

RUN = ExecPolicy.RUN  # mexecute allowed

BUMP = [sys.executable, "-m", "bump_blender.cli.bump"]


def processes_with(marker: str) -> int:
    """How many processes have ``marker`` in their command line."""
    count = 0
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            cmdline = Path(f"/proc/{entry}/cmdline").read_bytes()
        except OSError:
            continue
        count += marker.encode() in cmdline
    return count


def exec_scene(tmp_path: Path, command: str) -> Path:
    (tmp_path / "cube.ug").write_text("v a 0 0 0; v b 1 0 0; v c 0 1 0;\nf (a b c);\n")
    (tmp_path / "s.ug").write_text(f"def d;\n(mexecute {command});\nend;\ni (d);\n")
    return tmp_path / "s.ug"


def test_a_background_child_does_not_outlive_mexecute(tmp_path):
    marker = f"61.{os.getpid()}1"
    path = exec_scene(tmp_path, f"(sleep {marker}) & cat cube.ug")
    assert processes_with(marker) == 0
    t0 = time.perf_counter()
    anim = CompiledScene(parse_file(path), exec_policy=RUN, limits=Limits(exec_timeout=2))
    frame = anim.frame(0.0)
    assert time.perf_counter() - t0 < 10  # it was 60 s: the sleep held the pipes open
    assert frame.face_count() == 1
    time.sleep(0.2)
    assert processes_with(marker) == 0


def test_the_timeout_holds_when_a_background_child_keeps_the_pipes(tmp_path):
    marker = f"62.{os.getpid()}2"
    path = exec_scene(tmp_path, f"sleep {marker} & sleep {marker}; cat cube.ug")
    anim = CompiledScene(parse_file(path), exec_policy=RUN, limits=Limits(exec_timeout=2))
    t0 = time.perf_counter()
    with pytest.raises(UfoError, match=r"s\.ug:2:1: mexecute \(T=0\) timed out after 2 s"):
        anim.frame(0.0)
    assert time.perf_counter() - t0 < 10
    time.sleep(0.2)
    assert processes_with(marker) == 0


def test_bump_leaves_no_background_child(tmp_path):
    marker = f"63.{os.getpid()}3"
    path = exec_scene(tmp_path, f"(sleep {marker}) & cat cube.ug")
    out = subprocess.run([*BUMP, str(path), "0", "1", "2", "-p", str(tmp_path / "o"),
                          "--allow-exec", "--limit", "exec_timeout=2"], capture_output=True,
                         text=True, timeout=60, check=False)
    assert out.returncode == 0, out.stderr
    time.sleep(0.2)
    assert processes_with(marker) == 0
