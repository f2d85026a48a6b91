"""A hostile-file generator for the structured files the commands read (issue 24, item 6): run
manifests, recorder journals, bumprc files and the import options a .blend keeps, each made
by hypothesis from a valid one by damage (cut short, bytes flipped, values swapped for
hostile ones: NaN, 10**4000, deep nesting, wrong types, non-UTF-8) or from nothing at all.
Every reader gives the file's meaning or its one-line damage message, never another
exception; what it gives is in range."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bump_blender.cli.run_manifest import MAX_FRAME, DamagedManifest, read_manifest
from bump_blender.core.errors import UfoError
from bump_blender.core.plan.options import ImportOptions, StoredImport
from bump_blender.record import ConfigError, Journal, JournalDamaged, load_config

HOSTILE_NUMBERS = [math.nan, math.inf, -math.inf, 1e300, -1e300, 10 ** 40, -(10 ** 40), 0,
                   -1, 2 ** 63, 1e-320, True, 3.5]
FUZZ = settings(max_examples=150, deadline=None, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])

scalars = st.one_of(st.none(), st.booleans(), st.sampled_from(HOSTILE_NUMBERS),
                    st.integers(), st.floats(), st.text(max_size=20))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)),
    max_leaves=20)


def deep(depth: int, opener: str) -> str:
    closer = {"[": "]", "{\"a\": ": "}"}[opener]
    return opener * depth + "1" + closer * depth


@st.composite
def damaged_bytes(draw, valid: bytes) -> bytes:
    """``valid`` cut, with bytes flipped or inserted, or hostile text in its place."""
    how = draw(st.sampled_from(["cut", "flip", "insert", "deep", "binary", "valid"]))
    if how == "cut":
        return valid[:draw(st.integers(0, len(valid)))]
    if how == "flip":
        data = bytearray(valid)
        for _ in range(draw(st.integers(1, 5))):
            data[draw(st.integers(0, len(data) - 1))] = draw(st.integers(0, 255))
        return bytes(data)
    if how == "insert":
        at = draw(st.integers(0, len(valid)))
        return valid[:at] + draw(st.binary(max_size=30)) + valid[at:]
    if how == "deep":
        return deep(draw(st.sampled_from([50, 1000, 100_000])),
                    draw(st.sampled_from(["[", "{\"a\": "]))).encode()
    if how == "binary":
        return draw(st.binary(max_size=200))
    return valid


# --- run manifests -------------------------------------------------------------------------------
GOOD_MANIFEST = {"settings": {"frame_start": 1, "number": 3, "format": "png", "scene": "x",
                              "resolution": [640, 480]}, "frames": [1, 2]}


@st.composite
def manifests(draw) -> bytes:
    if draw(st.booleans()):
        return draw(damaged_bytes(json.dumps(GOOD_MANIFEST).encode()))
    data = json.loads(json.dumps(GOOD_MANIFEST))
    where = draw(st.sampled_from(["frame_start", "number", "format", "settings", "frames",
                                  "frame", "top"]))
    value = draw(values)
    if where == "settings":
        data["settings"] = value
    elif where == "frames":
        data["frames"] = value
    elif where == "frame":
        data["frames"].append(value)
    elif where == "top":
        data = value
    else:
        data["settings"][where] = value
    return json.dumps(data, allow_nan=True).encode()


@FUZZ
@given(manifests())
def test_a_hostile_manifest_is_read_or_damaged(tmp_path, data):
    (tmp_path / "bump-render.json").write_bytes(data)
    try:
        got = read_manifest(tmp_path)
    except DamagedManifest as e:
        assert "\n" not in str(e) and "is damaged" in str(e) and len(str(e)) < 400
        return
    assert got is not None and isinstance(got.get("settings", {}), dict)
    assert all(isinstance(f, int) and abs(f) <= MAX_FRAME for f in got.get("frames", []))
    number = got.get("settings", {}).get("number", 0)
    assert isinstance(number, int) and 0 <= number <= 1_000_000


# --- journals ------------------------------------------------------------------------------------
GOOD_JOURNAL = (b"# bump record journal: frame, file, time confirmed\n"
                b"# sent\t1\tframe_0001.png\t2025-01-31T10:00:00.000+01:00\n"
                b"1\tframe_0001.png\t2025-01-31T10:00:06.004+01:00\n"
                b"# sent\t2\tframe_0002.png\t2025-01-31T10:00:07.000+01:00\n"
                b"# skipped\t3\tframe_0003.png\t2025-01-31T10:02:00.000+01:00\n")


@st.composite
def journals(draw) -> bytes:
    if draw(st.booleans()):
        return draw(damaged_bytes(GOOD_JOURNAL))
    frame = draw(st.one_of(st.integers(), st.sampled_from(["9" * 5000, "-0", "00", "1e3"])))
    kind = draw(st.sampled_from(["", "# sent\t", "# skipped\t"]))
    return GOOD_JOURNAL + f"{kind}{frame}\tf.png\t2025-01-31T10:00:06.004+01:00\n".encode()


@FUZZ
@given(journals())
def test_a_hostile_journal_is_read_or_says_start_over(tmp_path, data):
    path = tmp_path / "bump-record.journal"
    path.write_bytes(data)
    try:
        journal = Journal.read(path)
    except JournalDamaged as e:
        assert "\n" not in str(e) and "start over" in str(e) and len(str(e)) < 400
        return
    frames = journal.confirmed | journal.in_doubt | journal.skipped
    assert all(abs(f) <= MAX_FRAME for f in frames)
    assert not journal.confirmed & journal.in_doubt  # a frame is never both


# --- bumprc --------------------------------------------------------------------------------------
GOOD_RC = (b"[render]\nengine = \"cycles\"\nresolution = \"1280x720\"\nsamples = 64\n"
           b"[record]\nurl = \"loop://\"\nwait = 2\ntimeout = 20\nretries = 1\nbaud = 9600\n")
TOML_VALUES = ["nan", "inf", "-inf", "1e300", "-1", "0", "9" * 5000, "true", "\"x\"", "[1, 2]",
               "{a = 1}", "[" * 1000 + "]" * 1000, "1.5"]


@st.composite
def bumprcs(draw) -> bytes:
    if draw(st.booleans()):
        return draw(damaged_bytes(GOOD_RC))
    section = draw(st.sampled_from(["render", "record"]))
    key = draw(st.sampled_from(["engine", "resolution", "samples", "fps", "url", "wait",
                                "timeout", "retries", "baud", "send", "ack", "resume"]))
    return f"[{section}]\n{key} = {draw(st.sampled_from(TOML_VALUES))}\n".encode()


@FUZZ
@given(bumprcs())
def test_a_hostile_bumprc_is_read_or_one_line(tmp_path, data):
    path = tmp_path / "bumprc.toml"
    path.write_bytes(data)
    try:
        config = load_config(path)
    except ConfigError as e:
        assert "\n" not in str(e) and str(e).startswith(str(path)), str(e)
        return
    record = config["record"]
    for key in ("wait", "timeout"):
        if key in record:
            assert math.isfinite(record[key]) and 0 <= record[key] <= 1e7
    for key in ("baud", "retries"):
        if key in record:
            assert isinstance(record[key], int) and 0 <= record[key] <= 10_000_000


# --- the import options a .blend keeps -----------------------------------------------------------
GOOD_STORED = ImportOptions().stored(__import__("pathlib").Path("/tmp/x.ufo"))


@st.composite
def stored_options(draw) -> str:
    if draw(st.booleans()):
        return draw(damaged_bytes(GOOD_STORED.encode())).decode("latin-1")
    data = json.loads(GOOD_STORED)
    key = draw(st.sampled_from(sorted(data)))
    data[key] = draw(values)
    return json.dumps(data, allow_nan=True)


@FUZZ
@given(stored_options())
def test_hostile_stored_options_are_read_or_say_re_import(raw):
    try:
        stored = StoredImport.from_json(raw, "scene")
    except UfoError as e:
        assert "\n" not in str(e) and str(e).endswith("re-import the file") and len(str(e)) < 400
        return
    options = stored.options
    options.check((-1_048_574, 1_048_574))  # what came back is in range
    assert options.frame_map() is not None


def test_the_generators_make_damage_as_well_as_files_that_read():
    """The fuzz is worth its time only if both outcomes come up."""
    import tempfile
    from pathlib import Path

    outcomes = set()

    @settings(max_examples=200, deadline=None, database=None)
    @given(manifests())
    def probe(data):
        with tempfile.TemporaryDirectory() as tmp:
            (Path(tmp) / "bump-render.json").write_bytes(data)
            try:
                read_manifest(Path(tmp))
                outcomes.add("read")
            except DamagedManifest:
                outcomes.add("damaged")

    probe()
    assert outcomes == {"read", "damaged"}


@pytest.mark.parametrize("depth", [10, 1000, 100_000])
def test_deep_nesting_is_damage_everywhere(tmp_path, depth):
    text = deep(depth, "[")
    (tmp_path / "bump-render.json").write_text(text)
    with pytest.raises(DamagedManifest):
        read_manifest(tmp_path)
    with pytest.raises(UfoError, match="re-import"):
        StoredImport.from_json(text, "scene")
