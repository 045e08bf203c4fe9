"""The compiled IK step builds mink's QP (H, c and the step's bounds) and integrates as ``mj_integratePos`` does."""

from __future__ import annotations

import dataclasses

import mink
import mujoco
import numpy as np
import pytest

from motionkit.compiled import HAVE_NUMBA
from motionkit.errors import RetargetError
from motionkit.retarget import preset_for
from motionkit.retarget.ik_kernel import KernelLimits, KernelModel, KernelStep
from motionkit.retarget.ik_terms import FrameTargets, PostureResidual, StackedLimits
from motionkit.retarget.mink_ik import MinkSolver
from motionkit.retarget.targets import build_targets
from motionkit.robot.h1 import default_qpos, load_h1
from motionkit.rotations import quat_from_axis_angle
from motionkit.source.ingest import load_bvh
from motionkit.source.synthetic import GaitConfig, write_gait_bvh

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="numba is not installed")


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _frames():
    """The retarget's frame targets plus a site with an orientation cost (a site's offset and rotation in its body)."""
    targets = preset_for("lafan1").targets
    frames = [(t.robot_frame, t.frame_type) for t in targets] + [("left_sole", "site")]
    pos_cost = np.array([t.position_weight for t in targets] + [2.0])
    ori_cost = np.array([t.orientation_weight for t in targets] + [0.5])
    return frames, pos_cost, ori_cost


def _mink_problem(model, conf, frames: FrameTargets, posture: PostureResidual, limits: StackedLimits, dt, damping, spent):
    res = [frames.compute_qp_residual(conf)[:2], posture.compute_qp_residual(conf)[:2]]
    w, e = np.concatenate([r[0] for r in res]), np.concatenate([r[1] for r in res])
    lower, upper = limits.bounds(conf, dt, spent)
    return w.T @ w + damping * np.eye(model.nv), -(e @ w), lower, upper


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("near", [0.0, 1e-9, 1e-6])
def test_the_compiled_qp_is_minks(seed, near):
    """Random bent H1s and targets (``near`` > 0: at the frames' own poses, the small-angle branches), with and
    without a predicted start's spent motion, with the speed limits and without: H, c and the bounds agree."""
    h1 = load_h1()
    model, rng = h1.model, np.random.default_rng(seed)
    frames, pos_cost, ori_cost = _frames()
    q = default_qpos(h1)
    q[:3] += rng.normal(0.0, 0.2, 3)
    q[3:7] = quat_from_axis_angle(_unit(rng.normal(size=3)), rng.uniform(0.0, 3.0))
    q[7:] = rng.uniform(h1.joint_limits[:, 0] - 0.05, h1.joint_limits[:, 1] + 0.05)  # some joints out of range
    conf = mink.Configuration(model)
    conf.update(q)
    ours = FrameTargets(model, frames, pos_cost, ori_cost)
    k = len(frames)
    if near:
        poses = np.array([conf.get_transform_frame_to_world(n, t).wxyz_xyz for n, t in frames])
        ours.set_targets(_unit(poses[:, :4] + rng.normal(0, near, (k, 4))), poses[:, 4:] + near)
    else:
        ours.set_targets(quat_from_axis_angle(_unit(rng.normal(size=(k, 3))), rng.uniform(0, 3, k)), rng.normal(0, 0.5, (k, 3)))
    cost = rng.uniform(0.0, 0.5, model.nv)
    posture = PostureResidual(model, cost, default_qpos(h1))
    speeds = dict(zip(h1.joint_names, rng.uniform(1.0, 20.0, len(h1.joint_names)), strict=True))
    row_cost = np.repeat(np.stack([pos_cost, ori_cost], -1), 3, axis=-1)
    step = KernelStep(KernelModel.build(model, frames, row_cost, cost, default_qpos(h1)), 1e-3)
    position = mink.ConfigurationLimit(model)
    for limits in (StackedLimits(position, mink.VelocityLimit(model, speeds)), StackedLimits(position)):
        for spent in (None, rng.normal(0.0, 0.02, model.nv)):
            want = _mink_problem(model, conf, ours, posture, limits, 1 / 30, 1e-3, spent)
            got = step.problem(q, ours.targets, KernelLimits.from_stacked(limits), 1 / 30, spent)
            assert np.allclose(got[0], want[0], rtol=1e-10, atol=1e-10)
            assert np.allclose(got[1], want[1], rtol=1e-10, atol=1e-10)
            assert np.array_equal(got[2], want[2]) and np.array_equal(got[3], want[3])


@pytest.mark.parametrize("angle", [0.0, 1e-17, 0.3, 3.0])
def test_integrate_is_mj_integrate_pos(angle):
    h1 = load_h1()
    rng = np.random.default_rng(5)
    q = default_qpos(h1)
    q[3:7] = quat_from_axis_angle(_unit(rng.normal(size=3)), 1.0)
    v = rng.normal(0.0, 1.0, h1.model.nv)
    v[3:6] = _unit(rng.normal(size=3)) * angle / 0.02
    want = q.copy()
    mujoco.mj_integratePos(h1.model, want, v, 0.02)
    frames, pos_cost, ori_cost = _frames()
    row_cost = np.repeat(np.stack([pos_cost, ori_cost], -1), 3, axis=-1)
    step = KernelStep(KernelModel.build(h1.model, frames, row_cost, np.zeros(h1.model.nv), q), 1e-3)
    got = q.copy()
    step.integrate(got, v, 0.02)
    assert np.allclose(got, want, rtol=0.0, atol=1e-15)


def test_a_take_solves_alike_on_both_paths(tmp_path):
    """A turning synthetic walk's IK, predicted starts on its fast frames included, through the compiled step and
    through mink's tasks: the same joint angles and root to 1e-9."""
    h1, cfg = load_h1(), preset_for("lafan1")
    m = load_bvh(write_gait_bvh(tmp_path / "w.bvh", GaitConfig(speed=2.5, duration=2.0, yaw_rate=0.6)))
    t = build_targets(m, cfg, h1)
    fast = np.zeros(m.num_frames, dtype=bool)
    fast[2::3] = True
    runs = []
    for compiled in (True, False):
        solver = MinkSolver(h1, dataclasses.replace(cfg, iterations=2), compiled=compiled)
        assert (solver.kernel is not None) is compiled
        runs.append(solver.solve(t.positions_w, t.quats_w, m.fps, fast=fast))
    assert np.abs(runs[0] - runs[1]).max() < 1e-9


def test_a_ball_joint_is_refused_by_the_kernel():
    """The kernel takes free and hinge joints only: a model with a ball joint is refused as a RetargetError (the
    solver then takes mink's path)."""
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body name='a'><freejoint/><geom size='0.1'/>"
        "<body name='b' pos='0 0 0.3'><joint type='ball'/><geom size='0.1'/></body></body></worldbody></mujoco>"
    )
    assert not KernelModel.supports(model) and KernelModel.supports(load_h1().model)
    with pytest.raises(RetargetError, match="free and hinge"):
        KernelModel.build(model, [("b", "body")], np.ones((1, 6)), np.zeros(model.nv), np.zeros(model.nq))
