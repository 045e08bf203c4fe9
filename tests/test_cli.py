"""Command-line conventions shared by motionkit and gad: ``--version``."""

from __future__ import annotations

import subprocess
import sys
from importlib.metadata import version

import pytest


def test_motionkit_version(capsys):
    from motionkit.cli import main

    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"motionkit {version('motionkit')}"


@pytest.mark.parametrize("module", ["gad.train", "gad.evaluate", "gad.export", "gad.play", "gad.showcase"])
def test_gad_commands_print_their_version(module, capsys):
    import importlib

    with pytest.raises(SystemExit) as e:
        importlib.import_module(module).main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"gad {version('motionkit')}"


def test_gad_train_teacher_version():
    r = subprocess.run([sys.executable, "-m", "gad.train", "teacher", "--version"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == f"gad {version('motionkit')}"


def test_version_falls_back_to_the_source_trees_version(monkeypatch):
    from importlib import metadata

    import motionkit
    from gad.argtypes import version as gad_version
    from motionkit.cli._common import version as motionkit_version

    def missing(name):
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(metadata, "version", missing)
    monkeypatch.setattr(motionkit, "__version__", "9.9.9")
    assert gad_version() == "9.9.9" and motionkit_version() == "9.9.9"
