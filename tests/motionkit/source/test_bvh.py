"""BVH parsing and forward kinematics against analytic answers and scipy."""

from __future__ import annotations

import json
import tracemalloc

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import motionkit
from motionkit.errors import BvhError, MotionkitError, SkeletonMappingError
from motionkit.rotations import euler_to_matrix, matrix_from_quat, quat_from_matrix
from motionkit.source import bvh_frames, fk
from motionkit.source.bvh import parse_bvh_text
from motionkit.source.fk import euler_quats_soa, pose_bvh
from motionkit.source.ingest import bvh_to_motion, load_bvh
from motionkit.source.mapping import MAPPINGS_DIR
from motionkit.source.measure import human_height
from motionkit.source.synthetic import GaitConfig, gait_bvh_text, write_gait_bvh

TWO_JOINT = """HIERARCHY
ROOT root
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT elbow
  {
    OFFSET 100 0 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    End Site
    {
      OFFSET 50 0 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.5
10 20 30 90 0 0 0 0 0
0 0 0 0 0 0 0 0 90
"""


def test_two_joint_fk_is_analytic():
    d = parse_bvh_text(TWO_JOINT)
    m = bvh_to_motion(d, unit_scale=0.01, up_axis="z")  # metres, no axis change
    assert m.fps == pytest.approx(2.0)
    # frame 0: root at (0.1, 0.2, 0.3) rotated 90 deg about Z: child offset (1, 0, 0) -> (0, 1, 0)
    np.testing.assert_allclose(m.positions_w[0, 0], [0.1, 0.2, 0.3], atol=1e-12)
    np.testing.assert_allclose(m.positions_w[0, 1], [0.1, 1.2, 0.3], atol=1e-12)
    np.testing.assert_allclose(
        matrix_from_quat(m.quats_w[0, 1]), Rotation.from_euler("z", 90, degrees=True).as_matrix(), atol=1e-12
    )
    # frame 1: only the elbow rolls about X: position unchanged, orientation is that roll
    np.testing.assert_allclose(m.positions_w[1, 1], [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(m.quats_w[1, 1], [np.cos(np.pi / 4), np.sin(np.pi / 4), 0, 0], atol=1e-12)


def test_y_up_becomes_z_up():
    m = bvh_to_motion(parse_bvh_text(TWO_JOINT.replace("10 20 30", "0 100 0")), unit_scale=0.01, up_axis="y")
    # BVH +Y (up) -> +Z; BVH +X -> +Y
    np.testing.assert_allclose(m.positions_w[0, 0], [0.0, 0.0, 1.0], atol=1e-12)


@pytest.mark.parametrize("order", ["ZYX", "ZXY", "XYZ", "YXZ"])
def test_euler_orders_match_scipy(order):
    rng = np.random.default_rng(1)
    ang = rng.uniform(-np.pi, np.pi, (50, 3))
    ref = Rotation.from_euler(order, ang).as_matrix()  # upper case = intrinsic, the BVH convention
    np.testing.assert_allclose(euler_to_matrix(order, ang), ref, atol=1e-12)
    q = euler_quats_soa(order, ang.T[:, None, :])[:, 0].T
    np.testing.assert_allclose(matrix_from_quat(q), ref, atol=1e-12)


def test_quat_matrix_round_trip():
    rng = np.random.default_rng(2)
    r = Rotation.random(200, random_state=3).as_matrix()
    q = quat_from_matrix(r)
    np.testing.assert_allclose(matrix_from_quat(q), r, atol=1e-12)
    assert (q[:, 0] >= 0).all()
    del rng


def test_synthetic_gait_loads_with_mapping_and_speed(tmp_path):
    for speed in (0.6, 1.5, -0.8):
        p = write_gait_bvh(tmp_path / f"g{speed}.bvh", GaitConfig(speed=speed, duration=3.0))
        m = load_bvh(p)
        assert m.mapping is not None and m.mapping.name == "lafan1"
        assert m.positions_w.shape == (91, 22, 3) and m.quats_w.shape == (91, 22, 4)
        pel = m.canonical("pelvis")[1:]
        v = np.diff(pel[:, 0]) * m.fps
        assert v.mean() == pytest.approx(speed, rel=0.02)
        assert 1.5 < human_height(m) < 1.9
        assert m.positions_w[1:, :, 2].min() > -1e-6  # nothing below the floor


def test_public_api(tmp_path):
    p = write_gait_bvh(tmp_path / "g.bvh")
    m = motionkit.load_bvh(p)
    assert len(m.joint_names) == len(m.parents) == m.positions_w.shape[1]
    assert m.parents[0] == -1 and m.fps == pytest.approx(30.0, rel=1e-4)
    np.testing.assert_allclose(np.linalg.norm(m.quats_w, axis=-1), 1.0, atol=1e-12)


def test_info_json(tmp_path, capsys):
    from motionkit.cli import main

    p = write_gait_bvh(tmp_path / "g.bvh", GaitConfig(speed=1.2))
    assert main(["info", str(p), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["skeleton"] == "lafan1" and info["frames"] == 121 and info["tpose_first_frame"]
    assert info["forward_speed_median_mps"] == pytest.approx(1.2, abs=0.15)  # the median of a stride, not its mean


BAD = {
    "empty": ("", "empty"),
    "truncated": (TWO_JOINT.split("MOTION")[0], "MOTION"),
    "wrong_count": (TWO_JOINT.replace("0 0 0 0 0 0 0 0 90", "0 0 0 0 0 0 0 90"), "8 values, expected 9"),
    "non_numeric": (TWO_JOINT.replace("0 0 0 0 0 0 0 0 90", "0 0 0 0 0 x 0 0 90"), "non-numeric"),
    "nan": (TWO_JOINT.replace("0 0 0 0 0 0 0 0 90", "0 0 0 0 0 nan 0 0 90"), "non-finite"),
    "inf": (TWO_JOINT.replace("0 0 0 0 0 0 0 0 90", "0 0 0 0 0 inf 0 0 90"), "non-finite"),
    "channel": (TWO_JOINT.replace("CHANNELS 3 Zrotation", "CHANNELS 3 Wrotation"), "unknown channel"),
    "duplicate": (TWO_JOINT.replace("JOINT elbow", "JOINT root"), "duplicate joint"),
    "frames_mismatch": (TWO_JOINT.replace("Frames: 2", "Frames: 3"), "Frames says 3"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_raises_typed_error_with_line(case, tmp_path):
    text, needle = BAD[case]
    p = tmp_path / f"{case}.bvh"
    p.write_text(text)
    with pytest.raises(BvhError) as exc:
        load_bvh(p, unit_scale=0.01)
    assert needle in str(exc.value)
    assert str(p) in str(exc.value)
    if case in ("wrong_count", "non_numeric", "nan", "inf"):
        assert exc.value.line == 20  # the second frame line (1-based: MOTION is line 16)
        assert TWO_JOINT.split("\n")[exc.value.line - 1].startswith("0 0 0 0 0 0 0 0 90")


def test_any_valid_bvh_loads_raw_and_the_mapping_step_says_why_not(tmp_path):
    p = tmp_path / "two.bvh"
    p.write_text(TWO_JOINT)
    m = load_bvh(p)  # a two-joint arm is valid BVH: it loads, in file units, without canonical joints
    assert m.mapping is None and m.positions_w.shape == (2, 2, 3)
    assert "too few leaf joints" in m.meta["mapping_error"]
    np.testing.assert_allclose(load_bvh(p, unit_scale=0.01).positions_w, 0.01 * m.positions_w)
    from motionkit.retarget import retarget

    with pytest.raises(MotionkitError, match="mapping"):
        retarget(m)
    with pytest.raises(SkeletonMappingError, match="lafan1"):
        load_bvh(p, mapping="lafan1")


def test_mapping_naming_missing_joint(tmp_path):
    bad = tmp_path / "bad.toml"
    text = (MAPPINGS_DIR / "lafan1.toml").read_text().replace('"LeftHand"', '"LeftPaw"')
    bad.write_text(text)
    p = write_gait_bvh(tmp_path / "g.bvh")
    with pytest.raises(SkeletonMappingError) as exc:
        load_bvh(p, mapping=bad)
    assert "LeftPaw" in str(exc.value) and "LeftHand" in str(exc.value)


def test_mapping_file_must_name_all_canonical_joints(tmp_path):
    bad = tmp_path / "short.toml"
    bad.write_text('name = "x"\nunit_scale = 0.01\n[joints]\npelvis = "Hips"\n')
    from motionkit.source.mapping import load_mapping

    with pytest.raises(SkeletonMappingError, match="missing"):
        load_mapping(bad)


def test_generator_text_is_deterministic():
    assert gait_bvh_text(GaitConfig(seed=3)) == gait_bvh_text(GaitConfig(seed=3))


@pytest.mark.parametrize("case", ["wrong_count", "non_numeric", "nan", "inf"])
@pytest.mark.parametrize("chunk", [1, 7, 40])
def test_frame_lines_read_a_chunk_at_a_time_name_the_same_line(case, chunk, monkeypatch):
    """Chunks cut at line ends (down to one line each, or less than a line): the same error on the same line."""
    monkeypatch.setattr(bvh_frames, "CHUNK_CHARS", chunk)
    with pytest.raises(BvhError) as exc:
        parse_bvh_text(BAD[case][0])
    assert exc.value.line == 20 and BAD[case][1] in str(exc.value)


def test_a_take_read_and_posed_in_chunks_equals_it_read_in_one(monkeypatch):
    head, frames = gait_bvh_text(GaitConfig(duration=2.0)).split("MOTION\n")
    lines = frames.split("\n")
    text = head + "MOTION\n" + "\r\n".join(lines[:30]) + "\n" + "\n".join(lines[30:])  # frame lines in CR LF, then LF
    whole = parse_bvh_text(text)
    pos, quat = pose_bvh(whole, 0.01)
    monkeypatch.setattr(bvh_frames, "CHUNK_CHARS", 300)
    monkeypatch.setattr(fk, "FK_FRAMES", 7)
    parts = parse_bvh_text(text)
    assert np.array_equal(parts.values, whole.values) and parts.num_frames == 61
    assert all(np.array_equal(a, b) for a, b in zip(pose_bvh(parts, 0.01), (pos, quat), strict=True))


def _ingest_peak(path) -> int:
    tracemalloc.start()
    load_bvh(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def test_ingest_memory_grows_by_the_values_and_the_motion_only(tmp_path):
    """Peak allocations per extra frame of load_bvh: the (T, C) values and the motion's positions and
    orientations (1.8 KB for the synthetic skeleton); a reader that splits every frame line into its own string
    and counts tokens with per-byte integers takes 15 KB."""
    paths = [write_gait_bvh(tmp_path / f"w{n}.bvh", GaitConfig(duration=n / 30.0)) for n in (6000, 12000)]
    m = load_bvh(paths[0])
    per_frame = (m.positions_w.nbytes + m.quats_w.nbytes) / m.num_frames + 8 * 69  # the motion and the 69 channels
    grown = (_ingest_peak(paths[1]) - _ingest_peak(paths[0])) / 6000
    assert grown < 1.25 * per_frame


def test_a_last_frame_line_keeps_its_tail_and_an_error_past_the_chunk_names_its_line(monkeypatch):
    """Only whole blank lines end the frames: a no-break space after the last value is not a number. And numpy
    refuses some spellings that float reads (``1_0``): the first value neither reads is found past its chunk."""
    two = TWO_JOINT.rstrip("\n")
    with pytest.raises(BvhError, match="could not be read as numbers"):
        parse_bvh_text(two + "\u00a0\n\n")
    monkeypatch.setattr(bvh_frames, "CHUNK_CHARS", 1)
    text = two.replace("10 20 30 90", "10 20 30 9_0").replace("0 0 0 0 0 0 0 0 90", "0 0 0 0 0 x 0 0 90")
    with pytest.raises(BvhError, match="non-numeric value 'x'") as exc:
        parse_bvh_text(text)
    assert exc.value.line == 20
