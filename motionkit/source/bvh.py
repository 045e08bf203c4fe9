"""BVH reader: text -> skeleton + per-frame channels.

This is the only module that knows about BVH units (centimetres, CMU units) and
the Y-up convention; everything it returns is SI, Z-up, quaternions wxyz.

The reader is strict and linear in the file size: every frame line must hold exactly
one value per channel (checked per line, errors name the line), End Site blocks must
be well formed, and frame time, offsets and channel values must be finite and within
:class:`BvhLimits`. Every problem is a :class:`~motionkit.errors.BvhError` with file
and 1-based line. The frame lines are read a chunk at a time (:mod:`motionkit.source.bvh_frames`), so
beside the file's text the reader holds its (T, C) values and one chunk's work.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from motionkit.errors import BvhError
from motionkit.source.bvh_frames import check_values, frame_values

ROTATION_CHANNELS = {"Xrotation": "X", "Yrotation": "Y", "Zrotation": "Z"}
"""BVH rotation channel name -> axis."""
POSITION_CHANNELS = {"Xposition": 0, "Yposition": 1, "Zposition": 2}
"""BVH position channel name -> component."""

# Y-up (BVH) to Z-up (motionkit): x' = z, y' = x, z' = y. A proper rotation (det = +1):
# BVH forward (+Z for LaFAN1 and most exporters) becomes +X, BVH up (+Y) becomes +Z.
Y_UP_TO_Z_UP = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
UP_AXES = {"y": Y_UP_TO_Z_UP, "z": np.eye(3)}


@dataclass(frozen=True)
class BvhLimits:
    """What the reader accepts as plausible motion capture."""

    min_frame_time: float = 1e-4
    """Shortest frame time (s): 10 kHz."""
    max_frame_time: float = 10.0
    """Longest frame time (s)."""
    max_abs_value: float = 1e6
    """Largest |offset| or |channel value| in file units (cm, degrees, ...)."""
    max_joints: int = 1000
    """Most joints in a hierarchy."""
    max_depth: int = 200
    """Deepest joint nesting."""


DEFAULT_LIMITS = BvhLimits()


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

    @property
    def num_channels(self) -> int:
        return int(self.values.shape[1])


def parse_bvh_text(text: str, path: str = "<string>", limits: BvhLimits = DEFAULT_LIMITS) -> BvhData:
    """Parse BVH text. Raises BvhError naming the file and line of any problem. Memory beyond the text: the
    (T, C) values and a chunk of frame lines at a time (:data:`motionkit.source.bvh_frames.CHUNK_CHARS`)."""
    if not text.strip():
        raise BvhError(path, None, "file is empty")
    found = _MOTION_LINE.search(text)
    if found is None:
        if not any(ln.strip().startswith("HIERARCHY") for ln in text.split("\n", 5)[:5]):
            raise BvhError(path, None, "not a BVH file (it does not start with HIERARCHY)")
        raise BvhError(path, None, "no MOTION section (truncated file?)")
    head = text[: found.start()].split("\n")[:-1]  # the lines before the MOTION line
    joints = _Hierarchy(path, limits).parse(head)
    n_channels = sum(len(j.channels) for j in joints)
    frame_time, values = _parse_motion(text, found.end() + 1, len(head) + 1, path, n_channels, limits)
    return BvhData(path=path, joints=tuple(joints), frame_time=frame_time, values=values)


_MOTION_LINE = re.compile(r"^[^\S\n]*MOTION[^\S\n]*$", re.MULTILINE)
"""The line that opens the MOTION section (blanks around the keyword allowed)."""


def read_bvh(path: str | Path, limits: BvhLimits = DEFAULT_LIMITS) -> BvhData:
    """Read and parse a BVH file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8", errors="strict")
    except UnicodeDecodeError as exc:
        raise BvhError(str(p), None, f"not a text file ({exc.reason})") from None
    except OSError as exc:
        raise BvhError(str(p), None, f"cannot read: {exc.strerror}") from None
    if "\x00" in text:
        raise BvhError(str(p), None, "not a text file (NUL bytes)")
    return parse_bvh_text(text, str(p), limits)


@dataclass
class _OpenJoint:
    name: str
    parent: int
    line: int
    offset: tuple[float, float, float] | None = None
    channels: tuple[str, ...] | None = None
    end_site: tuple[float, float, float] | None = None


class _Hierarchy:
    """Recursive-descent parser of the HIERARCHY section (one token stream with line numbers)."""

    def __init__(self, path: str, limits: BvhLimits) -> None:
        self.path, self.limits = path, limits
        self.toks: list[tuple[str, int]] = []
        self.i = 0
        self.joints: list[_OpenJoint] = []
        self.names: set[str] = set()

    def fail(self, line: int | None, msg: str):
        raise BvhError(self.path, line, msg)

    def parse(self, header: list[str]) -> list[BvhJoint]:
        for lineno, text in enumerate(header, start=1):
            for tok in text.replace("{", " { ").replace("}", " } ").split():
                self.toks.append((tok, lineno))
        self.last_line = len(header)
        if not self.toks or self.toks[0][0] != "HIERARCHY":
            self.fail(self.toks[0][1] if self.toks else 1, "file must start with HIERARCHY")
        self.i = 1
        tok, line = self.next("ROOT")
        if tok != "ROOT":
            self.fail(line, f"expected ROOT, got {tok!r}")
        self.joint(-1, line, 0)
        if self.i < len(self.toks):
            tok, line = self.toks[self.i]
            self.fail(line, "only one ROOT is supported" if tok == "ROOT" else f"unexpected {tok!r} after the ROOT block")
        return [
            BvhJoint(j.name, j.parent, j.offset, j.channels or (), j.end_site)  # type: ignore[arg-type]
            for j in self.joints
        ]

    def next(self, what: str) -> tuple[str, int]:
        if self.i >= len(self.toks):
            self.fail(self.last_line, f"unexpected end of HIERARCHY (expected {what})")
        t = self.toks[self.i]
        self.i += 1
        return t

    def expect(self, want: str) -> int:
        tok, line = self.next(repr(want))
        if tok != want:
            self.fail(line, f"expected {want!r}, got {tok!r}")
        return line

    def numbers(self, n: int, what: str, line: int) -> tuple[float, ...]:
        vals = []
        for _ in range(n):
            tok, tline = self.next(f"{n} numbers after {what}")
            try:
                v = float(tok)
            except ValueError:
                self.fail(tline, f"{what} needs {n} numbers, got {tok!r}")
            if not np.isfinite(v) or abs(v) > self.limits.max_abs_value:
                self.fail(tline, f"{what} value {tok} is not finite or beyond +-{self.limits.max_abs_value:g}")
            vals.append(v)
        return tuple(vals)

    def joint(self, parent: int, line: int, depth: int) -> None:
        if depth > self.limits.max_depth:
            self.fail(line, f"joints nested deeper than {self.limits.max_depth}")
        name, nline = self.next("a joint name")
        if name in ("{", "}", "OFFSET", "CHANNELS", "JOINT", "End") or nline != line:
            self.fail(nline, f"expected a joint name after {'ROOT' if parent < 0 else 'JOINT'}, got {name!r}")
        while self.i < len(self.toks) and self.toks[self.i][1] == line and self.toks[self.i][0] != "{":
            name += " " + self.toks[self.i][0]  # names with spaces ("Bip01 L Thigh") run to the end of the line
            self.i += 1
        if name in self.names:
            self.fail(nline, f"duplicate joint name {name!r}")
        if len(self.joints) >= self.limits.max_joints:
            self.fail(nline, f"more than {self.limits.max_joints} joints")
        self.names.add(name)
        j = _OpenJoint(name, parent, line)
        self.joints.append(j)
        me = len(self.joints) - 1
        self.expect("{")
        while True:
            tok, tline = self.next("'}'")
            if tok == "}":
                break
            if tok == "OFFSET":
                if j.offset is not None:
                    self.fail(tline, f"joint {name!r} has two OFFSETs")
                j.offset = self.numbers(3, "OFFSET", tline)  # type: ignore[assignment]
            elif tok == "CHANNELS":
                if j.channels is not None:
                    self.fail(tline, f"joint {name!r} has two CHANNELS lines")
                j.channels = self.channels(tline)
            elif tok == "JOINT":
                self.joint(me, tline, depth + 1)
            elif tok == "End":
                self.end_site(j, tline)
            else:
                self.fail(tline, f"unexpected token {tok!r} in joint {name!r}")
        if j.offset is None:
            self.fail(line, f"joint {name!r} has no OFFSET")
        if parent < 0 and not j.channels:
            self.fail(line, f"root {name!r} has no CHANNELS")

    def channels(self, line: int) -> tuple[str, ...]:
        tok, tline = self.next("a channel count")
        try:
            n = int(tok)
        except ValueError:
            self.fail(tline, f"CHANNELS needs a count, got {tok!r}")
        chans = tuple(self.next(f"{n} channel names")[0] for _ in range(max(n, 0)))
        for c in chans:
            if c not in ROTATION_CHANNELS and c not in POSITION_CHANNELS:
                self.fail(line, f"unknown channel {c!r} (expected X/Y/Z position or rotation)")
        if len(set(chans)) != len(chans):
            self.fail(line, f"repeated channel in {chans}")
        rot = [c for c in chans if c in ROTATION_CHANNELS]
        if len(rot) not in (0, 3) or len(chans) not in (3, 6):
            self.fail(line, f"unsupported channel set {chans} (3 rotations, optionally 3 positions)")
        return chans

    def end_site(self, owner: _OpenJoint, line: int) -> None:
        tok, tline = self.next("'Site'")
        if tok != "Site":
            self.fail(tline, f"expected 'End Site', got 'End {tok}'")
        if owner.end_site is not None:
            self.fail(line, f"joint {owner.name!r} has two End Sites")
        self.expect("{")
        tok, tline = self.next("OFFSET")
        if tok != "OFFSET":
            self.fail(tline, f"an End Site holds exactly one OFFSET, got {tok!r}")
        owner.end_site = self.numbers(3, "End Site OFFSET", tline)  # type: ignore[assignment]
        tok, tline = self.next("'}'")
        if tok != "}":
            self.fail(tline, f"an End Site holds exactly one OFFSET, then '}}'; got {tok!r}")


def _header_value(text: str, pos: int, line: int, key: str, path: str) -> tuple[str, int, int]:
    """The value after ``key`` on the first non-blank line at or after offset ``pos`` (0-based ``line``), and the
    offset and 0-based line after it."""
    while True:
        end = text.find("\n", pos)
        end = len(text) if end < 0 else end
        s = text[pos:end].strip()
        if s or end >= len(text):
            break
        pos, line = end + 1, line + 1
    if not s:
        raise BvhError(path, text.count("\n") + 1, f"expected '{key} ...'")
    if not s.startswith(key):
        raise BvhError(path, line + 1, f"expected '{key} ...'")
    rest = s[len(key) :].split()
    if len(rest) != 1:
        raise BvhError(path, line + 1, f"expected '{key} VALUE'")
    return rest[0], end + 1, line + 1


def _frames_end(text: str, pos: int) -> int:
    """Where the frame lines from offset ``pos`` end: trailing blank lines are not frames (the last frame line is
    kept whole, its trailing characters included)."""
    end = len(text)
    while end > pos:
        nl = text.rfind("\n", pos, end)
        if text[nl + 1 if nl >= 0 else pos : end].strip():
            return end
        end = nl if nl >= 0 else pos
    return pos


def _parse_motion(
    text: str, pos: int, line: int, path: str, n_channels: int, limits: BvhLimits
) -> tuple[float, NDArray[np.float64]]:
    """Frames, frame time and the (T, C) values of the MOTION section from offset ``pos`` (0-based ``line``)."""
    raw, pos, line = _header_value(text, pos, line, "Frames:", path)
    try:
        n_frames = int(raw)
    except ValueError:
        raise BvhError(path, line, f"Frames is not an integer: {raw!r}") from None
    if n_frames <= 0:
        raise BvhError(path, line, f"Frames must be at least 1, got {n_frames}")
    raw, pos, line = _header_value(text, pos, line, "Frame Time:", path)
    try:
        frame_time = float(raw)
    except ValueError:
        raise BvhError(path, line, f"Frame Time is not a number: {raw!r}") from None
    if not (np.isfinite(frame_time) and limits.min_frame_time <= frame_time <= limits.max_frame_time):
        raise BvhError(path, line, f"Frame Time {raw} s is outside [{limits.min_frame_time:g}, {limits.max_frame_time:g}]")
    end = _frames_end(text, pos)
    n_lines = text.count("\n", pos, end) + 1 if end > pos else 0
    if n_lines != n_frames:
        raise BvhError(path, line + min(n_lines, n_frames) + 1, f"Frames says {n_frames} but {n_lines} frame lines are present")
    values = frame_values(text, pos, end, n_frames, path, line + 1, n_channels)
    check_values(values, path, line + 1, limits.max_abs_value)
    return frame_time, values


def format_bvh(data: BvhData, precision: int = 6) -> str:
    """BVH text of ``data`` (the inverse of :func:`parse_bvh_text` up to number formatting)."""
    children: dict[int, list[int]] = {}
    for k, j in enumerate(data.joints):
        children.setdefault(j.parent, []).append(k)
    out = ["HIERARCHY"]
    fmt = lambda v: " ".join(f"{x:.{precision}f}" for x in v)

    def emit(k: int, depth: int) -> None:
        j, pad = data.joints[k], "  " * depth
        out.append(f"{pad}{'ROOT' if j.parent < 0 else 'JOINT'} {j.name}")
        out.append(pad + "{")
        out.append(f"{pad}  OFFSET {fmt(j.offset)}")
        if j.channels:
            out.append(f"{pad}  CHANNELS {len(j.channels)} {' '.join(j.channels)}")
        for c in children.get(k, []):
            emit(c, depth + 1)
        if j.end_site is not None:
            out.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {fmt(j.end_site)}", f"{pad}  }}"])
        out.append(pad + "}")

    for r in children.get(-1, []):
        emit(r, 0)
    out += ["MOTION", f"Frames: {data.num_frames}", f"Frame Time: {data.frame_time:.8f}"]
    out += [fmt(row) for row in data.values]
    return "\n".join(out) + "\n"
