"""The H1 model and its URDF export."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from motionkit.errors import RobotModelError
from motionkit.robot.h1 import H1_JOINTS, H1_SITES, load_h1, resolve_h1_mjcf
from motionkit.robot.urdf import cached_urdf_path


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
