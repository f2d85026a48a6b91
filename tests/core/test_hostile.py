"""Every statement kind at a hostile size, run by the ``bump`` command in a subprocess under a
2 GB address-space cap (``RLIMIT_AS``): each run ends in success or a located error (exit 2,
``file[:line:col]: message`` or ``bump: message``, never a traceback), within a generous time,
and leaves no process behind.

Sizes are hostile either outright (a 10⁹-copy array, 10⁵ nested defs, 2³¹ frames, a scale of
10³⁰⁸) or against a lowered limit (``max_text_bytes=400000``, ``max_keys=1000``), so that the whole
module runs in well under a minute.
"""

from __future__ import annotations

import math
import os
import re
import resource
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

MEMORY_CAP = 2 << 30  # bytes of address space per run
TIME_LIMIT = 60.0  # seconds per run: a hang guard, not a speed test
MARK = f"7{os.getpid()}.5"  # in every mexecute's sleeps, to count what is left running

TRI = "def tri;\nv a 0 0 0; v b 1 0 0; v c 0 1 0;\nf (a b c);\nend;\n"


def _repeat(make, n: int) -> str:
    return "".join(make(k) for k in range(n))


SMALL = ["--limit", "max_text_bytes=400000"]  # the files of ~300 kB below are parsed
CASES: dict[str, tuple[str, list[str]]] = {
    # kind: (file text, extra arguments)
    "v": (_repeat(lambda k: f"v p{k} {k} 1e308 -1e308;\n", 12_000), SMALL),
    "v-over-the-cap": (_repeat(lambda k: f"v p{k} {k} 0 0;\n", 12_000),
                       ["--limit", "max_text_bytes=100000"]),
    "v-out-of-range": ("v a 1e999 0 0;\n", []),
    "f": (_repeat(lambda k: f"f (p{k} p{k + 1} p{k + 2});\n", 12_000), SMALL),
    "f-unknown-vertex": (_repeat(lambda k: f"v p{k} 0 0 0;\n", 100) + "f (p0 q p1);\n", []),
    "w": (_repeat(lambda k: f"w (p{k} p{k + 1});\n", 15_000), SMALL),
    "w-long-contour": ("w (" + " ".join(f"p{k}" for k in range(30_000)) + ");\n", SMALL),
    "c": (_repeat(lambda k: f"c col{k} 0.5 {k} 0.8;\n", 10_000), SMALL),
    "c_rgb": (_repeat(lambda k: f"c_rgb col{k} 1e308 0.25 0.75;\n", 7_000), SMALL),
    "l": (_repeat(lambda k: f"l l{k} 0.5 1e308 1e308 1e308;\n", 7_000), SMALL),
    "i": (TRI + _repeat(lambda k: f"i (tri -sa 1e300 -sa 1e300 -tx {k});\n", 100), []),
    "i-many": (TRI + _repeat(lambda k: f"i (tri -tx {k});\n", 8_000), SMALL),
    "a-huge-count": (TRI + "a (tri) 1000000000 -tx 1;\n", []),
    "a-nested": (TRI + "def b;\na (tri) 1000 -tx 1;\nend;\na (b) 1000 -ty 1;\n", []),
    "cam": (_repeat(lambda k: f"cam c{k} -ep 1 2 {k} -vc 0 0 0 -va 30;\n", 6_000), SMALL),
    "cam-moving-far": ("cam -ep 0 0 10;\n(move -ep 0 10000000 (linear -tx (0 0) (10000000 4)));\n"
                       + TRI + "i (tri);\n", ["--limit", "max_frames=10"]),
    "def-deep": ("def d;\n" * 100_000 + "end;\n" * 100_000, []),
    "def-many": (_repeat(lambda k: f"def d{k}; end;\n", 15_000), SMALL),
    "include-bomb": ("", []),  # written by the test: 30 files, each including the next twice
    "mdef-deep": (_repeat(lambda k: f"(mdef m{k} 0 1 (m{k + 1} 0 1));\n", 2_000)
                  + "(mdef m2000 0 1 (linear -tx (0 0) (1 1)));\n" + TRI
                  + "i o (tri);\n(mapply o (m0 0 1));\n", []),
    "mdef-many": (_repeat(lambda k: f"(mdef m{k} 0 1 (linear -tx (0 0) (1 {k})));\n", 5_000),
                  SMALL),
    "move-keys": ("(move o 0 1 (linear -tx" + _repeat(lambda k: f" ({k} {k})", 3_000) + "));\n"
                  + TRI + "i o (tri);\n", ["--limit", "max_keys=1000"]),
    "move-zero-direction": (TRI + "i o (tri);\n(move o 0 2 (linear -rv (0 1 0 0 90) "
                            "(2 -1 0 0 90)));\n", []),
    "move-step-mirror": (TRI + "i o (tri);\n(move o 0 1 (step -mx (0) (1)));\n", []),
    "mapply-repetitions": (TRI + "i o (tri);\n(mdef grow 0 1 (linear -sa (0 1) (1 10)));\n"
                           "(mapply o (grow 0 1 1000000));\n",
                           ["--limit", "max_transforms=10", "--initial", "500000"]),
    "mapply-overflow": (TRI + "i o (tri);\n(mdef grow 0 1 (linear -sa (0 1) (1 10)));\n"
                        "(mapply o (grow 0 1 1000));\n", ["--initial", "400"]),
    "mapply-tiny-window": (TRI + "i o (tri);\n(mdef spin 0 1 (linear -ry (0 0) (1 90)));\n"
                           "(mapply o (spin 0 5e-324));\n", []),
    "M4-zero-w": (TRI + "i (tri -M4 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 0);\n", []),
    "meval-huge": (TRI + "def d;\n(meval i (tri -sa $pow(10, 200)$ -sa $pow(10, 200)$););\n"
                   "end;\ni (d);\n", []),
    "meval-nested": (TRI + "def d;\n(meval i (tri); (meval v a 0 0 0;););\nend;\ni (d);\n", []),
    "mexecute-background": (TRI + f"def d;\n(mexecute (sleep {MARK}) & echo 'v a 0 0 0;');\n"
                            "end;\ni (d);\n", ["--allow-exec", "--limit", "exec_timeout=2"]),
    "mexecute-holds-pipes": (TRI + f"def d;\n(mexecute sleep {MARK} & sleep {MARK});\nend;\n"
                             "i (d);\n", ["--allow-exec", "--limit", "exec_timeout=2"]),
    "mexecute-chatty": (TRI + "def d;\n(mexecute yes 'v a 0 0 0;');\nend;\ni (d);\n",
                        ["--allow-exec", "--limit", "max_text_bytes=100000"]),
    "frames": (TRI + "i (tri);\n", ["--number", "2147483648"]),
}

LOCATED = re.compile(r"^(bump: |\S+?(:\d+:\d+)?: )")


def _cap() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))


def run_case(tmp: Path, kind: str) -> tuple[str, subprocess.CompletedProcess, float]:
    text, extra = CASES[kind]
    folder = tmp / kind
    folder.mkdir()
    if kind == "include-bomb":
        for k in range(30):
            body = (f"include f{k + 1}.ug;\ninclude f{k + 1}.ug;\n" if k < 29 else TRI)
            (folder / f"f{k}.ug").write_text(body)
        path = folder / "f0.ug"
    else:
        path = folder / "s.ug"
        path.write_text(text)
    initial, number, args = "0", "2", []
    it = iter(extra)
    for a in it:
        if a == "--initial":
            initial = next(it)
        elif a == "--number":
            number = next(it)
        else:
            args.append(a)
    argv = [sys.executable, "-m", "bump_blender.cli.bump", str(path), initial, "1", number,
            "-p", str(folder / "out"), *args]
    t0 = time.perf_counter()
    out = subprocess.run(argv, capture_output=True, text=True, timeout=TIME_LIMIT,
                         preexec_fn=_cap, check=False)
    return kind, out, time.perf_counter() - t0


def leftovers(marker: str) -> int:
    count = 0
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                count += marker.encode() in Path(f"/proc/{entry}/cmdline").read_bytes()
            except OSError:
                pass
    return count


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("hostile")
    with ThreadPoolExecutor(max_workers=2) as pool:  # the machine has two cores
        done = list(pool.map(lambda k: run_case(tmp, k), CASES))
    time.sleep(0.3)
    return {kind: (out, secs) for kind, out, secs in done}


@pytest.mark.parametrize("kind", list(CASES))
def test_hostile_input_ends_in_success_or_a_located_error(results, kind):
    out, secs = results[kind]
    assert "Traceback" not in out.stderr, out.stderr[-3000:]
    assert out.returncode in (0, 2), (out.returncode, out.stderr[-3000:])
    if out.returncode == 2:
        assert LOCATED.match(out.stderr), out.stderr[-3000:]
    assert secs < TIME_LIMIT


def test_hostile_input_leaves_no_process_behind(results):
    assert leftovers(MARK) == 0


# --- the in-process filters keep the shell's limits (issue 24, finding 1) ------------------------
# The same mexecute command run both ways, each in a child with a deadline (before the fix the
# in-process run of a FIFO nobody writes never returned, and /dev/zero grew past 2.6 GB).
BOTH_WAYS = r"""
import json, sys
from bump_blender.core.engine import execute
from bump_blender.core.errors import UfoError
from bump_blender.core.ufo import model as m
from bump_blender.filters import inprocess
node = m.Node(m.Source("(mexecute ...)", "cmd.ufo"), 0)
command, cwd, timeout, cap = sys.argv[1], sys.argv[2], float(sys.argv[3]), int(sys.argv[4])
out = {}
for way in (True, False):
    execute.IN_PROCESS_ON = way
    try:
        got = execute.run_command(node, command, T=0.0, cwd=cwd, timeout=timeout,
                                  max_output=cap)
        out[way] = ["ok", got[0]]
    except UfoError as e:
        out[way] = ["error", str(e)]
print(json.dumps([out[True], out[False]]))
"""
EXAMPLES = Path(__file__).resolve().parent.parent.parent / "examples"


def both_ways(command: str, cwd: Path, timeout: float = 5.0, cap: int = 1 << 20,
              stdin=None) -> tuple[list, list]:
    out = subprocess.run([sys.executable, "-c", BOTH_WAYS, command, str(cwd), str(timeout),
                          str(cap)], capture_output=True, text=True, timeout=TIME_LIMIT,
                         preexec_fn=_cap, stdin=stdin, check=True)
    here, shell = __import__("json").loads(out.stdout)
    return here, shell


@pytest.mark.parametrize("argument", ["fifo", "/dev/zero", "/dev/stdin", "folder", "link"])
def test_a_filters_file_argument_is_refused_the_same_way_here_and_in_the_shell(tmp_path,
                                                                                argument):
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "folder").mkdir()
    (tmp_path / "link").symlink_to("/dev/zero")
    with open(EXAMPLES / "cube", "rb") as stdin:  # /dev/stdin here would be this file
        here, shell = both_ways(f"ugtrunc -t 0 {argument}", tmp_path, stdin=stdin)
    assert here == shell
    assert here[0] == "error" and "ugtrunc: cannot read" in here[1], here


def test_a_filter_run_here_keeps_the_output_cap_and_its_message(tmp_path):
    here, shell = both_ways("cat cube | ugtrunc -t 0.5", EXAMPLES, cap=200)
    assert here == shell
    assert here[0] == "error" and "printed more than 200 bytes" in here[1]


def test_a_filter_run_here_keeps_the_deadline_and_its_message(tmp_path):
    here, shell = both_ways("cat cube | ugtrunc -t 0.5 | ugstar -h 1", EXAMPLES,
                            timeout=1e-6)
    assert here == shell
    assert here[0] == "error" and "timed out after 1e-06 s" in here[1]


# --- every file a command reads, every number it takes (issue 24, findings 2 to 5) --------------
PNG = b"\x89PNG\r\n\x1a\n" + b"\x00" * 64 + b"\x00\x00\x00\x00IEND\xaeB`\x82"  # a whole frame
JOURNAL = "bump-record.journal"


def command(tmp: Path, module: str, *args: str, config: str | Path | None = None,
            timeout: float = TIME_LIMIT) -> tuple[int, str]:
    """(exit status, stderr) of ``python -m bump_blender.cli.<module> args`` in ``tmp``, with
    ``config`` as its bumprc (none by default), under the memory cap and a deadline."""
    env = dict(os.environ, XDG_CONFIG_HOME=str(tmp / "no-config"))
    env.pop("BUMP_CONFIG", None)
    if config is not None:
        env["BUMP_CONFIG"] = str(config)
    out = subprocess.run([sys.executable, "-m", f"bump_blender.cli.{module}", *args], cwd=tmp,
                         env=env, capture_output=True, text=True, timeout=timeout,
                         preexec_fn=_cap, stdin=subprocess.DEVNULL, check=False)
    return out.returncode, out.stderr


def one_line(status: int, err: str, *words: str) -> None:
    assert "Traceback" not in err, err[-3000:]
    assert status == 2, (status, err[-3000:])
    assert len(err.strip().splitlines()) == 1, err[-3000:]
    for word in words:
        assert word in err, err


ARGS = {"record": ("out", "--frames", "1-1"), "render": ("s.ug", "0", "1", "1", "-o", "out")}


@pytest.fixture
def frames_folder(tmp_path) -> Path:
    out = tmp_path / "out"
    out.mkdir()
    (out / "frame_0001.png").write_bytes(PNG)
    return tmp_path


@pytest.mark.parametrize("option", ["--record-wait", "--record-timeout"])
@pytest.mark.parametrize("value", ["nan", "inf", "1e300", "-1"])
def test_a_bad_record_wait_or_timeout_sends_and_journals_nothing(frames_folder, option, value):
    status, err = command(frames_folder, "record", "out", "--frames", "1-1", "--record",
                          "loop://", option, value, "--give-up", "5")
    one_line(status, err, option)
    assert not (frames_folder / "out" / JOURNAL).exists()  # the frame is not in doubt


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e300"])
@pytest.mark.parametrize("key", ["wait", "timeout"])
@pytest.mark.parametrize("module", ["record", "render"])
def test_a_bad_wait_or_timeout_in_the_bumprc_is_refused(frames_folder, value, key, module):
    rc = frames_folder / "bumprc.toml"
    rc.write_text(f"[record]\nurl = 'loop://'\n{key} = {value}\n")
    args = ARGS[module]
    status, err = command(frames_folder, module, *args, config=rc)
    one_line(status, err, f"[record] {key} must be")
    assert not (frames_folder / "out" / JOURNAL).exists()


def _bumprc(tmp: Path, kind: str) -> Path:
    path = tmp / "bumprc.toml"
    if kind == "latin-1":
        path.write_bytes(b"[record]\nsend = '\xff'\n")
    elif kind == "folder":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)
    elif kind == "deep":
        path.write_text("a = " + "[" * 100_000)
    elif kind == "huge":
        path.write_text("# " + "x" * (2 << 20) + "\n")
    else:
        path.symlink_to(kind)
    return path


@pytest.mark.parametrize("kind", ["latin-1", "folder", "/dev/zero", "fifo", "deep", "huge"])
@pytest.mark.parametrize("module", ["record", "render"])
def test_a_bumprc_that_is_not_one_is_a_one_line_message(tmp_path, kind, module):
    rc = _bumprc(tmp_path, kind)
    args = ARGS[module]
    status, err = command(tmp_path, module, *args, config=rc, timeout=20)
    one_line(status, err, str(rc))


def _damage(folder: Path, kind: str, what: str) -> None:
    """Write a damaged manifest or journal of ``kind`` into ``folder``."""
    path = folder / (JOURNAL if what == "journal" else "bump-render.json")
    import json as j
    good = {"settings": {"frame_start": 1, "number": 1, "format": "png"}, "frames": [1]}
    texts = {
        "deep": "[" * 100_000,
        "number": j.dumps({**good, "settings": {"frame_start": 1, "number": 10 ** 12}}),
        "settings-list": j.dumps({**good, "settings": [1]}),
        "frames-number": j.dumps({**good, "frames": 5}),
        "frame-digits": "# bump record journal\n" + "9" * 5000 + "\tf.png\t"
                        "2025-01-31T10:00:06.004+01:00\n",
        "not-utf8": "\udcff",
    }
    if kind == "folder":
        path.mkdir()
    elif kind == "/dev/zero":
        path.symlink_to("/dev/zero")
    elif kind == "not-utf8":
        path.write_bytes(b"\xff\xfe{")
    else:
        path.write_text(texts[kind])


@pytest.mark.parametrize("kind", ["deep", "number", "settings-list", "frames-number", "folder",
                                  "/dev/zero", "not-utf8"])
def test_a_damaged_manifest_asks_bump_record_for_a_re_render(frames_folder, kind):
    _damage(frames_folder / "out", kind, "manifest")
    status, err = command(frames_folder, "record", "out", "--record", "loop://", timeout=20)
    one_line(status, err, "bump-render.json is damaged", "re-render")


@pytest.mark.parametrize("kind", ["deep", "number", "settings-list", "frames-number", "folder",
                                  "/dev/zero", "not-utf8"])
def test_a_damaged_manifest_is_rendered_again_not_a_dead_folder(tmp_path, kind, capsys):
    from bump_blender.cli.frames import Manifest

    _damage(tmp_path, kind, "manifest")
    manifest = Manifest.resume(tmp_path, {"frame_start": 1, "number": 1, "format": "png"})
    assert manifest.frames == set()
    err = capsys.readouterr().err
    assert "is damaged" in err and "rendered again" in err and len(err.splitlines()) == 1


@pytest.mark.parametrize("kind", ["frame-digits", "folder", "/dev/zero"])
def test_a_damaged_journal_says_start_over_and_sends_nothing(frames_folder, kind):
    _damage(frames_folder / "out", kind, "journal")
    status, err = command(frames_folder, "record", "out", "--frames", "1-1", "--record",
                          "loop://", timeout=20)
    one_line(status, err, "is damaged", "start over")


@pytest.mark.parametrize("frames", ["0-999999999999", "1-" + "9" * 5000, "5-1", "-2000000-1"])
def test_a_frame_range_out_of_bounds_is_refused_before_anything(frames_folder, frames):
    status, err = command(frames_folder, "record", "out", f"--frames={frames}", "--record",
                          "loop://", timeout=20)
    one_line(status, err, "--frames")


# --- numbers out of range, before anything is made (issue 24, finding 7) -------------------------
@pytest.mark.parametrize("option", [
    ("--resolution", "99999999999999999999x1"), ("--resolution", "100000x100000"),
    ("--resolution", "20000x20000"), ("--samples", "-5"), ("--samples", "0"),
    ("--fps", "nan"), ("--fps", "1e39"), ("--frame-start", "99999999"),
    ("--workers", "100000"), ("--task-retries", "99999999"),
])
def test_a_bump_render_number_out_of_range_makes_nothing(tmp_path, option):
    (tmp_path / "s.ug").write_text(TRI + "i (tri);\n")
    status, err = command(tmp_path, "render", "s.ug", "0", "1", "2", "-o", "out", *option)
    one_line(status, err, option[0])
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("times", [("1e308", "1e308", "3"), ("0", "1e308", "3")])
def test_a_bump_run_whose_last_time_overflows_writes_no_frame(tmp_path, times):
    (tmp_path / "s.ug").write_text(TRI + "i o (tri);\n(move o 0 1 (linear -tx (0 0) (1 1)));\n")
    status, err = command(tmp_path, "bump", "s.ug", *times, "-p", "out")
    one_line(status, err, "not a finite number")
    assert not list(tmp_path.glob("out*"))


@pytest.mark.parametrize("argv", [
    ["ugstar", "-h", "1e308", "octa"], ["ugtrunc", "-t", "0.5", "big"],
    ["ugstar", "-h", "1", "big"],
])
def test_a_filter_on_huge_numbers_says_so_in_one_line(tmp_path, argv):
    (tmp_path / "octa").write_bytes((EXAMPLES / "octa").read_bytes())
    cube = (EXAMPLES / "cube").read_text()
    (tmp_path / "big").write_text(re.sub(r"(?<![\w.])1(?![\w.])", "1e308", cube))
    out = subprocess.run([sys.executable, "-m", f"bump_blender.filters.{argv[0]}", *argv[1:]],
                         cwd=tmp_path, capture_output=True, text=True, timeout=TIME_LIMIT,
                         check=False)
    assert out.returncode == 2 and "Warning" not in out.stderr, out.stderr[-3000:]
    assert out.stderr.strip().count("\n") == 0 and "overflow" in out.stderr


FLT_MAX = 3.4028234663852886e38


@pytest.mark.parametrize("name", ["time_initial", "time_increment", "fps", "scale"])
@pytest.mark.parametrize("value", [math.inf, FLT_MAX, 1e39, math.nan])
def test_import_options_refuse_times_past_flt_max_by_name(name, value):
    from bump_blender.core.plan.framemap import intended_double
    from bump_blender.core.plan.options import ImportOptions

    given = intended_double(value)  # what the operator does first (it raised OverflowError)
    with pytest.raises(ValueError, match=rf"\({name}\) must (be|lie)"):
        ImportOptions(**{name: given}).check((-1_048_574, 1_048_574))


@pytest.mark.parametrize("raw", [
    "[" * 200_000 + "]" * 200_000, '{"frame_start": ' + "9" * 4000 + "}",
    '{"frame_start": ' + "9" * 5000 + "}", '{"fps": 1e300}', '{"time_initial": 1e39}',
    '{"frame_count": -1}', '{"a": ' * 100 + "1" + "}" * 100, "x" * (2 << 20), '"text"',
])
def test_damaged_stored_options_say_re_import_in_one_short_line(raw):
    from bump_blender.core.errors import UfoError
    from bump_blender.core.plan.options import StoredImport

    with pytest.raises(UfoError) as caught:
        StoredImport.from_json(raw, "scene")
    message = str(caught.value)
    assert message.endswith("re-import the file") and "\n" not in message
    assert len(message) < 300


# --- an untrusted .blend's stored text stays inside its folder (issue 24, finding 8) -------------
@pytest.mark.parametrize("target", ["/etc/passwd", "../secret", "~/secret", "link",
                                    "inside/../../secret"])
def test_includes_confined_to_a_folder_refuse_everything_outside(tmp_path, target):
    from bump_blender.core.engine.compiled_scene import CompiledScene
    from bump_blender.core.errors import UfoError
    from bump_blender.core.ufo.parser import parse_text

    home = tmp_path / "home"
    home.mkdir()
    (tmp_path / "secret").write_text("SECRET-LINE:x:0:0\n")
    (home / "link").symlink_to(tmp_path / "secret")
    for text in (f"include {target};\n", f"def d;\n(meval include {target};)\nend;\ni (d);\n"):
        with pytest.raises(UfoError) as caught:
            scene = parse_text(text, str(home / "s.ug"), base_dir=home, within=str(home))
            CompiledScene(scene, within=str(home)).frame(0.0)
        assert "refused: the file is not trusted" in str(caught.value)
        assert "SECRET" not in str(caught.value)


def test_includes_confined_to_a_folder_still_find_it_and_the_shape_library(tmp_path):
    from bump_blender.core.ufo.parser import parse_text

    (tmp_path / "tri.ug").write_text("v a 0 0 0; v b 1 0 0; v c 0 1 0; f (a b c);\n")
    scene = parse_text("include tri.ug;\ninclude cube;\n", str(tmp_path / "s.ug"),
                       base_dir=tmp_path, within=str(tmp_path))
    assert len(scene.sources) == 3


@pytest.mark.parametrize("module", ["record", "render"])
def test_a_bumprc_under_a_file_is_no_such_file_not_a_traceback(tmp_path, module):
    (tmp_path / "afile").write_text("")
    status, err = command(tmp_path, module, *ARGS[module], config=tmp_path / "afile" / "x.toml")
    one_line(status, err, "no such config file")


def test_an_output_that_is_a_file_has_no_manifest_rather_than_a_damaged_one(tmp_path):
    (tmp_path / "out").write_text("")
    status, err = command(tmp_path, "record", "out", "--record", "loop://", timeout=20)
    one_line(status, err, "no run manifest")


@pytest.mark.parametrize("where", ["scene", "include"])
def test_a_fifo_nobody_writes_stops_at_read_timeout(tmp_path, where):
    os.mkfifo(tmp_path / "pipe.ug")
    scene = "pipe.ug" if where == "scene" else "s.ug"
    (tmp_path / "s.ug").write_text("include pipe.ug;\n")
    t0 = time.perf_counter()
    status, err = command(tmp_path, "bump", scene, "0", "1", "1", "-p", "out", "--limit",
                          "read_timeout=1", timeout=20)
    # (an include takes regular files only: a FIFO is never opened)
    one_line(status, err, "pipe.ug", "no bytes came within the deadline" if where == "scene"
             else "not found")
    assert time.perf_counter() - t0 < 15
