"""The progress line: drawn in place on a terminal, nothing on a pipe or a log."""

from __future__ import annotations

import io
import re
import sys

from motionkit.progress import NO_PROGRESS_ENV, Progress


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_draws_on_a_terminal_and_ends_its_line():
    out = _Terminal()
    with Progress(4, "evaluating", out, min_interval_s=0.0) as p:
        for _ in range(4):
            p.advance()
    text = out.getvalue()
    assert "\revaluating  1/4" in text and "\revaluating  4/4" in text
    assert text.endswith("\r\033[K")


def test_silent_on_a_pipe():
    out = io.StringIO()
    with Progress(3, "evaluating", out) as p:
        for _ in range(3):
            p.advance()
    assert out.getvalue() == "" and p.done == 3


def test_eta_is_shown_while_running_only():
    p = Progress(10, "x", io.StringIO())
    p.advance(5)
    assert "5/10" in p.line() and "ETA" in p.line()
    p.advance(5)
    assert "ETA" not in p.line()


def test_silenced_by_the_environment(monkeypatch):
    monkeypatch.setenv(NO_PROGRESS_ENV, "1")
    out = _Terminal()
    with Progress(3, "evaluating", out, min_interval_s=0.0) as p:
        p.advance(3)
    assert out.getvalue() == ""


def test_a_retarget_shows_its_frames_on_a_terminal(monkeypatch, tmp_path):
    """The retarget's per-frame loop draws its progress on a terminal."""
    from motionkit.retarget import retarget
    from motionkit.source.ingest import load_bvh
    from motionkit.source.synthetic import GaitConfig, write_gait_bvh

    m = load_bvh(write_gait_bvh(tmp_path / "walk.bvh", GaitConfig(speed=1.0, duration=1.0)))
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    monkeypatch.delenv(NO_PROGRESS_ENV, raising=False)
    retarget(m)
    assert re.search(r"\rretargeting \(mink\), frame  (\d+)/\1", term.getvalue()), term.getvalue()[-200:]
