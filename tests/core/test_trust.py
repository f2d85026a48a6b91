"""Hostile input stays bounded and located (the trust issue): memory and time under named
limits, mexecute's process group, and no traceback from any input.

Each test here failed before its fix (checked against the previous commit).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bump_blender.core.errors import LimitError, UfoError
from bump_blender.core.limits import Limits
from bump_blender.core.ufo.files import READ_CHUNK, read_capped
from bump_blender.core.ufo.parser import parse_file, parse_text

REPO = Path(__file__).resolve().parents[2]
BUMP = [sys.executable, "-m", "bump_blender.cli.bump"]


# In a fresh interpreter, so that nothing an earlier test left behind is counted: each kind's
# text is parsed once under tracemalloc, and its peak ÷ the text's size printed. Each text is
# big enough that a one-off growth of an interpreter-wide table does not decide the ratio: the
# parser interns every name, and the interned-strings dict, resized when it fills, added 1 MB to
# a 82 KB text of 2,000 cameras (31.6x, not 19x) whenever the imports before it (numpy 1.24's,
# say: the lowest-versions run) had left that dict near its limit.
MEASURE = r"""
import json, sys, tracemalloc
from bump_blender.core.ufo.parser import parse_text
kinds = {
    "w": (lambda k: f"w (p{k} p{k + 1} p{k + 2});\n", 20_000),
    "c": (lambda k: f"c col{k} 0.5 {k % 360} 0.8;\n", 3_000),
    "l": (lambda k: f"l l{k} 0.5 1 {k % 7} 1;\n", 3_000),
    # (8,000: at 2,000 (90 kB) a resize of the interpreter's table of interned names, which
    # the parse's names may happen to trigger, alone is 12x the text)
    "cam": (lambda k: f"cam c{k} -ep 1 2 {k % 100} -vc 0 0 0 -va 30;\n", 8_000),
    "a": (lambda k: f"a (cube -tx 1) 3 -tx {k % 100};\n", 2_000),
    "def": (lambda k: f"def d{k}; end;\n", 3_000),
    "mdef": (lambda k: f"(mdef m{k} 0 1 (linear -tx (0 0) (1 {k % 10})));\n", 1_000),
    "keys": (lambda k: f" ({k} {k % 97})" if k else "(move obj 0 1 (linear -tx", 5_000),
    # faces with holes (the ordinary path: 66x once) and free-standing meval (50x once)
    "holes": (lambda k: f"f (a{k} b{k} c{k}) (a{k} b{k} c{k});\n", 8_000),
    "holes-same": (lambda k: "f (a b c) (a b c);\n", 15_000),
    "meval": (lambda k: f"(meval v A{k} $T$ 0 0;)\n", 10_000),
}
parse_text("c a 1; (move o 0 1 (linear -tx (0 0)));", "warm.ufo")
out = {}
for kind, (make, count) in kinds.items():
    text = "".join(make(k) for k in range(count)) + ("));\n" if kind == "keys" else "")
    tracemalloc.start()
    scene = parse_text(text, "x.ufo")
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert scene.block.statements
    out[kind] = peak / len(text)
    del scene
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def peak_ratios() -> dict[str, float]:
    import json

    out = subprocess.run([sys.executable, "-c", MEASURE], capture_output=True, text=True,
                         timeout=300, check=True)
    return json.loads(out.stdout)


# --- memory: no parse tree of the whole file (it was 90× to 200× the file's size) ----------------
@pytest.mark.parametrize("kind", ["w", "c", "l", "cam", "a", "def", "mdef", "keys", "holes",
                                  "holes-same", "meval"])
def test_parse_memory_stays_within_30_times_the_file(peak_ratios, kind):
    assert peak_ratios[kind] < 30


def test_keys_are_counted_against_max_keys():
    text = "(move obj 0 1 (linear -tx" + "".join(f" ({k} 0)" for k in range(11)) + "));"
    parse_text(text, "x.ufo", limits=Limits(max_keys=11))
    with pytest.raises(LimitError, match=r"more than 10 motion keys in one parse \(max_keys\)"):
        parse_text(text, "x.ufo", limits=Limits(max_keys=10))
    # the 11th key, at column 1 + len("(move obj 0 1 (linear -tx") + 10 * len(" (k 0)") + 1
    with pytest.raises(LimitError) as e:
        parse_text(text, "x.ufo", limits=Limits(max_keys=10))
    assert str(e.value).startswith("x.ufo:1:")


def test_keys_keep_their_values():
    sc = parse_text("(mdef m 0 2 (linear -ta (0 1 2 3) (2 4 5 6)));", "x.ufo")
    comp = sc.block.statements[0].components[0]
    assert [(k.time, k.params) for k in comp.keys] == [(0, (1, 2, 3)), (2, (4, 5, 6))]


# --- includes and reading ---------------------------------------------------------------------
def test_an_include_bomb_stops_quickly(tmp_path):
    for k in range(30):
        body = f"include f{k + 1}.ug;\ninclude f{k + 1}.ug;\n" if k < 29 else "v a 0 0 0;\n"
        (tmp_path / f"f{k}.ug").write_text(body)
    t0 = time.perf_counter()
    with pytest.raises(LimitError, match=r"more than 1000 includes in one parse \(max_includes\)"):
        parse_file(tmp_path / "f0.ug")
    assert time.perf_counter() - t0 < 10  # (a hang guard; it takes a fraction of a second)


def test_included_text_is_counted_against_max_include_bytes(tmp_path):
    (tmp_path / "big.ug").write_text("v a 0 0 0;\n" * 100)  # 1100 bytes
    (tmp_path / "top.ug").write_text("def d1;\ninclude big.ug;\nend;\ndef d2;\ninclude big.ug;\n"
                                     "end;\n")
    parse_file(tmp_path / "top.ug", limits=Limits(max_include_bytes=2200))
    with pytest.raises(LimitError, match="max_include_bytes") as e:
        parse_file(tmp_path / "top.ug", limits=Limits(max_include_bytes=2000))
    assert str(e.value).startswith(f"{tmp_path / 'top.ug'}:5:1: ")


def test_dev_zero_stops_at_the_byte_cap():
    t0 = time.perf_counter()
    with pytest.raises(LimitError, match=r"over the limit of 100000 bytes \(max_text_bytes\)"):
        parse_file("/dev/zero", limits=Limits(max_text_bytes=100_000))
    assert time.perf_counter() - t0 < 10


def test_bump_on_dev_zero_is_a_located_error():
    out = subprocess.run([*BUMP, "/dev/zero", "0", "1", "1", "-p", "x", "--limit",
                          "max_text_bytes=100000"], capture_output=True, text=True, timeout=60,
                         check=False)
    assert out.returncode == 2, out.stderr
    assert out.stderr.startswith("/dev/zero: /dev/zero is over the limit of 100000 bytes")


def test_a_fifo_stops_at_the_byte_cap(tmp_path):
    fifo = tmp_path / "pipe.ug"
    os.mkfifo(fifo)
    writer = subprocess.Popen(["sh", "-c", f"yes 'v a 0 0 0;' > {fifo}"])
    try:
        with pytest.raises(LimitError, match="max_text_bytes"):
            parse_file(fifo, limits=Limits(max_text_bytes=100_000))
    finally:
        writer.kill()
        writer.wait()


def test_a_regular_file_is_read_whole_up_to_its_cap_and_refused_past_it(tmp_path):
    data = bytes(range(256)) * 5000  # 1.28 MB: more than one READ_CHUNK
    (tmp_path / "f.ug").write_bytes(data)
    assert read_capped(tmp_path / "f.ug", len(data)) == data
    assert read_capped(tmp_path / "f.ug", len(data) - 1) is None
    (tmp_path / "empty.ug").write_bytes(b"")
    assert read_capped(tmp_path / "empty.ug", 10) == b""


def test_a_file_whose_size_says_zero_is_read_all_the_same():
    status = Path("/proc/self/status")
    assert os.stat(status).st_size == 0
    data = read_capped(status, 1 << 20)
    assert data is not None and data.startswith(b"Name:") and b"\nPid:" in data


def test_a_fifo_below_the_cap_is_read_to_its_end(tmp_path):
    fifo = tmp_path / "pipe.ug"
    os.mkfifo(fifo)
    size = 3 * READ_CHUNK + 12345  # several reads, each shorter than asked for
    writer = subprocess.Popen(["sh", "-c", f"head -c {size} /dev/zero | tr '\\0' v > {fifo}"])
    try:
        data = read_capped(fifo, 4 * READ_CHUNK)
    finally:
        writer.wait(timeout=60)
    assert data == b"v" * size


def test_defs_nested_too_deep_are_counted_as_they_open():
    text = "def d;\n" * 70 + "end;\n" * 70
    with pytest.raises(LimitError, match=r"defs nested more than 64 deep") as e:
        parse_text(text, "x.ufo")
    assert str(e.value).startswith("x.ufo:65:1: ")


# --- no traceback from any input: located errors ----------------------------------------------
TRI = "def tri;\nv a 0 0 0; v b 1 0 0; v c 0 1 0;\nf (a b c);\nend;\n"  # lines 1-4
SPIN = "(mdef spin 0 1 (linear -ry (0 0) (1 90)));\n"


@pytest.mark.parametrize(
    ("text", "T", "expected"),
    [
        (TRI + "i (tri -rv 0 0 0 90);\n", 0, "x.ufo:5:8: -rv needs a non-zero direction"),
        (TRI + "i (tri -tv 0 0 0 3);\n", 0, "x.ufo:5:8: -tv needs a non-zero direction"),
        (TRI + "i (tri -sv 0 0 0 2);\n", 0, "x.ufo:5:8: -sv needs a non-zero direction"),
        (TRI + "i (tri -mv 0 0 0);\n", 0, "x.ufo:5:8: -mv needs a non-zero direction"),
        (TRI + "a (tri) 2 -rv 0 0 0 90;\n", 0, "x.ufo:5:11: -rv needs a non-zero direction"),
        # a direction that passes through 0 0 0 between two keys
        (TRI + "i o (tri);\n(move o 0 2 (linear -rv (0 1 0 0 90) (2 -1 0 0 90)));\n", 1,
         "x.ufo:6:13: -rv needs a non-zero direction, got 0 0 0 at local time 1"),
        (TRI + "i (tri -M4 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 0);\n", 0,
         "x.ufo:5:1: the transformations here make a vertex that is not finite"),
        (TRI + "i o (tri);\n(mdef grow 0 1 (linear -sa (0 1) (1 10)));\n"
         "(mapply o (grow 0 1 1000));\n", 400,
         "x.ufo:5:1: the transformations here make a vertex that is not finite"),
        (TRI + "i o (tri);\n" + SPIN + "(mapply o (spin 0 5e-324));\n", 1,
         "x.ufo:7:11: a window of 4.94066e-324 is too short for motion 'spin'"),
        (TRI + "i o (tri);\n" + SPIN + "(mapply o (spin 1e308 1e308 2));\n", 1,
         "x.ufo:7:11: the window ends past the largest time"),
        (TRI + "def d;\n(meval i (tri -sa $pow(10, 200)$ -sa $pow(10, 200)$););\nend;\ni (d);\n",
         0, "x.ufo:6:8: the transformations here make a vertex that is not finite"),
        (TRI + "i o (tri);\n" + SPIN + "(mapply o (spin 0 1));\n", math.inf,
         "x.ufo: time T=inf is not a finite number"),
    ],
)
def test_hostile_numbers_are_located_errors(text, T, expected):
    from bump_blender.core.engine.compiled_scene import CompiledScene

    with pytest.raises(UfoError) as e:
        CompiledScene(parse_text(text, "x.ufo")).frame(T)
    assert str(e.value).startswith(expected), str(e.value)


def test_a_step_mirror_motion_mirrors_from_its_first_key():
    from bump_blender.core.engine.compiled_scene import CompiledScene

    anim = CompiledScene(parse_text(TRI + "i o (tri);\n(move o 0 1 (step -mx (0.5) (1)));\n", "x"))
    assert anim.frame(0.0).pieces[0].flip is False
    assert anim.frame(0.75).pieces[0].flip is True
    assert anim.frame(0.75).pieces[0].matrix[0, 0] == -1.0


def test_a_meval_or_mexecute_in_generated_text_is_an_error():
    from bump_blender.core.engine.compiled_scene import CompiledScene

    text = TRI + "def d;\n(meval i (tri); (mexecute echo hi););\nend;\ni (d);\n"
    with pytest.raises(UfoError, match=r"x\.ufo:6:17: a mexecute inside the text that a meval "
                                       "produced is not run"):
        CompiledScene(parse_text(text, "x.ufo")).frame(0.0)


def test_a_move_in_generated_text_is_run_and_checked():
    from bump_blender.core.engine.compiled_scene import CompiledScene

    move = "(move o 0 1 (linear -tx (0 0) (1 $T*10$)));"
    text = TRI + f"def d;\n(meval i o (tri); {move});\nend;\ni (d);\n"
    anim = CompiledScene(parse_text(text, "x"))
    assert anim.frame(0.5).pieces[0].matrix[0, 3] == pytest.approx(2.5)
    bad = (TRI + "def d;\n(meval i o (tri); (move p 0 1 (linear -tx (0 0) (1 1))););\nend;\n"
           "i (d);\n")
    with pytest.raises(UfoError, match=r"x\.ufo:6:19: no instance or array named 'p' in def"):
        CompiledScene(parse_text(bad, "x.ufo")).frame(0.0)


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["nan", "1", "2"], "argument initial: must be a finite number, not 'nan'"),
        (["0", "inf", "2"], "argument increment: must be a finite number, not 'inf'"),
        (["0", "1", "2000000"], "bump: 2000000 frames were asked for, over the limit of 1000000"),
        (["1e308", "1e308", "3"], "time, 1e+308 + 2 x 1e+308, is not a finite number"),
    ],
)
def test_bump_times_are_checked(tmp_path, args, expected):
    path = tmp_path / "s.ug"
    path.write_text(TRI + "i o (tri);\n" + SPIN + "(mapply o (spin 0 1));\n")
    out = subprocess.run([*BUMP, str(path), *args, "-p", str(tmp_path / "o")],
                         capture_output=True, text=True, timeout=60, check=False)
    assert out.returncode == 2, out.stderr
    assert expected in out.stderr and "Traceback" not in out.stderr


def test_bump_on_a_zero_direction_is_a_located_error(tmp_path):
    path = tmp_path / "s.ug"
    path.write_text(TRI + "i (tri -rv 0 0 0 90);\n")
    out = subprocess.run([*BUMP, str(path), "0", "1", "1", "-p", str(tmp_path / "o")],
                         capture_output=True, text=True, timeout=60, check=False)
    assert out.returncode == 2
    assert out.stderr.startswith(f"{path}:5:8: -rv needs a non-zero direction")


# --- frames and samples -----------------------------------------------------------------------
def frames(text: str, requested: int = 0, increment: float = 1.0, **limits) -> int:
    from bump_blender.core.engine.compiled_scene import CompiledScene
    from bump_blender.core.plan.framemap import frame_count

    anim = CompiledScene(parse_text(text, "x.ufo"), limits=Limits(**limits))
    return frame_count(anim, 0.0, increment, requested)


def test_the_frame_count_rule():
    moving = TRI + "i o (tri);\n(move o 0 1 (linear -tx (0 0) (1 1)));\n"
    assert frames(TRI) == 0
    assert frames(moving, increment=0.05) == 21  # semantics §22: T = 0 … 1 at 0.05
    assert frames(moving, requested=7) == 7


def test_frames_past_max_frames_are_an_error():
    with pytest.raises(LimitError, match=r"x\.ufo: 2147483648 frames were asked for, over the "
                                         r"limit of 1000000 frames \(max_frames\)"):
        frames(TRI, requested=2**31)
    far = TRI + "i o (tri);\n(move o 0 10000000 (linear -tx (0 0) (10000000 4)));\n"
    with pytest.raises(LimitError, match=r"x\.ufo:6:1: the motions run to T=1e\+07: 10000001 "
                                         "frames"):
        frames(far)


def test_camera_and_matrix_samples_past_max_samples_are_an_error():
    cam = "cam -ep 0 0 10;\n(move -ep 0 500000 (linear -tx (0 0) (500000 4)));\n"
    assert frames(cam) == 500001
    matrix = (TRI + "i o (tri);\n(move o 0 100 (linear -M3 (0 1 0 0 0 1 0 0 0 1) "
              "(100 2 0 0 0 2 0 0 0 2)));\n")
    with pytest.raises(LimitError, match=r"x\.ufo: 600 frames were asked for, and 2 motions "
                                         r"are sampled every frame .*over the limit of 1000 "
                                         r"\(max_samples\)"):
        frames(cam + matrix, requested=600, max_samples=1000)
    assert frames(cam + matrix, requested=500, max_samples=1000) == 500


def test_a_render_file_is_read_up_to_the_cap(tmp_path):
    path = tmp_path / "s.ug"
    path.write_text(TRI + "i (tri);\n")
    out = subprocess.run([*BUMP, str(path), "0", "1", "1", "-r", "/dev/zero", "--limit",
                          "max_text_bytes=100000"], capture_output=True, text=True, timeout=60,
                         check=False)
    assert out.returncode == 2, out.stderr
    assert out.stderr.startswith("/dev/zero: render file /dev/zero is over the limit of 100000")


def test_bump_reports_running_out_of_memory_without_a_traceback(tmp_path, monkeypatch,
                                                                capsys):
    from bump_blender.cli import bump

    def exhausted(*args, **kw):
        raise MemoryError  # what 40 MB of wires did before the parser streamed

    monkeypatch.setattr(bump, "parse_file", exhausted)
    assert bump.main(["s.ug", "0", "1", "1", "-p", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.startswith("bump: s.ug: out of memory; lower a limit")
