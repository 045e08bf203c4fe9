"""Skeletons, forward kinematics, canonical humanoid joints and source mappings.

A :class:`Motion` is what every later stage consumes: world positions and
orientations of every joint of the source file, in metres, Z-up, wxyz.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from motionkit.bvh import _POS, _ROT, UP_AXES, BvhData, read_bvh
from motionkit.errors import SkeletonMappingError
from motionkit.rotations import quat_from_matrix

Array = NDArray[np.float64]

CANONICAL_JOINTS: tuple[str, ...] = (
    "pelvis",
    "left_hip",
    "left_knee",
    "left_ankle",
    "left_toe",
    "right_hip",
    "right_knee",
    "right_ankle",
    "right_toe",
    "spine",
    "chest",
    "neck",
    "head",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
)
"""Joints every source mapping must name. ``*_shoulder`` is the upper-arm (gleno-humeral) joint."""

MAPPINGS_DIR = Path(__file__).parent / "mappings"


@dataclass(frozen=True)
class SkeletonMapping:
    """How one source skeleton's joints map onto :data:`CANONICAL_JOINTS`.

    Loaded from a TOML file in ``motionkit/mappings`` (or a user path); adding a
    skeleton needs only a new file.
    """

    name: str  # short id, e.g. "lafan1"
    unit_scale: float  # metres per file unit (0.01 for centimetres)
    up_axis: str  # "y" or "z": the file's up axis
    joints: dict[str, str]  # canonical name -> joint name in the file
    tpose_frame: int | None = None  # a frame index holding a T-pose, if the source has one
    description: str = ""

    def missing_in(self, joint_names: tuple[str, ...] | list[str]) -> list[str]:
        """File joint names this mapping needs that the file does not have."""
        have = set(joint_names)
        return [v for v in self.joints.values() if v not in have]


def load_mapping(path: str | Path) -> SkeletonMapping:
    """Read a mapping TOML file; checks that it names every canonical joint."""
    p = Path(path)
    try:
        raw = tomllib.loads(p.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise SkeletonMappingError(f"{p}: cannot read mapping: {exc}") from None
    joints = raw.get("joints", {})
    unknown = sorted(set(joints) - set(CANONICAL_JOINTS))
    missing = [c for c in CANONICAL_JOINTS if c not in joints]
    if unknown or missing:
        raise SkeletonMappingError(
            f"{p}: mapping must name exactly the canonical joints {list(CANONICAL_JOINTS)}; missing {missing}, unknown {unknown}"
        )
    up = str(raw.get("up_axis", "y")).lower()
    if up not in UP_AXES:
        raise SkeletonMappingError(f"{p}: up_axis must be one of {sorted(UP_AXES)}, got {up!r}")
    if "unit_scale" not in raw:
        raise SkeletonMappingError(f"{p}: unit_scale (metres per file unit) is required")
    return SkeletonMapping(
        name=str(raw.get("name", p.stem)),
        unit_scale=float(raw["unit_scale"]),
        up_axis=up,
        joints={k: str(v) for k, v in joints.items()},
        tpose_frame=raw.get("tpose_frame"),
        description=str(raw.get("description", "")),
    )


def builtin_mappings() -> dict[str, SkeletonMapping]:
    """The shipped mappings, by name."""
    out = {}
    for f in sorted(MAPPINGS_DIR.glob("*.toml")):
        m = load_mapping(f)
        out[m.name] = m
    return out


def detect_mapping(joint_names: tuple[str, ...] | list[str], path: str = "<motion>") -> SkeletonMapping:
    """The builtin mapping whose joints all exist in the file (most specific first)."""
    candidates = [m for m in builtin_mappings().values() if not m.missing_in(joint_names)]
    if not candidates:
        lines = [f"{n}: missing {m.missing_in(joint_names)}" for n, m in builtin_mappings().items()]
        raise SkeletonMappingError(
            f"{path}: no skeleton mapping fits this file (joints: {list(joint_names)}). "
            + "; ".join(lines)
            + ". Write a mapping TOML (see motionkit/mappings) and pass it with --mapping."
        )
    # Prefer the mapping that covers the largest share of the file's joints.
    return max(candidates, key=lambda m: len(set(m.joints.values())))


def resolve_mapping(mapping: str | Path | SkeletonMapping | None, joint_names, path: str) -> SkeletonMapping:
    """A mapping from a name, a file, an object or auto-detection; validated against the file."""
    if mapping is None:
        return detect_mapping(joint_names, path)
    if isinstance(mapping, SkeletonMapping):
        m = mapping
    elif str(mapping) in builtin_mappings():
        m = builtin_mappings()[str(mapping)]
    else:
        m = load_mapping(mapping)
    miss = m.missing_in(joint_names)
    if miss:
        raise SkeletonMappingError(
            f"{path}: mapping {m.name!r} names joints the file does not have: {miss}; the file has {list(joint_names)}"
        )
    return m


@dataclass(frozen=True)
class Motion:
    """A source motion after ingest: every joint of the file, SI units, Z-up, wxyz.

    Arrays are read-only views; shapes: T frames, J joints.
    """

    joint_names: tuple[str, ...]
    parents: NDArray[np.int64]  # (J,), -1 for the root
    fps: float
    offsets: Array  # (J, 3) rest offsets in metres, parent frame
    positions_w: Array  # (T, J, 3) metres, Z-up
    quats_w: Array  # (T, J, 4) wxyz, world orientation of each joint frame
    source: str = ""
    mapping: SkeletonMapping | None = None
    meta: dict = field(default_factory=dict)

    @property
    def num_frames(self) -> int:
        return int(self.positions_w.shape[0])

    @property
    def duration(self) -> float:
        return self.num_frames / self.fps

    def slice(self, start: int, end: int | None = None) -> Motion:
        """Frames [start, end) as a new motion."""
        kw = dict(self.__dict__)
        kw["positions_w"] = self.positions_w[start:end]
        kw["quats_w"] = self.quats_w[start:end]
        return Motion(**kw)

    def index(self, name: str) -> int:
        return self.joint_names.index(name)

    def canonical(self, name: str) -> Array:
        """(T, 3) world positions of a canonical joint (needs a mapping)."""
        if self.mapping is None:
            raise SkeletonMappingError(f"{self.source}: motion has no skeleton mapping")
        return self.positions_w[:, self.index(self.mapping.joints[name])]

    def canonical_positions(self) -> Array:
        """(T, 19, 3) positions of :data:`CANONICAL_JOINTS` in order."""
        if self.mapping is None:
            raise SkeletonMappingError(f"{self.source}: motion has no skeleton mapping")
        idx = [self.index(self.mapping.joints[c]) for c in CANONICAL_JOINTS]
        return self.positions_w[:, idx]


def _qmul(a: Array, b: Array) -> Array:
    """Hamilton product over the first axis: (4, ...) x (4, ...) -> (4, ...)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def _qrot(q: Array, v: Array) -> Array:
    """Rotate (3, ...) vectors by (4, ...) quaternions."""
    w, x, y, z = q
    vx, vy, vz = v
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return np.stack([vx + w * tx + (y * tz - z * ty), vy + w * ty + (z * tx - x * tz), vz + w * tz + (x * ty - y * tx)])


def forward_kinematics(parents: NDArray[np.int64], local_quat: Array, local_pos: Array) -> tuple[Array, Array]:
    """World transforms of a kinematic tree, vectorised over frames.

    parents (J,) in topological order (parents first), -1 for roots;
    local_quat (T, J, 4) wxyz rotations of each joint in its parent frame;
    local_pos (T, J, 3) or (J, 3) translation of each joint in its parent frame.
    Returns positions (T, J, 3) and world quaternions (T, J, 4) wxyz.
    """
    t, j = local_quat.shape[:2]
    lp = np.broadcast_to(local_pos, (t, j, 3))
    pos, quat = _fk_soa(parents, np.ascontiguousarray(local_quat.transpose(2, 1, 0)), np.ascontiguousarray(lp.transpose(2, 1, 0)))
    return pos.transpose(2, 1, 0), quat.transpose(2, 1, 0)


def _fk_soa(parents: NDArray[np.int64], lq: Array, lp: Array) -> tuple[Array, Array]:
    """FK on structure-of-arrays layout: lq (4, J, T), lp (3, J, T) -> (3, J, T), (4, J, T)."""
    pos = np.empty_like(lp)
    quat = np.empty_like(lq)
    for k, p in enumerate(parents):
        if p < 0:
            pos[:, k] = lp[:, k]
            quat[:, k] = lq[:, k]
        else:
            quat[:, k] = _qmul(quat[:, p], lq[:, k])
            pos[:, k] = pos[:, p] + _qrot(quat[:, p], lp[:, k])
    return pos, quat


_AXIS_ROW = {"X": 1, "Y": 2, "Z": 3}


def _euler_quats_soa(order: str, ang: Array) -> Array:
    """Intrinsic Euler (BVH order) to quaternions: ang (3, n, T) radians -> (4, n, T).

    q = q_a q_b q_c for the three axis rotations; the first product has only four
    non-zero terms, so it is written out (a third of the work of two general products).
    """
    half = 0.5 * ang
    c, s = np.cos(half), np.sin(half)
    i, j, k = (_AXIS_ROW[a] for a in order)
    if len({i, j, k}) != 3:  # repeated axes (e.g. ZXZ): general products
        out = None
        for n, row in enumerate((i, j, k)):
            q = np.zeros((4,) + ang.shape[1:])
            q[0], q[row] = c[n], s[n]
            out = q if out is None else _qmul(out, q)
        assert out is not None
        return out
    # (c0 + s0 e_i)(c1 + s1 e_j) = c0c1 + s0c1 e_i + c0s1 e_j + s0s1 e_i e_j, with e_i e_j = sign * e_m
    m = 6 - i - j
    sign = 1.0 if (i, j) in ((1, 2), (2, 3), (3, 1)) else -1.0
    ab = np.empty((4,) + ang.shape[1:])
    ab[0] = c[0] * c[1]
    ab[i] = s[0] * c[1]
    ab[j] = c[0] * s[1]
    ab[m] = sign * s[0] * s[1]
    third = np.zeros((4,) + ang.shape[1:])
    third[0], third[k] = c[2], s[2]
    return _qmul(ab, third)


def bvh_to_motion(data: BvhData, unit_scale: float, up_axis: str = "y") -> Motion:
    """Convert raw BVH content to a :class:`Motion` (metres, Z-up, wxyz)."""
    joints = data.joints
    t = data.num_frames
    nj = len(joints)
    names = tuple(j.name for j in joints)
    parents = np.array([j.parent for j in joints], dtype=np.int64)
    offsets = np.array([j.offset for j in joints], dtype=np.float64) * unit_scale
    vals = np.ascontiguousarray(data.values.T)  # (C, T)
    lq = np.zeros((4, nj, t))
    lq[0] = 1.0
    lp = np.repeat(offsets.T[:, :, None], t, axis=2)  # (3, J, T)
    col = 0
    by_order: dict[str, tuple[list[int], list[int]]] = {}
    for k, jt in enumerate(joints):
        rot_cols = [col + n for n, c in enumerate(jt.channels) if c in _ROT]
        if rot_cols:
            order = "".join(_ROT[jt.channels[c - col]] for c in rot_cols)
            ks, cs = by_order.setdefault(order, ([], []))
            ks.append(k)
            cs.extend(rot_cols)
        for n, c in enumerate(jt.channels):
            if c in _POS:
                lp[_POS[c], k] = vals[col + n] * unit_scale
        col += len(jt.channels)
    for order, (ks, cs) in by_order.items():
        ang = np.deg2rad(vals[cs]).reshape(len(ks), 3, t).transpose(1, 0, 2)
        lq[:, ks] = _euler_quats_soa(order, ang)
    pos, quat = _fk_soa(parents, lq, lp)
    conv = UP_AXES[up_axis]
    conv_q = quat_from_matrix(conv)
    pos_w = np.einsum("ab,bjt->tja", conv, pos)
    quat_w = _qmul(conv_q.reshape(4, 1, 1), quat)
    quat_w = quat_w * np.where(quat_w[0] < 0, -1.0, 1.0)
    return Motion(
        joint_names=names,
        parents=parents,
        fps=1.0 / data.frame_time,
        offsets=offsets @ conv.T,
        positions_w=pos_w,
        quats_w=np.ascontiguousarray(quat_w.transpose(2, 1, 0)),
        source=data.path,
    )


def load_bvh(
    path: str | Path,
    *,
    mapping: str | Path | SkeletonMapping | None = None,
    unit_scale: float | None = None,
    up_axis: str | None = None,
) -> Motion:
    """Read a BVH file into a :class:`Motion`.

    The skeleton mapping (and with it the unit scale and up axis) is detected from
    the joint names unless given. For a hierarchy no mapping fits, pass
    ``unit_scale`` (metres per file unit) and ``up_axis`` explicitly; the motion
    then has ``mapping=None``.
    """
    data = read_bvh(path)
    names = [j.name for j in data.joints]
    m: SkeletonMapping | None
    if unit_scale is not None and mapping is None:
        m = None
        try:
            m = detect_mapping(names, str(path))
        except SkeletonMappingError:
            m = None
    else:
        m = resolve_mapping(mapping, names, str(path))
    scale = unit_scale if unit_scale is not None else m.unit_scale  # type: ignore[union-attr]
    up = up_axis if up_axis is not None else (m.up_axis if m is not None else "y")
    motion = bvh_to_motion(data, scale, up)
    return Motion(**{**motion.__dict__, "mapping": m})


def bone_lengths(motion: Motion) -> Array:
    """(T, J) distance of each joint to its parent (0 for the root)."""
    p = motion.parents.copy()
    p[p < 0] = 0
    d = np.linalg.norm(motion.positions_w - motion.positions_w[:, p], axis=-1)
    d[:, motion.parents < 0] = 0.0
    return d


def human_height(motion: Motion) -> float:
    """Standing height (m) of the mapped skeleton: T-pose frame or bone lengths.

    With a T-pose frame: head-joint height above the lower toe, plus a head-top
    allowance of 10 cm. Without: the chain toe-ankle-knee-hip-pelvis-spine-chest-neck-head
    of median bone lengths (vertical extent), plus the same allowance.
    """
    if motion.mapping is None:
        raise SkeletonMappingError(f"{motion.source}: height needs a skeleton mapping")
    head_top = 0.10
    tpose = motion.mapping.tpose_frame
    if tpose is not None and motion.meta.get("has_tpose", True) and tpose < motion.num_frames:
        f = tpose
        z = motion.positions_w[f]
        foot = min(z[motion.index(motion.mapping.joints[n]), 2] for n in ("left_toe", "right_toe", "left_ankle", "right_ankle"))
        head = z[motion.index(motion.mapping.joints["head"]), 2]
        if is_tpose(motion, f):
            return float(head - foot + head_top)
    return float(chain_height(motion) + head_top)


def chain_height(motion: Motion) -> float:
    """Ankle-to-head length from median distances along the canonical chain (m)."""
    c = {n: motion.canonical(n) for n in CANONICAL_JOINTS}

    def seg(a: str, b: str) -> float:
        return float(np.median(np.linalg.norm(c[a] - c[b], axis=-1)))

    leg = 0.5 * (
        seg("left_hip", "left_knee")
        + seg("left_knee", "left_ankle")
        + seg("right_hip", "right_knee")
        + seg("right_knee", "right_ankle")
    )
    # ankle height above the floor: median over frames of the lower ankle
    ankle = float(np.median(np.minimum(c["left_ankle"][:, 2], c["right_ankle"][:, 2])))
    hip_to_pelvis = 0.5 * float(
        np.median(np.abs(c["left_hip"][:, 2] - c["pelvis"][:, 2]) + np.abs(c["right_hip"][:, 2] - c["pelvis"][:, 2]))
    )
    trunk = seg("pelvis", "spine") + seg("spine", "chest") + seg("chest", "neck") + seg("neck", "head")
    return leg + ankle + hip_to_pelvis + trunk


def is_tpose(motion: Motion, frame: int) -> bool:
    """True when arms are near horizontal and legs straight at ``frame``."""
    m = motion.mapping
    if m is None:
        return False
    p = motion.positions_w[frame]

    def g(n: str) -> Array:
        return p[motion.index(m.joints[n])]

    arm = g("left_wrist") - g("left_shoulder")
    leg = g("left_ankle") - g("left_hip")
    arm_flat = abs(arm[2]) < 0.25 * np.linalg.norm(arm)
    leg_down = -leg[2] > 0.9 * np.linalg.norm(leg)
    return bool(arm_flat and leg_down)
