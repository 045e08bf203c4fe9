"""BVH reader: text -> skeleton + per-frame channels.

This is the only module that knows about BVH units (centimetres, CMU units) and
the Y-up convention; everything it returns is SI, Z-up, quaternions wxyz.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from motionkit.errors import BvhError

_ROT = {"Xrotation": "X", "Yrotation": "Y", "Zrotation": "Z"}
_POS = {"Xposition": 0, "Yposition": 1, "Zposition": 2}

# Y-up (BVH) to Z-up (motionkit): x' = z, y' = x, z' = y. A proper rotation (det = +1):
# BVH forward (+Z for LaFAN1 and most exporters) becomes +X, BVH up (+Y) becomes +Z.
Y_UP_TO_Z_UP = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
UP_AXES = {"y": Y_UP_TO_Z_UP, "z": np.eye(3)}


@dataclass(frozen=True)
class BvhJoint:
    """One joint of a BVH hierarchy, as written in the file (file units)."""

    name: str
    parent: int  # index of the parent joint, -1 for the root
    offset: tuple[float, float, float]  # OFFSET in file units
    channels: tuple[str, ...]  # e.g. ("Xposition", ..., "Zrotation", ...)
    end_site: tuple[float, float, float] | None  # End Site OFFSET, if any


@dataclass(frozen=True)
class BvhData:
    """Raw content of a BVH file. ``values`` is (T, C) in file units and degrees."""

    path: str
    joints: tuple[BvhJoint, ...]
    frame_time: float
    values: NDArray[np.float64]  # (T, C)

    @property
    def num_frames(self) -> int:
        return int(self.values.shape[0])


def _tokens(text: str) -> list[tuple[str, int]]:
    out: list[tuple[str, int]] = []
    for lineno, line in enumerate(text.split("\n"), start=1):
        for tok in line.replace("{", " { ").replace("}", " } ").split():
            out.append((tok, lineno))
    return out


def parse_bvh_text(text: str, path: str = "<string>") -> BvhData:
    """Parse BVH text. Raises BvhError naming the file and line of any problem."""
    if not text.strip():
        raise BvhError(path, None, "file is empty")
    m = re.search(r"^\s*MOTION\s*$", text, flags=re.MULTILINE)
    if m is None:
        raise BvhError(path, None, "no MOTION section (truncated file?)")
    header, motion = text[: m.start()], text[m.end() :]
    header_lines = header.count("\n")
    joints = _parse_hierarchy(header, path)
    motion_first_line = header_lines + 2  # 1-based line after "MOTION"
    frame_time, values = _parse_motion(motion, path, motion_first_line, sum(len(j.channels) for j in joints))
    return BvhData(path=path, joints=tuple(joints), frame_time=frame_time, values=values)


def read_bvh(path: str | Path) -> BvhData:
    """Read and parse a BVH file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8", errors="strict")
    except UnicodeDecodeError as exc:
        raise BvhError(str(p), None, f"not a text file ({exc.reason})") from None
    except OSError as exc:
        raise BvhError(str(p), None, f"cannot read: {exc.strerror}") from None
    return parse_bvh_text(text, str(p))


def _parse_hierarchy(header: str, path: str) -> list[BvhJoint]:
    toks = _tokens(header)
    if not toks or toks[0][0] != "HIERARCHY":
        raise BvhError(path, toks[0][1] if toks else 1, "file must start with HIERARCHY")
    joints: list[dict] = []
    stack: list[int] = []  # indices of open joints; -2 marks an End Site block
    names: set[str] = set()
    i = 1
    pending: dict | None = None

    def need(n: int) -> list[tuple[str, int]]:
        if i + n > len(toks):
            raise BvhError(path, toks[-1][1], "unexpected end of HIERARCHY")
        return toks[i : i + n]

    while i < len(toks):
        tok, line = toks[i]
        if tok in ("ROOT", "JOINT"):
            ((name, nline),) = need(2)[1:]
            if tok == "ROOT" and (joints or stack):
                raise BvhError(path, line, "only one ROOT is supported")
            if tok == "JOINT" and not stack:
                raise BvhError(path, line, "JOINT outside of ROOT")
            if name in names:
                raise BvhError(path, nline, f"duplicate joint name {name!r}")
            names.add(name)
            parent = stack[-1] if stack else -1
            if parent == -2:
                raise BvhError(path, line, "JOINT inside an End Site")
            pending = {"name": name, "parent": parent, "offset": None, "channels": (), "end": None, "line": line}
            i += 2
        elif tok == "End":
            if need(2)[1][0] != "Site":
                raise BvhError(path, line, "expected 'End Site'")
            pending = {"end_of": stack[-1] if stack else None, "line": line}
            i += 2
        elif tok == "{":
            if pending is None:
                raise BvhError(path, line, "unexpected '{'")
            if "end_of" in pending:
                stack.append(-2)
                stack_end_owner = pending["end_of"]
                pending = {"end_site_for": stack_end_owner}
            else:
                joints.append(pending)
                stack.append(len(joints) - 1)
                pending = None
            i += 1
        elif tok == "}":
            if not stack:
                raise BvhError(path, line, "unbalanced '}'")
            stack.pop()
            pending = None
            i += 1
        elif tok == "OFFSET":
            vals = need(4)[1:]
            try:
                off = tuple(float(v) for v, _ in vals)
            except ValueError:
                raise BvhError(path, line, f"OFFSET needs 3 numbers, got {' '.join(v for v, _ in vals)!r}") from None
            if not all(np.isfinite(off)):
                raise BvhError(path, line, "OFFSET is not finite")
            if stack and stack[-1] == -2:
                owner = pending["end_site_for"] if pending else None
                if owner is not None:
                    joints[owner]["end"] = off
            elif stack:
                joints[stack[-1]]["offset"] = off
            else:
                raise BvhError(path, line, "OFFSET outside of a joint")
            i += 4
        elif tok == "CHANNELS":
            if not stack or stack[-1] == -2:
                raise BvhError(path, line, "CHANNELS outside of a joint")
            try:
                n = int(need(2)[1][0])
            except ValueError:
                raise BvhError(path, line, "CHANNELS needs a count") from None
            chans = tuple(t for t, _ in need(2 + n)[2:])
            for c in chans:
                if c not in _ROT and c not in _POS:
                    raise BvhError(path, line, f"unknown channel {c!r} (expected X/Y/Z position or rotation)")
            rot = [c for c in chans if c in _ROT]
            if len(rot) not in (0, 3) or len(chans) not in (3, 6) and len(chans) != len(rot):
                raise BvhError(path, line, f"unsupported channel set {chans} (3 or 6 channels with 3 rotations)")
            joints[stack[-1]]["channels"] = chans
            i += 2 + n
        else:
            raise BvhError(path, line, f"unexpected token {tok!r} in HIERARCHY")
    if stack:
        raise BvhError(path, toks[-1][1], "HIERARCHY has unclosed '{'")
    if not joints:
        raise BvhError(path, 1, "HIERARCHY defines no joint")
    out = []
    for j in joints:
        if j["offset"] is None:
            raise BvhError(path, j["line"], f"joint {j['name']!r} has no OFFSET")
        out.append(BvhJoint(j["name"], j["parent"], j["offset"], j["channels"], j["end"]))
    return out


def _parse_motion(motion: str, path: str, first_line: int, n_channels: int) -> tuple[float, NDArray[np.float64]]:
    lines = motion.split("\n")
    # Skip leading blank lines, then expect "Frames:" and "Frame Time:".
    k = 0
    while k < len(lines) and not lines[k].strip():
        k += 1
    fr = re.match(r"^\s*Frames:\s*(\S+)\s*$", lines[k]) if k < len(lines) else None
    if fr is None:
        raise BvhError(path, first_line + k, "expected 'Frames: N'")
    try:
        n_frames = int(fr.group(1))
    except ValueError:
        raise BvhError(path, first_line + k, f"Frames is not an integer: {fr.group(1)!r}") from None
    k += 1
    ft = re.match(r"^\s*Frame Time:\s*(\S+)\s*$", lines[k]) if k < len(lines) else None
    if ft is None:
        raise BvhError(path, first_line + k, "expected 'Frame Time: SECONDS'")
    try:
        frame_time = float(ft.group(1))
    except ValueError:
        raise BvhError(path, first_line + k, f"Frame Time is not a number: {ft.group(1)!r}") from None
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise BvhError(path, first_line + k, f"Frame Time must be positive, got {frame_time}")
    k += 1
    data_start = k
    body = lines[k:]
    while body and not body[-1].strip():
        body.pop()
    if len(body) != n_frames:
        raise BvhError(
            path,
            first_line + data_start + min(len(body), n_frames),
            f"Frames says {n_frames} but {len(body)} frame lines are present",
        )
    if n_frames == 0:
        return frame_time, np.zeros((0, n_channels))
    # Fast C path over the raw block (newlines count as separators); the slow
    # per-line scan only runs to name the offending line when the count is off.
    block = motion.split("\n", data_start)[-1] if data_start else motion
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            flat = np.fromstring(block, dtype=np.float64, sep=" ")
        except (DeprecationWarning, ValueError):
            flat = None
    if flat is None or flat.size != n_frames * n_channels:
        _locate_bad_line(body, path, first_line + data_start, n_channels)
        raise BvhError(path, None, "MOTION data does not match the channel count")  # pragma: no cover
    values = flat.reshape(n_frames, n_channels)
    if not np.isfinite(values).all():
        row = int(np.argwhere(~np.isfinite(values))[0, 0])
        raise BvhError(path, first_line + data_start + row, "non-finite value (NaN or inf) in frame data")
    return frame_time, values


def _locate_bad_line(body: list[str], path: str, line0: int, n_channels: int) -> None:
    for r, line in enumerate(body):
        parts = line.split()
        if len(parts) != n_channels:
            raise BvhError(path, line0 + r, f"frame has {len(parts)} values, expected {n_channels}")
        for p in parts:
            try:
                float(p)
            except ValueError:
                raise BvhError(path, line0 + r, f"non-numeric value {p!r}") from None
