"""Infer a skeleton mapping from any humanoid BVH: names, topology and geometry, with confidences.

1. Names are normalised (case, separators, prefixes such as ``mixamorig:`` or ``Bip01``) and their
   side markers read (Left/Right, L/R, l_/_l, .L/.R).
2. The rest pose (all channels zero) gives geometry: the up axis is the head-to-toe direction,
   the unit scale the one that makes the standing height human (1.4-2.1 m), and zero-length
   helper joints and leaf "nub"/"end" joints are skipped.
3. Topology: the two lowest leaves end the legs, the pelvis is where the legs meet, the top leaf
   is the head, the two chains that branch off the trunk towards the sides are the arms. Along
   each chain the canonical joints are the two longest consecutive segments (thigh + shin,
   upper arm + forearm) and the joints around them.
4. Names vote on every choice; each canonical joint gets a confidence (1 when name and topology
   agree, lower when only one speaks). Left/right come from the names when they say so and are
   checked against the geometry (the left hip is on the +y side of the heading frame); a
   contradiction, an ambiguous side or a confidence under :data:`MIN_CONFIDENCE` is an
   :class:`~motionkit.errors.SkeletonMappingError` that lists the candidates.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from motionkit.errors import SkeletonMappingError
from motionkit.source.bvh import BvhData
from motionkit.source.fk import pose_bvh
from motionkit.source.joint_names import NUB, kind_score, normalise
from motionkit.source.mapping import CANONICAL_JOINTS, SkeletonMapping
from motionkit.source.measure import HEAD_TOP

Array = NDArray[np.float64]

MIN_CONFIDENCE = 0.5
HUMAN_HEIGHT = (1.4, 2.1)
"""Plausible standing heights (m)."""
UNITS = {"m": 1.0, "dm": 0.1, "cm": 0.01, "mm": 0.001, "inch": 0.0254, "foot": 0.3048, "cmu": 0.0564}
"""Unit scales tried, metres per file unit (CMU's cgspeed conversions use 0.0564 m)."""


@dataclass(frozen=True)
class Inference:
    """An inferred mapping and how it was reached."""

    mapping: SkeletonMapping
    confidence: dict[str, float]  # canonical joint -> 0..1
    unit_scale: float
    unit: str
    up_axis: str
    height_m: float
    notes: tuple[str, ...]


@dataclass(frozen=True)
class _Tree:
    names: tuple[str, ...]
    parent: NDArray[np.int64]
    pos: Array  # (J, 3) rest positions, file units, Z-up
    children: tuple[tuple[int, ...], ...]
    helper: NDArray[np.bool_]  # zero-length joints (or nub leaves) skipped in chains


def _posed_tree(data: BvhData, up: str, frame: int) -> _Tree:
    """The hierarchy posed at ``frame`` (file units, Z-up after the ``up`` conversion)."""
    names = tuple(j.name for j in data.joints)
    parent = np.array([j.parent for j in data.joints], dtype=np.int64)
    pos = pose_bvh(replace(data, values=data.values[frame : frame + 1]), 1.0, up)[0][0]
    children: list[list[int]] = [[] for _ in names]
    for k, p in enumerate(parent):
        if p >= 0:
            children[p].append(k)
    off = np.linalg.norm(np.array([j.offset for j in data.joints], dtype=np.float64), axis=1)
    scale = max(float(off.max()), 1e-9)
    helper = (off < 1e-3 * scale) & (parent >= 0)
    leaf = np.array([not c for c in children])
    nub = np.array([bool(NUB.search(normalise(n)[0])) for n in names]) & leaf
    return _Tree(names, parent, pos, tuple(tuple(c) for c in children), helper | nub)


def _upright_pose(data: BvhData) -> tuple[str, _Tree]:
    """(up axis, tree posed at the frame where the top leaf stands highest above the two lowest leaves).

    Tried: ``y`` and ``z`` up, five frames spread over the clip (a rest pose of zero rotations is not
    a standing pose in many files, e.g. LaFAN1's bones lie along +x)."""
    best, out = -np.inf, None
    frames = sorted({int(f) for f in np.linspace(0, data.num_frames - 1, min(5, data.num_frames))})
    for up in ("y", "z"):
        for f in frames:
            t = _posed_tree(data, up, f)
            leaves = sorted({_last_real(t, k) for k in range(len(t.names)) if not t.children[k]}, key=lambda k: t.pos[k, 2])
            if len(leaves) < 3:
                continue
            rise = t.pos[leaves[-1], 2] - 0.5 * (t.pos[leaves[0], 2] + t.pos[leaves[1], 2])
            if rise > best:
                best, out = rise, (up, t)
    if out is None:
        raise SkeletonMappingError(f"{data.path}: too few leaf joints for a humanoid")
    return out


def _path_to_root(t: _Tree, k: int) -> list[int]:
    out = []
    while k >= 0:
        out.append(k)
        k = int(t.parent[k])
    return out[::-1]


def _chain(t: _Tree, top: int, leaf: int) -> list[int]:
    """Non-helper joints strictly below ``top`` down to ``leaf``; at a zero-length run the deepest joint."""
    path = _path_to_root(t, leaf)
    path = path[path.index(top) + 1 :]
    out: list[int] = []
    for k in path:
        if t.helper[k]:
            continue
        out.append(k)
    # joints at the same place as their (non-helper) parent: keep the deepest
    dedup: list[int] = []
    for k in out:
        if dedup and np.linalg.norm(t.pos[k] - t.pos[dedup[-1]]) < 1e-9:
            dedup[-1] = k
        else:
            dedup.append(k)
    return dedup


def _lca(t: _Tree, a: int, b: int) -> int:
    pa = _path_to_root(t, a)
    pb = set(_path_to_root(t, b))
    return [k for k in pa if k in pb][-1]


def _segment_pair(t: _Tree, chain: list[int]) -> int:
    """Index i in ``chain`` whose two following segments (i->i+1->i+2) are the longest pair."""
    seg = [float(np.linalg.norm(t.pos[chain[i + 1]] - t.pos[chain[i]])) for i in range(len(chain) - 1)]
    pairs = [seg[i] + seg[i + 1] for i in range(len(seg) - 1)]
    if not pairs:
        raise SkeletonMappingError(f"a limb chain {[t.names[k] for k in chain]} is too short")
    return int(np.argmax(pairs))


def _pick(t: _Tree, chain: list[int], kind: str, default: int) -> tuple[int, float]:
    """The chain joint whose name is of ``kind`` (named joints win), else ``default``; with a confidence."""
    scored = [(k, kind_score(normalise(t.names[k])[0], kind)) for k in chain]
    best = max(scored, key=lambda x: x[1])
    if best[1] > 0 and best[0] == default:
        return default, 1.0
    if best[1] >= 0.8 and best[0] != default:
        return best[0], 0.8  # the name overrides the geometry
    return default, 0.6 if best[1] == 0 else 0.55


def infer_mapping(data: BvhData, name: str | None = None) -> Inference:
    """Infer the mapping of a parsed BVH (see the module doc)."""
    up, t = _upright_pose(data)
    notes: list[str] = []
    leaves = [k for k in range(len(t.names)) if not t.children[k]]
    if len(leaves) < 5:
        raise SkeletonMappingError(f"{data.path}: {len(leaves)} leaf joints; a humanoid needs two feet, two hands and a head")
    real_leaves = sorted({_last_real(t, k) for k in leaves})
    by_height = sorted(real_leaves, key=lambda k: t.pos[k, 2])
    feet, head_leaf = by_height[:2], by_height[-1]
    pelvis = _lca(t, feet[0], feet[1])
    legs = [_chain(t, pelvis, f) for f in feet]
    # arms: the two remaining leaves farthest to the sides, on chains that leave the trunk above the pelvis
    trunk = set(_path_to_root(t, head_leaf))
    others = [k for k in by_height[2:-1] if k not in trunk and pelvis in _path_to_root(t, k)]
    lateral = _lateral_axis(t, feet, legs)
    arm_pair = _arm_pair(t, others, head_leaf)
    out: dict[str, str] = {}
    conf: dict[str, float] = {}
    sides = _assign_sides(t, legs, arm_pair, lateral, notes, data.path)
    for side, chain in (("left", legs[sides["legs"][0]]), ("right", legs[sides["legs"][1]])):
        i = _segment_pair(t, chain)
        if i + 3 >= len(chain):
            raise SkeletonMappingError(f"{data.path}: the {side} leg {[t.names[k] for k in chain]} has no toe joint")
        for j, kind in enumerate(("hip", "knee", "ankle", "toe")):
            k, c = _pick(t, chain, kind, chain[i + j])
            out[f"{side}_{kind}"], conf[f"{side}_{kind}"] = t.names[k], c
    for side, leaf in (("left", arm_pair[sides["arms"][0]]), ("right", arm_pair[sides["arms"][1]])):
        top = _lca(t, leaf, head_leaf)
        chain = _chain(t, top, leaf)
        i = _segment_pair(t, chain)
        if chain and i + 2 >= len(chain):
            i = max(0, len(chain) - 3)
        for j, kind in enumerate(("shoulder", "elbow", "wrist")):
            k, c = _pick(t, chain, kind, chain[i + j])
            out[f"{side}_{kind}"], conf[f"{side}_{kind}"] = t.names[k], c
    spine_chain = _chain(t, pelvis, head_leaf)
    _trunk(t, spine_chain, arm_pair, head_leaf, out, conf, data.path)
    out["pelvis"], conf["pelvis"] = t.names[pelvis], 1.0 if kind_score(normalise(t.names[pelvis])[0], "pelvis") else 0.8
    unit, scale, height = _unit_scale(t, out, up)
    notes.append(f"up axis {up}, unit {unit} ({scale:g} m per unit), standing height {height:.2f} m")
    low = {c: v for c, v in conf.items() if v < MIN_CONFIDENCE}
    if low:
        raise SkeletonMappingError(f"{data.path}: low confidence for {sorted(low)}; candidates: {dict(sorted(out.items()))}")
    mapping = SkeletonMapping(
        name=name or "inferred",
        unit_scale=scale,
        up_axis=up,
        joints={c: out[c] for c in CANONICAL_JOINTS},
        description=f"inferred from {data.path}",
        origin="inferred",
        confidence={c: round(conf[c], 2) for c in CANONICAL_JOINTS},
    )
    return Inference(mapping, mapping.confidence, scale, unit, up, height, tuple(notes))


def _last_real(t: _Tree, leaf: int) -> int:
    """The leaf itself, or its nearest non-helper ancestor when the leaf is a nub/end joint."""
    k = leaf
    while k >= 0 and t.helper[k]:
        k = int(t.parent[k])
    return max(k, 0)


def _lateral_axis(t: _Tree, feet: list[int], legs: list[list[int]]) -> Array:
    """Unit horizontal axis from one leg to the other (sign arbitrary)."""
    d = t.pos[legs[0][0]] - t.pos[legs[1][0]]
    d[2] = 0.0
    n = np.linalg.norm(d)
    if n < 1e-9:
        raise SkeletonMappingError("the two hips are at the same place in the rest pose")
    return d / n


def _arm_pair(t: _Tree, cands: list[int], head_leaf: int) -> tuple[int, int]:
    """The two arm leaves: leaves grouped by the joint where their chain leaves the trunk; the two groups
    with the longest chains are the arms, each represented by its farthest leaf."""
    trunk = _path_to_root(t, head_leaf)
    groups: dict[int, tuple[float, int]] = {}
    for k in cands:
        path = _path_to_root(t, k)
        on = [j for j in path if j in trunk]
        first_off = path[len(on)] if len(on) < len(path) else k
        length = sum(float(np.linalg.norm(t.pos[path[i + 1]] - t.pos[path[i]])) for i in range(len(on) - 1, len(path) - 1))
        if first_off not in groups or length > groups[first_off][0]:
            groups[first_off] = (length, k)
    best = sorted(groups.values(), reverse=True)[:2]
    if len(best) < 2:
        raise SkeletonMappingError(f"cannot find two arms (leaf candidates: {[t.names[k] for k in cands]})")
    return best[0][1], best[1][1]


def _assign_sides(t: _Tree, legs, arms, lateral: Array, notes: list[str], path: str) -> dict[str, tuple[int, int]]:
    """Which leg / arm is left: from the names, checked against the geometry (forward from the toes)."""
    fwd = np.sum([t.pos[ch[-1]] - t.pos[ch[-2]] for ch in legs], axis=0)  # ankle -> toe points forward
    fwd[2] = 0.0
    left_axis = np.cross([0.0, 0.0, 1.0], fwd / max(np.linalg.norm(fwd), 1e-9))  # heading frame +y
    geo_leg0_left = float((t.pos[legs[0][0]] - t.pos[legs[1][0]]) @ left_axis) > 0
    shoulders = [_chain(t, _lca(t, arms[0], arms[1]), a)[0] for a in arms]
    geo_arm0_left = float((t.pos[shoulders[0]] - t.pos[shoulders[1]]) @ left_axis) > 0
    out = {}
    for part, items, geo0 in (("legs", [legs[0][0], legs[1][0]], geo_leg0_left), ("arms", list(arms), geo_arm0_left)):
        named = [_chain_side(t, k) for k in items]
        if named[0] and named[1] and named[0] != named[1]:
            name0_left = named[0] == "left"
            if name0_left != geo0:
                raise SkeletonMappingError(
                    f"{path}: {part}: the names say {t.names[items[0]]} is {named[0]}, the geometry says the opposite; "
                    "write the mapping by hand (motionkit mapping suggest gives a starting point)"
                )
            out[part] = (0, 1) if name0_left else (1, 0)
        elif named[0] and named[1]:
            raise SkeletonMappingError(f"{path}: ambiguous sides: {[t.names[k] for k in items]} are both {named[0]}")
        else:
            out[part] = (0, 1) if geo0 else (1, 0)
            notes.append(f"{part}: sides from geometry (names carry no side)")
    return out


def _chain_side(t: _Tree, k: int) -> str | None:
    """The side named by the joint or its nearest named ancestor below the trunk."""
    while k >= 0:
        s = normalise(t.names[k])[1]
        if s:
            return s
        k = int(t.parent[k])
        if k >= 0 and len(t.children[k]) > 2:
            break
    return None


def _trunk(t: _Tree, chain: list[int], arms: tuple[int, int], head_leaf: int, out: dict, conf: dict, path: str) -> None:
    """spine, chest, neck, head along the pelvis -> head chain: chest is where the arms branch off."""
    if len(chain) < 3:
        raise SkeletonMappingError(f"{path}: the trunk {[t.names[k] for k in chain]} is too short for spine, chest, neck, head")
    branch = _lca(t, arms[0], arms[1])
    below = [k for k in chain if k in _path_to_root(t, branch)]
    head_named = [k for k in chain if kind_score(normalise(t.names[k])[0], "head") > 0]
    head = head_named[0] if head_named else chain[-1]
    neck_named = [k for k in chain if kind_score(normalise(t.names[k])[0], "neck") > 0 and k != head]
    above = [k for k in chain if k not in below and k != head and chain.index(k) < chain.index(head)]
    chest = below[-1] if below else chain[0]
    neck = neck_named[0] if neck_named else (above[0] if above else None)
    if neck is None:
        raise SkeletonMappingError(f"{path}: no neck joint between the shoulders' branch and the head")
    spine = chain[0] if chain[0] != chest else chest
    out.update(spine=t.names[spine], chest=t.names[chest], neck=t.names[neck], head=t.names[head])
    conf.update(
        spine=1.0 if kind_score(normalise(t.names[spine])[0], "spine") else 0.7,
        chest=1.0 if (kind_score(normalise(t.names[chest])[0], "chest") or chest != spine) else 0.6,
        neck=1.0 if neck_named else 0.7,
        head=1.0 if head_named else 0.7,
    )


def _extent(t: _Tree, out: dict[str, str]) -> float:
    """Standing height without the head top, in file units, from bone lengths (pose independent):
    pelvis-to-head along the trunk, hip height below the pelvis, thigh + shin, ankle above the toe."""
    idx = {n: i for i, n in enumerate(t.names)}
    p = lambda c: t.pos[idx[out[c]]]
    seg = lambda a, b: float(np.linalg.norm(p(a) - p(b)))
    trunk = seg("pelvis", "spine") + seg("spine", "chest") + seg("chest", "neck") + seg("neck", "head")
    legs = [
        abs(p("pelvis")[2] - p(f"{s}_hip")[2]) + seg(f"{s}_hip", f"{s}_knee") + seg(f"{s}_knee", f"{s}_ankle")
        for s in ("left", "right")
    ]
    ankle = max(0.0, float(np.mean([p(f"{s}_ankle")[2] - p(f"{s}_toe")[2] for s in ("left", "right")])))
    return trunk + float(np.mean(legs)) + ankle


def _unit_scale(t: _Tree, out: dict[str, str], up: str) -> tuple[str, float, float]:
    """The unit that gives a human standing height (see :func:`_extent`)."""
    extent = _extent(t, out)
    if extent <= 0:
        raise SkeletonMappingError("the skeleton has no length")
    lo, hi = HUMAN_HEIGHT
    fits = [(u, s, extent * s + HEAD_TOP) for u, s in UNITS.items() if lo <= extent * s + HEAD_TOP <= hi]
    if fits:
        u, s, h = min(fits, key=lambda f: abs(f[2] - 1.7))
        return u, s, h
    s = (1.7 - HEAD_TOP) / extent
    return "custom", float(s), 1.7


def infer_units(data: BvhData) -> tuple[str, float, str]:
    """(unit, metres per unit, up axis) of an unmapped file: the top leaf's rise above the two lowest
    leaves (about the head joint above the feet) made human-sized; file units and y-up for no humanoid."""
    try:
        up, t = _upright_pose(data)
    except SkeletonMappingError:
        return "file", 1.0, "y"
    leaves = sorted({_last_real(t, k) for k in range(len(t.names)) if not t.children[k]}, key=lambda k: t.pos[k, 2])
    rise = float(t.pos[leaves[-1], 2] - 0.5 * (t.pos[leaves[0], 2] + t.pos[leaves[1], 2])) if len(leaves) >= 3 else 0.0
    lo, hi = HUMAN_HEIGHT
    fits = [(u, s) for u, s in UNITS.items() if rise > 0 and lo <= rise * s + HEAD_TOP <= hi]
    if fits:
        u, s = min(fits, key=lambda f: abs(rise * f[1] + HEAD_TOP - 1.7))
        return u, s, up
    return "m", 1.0, up


def standing_height(data: BvhData, mapping: SkeletonMapping, unit_scale: float | None = None) -> float:
    """Standing height (m) that ``mapping`` (with its unit scale, or ``unit_scale``) gives this file."""
    up, t = _upright_pose(data)
    return _extent(t, mapping.joints) * (unit_scale if unit_scale is not None else mapping.unit_scale) + HEAD_TOP


def fit_units(data: BvhData, mapping: SkeletonMapping) -> tuple[str, float, float]:
    """(unit, metres per unit, height) that make ``mapping``'s skeleton human-sized."""
    up, t = _upright_pose(data)
    return _unit_scale(t, mapping.joints, up)


def mapping_toml(m: SkeletonMapping, notes: tuple[str, ...] = ()) -> str:
    """A mapping as a reviewable TOML file (the format of ``motionkit/mappings``)."""
    lines = [f"# {n}" for n in notes]
    lines += [
        f'name = "{m.name}"',
        f'description = "{m.description}"',
        f"unit_scale = {m.unit_scale!r}",
        f'up_axis = "{m.up_axis}"',
    ]
    lines += ["", "[joints]"]
    for c in CANONICAL_JOINTS:
        conf = m.confidence.get(c)
        lines.append(f'{c} = "{m.joints[c]}"' + (f"  # confidence {conf:.2f}" if conf is not None else ""))
    return "\n".join(lines) + "\n"
