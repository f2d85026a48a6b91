"""Tests for the frame-record hook (the bump_blender/record package), against a simulated
recorder.

The recorder is tests/fixtures/recorder_sim.py, a separate process on a pseudo-terminal from
``os.openpty()``; the Recorder opens the pty's slave by its tty name, as it would open
/dev/ttyUSB0.  The simulator logs every command it receives, so its log is "the tape": the
tests compare it with the journal.  Killed-renderer runs use tests/fixtures/record_driver.py
in a subprocess.  No Blender is needed (attach_to_blender, in record_panel.py, is tested
with real bpy in tests/blender/test_record_attach.py).
"""

from __future__ import annotations

import argparse
import os
import select
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from bump_blender import record
from bump_blender.record import (
    ConfigError,
    Journal,
    Recorder,
    RecordError,
    add_record_arguments,
    confirmed_frames,
    first_unconfirmed,
    format_bytes,
    frames_in_doubt,
    journal_for,
    load_config,
    parse_bytes,
    recorder_from_args,
)

pytestmark = pytest.mark.skipif(not hasattr(os, "openpty"), reason="needs POSIX ptys")

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "fixtures"))
from simulators import Sim, Simulators  # noqa: E402

DRIVER = ROOT / "tests" / "fixtures" / "record_driver.py"
FAST = {"timeout": 0.2, "wait": 0}  # keep the suite fast


# --------------------------------------------------------------------------------------------
# The simulator


@pytest.fixture
def sim(tmp_path: Path) -> Iterator[Callable[..., Sim]]:
    """Start tests/fixtures/recorder_sim.py on a pty; stopped after the test."""
    sims = Simulators(tmp_path)
    yield sims.start
    sims.stop()


def frame_file(out: Path, frame: int) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"frame_{frame:04d}.png"
    path.write_bytes(b"frame %d\n" % frame)
    return path


class Driver:
    """record_driver.py in a subprocess, with its output read line by line as it comes."""

    def __init__(self, url: str, out: Path, first: int, last: int, *options: str) -> None:
        # unbuffered bytes and os.read: select() on a buffered text pipe misses lines that
        # readline() has already pulled into the buffer
        self.proc = subprocess.Popen([sys.executable, str(DRIVER), url, str(out), str(first),
                                      str(last), *options], stdout=subprocess.PIPE, bufsize=0,
                                     cwd=ROOT)
        self.lines: list[str] = []
        self._pending = b""

    def read_until(self, wanted: str, timeout: float = 10.0) -> list[str]:
        """Every line the driver printed so far, once it has printed ``wanted``."""
        assert self.proc.stdout is not None
        fd = self.proc.stdout.fileno()
        deadline = time.monotonic() + timeout
        while wanted not in self.lines:
            left = deadline - time.monotonic()
            ready, _, _ = select.select([fd], [], [], max(left, 0))
            assert ready, f"driver said {self.lines}, never {wanted!r}"
            chunk = os.read(fd, 4096)
            assert chunk, f"driver exited after {self.lines}, never said {wanted!r}"
            self._pending += chunk
            *done, self._pending = self._pending.split(b"\n")
            self.lines += [line.decode().strip() for line in done]
        return self.lines

    def kill(self) -> None:
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(5)


def rec_commands(frames: range) -> list[str]:
    return [f"REC {f}\n" for f in frames]


# --------------------------------------------------------------------------------------------
# Exactly once


def test_every_frame_confirmed_exactly_once(sim, tmp_path):
    s = sim()
    out = tmp_path / "out"
    with Recorder(s.tty, send=b"REC {frame}\n", ack=b"OK\n", **FAST) as recorder:
        assert [recorder.record(f, frame_file(out, f)) for f in range(10)] == [True] * 10
        # a second pass over the same frames (a resumed run) sends nothing
        assert [recorder.record(f, out / f"frame_{f:04d}.png") for f in range(10)] == [False] * 10
    journal = out / "bump-record.journal"
    assert journal == journal_for(out) == journal_for(out / "frame_0000.png")
    assert confirmed_frames(journal) == set(range(10))
    assert frames_in_doubt(journal) == set()
    time.sleep(0.1)  # anything stray would have reached the simulator by now
    assert s.commands() == s.recorded() == rec_commands(range(10))
    lines = [ln for ln in journal.read_text().splitlines() if not ln.startswith("#")]
    assert [ln.split("\t")[:2] for ln in lines] == [[str(f), f"frame_{f:04d}.png"]
                                                   for f in range(10)]


def test_default_is_the_vas_iv_command_and_a_wait(sim, tmp_path):
    s = sim("--then", "silent")  # a VAS-IV records and says nothing
    recorder = Recorder(s.tty, wait=0.15)
    assert (recorder.send, recorder.ack, recorder.baud) == (b"'\n", None, 9600)
    start = time.monotonic()
    assert recorder.record(7, frame_file(tmp_path, 7))
    assert time.monotonic() - start >= 0.15
    recorder.wait = 0
    assert recorder.record(8, frame_file(tmp_path, 8))
    recorder.close()
    s.wait_for_entries(2)
    assert s.recorded() == ["'\n", "'\n"]
    assert confirmed_frames(journal_for(tmp_path)) == {7, 8}


# --------------------------------------------------------------------------------------------
# Killed renderer: rerun resumes at the first unconfirmed frame


def test_kill_while_rendering_then_resume(sim, tmp_path):
    s = sim()
    out = tmp_path / "out"
    first = Driver(s.tty, out, 0, 9, "--slow-frame", "4")
    first.read_until("rendering 4")  # frames 0-3 are recorded; frame 4 is being rendered
    first.kill()
    assert confirmed_frames(journal_for(out)) == {0, 1, 2, 3}
    assert frames_in_doubt(journal_for(out)) == set()

    second = Driver(s.tty, out, 0, 9)
    lines = second.read_until("done")
    assert second.proc.wait(5) == 0
    assert lines[0] == "resume 4"
    assert [ln for ln in lines if ln.startswith("skipped")] == [f"skipped {f}" for f in range(4)]
    assert s.commands() == s.recorded() == rec_commands(range(10))  # none lost, none twice
    assert confirmed_frames(journal_for(out)) == set(range(10))


def test_kill_while_recorder_busy_then_resume(sim, tmp_path):
    # The recorder takes frame 3's command and never answers; the renderer is killed while
    # waiting.  Frame 3 is not on the tape, so the rerun must record it, and only it, again.
    s = sim("--plan", "ack,ack,ack,stall")
    out = tmp_path / "out"
    first = Driver(s.tty, out, 0, 9, "--timeout", "30")
    s.wait_for_entries(4)
    first.read_until("recording 3")
    first.kill()
    journal = journal_for(out)
    assert confirmed_frames(journal) == {0, 1, 2}
    assert frames_in_doubt(journal) == {3}  # sent, never confirmed
    assert first_unconfirmed(range(10), confirmed_frames(journal)) == 3

    second = Driver(s.tty, out, 0, 9)
    lines = second.read_until("done")
    assert second.proc.wait(5) == 0
    assert lines[0] == "resume 3"
    assert s.commands() == rec_commands(range(4)) + rec_commands(range(3, 10))
    assert s.recorded() == rec_commands(range(10))  # every frame on the tape exactly once
    assert confirmed_frames(journal) == set(range(10))
    assert frames_in_doubt(journal) == set()


@pytest.mark.parametrize("resume", ["resend", "skip"])
def test_kill_during_acknowledgement_then_resume(sim, tmp_path, resume):
    # The recorder records frame 3 but its answer is late; the renderer is killed while it
    # waits.  The journal has frame 3 in doubt: "resend" records it again (the tape holds it
    # twice, the one frame that can be), "skip" takes it as recorded (once on this tape).
    s = sim("--plan", "ack,ack,ack,silent")
    out = tmp_path / "out"
    first = Driver(s.tty, out, 0, 9, "--timeout", "30")
    s.wait_for_entries(4)
    first.read_until("recording 3")
    first.kill()
    journal = journal_for(out)
    assert confirmed_frames(journal) == {0, 1, 2} and frames_in_doubt(journal) == {3}
    assert s.recorded() == rec_commands(range(4))  # frame 3 is on the tape already

    second = Driver(s.tty, out, 0, 9, "--resume", resume)
    lines = second.read_until("done")
    assert second.proc.wait(5) == 0
    if resume == "resend":
        assert "recorded 3" in lines
        assert s.recorded() == rec_commands(range(4)) + rec_commands(range(3, 10))
    else:
        assert "skipped 3" in lines
        assert s.recorded() == rec_commands(range(10))  # every frame exactly once
    assert frames_in_doubt(journal) == set()
    assert Journal.read(journal).skipped == ({3} if resume == "skip" else set())

    third = Driver(s.tty, out, 0, 9, "--resume", "resend")  # all done: nothing is sent
    third.read_until("done")
    assert third.proc.wait(5) == 0
    assert len(s.commands()) == (11 if resume == "resend" else 10)


@pytest.mark.parametrize("resume", ["resend", "skip"])
def test_resume_says_what_it_does_with_the_frame_in_doubt(sim, tmp_path, resume):
    s = sim()
    journal = Journal(tmp_path / "bump-record.journal")
    journal.mark_sent(5, "frame_0005.png")
    said: list[str] = []
    with Recorder(s.tty, send=b"REC {frame}\n", ack=b"OK\n", resume=resume, report=said.append,
                  **FAST) as recorder:
        assert recorder.record(5, frame_file(tmp_path, 5)) is (resume == "resend")
        assert recorder.record(5, frame_file(tmp_path, 5)) is False  # done either way
    (message,) = said
    assert message.startswith("frame 5: its record command was sent but never confirmed")
    assert ("sending it again" if resume == "resend" else "not sent again") in message
    assert 5 in recorder.confirmed(tmp_path)  # confirmed, or skipped: not sent on a resume
    time.sleep(0.1)
    assert s.commands() == (["REC 5\n"] if resume == "resend" else [])
    with pytest.raises(ValueError, match="resume must be one of resend, skip"):
        Recorder(s.tty, resume="twice", do_not_open=True)


# --------------------------------------------------------------------------------------------
# Faults, each with its message


def test_wrong_answer(sim, tmp_path):
    s = sim("--plan", "ack,wrong")
    recorder = Recorder(s.tty, send=b"REC {frame}\n", ack=b"OK\n", **FAST)
    assert recorder.record(1, frame_file(tmp_path, 1))
    with pytest.raises(RecordError) as info:
        recorder.record(2, frame_file(tmp_path, 2))
    err = info.value
    assert (err.reason, err.frame, err.received) == ("wrong-answer", 2, b"ERR tape end\n")
    assert str(err) == (f"frame 2: the recorder on {s.tty!r} answered b'ERR tape end\\n' "
                        f"instead of b'OK\\n'")
    assert recorder.error is err
    assert confirmed_frames(journal_for(tmp_path)) == {1}
    assert frames_in_doubt(journal_for(tmp_path)) == {2}
    recorder.close()


def test_stall_times_out_after_retries(sim, tmp_path):
    s = sim("--then", "stall")
    recorder = Recorder(s.tty, send=b"REC {frame}\n", ack=b"OK\n", retries=2, **FAST)
    start = time.monotonic()
    with pytest.raises(RecordError) as info:
        recorder.record(5, frame_file(tmp_path, 5))
    elapsed = time.monotonic() - start
    err = info.value
    assert (err.reason, err.frame) == ("timeout", 5)
    assert str(err) == (f"frame 5: the recorder on {s.tty!r} timed out after 3 attempts: no "
                        f"acknowledgement within 0.2 s (sent b'REC 5\\n', waiting for "
                        f"b'OK\\n', received nothing)")
    assert 0.6 <= elapsed < 2.0
    s.wait_for_entries(3)
    assert s.commands() == ["REC 5\n"] * 3 and s.recorded() == []
    assert confirmed_frames(journal_for(tmp_path)) == set()
    recorder.close()


def test_stall_then_ack_on_retry(sim, tmp_path):
    s = sim("--plan", "stall")
    with Recorder(s.tty, ack=b"OK\n", retries=1, **FAST) as recorder:
        assert recorder.record(0, frame_file(tmp_path, 0))
    assert confirmed_frames(journal_for(tmp_path)) == {0}
    assert s.commands() == ["'\n", "'\n"] and s.recorded() == ["'\n"]


def test_partial_answer_is_quoted_on_timeout(sim, tmp_path):
    s = sim("--ack", "O")  # the recorder answers only part of the acknowledgement
    recorder = Recorder(s.tty, ack=b"OK\n", **FAST)
    with pytest.raises(RecordError, match=r"timed out after 1 attempt: .*received only b'O'"):
        recorder.record(0, frame_file(tmp_path, 0))
    recorder.close()


def test_port_closed_while_waiting(sim, tmp_path):
    s = sim("--plan", "close")
    recorder = Recorder(s.tty, ack=b"OK\n", timeout=5, wait=0)
    with pytest.raises(RecordError) as info:
        recorder.record(3, frame_file(tmp_path, 3))
    err = info.value
    assert (err.reason, err.frame) == ("vanished", 3)
    assert str(err).startswith(f"frame 3: the recorder port {s.tty!r} vanished while "
                               f"waiting for the acknowledgement: ")
    assert not recorder.is_open
    with pytest.raises(RecordError, match=r"frame 4: .* is not open"):
        recorder.record(4, frame_file(tmp_path, 4))


def test_port_vanished_before_sending(sim, tmp_path):
    s = sim("--plan", "ackclose")  # answers frame 0, then the port goes away
    recorder = Recorder(s.tty, ack=b"OK\n", **FAST)
    assert recorder.record(0, frame_file(tmp_path, 0))
    s.proc.wait(5)
    with pytest.raises(RecordError) as info:
        recorder.record(1, frame_file(tmp_path, 1))
    assert info.value.reason == "vanished"
    assert str(info.value).startswith(f"frame 1: the recorder port {s.tty!r} vanished while "
                                      f"sending the record command: [Errno 5] ")
    assert confirmed_frames(journal_for(tmp_path)) == {0}


def test_port_does_not_exist():
    with pytest.raises(RecordError) as info:
        Recorder("/dev/ttyBUMP-does-not-exist")
    assert info.value.reason == "open"
    assert "cannot open the recorder port '/dev/ttyBUMP-does-not-exist'" in str(info.value)
    assert "No such file or directory" in str(info.value)
    with pytest.raises(RecordError, match=r"cannot open .*'nonsense://x'"):
        Recorder("nonsense://x")


def test_pyserial_url(tmp_path):
    # loop:// echoes what is sent, so the command is its own acknowledgement
    with Recorder("loop://", ack=b"'\n", **FAST) as recorder:
        assert recorder.record(0, frame_file(tmp_path, 0))
    assert confirmed_frames(journal_for(tmp_path)) == {0}


def test_settings_are_checked():
    for bad in ({"send": b""}, {"timeout": 0}, {"wait": -1}, {"retries": -1}):
        with pytest.raises(ValueError):
            Recorder("loop://", do_not_open=True, **bad)
    assert Recorder("loop://", ack=b"", do_not_open=True).ack is None


# --------------------------------------------------------------------------------------------
# Journal


def test_journal_ignores_torn_lines(tmp_path):
    path = tmp_path / "bump-record.journal"
    path.write_text("# bump record journal\n"
                    "0\tframe_0000.png\t2025-01-31T10:00:06.004+01:00\n"
                    "# sent\t1\tframe_0001.png\t2025-01-31T10:00:07.000+01:00\n"
                    "1\tframe_0001.png\t2025-01-31T10:00:13.000+01:00\n"
                    "garbage\n"
                    "12\tframe_0012.png\t2025-01-31T10:0")  # torn by a power cut
    assert confirmed_frames(path) == {0, 1}
    journal = Journal.read(path)
    journal.mark_sent(2, "frame_0002.png")
    journal.mark_confirmed(2, "frame_0002.png")
    assert confirmed_frames(path) == {0, 1, 2}  # the fragment did not swallow our line
    tail = path.read_text().splitlines()[-3:]
    assert tail[0] == "12\tframe_0012.png\t2025-01-31T10:0"  # left alone, still ignored
    assert tail[1].startswith("# sent\t2\t") and tail[2].startswith("2\tframe_0002.png\t")
    assert first_unconfirmed([0, 1, 2, 3, 4], {0, 1, 2}) == 3
    assert first_unconfirmed([0, 1], {0, 1}) is None
    assert confirmed_frames(tmp_path / "missing.journal") == set()


def test_negative_frames_and_odd_names(tmp_path):
    journal = Journal.read(tmp_path / "j")
    journal.mark_confirmed(-3, "a\tb\nc.png")
    assert confirmed_frames(tmp_path / "j") == {-3}


# --------------------------------------------------------------------------------------------
# Bytes, config, command line


@pytest.mark.parametrize(("text", "data"), [
    ("\\'\\n", b"'\n"), ("'\\n", b"'\n"), ("OK\\r\\n", b"OK\r\n"), ("\\x1bR", b"\x1bR"),
    ("\\e", b"\x1b"), ("a\\\\b", b"a\\b"), ("é", "é".encode()), ("", b""),
])
def test_parse_bytes(text, data):
    assert parse_bytes(text) == data


@pytest.mark.parametrize("text", ["\\", "\\q", "\\x4", "\\xzz"])
def test_parse_bytes_rejects(text):
    with pytest.raises(ValueError):
        parse_bytes(text)


def test_parse_bytes_passes_bytes_through():
    assert parse_bytes(b"\\n") == b"\\n"  # already bytes (from load_config): left alone


def test_recorder_confirmed(tmp_path):
    journal = tmp_path / "out" / "bump-record.journal"
    with Recorder("loop://", ack=b"'\n", journal=journal, **FAST) as recorder:
        assert recorder.confirmed() == set()
        recorder.record(4, frame_file(tmp_path / "out", 4))
        assert recorder.confirmed() == {4} == recorder.confirmed(tmp_path / "out")
    assert Recorder("loop://", do_not_open=True).confirmed(tmp_path / "out") == {4}


def test_format_bytes():
    assert format_bytes(b"'\n") == "'\\n"
    assert parse_bytes(format_bytes(b"\x00\x1b\xffOK\r\n\\")) == b"\x00\x1b\xffOK\r\n\\"


def test_load_config(tmp_path, monkeypatch):
    rc = tmp_path / "bumprc.toml"
    rc.write_text('[render]\nengine = "cycles"\nresolution = "640x480"\nsamples = 16\nfps = 24\n'
                  '[record]\nurl = "/dev/ttyUSB0"\nsend = "\\\\\'\\\\n"\nack = "OK\\\\r\\\\n"\n'
                  'wait = 2\ntimeout = 1.5\nretries = 1\n')
    monkeypatch.setenv("BUMP_CONFIG", str(rc))
    assert record.config_path() == rc
    assert load_config() == {
        "render": {"engine": "cycles", "resolution": "640x480", "samples": 16, "fps": 24},
        "record": {"url": "/dev/ttyUSB0", "send": b"'\n", "ack": b"OK\r\n", "wait": 2,
                   "timeout": 1.5, "retries": 1},
    }


def test_config_default_location(tmp_path, monkeypatch):
    monkeypatch.delenv("BUMP_CONFIG", raising=False)
    monkeypatch.delenv("XDG_CONFIG_HOME", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    assert record.config_path() == tmp_path / ".config" / "bump" / "bumprc.toml"
    assert load_config() == {"render": {}, "record": {}}  # no file: no defaults
    (tmp_path / ".config" / "bump").mkdir(parents=True)
    record.config_path().write_text("[record]\nwait = 6\n")
    assert load_config()["record"] == {"wait": 6}


@pytest.mark.parametrize(("text", "message"), [
    ("[record]\nbaud = \n", "Invalid value"),
    ("[recorder]\n", "unknown section [recorder]"),
    ("[record]\nwiat = 6\n", "unknown key 'wiat' in [record]"),
    ("[record]\nretries = true\n", "retries must be an integer, not True"),
    ('[record]\nbaud = "fast"\n', "baud must be an integer, not 'fast'"),
    ("[record]\ntimeout = 0\n", "timeout must be more than 0 and at most 1e.07 seconds, not 0"),
    ('[record]\nsend = "\\\\q"\n', "unknown escape"),
    ('[render]\nengine = "povray"\n', "engine must be one of eevee, cycles, workbench"),
    ('[render]\nresolution = "big"\n', "resolution must look like 1920x1080"),
])
def test_config_errors(tmp_path, text, message):
    rc = tmp_path / "bumprc.toml"
    rc.write_text(text)
    with pytest.raises(ConfigError, match=f"^{rc}: .*" + message.replace("[", r"\[")
                       .replace("]", r"\]")):
        load_config(rc)


def test_config_named_but_missing(tmp_path):
    with pytest.raises(ConfigError, match="no such config file"):
        load_config(tmp_path / "nope.toml")


def test_command_line_overrides_config():
    config = {"url": "/dev/ttyUSB0", "ack": b"OK\n", "timeout": 5.0, "retries": 2}
    parser = argparse.ArgumentParser()
    add_record_arguments(parser, config)
    args = parser.parse_args([])
    assert (args.record_url, args.record_ack, args.record_timeout, args.record_retries,
            args.record_send, args.record_wait, args.record_baud) == (
        "/dev/ttyUSB0", b"OK\n", 5.0, 2, b"'\n", 6.0, 9600)
    args = parser.parse_args(["--record", "loop://", "--record-send", "\\'\\n",
                              "--record-ack", "'\\n", "--record-timeout", "0.2"])
    assert (args.record_url, args.record_send, args.record_ack, args.record_timeout) == (
        "loop://", b"'\n", b"'\n", 0.2)
    with recorder_from_args(args) as recorder:
        assert (recorder.url, recorder.retries) == ("loop://", 2)
    assert recorder_from_args(parser.parse_args(["--no-record"])) is None
    with pytest.raises(SystemExit):
        parser.parse_args(["--record-send", "\\q"])
