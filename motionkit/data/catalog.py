"""Where datasets live: the datasets folder, a dataset found by id or id prefix, the list of them.

The folder is ``--root`` where a command takes one, else ``$MOTIONKIT_DATASETS``, else
``$MOTIONKIT_HOME/datasets``, else ``processed/datasets`` under the working folder.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

from motionkit.data.dataset_info import DatasetInfo
from motionkit.errors import DatasetError

ID_PATTERN = re.compile(r"^[0-9a-f]{16}$")
"""A dataset id: the first 16 hex digits of its manifest's SHA-256 (the folder name under the root)."""

DEFAULT_ROOT = Path("processed/datasets")
"""Where datasets go when neither ``$MOTIONKIT_DATASETS`` nor ``$MOTIONKIT_HOME`` is set (relative to the working folder)."""


def dataset_root(root: str | Path | None = None) -> Path:
    """The datasets folder: ``root`` if given, else ``$MOTIONKIT_DATASETS``, else ``$MOTIONKIT_HOME/datasets``,
    else :data:`DEFAULT_ROOT`."""
    if root is not None:
        return Path(root)
    if os.environ.get("MOTIONKIT_DATASETS"):
        return Path(os.environ["MOTIONKIT_DATASETS"])
    if os.environ.get("MOTIONKIT_HOME"):
        return Path(os.environ["MOTIONKIT_HOME"]) / "datasets"
    return DEFAULT_ROOT


def read_manifest(path: Path) -> dict:
    try:
        m = json.loads((path / "manifest.json").read_text())
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DatasetError(f"{path}: no readable manifest.json ({exc})") from None
    if not isinstance(m, dict):
        raise DatasetError(f"{path}: manifest.json is not a JSON object")
    return m


def resolve_dataset(ref: str | Path, root: str | Path | None = None) -> tuple[Path, str | None]:
    """(folder, id asked for) from a folder path, or an exact id or unique id prefix under ``root``.

    The id asked for is the folder name when the path's name is an id, else None (a custom ``--out``).
    """
    text = str(ref)
    p = Path(ref)
    if text and (p / "manifest.json").is_file():
        return p, (p.name if ID_PATTERN.match(p.name) else None)
    if not re.fullmatch(r"[0-9a-f]{1,16}", text):
        raise DatasetError(f"no dataset {text!r}: not a folder with manifest.json, and not a dataset id (hex digits)")
    r = dataset_root(root)
    cands = [d for d in sorted(r.iterdir()) if d.name.startswith(text) and ID_PATTERN.match(d.name)] if r.is_dir() else []
    cands = [d for d in cands if (d / "manifest.json").is_file()]
    if len(cands) == 1:
        return cands[0], text
    if not cands:
        raise DatasetError(f"no dataset {text!r} under {r}")
    raise DatasetError(f"dataset id prefix {text!r} is ambiguous: {[c.name for c in cands]}")


def list_datasets(root: str | Path | None = None) -> tuple[list[dict], list[tuple[str, str]]]:
    """(readable datasets, [(folder, problem)] of broken ones) under ``root`` (:func:`dataset_root`)."""
    r = dataset_root(root)
    out, broken = [], []
    for d in sorted(r.iterdir()) if r.is_dir() else []:
        if not d.is_dir() or d.name.startswith(".") or not (d / "manifest.json").exists():
            continue
        try:
            info = DatasetInfo.from_manifest(read_manifest(d), str(d / "manifest.json"))
        except DatasetError as exc:
            broken.append((str(d), str(exc)))
            continue
        n_inputs = len(read_manifest(d).get("inputs", []))
        out.append(
            {"id": info.dataset_id, "path": str(d), "styles": {k: v.clips for k, v in info.styles.items()}, "inputs": n_inputs}
        )
    return out, broken
