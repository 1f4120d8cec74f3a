"""Progress bars: drawn on a terminal, silent in pipes and with -q / MIMETIC_QUIET."""

from __future__ import annotations

import io
import os

import pytest

from mimetic.cli import build_parser, main
from mimetic.progress import QUIET_ENV, is_quiet, progress, set_quiet


def _drawn(monkeypatch: pytest.MonkeyPatch, quiet: bool) -> str:
    monkeypatch.delenv(QUIET_ENV, raising=False)
    if quiet:
        set_quiet()
    master, slave = os.openpty()
    os.set_blocking(master, False)
    with os.fdopen(slave, "w") as tty:
        for _ in progress(range(5), desc="folds-demo", unit="fold", file=tty, mininterval=0):
            pass
        tty.flush()
        try:
            data = os.read(master, 65536).decode("utf-8", "replace")
        except BlockingIOError:  # nothing written
            data = ""
    os.close(master)
    set_quiet(False)
    return data


def test_bar_drawn_on_a_terminal(monkeypatch: pytest.MonkeyPatch) -> None:
    assert "folds-demo" in _drawn(monkeypatch, quiet=False)


def test_quiet_silences_the_bar(monkeypatch: pytest.MonkeyPatch) -> None:
    assert _drawn(monkeypatch, quiet=True) == ""
    assert not is_quiet()


def test_no_bar_in_a_pipe(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(QUIET_ENV, raising=False)
    buf = io.StringIO()
    for _ in progress(range(5), desc="folds-demo", file=buf):
        pass
    assert buf.getvalue() == ""


def test_cli_quiet_flag_sets_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    """``mimetic -q`` silences the bars of the command and of its child processes."""
    monkeypatch.delenv(QUIET_ENV, raising=False)
    assert build_parser().parse_args(["-q", "check"]).quiet
    # a command that fails fast on its input still goes through the flag handling first
    assert main(["-q", "run", "no-such-scenario-xyz"]) == 2
    assert is_quiet()
    set_quiet(False)
