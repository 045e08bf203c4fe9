"""The H1 model and its URDF export."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from motionkit.errors import RobotModelError
from motionkit.robot.feet import FootGeometry, standing_base_height
from motionkit.robot.h1 import (
    FOOT_SOLE_DEPTH,
    H1_JOINTS,
    H1_SITES,
    h1_tree,
    joint_ids,
    joint_span,
    load_h1,
    resolve_h1_mjcf,
)
from motionkit.robot.kinematics import forward_kinematics
from motionkit.robot.urdf import cached_urdf_path
from motionkit.rotations import matrix_from_quat, quat_from_axis_angle


def test_h1_facts():
    h1 = load_h1()
    assert h1.joint_names == H1_JOINTS and len(H1_JOINTS) == 19
    assert h1.joint_limits.shape == (19, 2) and (h1.joint_limits[:, 0] < h1.joint_limits[:, 1]).all()
    assert 1.7 < h1.height < 1.9
    assert "pelvis" in h1.body_names and "torso_link" in h1.body_names
    assert h1.nq == 26


def test_user_path_must_exist(tmp_path):
    with pytest.raises(RobotModelError):
        resolve_h1_mjcf(tmp_path / "nope.xml")


def test_urdf_fk_matches_mjcf():
    import pinocchio as pin

    h1 = load_h1()
    m = h1.model
    d = mujoco.MjData(m)
    pm = pin.buildModelFromUrdf(str(cached_urdf_path()), pin.JointModelFreeFlyer())
    pd = pm.createData()
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(50):
        q = np.zeros(m.nq)
        q[:3] = rng.normal(size=3)
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        q[3:7] = quat
        q[7:] = rng.uniform(h1.joint_limits[:, 0], h1.joint_limits[:, 1])
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        qp = np.zeros(pm.nq)
        qp[:3] = q[:3]
        qp[3:7] = [quat[1], quat[2], quat[3], quat[0]]
        for i, n in enumerate(H1_JOINTS):
            qp[pm.joints[pm.getJointId(n)].idx_q] = q[7 + i]
        pin.framesForwardKinematics(pm, pd, qp)
        for b in range(1, m.nbody):
            worst = max(worst, np.abs(pd.oMf[pm.getFrameId(m.body(b).name)].translation - d.xpos[b]).max())
        for s in H1_SITES:
            worst = max(worst, np.abs(pd.oMf[pm.getFrameId(s)].translation - d.site(s).xpos).max())
    assert worst < 1e-3


def test_lowest_foot_point_below_its_body_for_any_orientation():
    feet = FootGeometry.from_model(load_h1().model)
    flat = np.eye(3)[None]
    assert feet.lowest_offsets(0, flat)[0] == pytest.approx(-FOOT_SOLE_DEPTH, abs=0.01)  # the sole of a flat foot
    pitched = matrix_from_quat(quat_from_axis_angle(np.array([0.0, 1.0, 0.0]), np.array([0.3])))
    assert feet.lowest_offsets(1, pitched)[0] < feet.lowest_offsets(1, flat)[0] - 0.01  # a tilted foot reaches lower
    pos = np.array([[[0.0, 0.1, 0.2], [0.0, -0.1, 0.3]]])
    rot = np.stack([flat[0], pitched[0]])[None]
    z = feet.heights_of_feet(pos, rot)[0]
    assert z[0] == pytest.approx(0.2 + feet.lowest_offsets(0, flat)[0]) and z[1] == pytest.approx(
        0.3 + feet.lowest_offsets(1, pitched)[0]
    )


def test_standing_base_height_puts_the_lowest_foot_point_on_the_ground():
    """At the returned pelvis height, FK of the pose (motionkit's own, not MuJoCo's) has its lowest foot
    point at z = 0, for a batch of bent-leg poses of any leading shape."""
    h1 = load_h1()
    feet, tree = FootGeometry.from_model(h1.model), h1_tree()
    joints = np.random.default_rng(0).uniform(-0.3, 0.3, (2, 3, len(H1_JOINTS)))
    height = standing_base_height(h1.model, joints)
    assert height.shape == (2, 3) and (height > 0.5).all()
    q = np.zeros((2, 3, h1.model.nq))
    q[..., 2], q[..., 3], q[..., 7:] = height, 1.0, joints
    poses = forward_kinematics(tree, q.reshape(6, -1), list(feet.bodies))
    np.testing.assert_allclose(feet.sole_heights(poses.pos_w, poses.rot_w).min(-1), 0.0, atol=1e-9)


def test_joint_span_is_the_slice_of_adjacent_joints_only():
    span = joint_span("left_hip_pitch", "left_knee", "left_ankle")
    assert list(range(len(H1_JOINTS)))[span] == list(joint_ids("left_hip_pitch", "left_knee", "left_ankle"))
    with pytest.raises(KeyError, match="not adjacent"):
        joint_span("left_ankle", "right_hip_yaw", "left_knee")


def test_the_leg_length_and_pelvis_offset_constants_are_the_models():
    from motionkit.robot.h1 import FOOT_SOLE_DEPTH, H1_LEG_LENGTH, PELVIS_FROM_HIP_CENTER_B, default_qpos, h1_tree, load_h1

    tree = h1_tree()
    poses = forward_kinematics(tree, default_qpos(load_h1())[None])  # zero joints, identity base
    pos = lambda b: poses.pos_w[0, tree.body_id(b)]
    for side in ("left", "right"):
        thigh = np.linalg.norm(pos(f"{side}_knee_link") - pos(f"{side}_hip_pitch_link"))
        shank = np.linalg.norm(pos(f"{side}_ankle_link") - pos(f"{side}_knee_link"))
        assert thigh + shank == pytest.approx(H1_LEG_LENGTH, abs=1e-4)
    hip_c = 0.5 * (pos("left_hip_pitch_link") + pos("right_hip_pitch_link"))
    np.testing.assert_allclose(pos("pelvis") - hip_c, PELVIS_FROM_HIP_CENTER_B, atol=1e-4)  # zero pose: pelvis frame = world
    assert 0.05 < FOOT_SOLE_DEPTH < 0.09


def test_the_h1_without_its_visual_meshes_has_the_same_bodies_joints_inertias_and_collision_geoms():
    bare, full = load_h1(), load_h1(visual=True)
    assert bare.model.nmesh == 0 and full.model.nmesh > 0 and bare.model.ngeom < full.model.ngeom
    for field in ("body_pos", "body_quat", "body_mass", "body_inertia", "body_ipos", "body_iquat", "jnt_axis", "jnt_range"):
        assert np.array_equal(getattr(bare.model, field), getattr(full.model, field)), field
    collision = lambda m: [  # every geom that can touch anything, field by field
        (m.geom_bodyid[g], m.geom_type[g], m.geom_group[g], *m.geom_size[g], *m.geom_pos[g], *m.geom_quat[g], *m.geom_friction[g])
        for g in range(m.ngeom)
        if m.geom_contype[g] or m.geom_conaffinity[g]
    ]
    assert collision(bare.model) == collision(full.model) and len(collision(bare.model)) > 0
    assert bare.height == full.height and np.array_equal(bare.effort_limits, full.effort_limits)
    assert [bare.model.site(s).name for s in range(bare.model.nsite)] == [
        full.model.site(s).name for s in range(full.model.nsite)
    ]
