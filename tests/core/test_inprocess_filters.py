"""mexecute runs a pipeline of the project's own filters in process (filters/inprocess.py, decided
in core/engine/execute.py): the same output as /bin/sh gives, and the shell for anything else —
other commands, anything a shell would expand or redirect, and every run that fails (so its
messages and exit status are the shell's)."""

from __future__ import annotations

from pathlib import Path

import pytest

from bump_blender.core.engine import execute
from bump_blender.core.engine.compiled_scene import CompiledScene
from bump_blender.core.engine.execute import ExecPolicy
from bump_blender.core.engine.frame_writer import write_frame
from bump_blender.core.errors import UfoError
from bump_blender.core.ufo import model as m
from bump_blender.core.ufo.parser import parse_file
from bump_blender.filters import inprocess

EXAMPLES = Path(__file__).resolve().parent.parent.parent / "examples"
NODE = m.Node(m.Source("(mexecute …)", "cmd.ufo"), 0)


def run(command: str, in_process: bool):
    saved = execute.IN_PROCESS_ON
    execute.IN_PROCESS_ON = in_process
    try:
        return "ok", execute.run_command(NODE, command, T=1.0, cwd=str(EXAMPLES), timeout=30,
                                         max_output=1 << 20)
    except UfoError as e:
        return "error", str(e)
    finally:
        execute.IN_PROCESS_ON = saved


def spy(monkeypatch) -> list:
    calls = []
    real = inprocess.run_filter
    monkeypatch.setattr(inprocess, "run_filter",
                        lambda *a: calls.append(r := real(*a)) or r)
    inprocess.register()  # the registry holds the spy
    return calls


@pytest.fixture(autouse=True)
def _registered():
    yield
    inprocess.register()


@pytest.mark.parametrize("command", [
    "cat octa | ugstar -h 1", "(cat octa | ugstar -h \\\n 1.25)", "cat cube | ugtrunc -t 0.5",
    "cat cube | ugtrunc -t 0.5 | ugstar -h 0.3", "ugstar -h 2 octa", "mkrobot -h 60 -r 30",
    "mkrobot --no-colors", "\n  cat octa\t|  ugstar -h -1e-05 \n", "cat cube | ugstar -h 0",
])
def test_pipelines_of_filters_run_here_and_agree(command, monkeypatch):
    calls = spy(monkeypatch)
    here = run(command, True)
    assert calls and all(c is not None for c in calls)
    assert here[0] == "ok" and here[1][0].startswith("{")
    assert here == run(command, False)


@pytest.mark.parametrize("command", [
    "cat octa | ugstar", "cat octa | ugstar -h x", "cat nothere | ugstar -h 1",
    "cat octa | ugstar -h 1 nothere", "ugstar -h 1", "cat octa | ugstar -h 1 --help",
    "cat octa | ugstar -h 1 --he", "cat cube | ugtrunc -t 2", "cat filter | ugstar -h 1",
])
def test_failing_runs_are_the_shells(command, monkeypatch):
    calls = spy(monkeypatch)
    here = run(command, True)
    assert all(c is None for c in calls)  # not done here: the shell ran it
    assert here == run(command, False)
    assert here[0] == "error" or "--he" in command


@pytest.mark.parametrize("command", [
    "cat octa > /dev/null | ugstar -h 1", "cat octa; ugstar -h 1", "cat $HOME | ugstar -h 1",
    "cat 'octa' | ugstar -h 1", "cat octa | ugstar -h 1 &", "cat octa || ugstar -h 1",
    "cat -n octa | ugstar -h 1", "cat octa | sort", "cat octa |", "x=1 ugstar -h 1 octa",
    "cat oc* | ugstar -h 1", "cat ~/octa | ugstar -h 1", "cat octa | ugstar -h 1\necho hi",
    "cat octa", "(cat octa) | (ugstar -h 1)", "cat octa | ugstar -h `echo 1`", "cat octa|\r",
    "cat octa | /usr/bin/ugstar -h 1", "cat octa \\| ugstar -h 1",
])
def test_other_commands_are_not_pipelines_of_filters(command):
    assert execute._pipeline(command) is None


def test_octastar_frames_agree(monkeypatch):
    calls = spy(monkeypatch)
    frames = {}
    for on in (True, False):
        execute.IN_PROCESS_ON = on
        try:
            anim = CompiledScene(parse_file(EXAMPLES / "octastar.ufo"), exec_policy=ExecPolicy.RUN)
            frames[on] = [write_frame(anim.frame(T)) for T in (0, 13, 25, 60, 75)]
        finally:
            execute.IN_PROCESS_ON = True
    assert len(calls) >= 4 and all(c is not None for c in calls)
    assert frames[True] == frames[False]


def test_not_allowed_is_still_not_allowed():
    with pytest.raises(execute.ExecNotAllowed):
        CompiledScene(parse_file(EXAMPLES / "octastar.ufo")).frame(25)
