"""gad.evaluate's command line: a bad checkpoint is one line on stderr and exit code 2, before any evaluation."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest
import torch

from gad.checkpoint import PRETRAINED_TEACHER
from gad.evaluate import main

TEACHER = PRETRAINED_TEACHER


def _bad(kind: str, tmp_path: Path) -> Path:
    p = tmp_path / "bad.pt"
    if kind == "text":
        p.write_text("not a checkpoint\n")
    elif kind == "empty":
        p.write_bytes(b"")
    elif kind == "list":
        torch.save([1, 2, 3], p)
    elif kind == "meta-not-a-dict":
        torch.save({"model": {}, "meta": [1]}, p)
    elif kind == "object":  # refused by the weights-only unpickler
        torch.save({"model": {}, "meta": {}, "args": argparse.Namespace(a=1)}, p)
    elif kind == "directory":
        p.mkdir()
    return p  # "missing": never written


@pytest.mark.parametrize("kind", ["missing", "directory", "text", "empty", "list", "meta-not-a-dict", "object"])
def test_bad_checkpoint_is_one_line_and_exit_code_2(kind, tmp_path, capsys):
    bad = _bad(kind, tmp_path)
    assert main([str(TEACHER), str(bad), "--episodes", "1", "--json", str(tmp_path / "r.json")]) == 2
    out, err = capsys.readouterr()
    assert err.startswith(f"error: {bad}") and len(err.strip().splitlines()) == 1
    assert out == "" and not (tmp_path / "r.json").exists()  # nothing evaluated: every checkpoint is read first


def test_checkpoint_loader_raises_checkpoint_error_for_foreign_files(tmp_path):
    from gad.checkpoint import load_checkpoint
    from gad.errors import CheckpointError

    for kind in ("missing", "text", "empty", "list", "meta-not-a-dict", "object"):
        (tmp_path / kind).mkdir()
        with pytest.raises(CheckpointError):
            load_checkpoint(_bad(kind, tmp_path / kind))
