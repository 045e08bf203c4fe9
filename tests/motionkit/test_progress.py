"""The progress line: drawn in place on a terminal, nothing on a pipe or a log."""

from __future__ import annotations

import io

from motionkit.progress import Progress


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
