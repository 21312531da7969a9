"""Termination signals: in-process semantics of lasersim.signals, and real commands killed mid-run.

A killed ``lasersim episode --video`` or ``lasersim experiment`` must end with one line on
stderr and the exit status 128 + signal, leaving the previous output folder untouched and
no staging folder (``.DIR.*.partial``) behind.
"""

import ctypes
import os
import signal
import subprocess
import sys
import time

import pytest

from lasersim.cli import run_guarded
from lasersim.errors import ConfigError
from lasersim.json_lines import append_json_line
from lasersim.output_folder import staged_file, staged_output_folder
from lasersim.signals import Interrupted, deferred_signals, raise_if_interrupted, signals_as_exceptions


def _lost_signal(signum=signal.SIGTERM) -> None:
    """A signal whose Interrupted is swallowed, as C code running a Python callback (numba's compiler) drops it."""
    try:
        os.kill(os.getpid(), signum)
        time.sleep(5)  # the handler interrupts the sleep
    except Interrupted:
        pass


def test_a_signal_becomes_interrupted_with_the_shell_exit_code():
    for signum, code in ((signal.SIGTERM, 143), (signal.SIGHUP, 129), (signal.SIGINT, 130)):
        with signals_as_exceptions():
            with pytest.raises(Interrupted) as caught:
                os.kill(os.getpid(), signum)
                time.sleep(5)  # the handler interrupts the sleep
        assert caught.value.exit_code == code and caught.value.signum == signum
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # handlers restored


def test_a_signal_whose_exception_was_lost_publishes_nothing(tmp_path):
    out, log, single = tmp_path / "out", tmp_path / "log.jsonl", tmp_path / "one.txt"
    out.mkdir()
    (out / "a.txt").write_text("previous run")
    log.write_text('{"row": 1}\n')
    single.write_text("previous run")
    for publish in ("folder", "file", "log"):
        with pytest.raises(Interrupted) as caught, signals_as_exceptions():
            if publish == "folder":
                with staged_output_folder(out, ["a.txt"]) as staging:
                    (staging / "a.txt").write_text("new")
                    _lost_signal()
            elif publish == "file":
                with staged_file(single) as handle:
                    handle.write("new")
                    _lost_signal()
            else:
                _lost_signal()
                append_json_line(log, {"row": 2})
        assert caught.value.signum == signal.SIGTERM
    assert (out / "a.txt").read_text() == "previous run" and single.read_text() == "previous run"
    assert log.read_text() == '{"row": 1}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.jsonl", "one.txt", "out"]  # nothing staged left
    raise_if_interrupted()  # outside the block: nothing to raise
    with signals_as_exceptions():
        raise_if_interrupted()  # a block of its own: no signal yet


def test_a_command_whose_signal_was_lost_ends_with_the_signal_exit_status(capsys):
    def command():
        _lost_signal(signal.SIGHUP)
        return 0

    assert run_guarded("lasersim test", command) == 129
    assert capsys.readouterr().err.strip() == "lasersim test: interrupted by SIGHUP"


def test_a_signal_wrapped_by_ctypes_ends_with_the_signal_exit_status(capsys):
    """SIGTERM while ctypes converts an argument (as in the renderer's EGL calls) comes out as ArgumentError."""

    class Terminated:  # a ctypes argument type whose conversion receives SIGTERM
        @classmethod
        def from_param(cls, value):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)  # the handler interrupts the sleep
            return value

    absolute = ctypes.CDLL(None).abs  # the C library's abs (Linux: the process's own symbols)
    absolute.argtypes, absolute.restype = [Terminated], ctypes.c_int

    def command():
        absolute(-1)
        return 0

    with pytest.raises(ctypes.ArgumentError), signals_as_exceptions():  # what run_guarded has to recognise
        absolute(-1)
    assert run_guarded("lasersim test", command) == 143
    assert capsys.readouterr().err.strip() == "lasersim test: interrupted by SIGTERM"

    def failing():
        raise RuntimeError("a real error")

    with pytest.raises(RuntimeError, match="a real error"):  # without a signal, an error stays itself
        run_guarded("lasersim test", failing)


def test_an_error_after_a_signal_ends_with_the_signal_status_and_is_printed(capsys):
    """A genuine error (or a LasersimError) after a lost signal: the signal's status, the error's line kept."""
    for error, line in ((ValueError("a genuine bug"), "ValueError: a genuine bug (after the signal)"),
                        (ConfigError("--count must be positive"), "ConfigError: --count must be positive (after")):
        def command():
            _lost_signal()
            raise error

        assert run_guarded("lasersim test", command) == 143
        printed = capsys.readouterr().err.strip().splitlines()
        assert printed[0].startswith(f"lasersim test: {line}") and printed[1] == "lasersim test: interrupted by SIGTERM"


def test_a_signal_while_an_error_is_reported_ends_with_the_signal_status(capsys):
    class Reporting(ConfigError):  # its message is read as the error is reported: a first signal arrives then
        def __str__(self):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)  # the handler interrupts the sleep
            return "never printed"

    def command():
        raise Reporting()

    assert run_guarded("lasersim test", command) == 143
    assert capsys.readouterr().err.strip() == "lasersim test: interrupted by SIGTERM"


def test_deferred_signals_hold_the_signal_until_the_section_ends_and_later_ones_are_ignored():
    steps = []
    with signals_as_exceptions():
        with pytest.raises(Interrupted, match="SIGHUP"):
            with deferred_signals():
                os.kill(os.getpid(), signal.SIGHUP)
                steps.append("section finished")
        os.kill(os.getpid(), signal.SIGTERM)  # during clean-up: ignored
        steps.append("clean-up finished")
    assert steps == ["section finished", "clean-up finished"]


def test_an_interrupt_inside_a_staged_folder_leaves_the_old_folder(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "old.txt").write_text("previous run")
    with signals_as_exceptions(), pytest.raises(Interrupted):
        with staged_output_folder(out, {"old.txt", "new.txt"}) as staging:
            (staging / "new.txt").write_text("half")
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert [p.name for p in out.iterdir()] == ["old.txt"]


def _kill_mid_run(tmp_path, command, signum, started, previous):
    """Run ``lasersim COMMAND --out DIR`` over an older DIR holding ``previous``, send ``signum`` once ``started``."""
    out = tmp_path / "out"
    (out / previous).parent.mkdir(parents=True)
    (out / previous).write_text("previous run")
    process = subprocess.Popen(
        [sys.executable, "-m", "lasersim.cli", *command, "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")},
    )
    try:
        deadline = time.monotonic() + 300
        while not started(tmp_path):
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline, "the command never started its work"
            time.sleep(0.05)
        process.send_signal(signum)
        _, stderr = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 128 + signum, stderr
    assert "Traceback" not in stderr and len(stderr.strip().splitlines()) == 1, stderr
    assert signal.Signals(signum).name in stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no .out.*.partial or .old
    assert [str(p.relative_to(out)) for p in sorted(out.rglob("*")) if p.is_file()] == [previous]
    assert (out / previous).read_text() == "previous run"


def _staging(tmp_path):
    return [p for p in tmp_path.iterdir() if p.name.endswith(".partial")]


def test_sigterm_during_episode_video_leaves_the_previous_folder(tmp_path):
    def filming(path):  # the partial MP4 has frames in it
        return any(f.suffix == ".mp4" and f.stat().st_size > 0 for s in _staging(path) for f in s.iterdir())

    _kill_mid_run(tmp_path, ["episode", "--video", "--policy", "perpendicular"], signal.SIGTERM, filming, "metrics.json")


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_a_signal_during_experiment_leaves_the_previous_folder(tmp_path, signum):
    begun = []

    def running(path):  # staging folder made, tests under way for half a second
        if _staging(path) and not begun:
            begun.append(time.monotonic())
        return bool(begun) and time.monotonic() - begun[0] > 0.5

    _kill_mid_run(tmp_path, ["experiment", "all"], signum, running, "test2/results.json")
