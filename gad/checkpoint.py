"""Loading checkpoints safely: ``torch.load(weights_only=True)`` (tensors and plain values only).

Checkpoints are written by :meth:`gad.rl.runner.OnPolicyRunner.save` with tensors, numbers, strings,
lists and dicts only, so they load without unpickling arbitrary objects.
"""

from __future__ import annotations

import pickle
import zipfile
from pathlib import Path

from gad.errors import CheckpointError


def load_checkpoint(path: str | Path) -> dict:
    """The checkpoint dict at ``path``; :class:`CheckpointError` with the reason otherwise."""
    p = Path(path)
    if not p.is_file():
        raise CheckpointError(f"{p}: no such checkpoint")
    if not zipfile.is_zipfile(p):
        raise CheckpointError(f"{p}: not a readable gad checkpoint (not a PyTorch zip archive)")
    try:
        import torch  # heavy: only when a checkpoint is read (keeps the commands' --help fast)

        ck = torch.load(p, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:
        raise CheckpointError(
            f"{p}: not a readable gad checkpoint (it holds objects other than tensors and plain values)"
        ) from None
    except Exception as e:  # torch raises several types for truncated, foreign or unsafe files
        raise CheckpointError(
            f"{p}: not a readable gad checkpoint ({type(e).__name__}: {(str(e).splitlines() or [''])[0][:200]})"
        ) from None
    if not isinstance(ck, dict) or "model" not in ck or "meta" not in ck:
        raise CheckpointError(f"{p}: not a gad checkpoint (no model/meta entries)")
    if not isinstance(ck["model"], dict) or not isinstance(ck["meta"], dict):
        raise CheckpointError(f"{p}: not a gad checkpoint (model and meta are not dicts)")
    return ck


def checkpoint_kind(ck: dict) -> str:
    """``teacher`` or ``student``."""
    kind = ck["meta"].get("kind", "teacher")
    if kind not in ("teacher", "student"):
        raise CheckpointError(f"unknown checkpoint kind {kind!r}")
    return kind


PRETRAINED_TEACHER = Path(__file__).resolve().parents[1] / "checkpoints" / "teacher_h1.pt"
"""The teacher checkpoint committed with the project, found from the package (any working folder)."""


def resolve_teacher(path: str | Path) -> str:
    """``path`` if it exists; the committed teacher if ``path`` names it relative to another folder (a student's
    meta records the path it was trained with); else ``path`` as given, for the loader to report."""
    p = Path(path)
    if not p.is_file() and p.name == PRETRAINED_TEACHER.name and PRETRAINED_TEACHER.is_file():
        return str(PRETRAINED_TEACHER)
    return str(p)
