"""The numpy FK against MuJoCo's own: poses (mj_kinematics) and twists (mj_objectVelocity)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from motionkit.robot.h1 import FOOT_BODIES, load_h1
from motionkit.robot.kinematics import KinematicTree, body_velocities, forward_kinematics


@pytest.fixture(scope="module")
def h1():
    return load_h1()


def _random_states(h1, n: int, seed: int = 0):
    m = h1.model
    rng = np.random.default_rng(seed)
    q = np.zeros((n, m.nq))
    q[:, :3] = rng.normal(size=(n, 3))
    quat = rng.normal(size=(n, 4))
    q[:, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    q[:, 7:] = rng.uniform(h1.joint_limits[:, 0], h1.joint_limits[:, 1], (n, m.nq - 7))
    return q, rng.normal(size=(n, m.nv))


def _mujoco(m, q, qd):
    d = mujoco.MjData(m)
    pos, rot, lin, ang = [], [], [], []
    v6 = np.zeros(6)
    for qi, vi in zip(q, qd, strict=True):
        d.qpos[:], d.qvel[:] = qi, vi
        mujoco.mj_forward(m, d)  # poses and cvel
        pos.append(d.xpos.copy())
        rot.append(d.xmat.reshape(-1, 3, 3).copy())
        li, ai = [], []
        for b in range(m.nbody):
            mujoco.mj_objectVelocity(
                m, d, mujoco.mjtObj.mjOBJ_XBODY, b, v6, 0
            )  # at the body frame origin, world axes: [ang, lin]
            ai.append(v6[:3].copy())
            li.append(v6[3:].copy())
        lin.append(li)
        ang.append(ai)
    return np.array(pos), np.array(rot), np.array(lin), np.array(ang)


def test_poses_and_twists_match_mujoco(h1):
    m = h1.model
    tree = KinematicTree.from_model(m)
    q, qd = _random_states(h1, 16)
    pos, rot, lin, ang = _mujoco(m, q, qd)
    poses = forward_kinematics(tree, q)
    np.testing.assert_allclose(poses.pos_w[:, 1:], pos[:, 1:], atol=1e-12)
    np.testing.assert_allclose(poses.rot_w[:, 1:], rot[:, 1:], atol=1e-12)
    tw = body_velocities(tree, poses, qd)
    np.testing.assert_allclose(tw.lin_w[:, 1:], lin[:, 1:], atol=1e-10)
    np.testing.assert_allclose(tw.ang_w[:, 1:], ang[:, 1:], atol=1e-10)


def test_a_body_subset_matches_the_full_tree(h1):
    m = h1.model
    tree = KinematicTree.from_model(m)
    q, qd = _random_states(h1, 8, seed=1)
    feet = [tree.body_id(b) for b in FOOT_BODIES]
    sub = forward_kinematics(tree, q, feet)
    full = forward_kinematics(tree, q)
    assert set(feet) <= set(sub.bodies) and len(sub.bodies) < len(full.bodies)
    for b in sub.bodies:
        np.testing.assert_allclose(sub.pos_w[:, b], full.pos_w[:, b], atol=1e-14)
        np.testing.assert_allclose(sub.rot_w[:, b], full.rot_w[:, b], atol=1e-14)
    t_sub, t_full = body_velocities(tree, sub, qd), body_velocities(tree, full, qd)
    np.testing.assert_allclose(t_sub.lin_w[:, feet], t_full.lin_w[:, feet], atol=1e-12)
