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


COMMITTED = Path(__file__).resolve().parents[1] / "checkpoints"
"""The checkpoints committed with the project, found from the package (any working folder)."""
PRETRAINED_TEACHER = COMMITTED / "teacher_h1.pt"
"""The committed teacher (a gait clock of a fixed 0.8 s cycle)."""
CADENCE_TEACHER = COMMITTED / "teacher_h1_cadence.pt"
"""The committed teacher on a cadence clock (fewer, longer steps at each speed; docs/results.md)."""


def resolve_teacher(path: str | Path) -> str:
    """``path`` if it exists; a committed checkpoint if ``path`` names one relative to another folder (a student's
    meta records the path it was trained with); else ``path`` as given, for the loader to report."""
    p = Path(path)
    if not p.is_file() and (COMMITTED / p.name).is_file():
        return str(COMMITTED / p.name)
    return str(p)
