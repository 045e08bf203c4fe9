"""Automatic skeleton mapping: shipped mappings re-derived, synthetic skeletons renamed into the common
naming families (Mixamo, 3ds Max Biped, Rigify, HumanIK, Xsens MVN, Rokoko, Vicon/ASF, OptiTrack Motive and
others; with helper joints, a second chest and neck, shuffled children, other units) mapped correctly, sides
never swapped."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np
import pytest

from motionkit.errors import SkeletonMappingError
from motionkit.source.automap import infer_mapping, mapping_toml
from motionkit.source.bvh import BvhData, BvhJoint, format_bvh, parse_bvh_text, read_bvh
from motionkit.source.ingest import load_bvh
from motionkit.source.joint_names import normalise
from motionkit.source.mapping import CANONICAL_JOINTS, builtin_mappings, detect_mapping
from motionkit.source.synthetic import GaitConfig, gait_bvh_text

LAFAN = builtin_mappings()["lafan1"].joints  # canonical -> LaFAN1-style name (the synthetic skeleton's)

FAMILIES: dict[str, dict[str, str]] = {
    "mixamo": {n: f"mixamorig:{n}" for n in ("Hips", "Spine", "Spine1", "Spine2", "Neck", "Head")}
    | {f"{s}{p}": f"mixamorig:{s}{q}" for s in ("Left", "Right") for p, q in (
        ("UpLeg", "UpLeg"), ("Leg", "Leg"), ("Foot", "Foot"), ("Toe", "ToeBase"), ("Shoulder", "Shoulder"),
        ("Arm", "Arm"), ("ForeArm", "ForeArm"), ("Hand", "Hand"))},
    "biped": {"Hips": "Bip01 Pelvis", "Spine": "Bip01 Spine", "Spine1": "Bip01 Spine1", "Spine2": "Bip01 Spine2",
              "Neck": "Bip01 Neck", "Head": "Bip01 Head"}
    | {f"{s}{p}": f"Bip01 {s[0]} {q}" for s in ("Left", "Right") for p, q in (
        ("UpLeg", "Thigh"), ("Leg", "Calf"), ("Foot", "Foot"), ("Toe", "Toe0"), ("Shoulder", "Clavicle"),
        ("Arm", "UpperArm"), ("ForeArm", "Forearm"), ("Hand", "Hand"))},
    "rigify": {"Hips": "hips", "Spine": "spine", "Spine1": "spine.001", "Spine2": "chest", "Neck": "neck", "Head": "head"}
    | {f"{s}{p}": f"{q}.{s[0]}" for s in ("Left", "Right") for p, q in (
        ("UpLeg", "thigh"), ("Leg", "shin"), ("Foot", "foot"), ("Toe", "toe"), ("Shoulder", "shoulder"),
        ("Arm", "upper_arm"), ("ForeArm", "forearm"), ("Hand", "hand"))},
    "cmu_alt": {"Hips": "Hips", "Spine": "lowerback", "Spine1": "Chest", "Spine2": "Chest2", "Neck": "Neck", "Head": "Head"}
    | {f"{s}{p}": f"{s}{q}" for s in ("Left", "Right") for p, q in (
        ("UpLeg", "Hip"), ("Leg", "Knee"), ("Foot", "Ankle"), ("Toe", "Toe"), ("Shoulder", "Collar"),
        ("Arm", "Shoulder"), ("ForeArm", "Elbow"), ("Hand", "Wrist"))},
    "lower_prefixed": {n: f"char1:{n.lower()}" for n in ("Hips", "Spine", "Spine1", "Spine2", "Neck", "Head")}
    | {f"{s}{p}": f"char1:{s[0].lower()}_{q}" for s in ("Left", "Right") for p, q in (
        ("UpLeg", "thigh"), ("Leg", "knee"), ("Foot", "ankle"), ("Toe", "toe"), ("Shoulder", "clavicle"),
        ("Arm", "upperarm"), ("ForeArm", "elbow"), ("Hand", "wrist"))},
    "truebones": {n: n for n in ("Hips", "Spine", "Spine1", "Spine2", "Neck", "Head")}
    | {f"{s}{p}": f"{s}{q}" for s in ("Left", "Right") for p, q in (
        ("UpLeg", "UpLeg"), ("Leg", "Leg"), ("Foot", "Foot"), ("Toe", "ToeBase"), ("Shoulder", "Shoulder"),
        ("Arm", "Arm"), ("ForeArm", "ForeArm"), ("Hand", "Hand"))},
    "humanik": {n: f"Character1_{n}" for n in ("Hips", "Spine", "Spine1", "Spine2", "Neck", "Head")}
    | {f"{s}{p}": f"Character1_{s}{q}" for s in ("Left", "Right") for p, q in (
        ("UpLeg", "UpLeg"), ("Leg", "Leg"), ("Foot", "Foot"), ("Toe", "ToeBase"), ("Shoulder", "Shoulder"),
        ("Arm", "Arm"), ("ForeArm", "ForeArm"), ("Hand", "Hand"))},
    "xsens_mvn": {"Hips": "Pelvis", "Spine": "L5", "Spine1": "L3", "Spine2": "T8", "Neck": "Neck", "Head": "Head"}
    | {f"{s}{p}": f"{s}{q}" for s in ("Left", "Right") for p, q in (
        ("UpLeg", "UpperLeg"), ("Leg", "LowerLeg"), ("Foot", "Foot"), ("Toe", "Toe"), ("Shoulder", "Shoulder"),
        ("Arm", "UpperArm"), ("ForeArm", "ForeArm"), ("Hand", "Hand"))},
    "rokoko": {n: n for n in ("Hips", "Spine", "Spine1", "Spine2", "Neck", "Head")}
    | {f"{s}{p}": f"{s}{q}" for s in ("Left", "Right") for p, q in (
        ("UpLeg", "Thigh"), ("Leg", "Shin"), ("Foot", "Foot"), ("Toe", "Toe"), ("Shoulder", "Shoulder"),
        ("Arm", "Arm"), ("ForeArm", "ForeArm"), ("Hand", "Hand"))},
    "vicon_asf": {"Hips": "root", "Spine": "lowerback", "Spine1": "upperback", "Spine2": "thorax", "Neck": "lowerneck", "Head": "head"}
    | {f"{s}{p}": f"{s[0].lower()}{q}" for s in ("Left", "Right") for p, q in (
        ("UpLeg", "femur"), ("Leg", "tibia"), ("Foot", "foot"), ("Toe", "toes"), ("Shoulder", "clavicle"),
        ("Arm", "humerus"), ("ForeArm", "radius"), ("Hand", "hand"))},
    "optitrack": {"Hips": "Skeleton_Hip", "Spine": "Skeleton_Ab", "Spine1": "Skeleton_Spine1", "Spine2": "Skeleton_Chest",
                  "Neck": "Skeleton_Neck", "Head": "Skeleton_Head"}
    | {f"{s}{p}": f"Skeleton_{s[0]}{q}" for s in ("Left", "Right") for p, q in (
        ("UpLeg", "Thigh"), ("Leg", "Shin"), ("Foot", "Foot"), ("Toe", "Toe"), ("Shoulder", "Shoulder"),
        ("Arm", "UArm"), ("ForeArm", "FArm"), ("Hand", "Hand"))},
}  # fmt: skip


def _synthetic(seconds: float = 1.0) -> BvhData:
    return parse_bvh_text(gait_bvh_text(GaitConfig(duration=seconds, speed=1.2)), "synthetic.bvh")


def _rename(d: BvhData, names: dict[str, str]) -> BvhData:
    return dataclasses.replace(d, joints=tuple(dataclasses.replace(j, name=names.get(j.name, j.name)) for j in d.joints))


def _scale(d: BvhData, factor: float) -> BvhData:
    """The same skeleton in another unit: offsets and position channels times ``factor``."""
    joints, cols, vals = [], [], d.values.copy()
    c = 0
    for j in d.joints:
        joints.append(dataclasses.replace(j, offset=tuple(factor * x for x in j.offset),
                                          end_site=None if j.end_site is None else tuple(factor * x for x in j.end_site)))  # fmt: skip
        cols += [c + i for i, ch in enumerate(j.channels) if ch.endswith("position")]
        c += len(j.channels)
    vals[:, cols] *= factor
    return dataclasses.replace(d, joints=tuple(joints), values=vals)


def _insert_helper(d: BvhData, child: str, helper: str) -> BvhData:
    """A zero-length joint with three (zero) rotation channels between ``child`` and its parent."""
    k = [j.name for j in d.joints].index(child)
    parent = d.joints[k].parent
    joints = list(d.joints)
    joints.insert(k, BvhJoint(helper, parent, (0.0, 0.0, 0.0), ("Zrotation", "Xrotation", "Yrotation"), None))
    fixed = []
    for i, j in enumerate(joints):
        p = j.parent if i == k else (j.parent + (1 if j.parent >= k else 0) if j.parent >= 0 else -1)
        if i == k + 1:
            p = k
        fixed.append(dataclasses.replace(j, parent=p))
    col = sum(len(j.channels) for j in d.joints[:k])
    vals = np.insert(d.values, [col] * 3, 0.0, axis=1)
    return dataclasses.replace(d, joints=tuple(fixed), values=vals)


def _shuffle_children(d: BvhData, seed: int) -> BvhData:
    """The same skeleton with sibling order shuffled (a different DFS order; columns permuted to match)."""
    rng = np.random.default_rng(seed)
    kids: dict[int, list[int]] = {}
    for i, j in enumerate(d.joints):
        kids.setdefault(j.parent, []).append(i)
    order: list[int] = []

    def visit(i: int) -> None:
        order.append(i)
        for c in rng.permutation(kids.get(i, [])):
            visit(int(c))

    for r in kids[-1]:
        visit(r)
    new_index = {old: n for n, old in enumerate(order)}
    starts = np.cumsum([0] + [len(j.channels) for j in d.joints])
    cols = np.concatenate([np.arange(starts[i], starts[i + 1]) for i in order])
    joints = tuple(dataclasses.replace(d.joints[i], parent=new_index.get(d.joints[i].parent, -1)) for i in order)
    return dataclasses.replace(d, joints=joints, values=d.values[:, cols])


def _expected(names: dict[str, str]) -> dict[str, str]:
    return {c: names.get(LAFAN[c], LAFAN[c]) for c in CANONICAL_JOINTS}


@pytest.mark.parametrize("family", sorted(FAMILIES))
@pytest.mark.parametrize("unit,factor", [("cm", 1.0), ("m", 0.01), ("inch", 1 / 2.54)])
def test_naming_families_map_correctly_in_any_unit(family, unit, factor, tmp_path):
    d = _scale(_rename(_synthetic(), FAMILIES[family]), factor)
    if family == "cmu_alt":
        d = _insert_helper(d, "LeftHip", "LHipJoint")
        d = _insert_helper(d, "RightHip", "RHipJoint")
    inf = infer_mapping(d)
    assert inf.mapping.joints == _expected(FAMILIES[family])
    assert inf.unit == unit and inf.up_axis == "y"
    assert min(inf.confidence.values()) >= 0.5
    # the BVH written out and loaded through the public API gets the same mapping and a human height
    p = tmp_path / "clip.bvh"
    p.write_text(format_bvh(d))
    m = load_bvh(p)
    assert m.mapping is not None and m.mapping.origin == "inferred" and m.mapping.joints == inf.mapping.joints
    from motionkit.source.measure import human_height

    assert 1.5 < human_height(m) < 1.95


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_helpers_and_shuffled_children(seed):
    d = _rename(_synthetic(), FAMILIES["mixamo"])
    d = _insert_helper(d, "mixamorig:Spine", "mixamorig:SpineHelper")
    d = _insert_helper(d, "mixamorig:LeftArm", "mixamorig:LeftArmTwistRoot")
    d = _shuffle_children(d, seed)
    assert infer_mapping(d).mapping.joints == _expected(FAMILIES["mixamo"])


@pytest.mark.parametrize("family", ["mixamo", "xsens_mvn", "rokoko", "humanik"])
def test_a_second_chest_and_a_second_neck_keep_the_mapping(family):
    names = FAMILIES[family]
    d = _insert_helper(_rename(_synthetic(), names), names["Neck"], names["Spine2"] + "_B")  # chest, chest_B, neck
    d = _insert_helper(d, names["Head"], names["Neck"] + "1")  # neck, neck1, head
    assert infer_mapping(d).mapping.joints == _expected(names)


def test_left_and_right_are_never_swapped():
    """The left hip is on the +y side of the heading frame; names that say otherwise are refused."""
    d = _rename(_synthetic(), FAMILIES["rigify"])
    inf = infer_mapping(d)
    m = load_bvh_from(d, inf.mapping)
    heading_left = _left_axis(m)
    lh, rh = m.canonical("left_hip"), m.canonical("right_hip")
    assert (np.sum((lh - rh) * heading_left, axis=1) > 0).all()
    # swap only the leg names: names and geometry disagree -> a clear error, never a silent guess
    swapped = {"thigh.L": "thigh.R", "thigh.R": "thigh.L", "shin.L": "shin.R", "shin.R": "shin.L",
               "foot.L": "foot.R", "foot.R": "foot.L", "toe.L": "toe.R", "toe.R": "toe.L"}  # fmt: skip
    with pytest.raises(SkeletonMappingError, match="geometry"):
        infer_mapping(_rename(d, swapped))


def test_sides_from_geometry_when_names_carry_none():
    anon = {n: f"joint{k:02d}" for k, n in enumerate(j.name for j in _synthetic().joints)}
    inf = infer_mapping(_rename(_synthetic(), anon))
    assert inf.mapping.joints == _expected(anon)
    assert any("geometry" in n for n in inf.notes)


def test_ambiguous_input_is_an_error_listing_candidates():
    d = _synthetic()
    few = BvhData(d.path, d.joints[:5], d.frame_time, d.values[:, : sum(len(j.channels) for j in d.joints[:5])])
    with pytest.raises(SkeletonMappingError, match="leaf joints|candidates"):
        infer_mapping(few)


def load_bvh_from(d: BvhData, mapping):
    from motionkit.source.ingest import bvh_to_motion

    m = bvh_to_motion(d, mapping.unit_scale, mapping.up_axis)
    return dataclasses.replace(m, mapping=mapping)


def _left_axis(m) -> np.ndarray:
    """Heading-frame +y per frame, from the pelvis forward direction (toes ahead of the ankles)."""
    fwd = (m.canonical("left_toe") - m.canonical("left_ankle")) + (m.canonical("right_toe") - m.canonical("right_ankle"))
    fwd[:, 2] = 0
    fwd /= np.linalg.norm(fwd, axis=1, keepdims=True)
    return np.cross([0.0, 0.0, 1.0], fwd)


def test_normalise_reads_prefixes_and_side_markers():
    cases = {
        "mixamorig:LeftUpLeg": ("upleg", "left"),
        "Bip01 L Thigh": ("thigh", "left"),
        "thigh.R": ("thigh", "right"),
        "LHipJoint": ("hipjoint", "left"),
        "l_knee": ("knee", "left"),
        "UpperLeg_R": ("upperleg", "right"),
        "LowerBack": ("lowerback", None),
        "Root": ("root", None),
    }
    for name, want in cases.items():
        assert normalise(name) == want, name


def test_mapping_suggest_cli_writes_a_loadable_toml(tmp_path, capsys):
    from motionkit.cli import main
    from motionkit.source.mapping import load_mapping

    p = tmp_path / "mixamo.bvh"
    p.write_text(format_bvh(_rename(_synthetic(), FAMILIES["mixamo"])))
    assert main(["mapping", "suggest", str(p)]) == 0
    toml = tmp_path / "my.toml"
    toml.write_text(capsys.readouterr().out)
    m = load_mapping(toml)
    assert m.joints == _expected(FAMILIES["mixamo"]) and m.unit_scale == 0.01
    assert load_bvh(p, mapping=toml).mapping.origin == "file"
    assert main(["info", str(p)]) == 0
    assert "inferred" in capsys.readouterr().out
    inferred = infer_mapping(read_bvh(p)).mapping
    assert "# confidence 1.00" in mapping_toml(inferred) and "# confidence" not in mapping_toml(m)


SHARED = os.environ.get("MOTIONKIT_SHARED_DATA")


@pytest.mark.shared
@pytest.mark.skipif(not SHARED, reason="$MOTIONKIT_SHARED_DATA not set: real-data test skipped")
def test_every_shared_file_re_derives_its_shipped_mapping():
    files = sorted(Path(SHARED).glob("*/*.bvh"))
    assert files
    for f in files:
        d = read_bvh(f)
        shipped = detect_mapping([j.name for j in d.joints])
        inf = infer_mapping(d)
        assert inf.mapping.joints == shipped.joints, f.name
        assert inf.unit_scale == pytest.approx(shipped.unit_scale), f.name
        assert inf.up_axis == shipped.up_axis, f.name


@pytest.mark.shared
@pytest.mark.skipif(not SHARED, reason="$MOTIONKIT_SHARED_DATA not set: real-data test skipped")
@pytest.mark.parametrize("rel", ["lafan1/walk1_subject1_walk.bvh", "bandai/dataset-2_walk_normal_001.bvh", "cmu/02_01.bvh"])
def test_inferred_mapping_retargets_like_the_shipped_one(rel):
    """Same metrics within 1 % (here: identical), the CMU take at 120 fps included, both retargeted with the
    preset an inferred mapping gets (the default, its widths scaled to the file's frame rate; a shipped
    skeleton's own preset may differ, as Bandai's stance settings do)."""
    from motionkit.retarget import preset_for, retarget
    from motionkit.retarget.quality import evaluate

    path = Path(SHARED) / rel
    shipped = load_bvh(path)
    inferred = load_bvh(path, mapping=infer_mapping(read_bvh(path)).mapping)
    assert shipped.mapping.origin == "shipped" and inferred.mapping.origin == "inferred"
    n = min(shipped.num_frames, int(8 * shipped.fps))
    a, b = shipped.slice(0, n), inferred.slice(0, n)
    cfg = preset_for(None, shipped.fps)
    qa, qb = evaluate(retarget(a, cfg), a, cfg=cfg), evaluate(retarget(b, cfg), b, cfg=cfg)
    for k, v in qa.items():
        assert qb[k] == pytest.approx(v, rel=0.01, abs=1e-6), k
