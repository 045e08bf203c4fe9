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


def test_a_batch_retarget_shows_each_takes_frames_on_a_terminal(monkeypatch, tmp_path):
    """The retarget itself prints nothing (its ``on_frame`` hook counts every IK frame); the batch job, at the
    file edge, draws the frames of the take it is on."""
    from motionkit.retarget import retarget
    from motionkit.retarget.batch import Job, RetargetOptions, run_job
    from motionkit.source.ingest import load_bvh
    from motionkit.source.synthetic import GaitConfig, write_gait_bvh

    src = write_gait_bvh(tmp_path / "walk.bvh", GaitConfig(speed=1.0, duration=1.0))
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    monkeypatch.delenv(NO_PROGRESS_ENV, raising=False)
    seen: list[tuple[int, int]] = []
    retarget(load_bvh(src), on_frame=lambda i, n: seen.append((i, n)))
    assert term.getvalue() == "" and seen and seen[-1][0] == seen[-1][1] == len(seen)
    result = run_job(Job(str(src), str(tmp_path / "walk.npz"), "k", RetargetOptions()))
    assert result.ok, result.error
    assert re.search(r"\rretargeting walk\.bvh, frame  \d+/\d+", term.getvalue()), term.getvalue()[-200:]
