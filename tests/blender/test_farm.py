"""The farm (issue 15) with real Dask processes and real bpy: ``bump-render --scheduler``
against a ``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1 (TCP), started
here from this venv's bin as their own process groups and killed at the end of each test.

* 24 frames through the scheduler are pixel-identical to a local bump-render of them, and
  both workers rendered some;
* killing one worker (its whole process group: nanny, worker and the renderer it started)
  once its renderer has written a frame of its task still finishes with every frame whole;
  no frame file is written again after it was first whole (a poller notes each file's inode
  and mtime the moment it is whole), and the task run again elsewhere renders none of the
  frames the lost one had finished (the client's summary counts them);
* ``--workers 2`` (a LocalCluster) renders the same frames as a local run;
* a worker keeps one renderer for all its tasks of a run, starts another when it is killed
  between tasks, and stops it when the run ends (issue 21, item 5).
"""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")
from images import pixels  # noqa: E402  (tests/blender, beside this file)

distributed = pytest.importorskip("distributed")

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "tests" / "fixtures"
SQUARE = FIXTURES / "render" / "moving_square.ufo"
SLOW_SQUARE = FIXTURES / "render" / "slow_square.ufo"
import run_installed  # noqa: E402  (tools/, put on sys.path by conftest.py)

DASK = Path(sys.executable).parent / "dask"
TINY = ("--resolution", "64x48", "--samples", "2")
TIMEOUT = 300  # seconds for one run on a loaded 2-core machine
N = 24

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="process groups and /proc")


def names(n: int = N) -> list[str]:
    return [f"frame_{f:04d}.png" for f in range(1, n + 1)]


def assert_same_frames(a: Path, b: Path, files: list[str]) -> None:
    for name in files:
        assert np.array_equal(pixels(bpy, a / name), pixels(bpy, b / name)), f"{name} differs"
    # not trivially equal: the square moves
    assert not np.array_equal(pixels(bpy, a / files[0]), pixels(bpy, a / files[-1]))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def group_processes(pgid: int) -> list[tuple[int, str]]:
    """(pid, command line) of the processes in a process group (from /proc)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            if int(stat.rsplit(")", 1)[1].split()[2]) == pgid:
                command = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
                if command:  # not a zombie
                    found.append((int(entry.name), command))
        except (OSError, ValueError, IndexError):
            continue
    return found


def group_commands(pgid: int) -> list[str]:
    """The command lines of the processes in a process group."""
    return [command for _, command in group_processes(pgid)]


def renderers(pgid: int) -> list[int]:
    """The pids of the farm renderers in a process group."""
    return [pid for pid, command in group_processes(pgid) if "bump-farm-run=" in command]


def wait_until(condition, seconds: float, what: str) -> None:
    deadline = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < deadline, what
        time.sleep(0.02)


@dataclass
class Farm:
    address: str
    workers: list[subprocess.Popen]
    started: list[subprocess.Popen] = field(default_factory=list)


def _start(cmd: list, log: Path, env: dict) -> subprocess.Popen:
    with open(log, "w") as out:
        return subprocess.Popen([str(c) for c in cmd], stdout=out, stderr=subprocess.STDOUT,
                                env=env, cwd=log.parent, start_new_session=True)


def _kill(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    try:
        proc.wait(30)
    except subprocess.TimeoutExpired:
        pass


@pytest.fixture
def farm(tmp_path: Path, extension) -> Iterator[Farm]:
    """A dask scheduler and two dask workers on 127.0.0.1, all killed afterwards."""
    assert DASK.exists(), f"{DASK}: tools/bpy_env.py installs distributed into the bpy venvs"
    env = run_installed.child_env(tmp_path / "config")
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    started: list[subprocess.Popen] = []
    try:
        started.append(_start([DASK, "scheduler", "--host", "127.0.0.1", "--port", port,
                               "--no-dashboard"], tmp_path / "scheduler.log", env))
        workers = [_start([DASK, "worker", address, "--host", "127.0.0.1", "--nworkers", "1",
                           "--nthreads", "1", "--no-dashboard", "--name", f"w{i}"],
                          tmp_path / f"worker{i}.log", env) for i in (1, 2)]
        started += workers
        with distributed.Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=120)
        yield Farm(address, workers, started)
    finally:
        for proc in started:
            _kill(proc)


def farm_command(extension, *args) -> list[str]:
    return run_installed.command(extension.repo_dir, run="cli.render",
                                 args=tuple(map(str, args)))


def test_scheduler_frames_equal_a_local_render(tmp_path, farm, bump_render, extension):
    local, farmed = tmp_path / "local", tmp_path / "farm"
    bump_render(tmp_path, SQUARE, 0, 0.125, N, "-o", local, *TINY, timeout=TIMEOUT)
    run = bump_render(tmp_path, SQUARE, 0, 0.125, N, "-o", farmed, *TINY, "--scheduler",
                      farm.address, "--task-frames", 3, timeout=TIMEOUT)
    assert sorted(p.name for p in farmed.glob("frame_*.png")) == names()
    assert not list(farmed.glob(".*part*")), "temporary files left"
    assert_same_frames(local, farmed, names())
    pids = {line.split("worker pid ")[1].split(")")[0]
            for line in run.stderr.splitlines() if "worker pid" in line}
    assert len(pids) == 2, f"not both workers rendered:\n{run.stderr}"
    # a second run keeps every frame: nothing is submitted
    again = bump_render(tmp_path, SQUARE, 0, 0.125, N, "-o", farmed, *TINY, "--scheduler",
                        farm.address, timeout=TIMEOUT)
    assert f"all {N} frames are there already" in again.stderr


def test_killing_a_worker_mid_run(tmp_path, farm, extension):
    out = tmp_path / "out"
    out.mkdir()
    first_whole: dict[str, tuple[int, int]] = {}
    rewritten: list[str] = []
    stop = threading.Event()

    def watch() -> None:  # note each frame when it is first whole, and any later rewrite
        from_png = b"\x00\x00\x00\x00IEND\xaeB`\x82"
        while not stop.is_set():
            for path in out.glob("frame_*.png"):
                try:
                    st = path.stat()
                    with open(path, "rb") as f:
                        f.seek(max(st.st_size - 12, 0))
                        whole = f.read() == from_png
                except OSError:
                    continue
                if not whole:
                    continue
                stamp = (st.st_ino, st.st_mtime_ns)
                if path.name not in first_whole:
                    first_whole[path.name] = stamp
                elif first_whole[path.name] != stamp and path.name not in rewritten:
                    rewritten.append(path.name)
            time.sleep(0.02)

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    log = tmp_path / "client.log"
    with open(log, "w") as err:
        proc = subprocess.Popen(
            farm_command(extension, SLOW_SQUARE, 0, 0.125, N, "-o", out, "--allow-exec", *TINY,
                         "--scheduler", farm.address, "--task-frames", 4),
            stdout=subprocess.DEVNULL, stderr=err, cwd=tmp_path,
            env=run_installed.child_env(tmp_path / "config"))
    try:
        deadline = time.monotonic() + TIMEOUT
        victim = None
        with distributed.Client(farm.address, timeout=60) as client:
            while victim is None:  # a worker whose task has some of its frames whole, not all
                assert proc.poll() is None, f"the run ended before the kill:\n{log.read_text()}"
                assert time.monotonic() < deadline, "no worker was ever caught mid-task"
                victim = _worker_mid_task(client, farm, first_whole)
                time.sleep(0.02)
        whole_at_kill = len(first_whole)
        os.killpg(victim.pid, signal.SIGKILL)
        victim.wait(30)
        proc.wait(TIMEOUT)
    finally:
        stop.set()
        if proc.poll() is None:
            proc.kill()
            proc.wait(30)
        watcher.join(10)
    assert proc.returncode == 0, log.read_text()
    assert whole_at_kill < N, "the kill came after the last frame"
    assert sorted(p.name for p in out.glob("frame_*.png")) == names()
    assert sorted(first_whole) == names()
    assert rewritten == [], f"rewritten after they were whole: {rewritten}"
    for name in names():  # every frame whole, with the stamp it had when first whole
        st = (out / name).stat()
        assert (st.st_ino, st.st_mtime_ns) == first_whole[name], name
        assert pixels(bpy, out / name).size == 64 * 48 * 4
    assert not list(out.glob(".*part*")), "temporary files left"
    assert not any("farm_worker" in c for c in group_commands(victim.pid))
    # the lost task ran again elsewhere: it found the frames it had written whole and left
    # them, and rendered no frame that was whole by then
    summary = re.search(r"(\d+) rendered, (\d+) already whole \(a lost worker's\), "
                        r"(\d+) rendered again", log.read_text())
    assert summary, log.read_text()
    rendered, kept, again = map(int, summary.groups())
    assert (rendered + kept, again) == (N, 0), summary[0]
    assert kept >= 1, summary[0]


def _worker_mid_task(client, farm: Farm, whole: dict) -> subprocess.Popen | None:
    """The worker (of ``farm``) on a task some of whose frames are in ``whole`` but not all
    (tasks are keyed ``bump-frames-FIRST-LAST-…``), or None."""
    names = {address: info["name"] for address, info in
             client.scheduler_info()["workers"].items()}
    for address, keys in client.processing().items():
        for key in keys:
            first, last = map(int, re.match(r"bump-frames-(\d+)-(\d+)-", str(key)).groups())
            done = [f"frame_{f:04d}.png" in whole for f in range(first, last + 1)]
            if any(done) and not all(done):
                return farm.workers[int(str(names[address]).lstrip("w")) - 1]
    return None


def test_a_worker_keeps_its_renderer_and_restarts_a_lost_one(tmp_path, extension):
    """Six tasks on one worker: one renderer serves them all; killed (SIGKILL) once two
    frames are whole, the next task starts another and the run completes, every frame equal
    to a local render's; no renderer is left when the run is over."""
    out, n = tmp_path / "out", 6
    log = tmp_path / "client.log"
    with open(log, "w") as err:
        proc = subprocess.Popen(
            farm_command(extension, SLOW_SQUARE, 0, 0.5, n, "-o", out, "--allow-exec", *TINY,
                         "--workers", 1, "--task-frames", 1),
            stdout=subprocess.DEVNULL, stderr=err, cwd=tmp_path, start_new_session=True,
            env=run_installed.child_env(tmp_path / "config"))
    try:
        wait_until(lambda: (out / "frame_0002.png").exists() or proc.poll() is not None,
                   TIMEOUT, "frame 2 never came")
        first = renderers(proc.pid)
        assert proc.poll() is None and len(first) == 1, (first, log.read_text())
        os.kill(first[0], signal.SIGKILL)
        proc.wait(TIMEOUT)
        # gone with the client (SIGKILL at its exit), though not always in the same instant
        wait_until(lambda: not renderers(proc.pid), 30, "a renderer outlived the run")
    finally:
        _kill(proc)
    text = log.read_text()
    assert proc.returncode == 0, text
    assert sorted(p.name for p in out.glob("frame_*.png")) == names(n)
    assert "6 tasks" in text and "2 renderers started" in text, text
    local = tmp_path / "local"
    subprocess.run(farm_command(extension, SLOW_SQUARE, 0, 0.5, n, "-o", local,
                                "--allow-exec", *TINY), cwd=tmp_path, timeout=TIMEOUT,
                   env=run_installed.child_env(tmp_path / "config"), check=True,
                   capture_output=True)
    assert_same_frames(local, out, names(n))


def _parent(pid: int) -> int:
    return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])


def test_a_renderer_dies_with_its_worker_process(tmp_path, farm, extension):
    """SIGKILL to a worker process alone (not its group: the nanny lives on and starts
    another): its kept renderer ends too (SIGKILL by PR_SET_PDEATHSIG, from the thread that
    started it and lives as long as the worker; else its stdin ends), and the run completes."""
    out = tmp_path / "out"
    log = tmp_path / "client.log"
    with open(log, "w") as err:
        proc = subprocess.Popen(
            farm_command(extension, SLOW_SQUARE, 0, 0.5, 8, "-o", out, "--allow-exec", *TINY,
                         "--scheduler", farm.address, "--task-frames", 1),
            stdout=subprocess.DEVNULL, stderr=err, cwd=tmp_path,
            env=run_installed.child_env(tmp_path / "config"))
    try:
        wait_until(lambda: (out / "frame_0001.png").exists() or proc.poll() is not None,
                   TIMEOUT, "frame 1 never came")
        found = [pid for w in farm.workers for pid in renderers(w.pid)]
        assert found and proc.poll() is None, log.read_text()
        renderer = found[0]
        os.kill(_parent(renderer), signal.SIGKILL)
        wait_until(lambda: not Path(f"/proc/{renderer}/cmdline").exists()
                   or not Path(f"/proc/{renderer}/cmdline").read_bytes(), 30,
                   "the renderer outlived its worker")
        proc.wait(TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(30)
    assert proc.returncode == 0, log.read_text()
    assert sorted(p.name for p in out.glob("frame_*.png")) == names(8)


def test_scheduler_workers_release_their_renderers(tmp_path, farm, bump_render):
    """Through a scheduler: each worker serves its tasks with one renderer, and stops it
    when the run ends (the workers live on)."""
    run = bump_render(tmp_path, SQUARE, 0, 0.5, 8, "-o", tmp_path / "out", *TINY,
                      "--scheduler", farm.address, "--task-frames", 1, timeout=TIMEOUT)
    started = int(re.search(r"(\d+) renderers started", run.stderr)[1])
    assert "8 tasks" in run.stderr and 1 <= started <= 2, run.stderr
    wait_until(lambda: not any(renderers(w.pid) for w in farm.workers), 30,
               "a renderer outlived the run")
    assert all(w.poll() is None for w in farm.workers)


def test_local_workers_equal_a_local_render(tmp_path, bump_render):
    """… and say nothing of Dask's own: with :8787 taken (here, or by another cluster), the
    local scheduler's HTTP server takes a free port of 127.0.0.1 without a warning."""
    local, farmed = tmp_path / "local", tmp_path / "farm"
    n = 6
    bump_render(tmp_path, SQUARE, 0, 0.5, n, "-o", local, *TINY, timeout=TIMEOUT)
    with socket.socket() as taken:
        try:
            taken.bind(("127.0.0.1", 8787))
            taken.listen()
        except OSError:
            pass  # someone else holds it
        run = bump_render(tmp_path, SQUARE, 0, 0.5, n, "-o", farmed, *TINY, "--workers", 2,
                          "--task-frames", 2, timeout=TIMEOUT)
    assert "already in use" not in run.stderr and "warn" not in run.stderr, run.stderr
    assert_same_frames(local, farmed, names(n))


def test_local_workers_from_a_pip_layout(tmp_path, extension):
    """The package imported as a top-level ``bump_blender`` from files of its own (as a pip
    install's console script runs it, not on a fresh Python's sys.path): --workers runs its
    workers in this process, which must start renderers as this process was started, not by
    ``python -m bump_blender`` (which only this process can import)."""
    out = tmp_path / "out"
    cmd = run_installed.command(extension.repo_dir, run="cli.render", enable=False, args=tuple(
        map(str, (SQUARE, 0, 0.5, 3, "-o", out, *TINY, "--workers", 1))))
    proc = subprocess.run(cmd, cwd=tmp_path, env=run_installed.child_env(tmp_path / "config"),
                          capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.glob("frame_*.png")) == names(3)


def test_local_workers_record_in_frame_order(tmp_path, bump_render):
    """--record on a farm run: the tasks finish in any order, the recorder gets the frames in
    frame order, each once, journalled; a re-run sends nothing."""
    sys.path.insert(0, str(FIXTURES))
    from simulators import Simulators

    sims = Simulators(tmp_path)
    try:
        recorder = sims.start("--then", "ack")
        out = tmp_path / "out"
        args = (SQUARE, 0, 0.5, 6, "-o", out, *TINY, "--workers", 2, "--task-frames", 1,
                "--record", recorder.tty, "--record-send", "REC {frame}\\n", "--record-ack",
                "OK\\n", "--record-timeout", "20")
        bump_render(tmp_path, *args, timeout=TIMEOUT)
        assert recorder.recorded() == [f"REC {f}\n" for f in range(1, 7)]
        journal = (out / "bump-record.journal").read_text().splitlines()
        assert [int(x.split("\t")[0]) for x in journal if x and not x.startswith("#")] == [
            1, 2, 3, 4, 5, 6]
        bump_render(tmp_path, *args, timeout=TIMEOUT)
        assert len(recorder.entries()) == 6
    finally:
        sims.stop()


def test_farm_bad_input_is_one_line_and_status_2(tmp_path, bump_render):
    """A scheduler nobody listens on, and a bad scene: one line each, status 2."""
    port = free_port()  # nothing listens there
    proc = bump_render(tmp_path, SQUARE, 0, 1, 3, "-o", tmp_path / "a", "--scheduler",
                       f"tcp://127.0.0.1:{port}", check=False, timeout=TIMEOUT)
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("bump-render:")]
    assert len(lines) == 1 and "cannot connect" in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
    bad = tmp_path / "bad.ufo"
    bad.write_text("def x;\n  v a 1 2;\n")
    proc = bump_render(tmp_path, bad, 0, 1, 3, "-o", tmp_path / "b", "--workers", 1,
                       check=False, timeout=TIMEOUT)
    assert proc.returncode == 2, proc.stderr
    assert "bad.ufo:" in proc.stderr and "Traceback" not in proc.stderr
