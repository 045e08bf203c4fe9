"""Every command-line option of every command says what it does (``--help`` is the manual)."""

from __future__ import annotations

import argparse

import pytest

import gad.compare
import gad.evaluate
import gad.export
import gad.limp
import gad.play
import gad.plots
import gad.showcase
import gad.style_gap
import gad.train
from motionkit.cli import build_parser

PARSERS = {
    "motionkit": build_parser,
    "gad.train": lambda: gad.train.build_parser("student"),
    "gad.train teacher": lambda: gad.train.build_parser("teacher"),
    **{
        m.__name__: m.build_parser
        for m in (gad.compare, gad.evaluate, gad.export, gad.limp, gad.play, gad.plots, gad.showcase, gad.style_gap)
    },
}


def _undocumented(p: argparse.ArgumentParser, where: str) -> list[str]:
    out = []
    for a in p._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, sub in a.choices.items():
                out += _undocumented(sub, f"{where} {name}")
        elif not isinstance(a, argparse._HelpAction | argparse._VersionAction) and not (a.help or "").strip():
            out.append(f"{where}: {'/'.join(a.option_strings) or a.dest}")
    return out


@pytest.mark.parametrize("name", sorted(PARSERS))
def test_every_option_has_a_help_text(name):
    assert _undocumented(PARSERS[name](), name) == []


@pytest.mark.parametrize("name", sorted(PARSERS))
def test_every_command_has_a_version_option(name):
    assert any(isinstance(a, argparse._VersionAction) for a in PARSERS[name]()._actions)
