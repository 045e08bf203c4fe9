"""The batched frame targets give mink's FrameTask errors, Jacobians and QP objective (compiled kernels or not)."""

from __future__ import annotations

import mink
import numpy as np
import pytest
from mink.solve_ik import _compute_qp_objective

from motionkit.errors import RetargetError
from motionkit.retarget.config import RetargetConfig
from motionkit.retarget.ik_terms import FrameTargets, StackedLimits, predicted_start, se3_ljacinv, se3_log
from motionkit.robot.h1 import default_qpos, load_h1
from motionkit.rotations import quat_from_axis_angle


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _case(seed: int, near: float):
    """A bent H1 and targets for the retarget's frames plus a site (``near`` > 0: targets at the frames' own
    poses, up to that much: the small-angle branches and the band above them)."""
    h1 = load_h1()
    rng = np.random.default_rng(seed)
    conf = mink.Configuration(h1.model)
    q = default_qpos(h1)
    q[7:] += rng.normal(0.0, 0.3, h1.nq - 7)
    q[3:7] = quat_from_axis_angle(_unit(rng.normal(size=3)), 0.4)
    conf.update(q)
    targets = list(RetargetConfig().targets)
    frames = [(t.robot_frame, t.frame_type) for t in targets] + [("left_sole", "site")]
    pos_cost = np.array([t.position_weight for t in targets] + [2.0])
    ori_cost = np.array([t.orientation_weight for t in targets] + [0.5])
    k = len(frames)
    if near:
        poses = np.array([conf.get_transform_frame_to_world(n, t).wxyz_xyz for n, t in frames])
        quat, pos = _unit(poses[:, :4] + rng.normal(0, near, (k, 4))), poses[:, 4:] + near
    else:
        quat = quat_from_axis_angle(_unit(rng.normal(size=(k, 3))), rng.uniform(0.0, 3.0, k))
        pos = rng.normal(0.0, 0.5, (k, 3)) + [0.0, 0.0, 1.0]
    mink_tasks = []
    for (name, kind), pc, oc, qk, pk in zip(frames, pos_cost, ori_cost, quat, pos, strict=True):
        task = mink.FrameTask(name, kind, position_cost=pc, orientation_cost=oc, lm_damping=0.0)
        task.set_target(mink.SE3(np.concatenate([qk, pk])))
        mink_tasks.append(task)
    ours = FrameTargets(h1.model, frames, pos_cost, ori_cost)
    ours.set_targets(quat, pos)
    return conf, mink_tasks, ours


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("near", [0.0, 1e-9, 1e-6])
def test_errors_jacobians_and_objective_match_minks_frame_tasks(compiled, near):
    conf, tasks, ours = _case(3, near)
    if not compiled:
        ours._native = None
    elif ours._native is None:
        pytest.skip("this mink has no compiled Lie kernels")
    err, jac = ours.compute_error(conf), ours.compute_jacobian(conf)
    for k, task in enumerate(tasks):
        assert np.allclose(err[k], task.compute_error(conf), atol=1e-10)
        assert np.allclose(jac[k], task.compute_jacobian(conf), atol=1e-9)
    h_ref, c_ref = _compute_qp_objective(conf, tasks, 1e-12)
    h, c = _compute_qp_objective(conf, [ours], 1e-12)
    assert np.allclose(h, h_ref, rtol=1e-10, atol=1e-9) and np.allclose(c, c_ref, rtol=1e-10, atol=1e-9)
    assert len(ours.rows) < 6 * len(tasks)  # the position-only targets' orientation rows are left out


def test_lie_formulas_on_known_transforms():
    """A pure translation logs to itself; a rotation about z to its rotation vector; ljacinv at 0 is I."""
    q_id = np.array([[1.0, 0.0, 0.0, 0.0]])
    assert np.allclose(se3_log(q_id, np.array([[0.1, -0.2, 0.3]])), [[0.1, -0.2, 0.3, 0.0, 0.0, 0.0]])
    qz = quat_from_axis_angle(np.array([[0.0, 0.0, 1.0]]), np.array([0.7]))
    assert np.allclose(se3_log(qz, np.zeros((1, 3)))[0, 3:], [0.0, 0.0, 0.7])
    assert np.allclose(se3_ljacinv(np.zeros((1, 6)))[0], np.eye(6))


def test_unknown_frame_is_refused():
    with pytest.raises(RetargetError, match="unknown frame"):
        FrameTargets(load_h1().model, [("no_such_link", "body")], np.ones(1), np.ones(1))


def test_posture_residual_and_stacked_limits_match_minks_task_and_limits():
    from mink.solve_ik import _compute_qp_inequalities

    from motionkit.retarget.ik_terms import PostureResidual, StackedLimits

    conf, _, _ = _case(5, near=0.0)
    model = conf.model
    rng = np.random.default_rng(5)
    cost = rng.uniform(0.0, 2.0, model.nv)
    cost[8] = 0.0  # a joint without posture cost
    target = default_qpos(load_h1())
    target[7:] += rng.normal(0.0, 0.2, model.nq - 7)
    task = mink.PostureTask(model, cost=cost)
    task.set_target(target)
    h_ref, c_ref = _compute_qp_objective(conf, [task], 1e-12)
    h, c = _compute_qp_objective(conf, [PostureResidual(model, cost, target)], 1e-12)
    assert np.allclose(h, h_ref, atol=1e-12) and np.allclose(c, c_ref, atol=1e-12)
    position = mink.ConfigurationLimit(model)
    velocity = mink.VelocityLimit(model, {f"{n}": 2.0 + k for k, n in enumerate(load_h1().joint_names)})
    for limits, stacked in (([position, velocity], StackedLimits(position, velocity)), ([position], StackedLimits(position))):
        g_ref, b_ref = _compute_qp_inequalities(conf, limits, 0.02)
        g, b = _compute_qp_inequalities(conf, [stacked], 0.02)
        assert np.array_equal(g, g_ref) and np.allclose(b, b_ref, atol=1e-12)


def test_stacked_limits_bounds_are_the_rows_of_g_and_h():
    """Each dof's upper bound is the smallest h of its +1 rows, its lower bound minus the smallest h of its -1 rows."""
    from motionkit.retarget.ik_terms import StackedLimits

    conf, _, _ = _case(7, near=0.0)
    model = conf.model
    position = mink.ConfigurationLimit(model)
    velocity = mink.VelocityLimit(model, {n: 1.0 + 0.5 * k for k, n in enumerate(load_h1().joint_names)})
    for stacked in (StackedLimits(position, velocity), StackedLimits(position)):
        ineq = stacked.compute_qp_inequalities(conf, 0.05)
        lower, upper = stacked.bounds(conf, 0.05)
        for d in range(model.nv):
            up_rows, down_rows = ineq.G[:, d] == 1.0, ineq.G[:, d] == -1.0
            assert upper[d] == pytest.approx(ineq.h[up_rows].min() if up_rows.any() else np.inf, abs=1e-12)
            assert lower[d] == pytest.approx(-ineq.h[down_rows].min() if down_rows.any() else -np.inf, abs=1e-12)
        assert np.all(np.abs(ineq.G).sum(axis=1) == 1.0)  # every row is a box on one dof


@pytest.mark.parametrize(("near", "dt", "limited"), [(1e-3, 1.0, False), (0.0, 0.01, True)])
def test_ik_velocity_is_minks_solve_ik(near, dt, limited):
    """The step of the retarget's solver equals mink's ``solve_ik`` on the same terms: targets near the frames
    (no limit active) and far targets in a short step (speed limits active on many joints)."""
    from motionkit.retarget.ik_terms import PostureResidual, StackedLimits
    from motionkit.retarget.mink_ik import ik_velocity

    conf, _, ours = _case(11, near=near)
    model = conf.model
    posture = PostureResidual(model, np.full(model.nv, 0.3), default_qpos(load_h1()))
    limits = StackedLimits(mink.ConfigurationLimit(model), mink.VelocityLimit(model, dict.fromkeys(load_h1().joint_names, 2.0)))
    ref = mink.solve_ik(conf, [ours, posture], dt, solver="daqp", damping=1e-3, limits=[limits])
    v = ik_velocity([ours.compute_qp_residual(conf)[:2], posture.compute_qp_residual(conf)[:2]], limits, conf, dt, 1e-3)
    lower, upper = limits.bounds(conf, dt)
    active = int(np.sum((ref * dt <= lower + 1e-9) | (ref * dt >= upper - 1e-9)))
    assert (active > 5) if limited else (active == 0)
    assert np.allclose(v, ref, atol=1e-7 * max(1.0, np.abs(ref).max()))


@pytest.mark.parametrize("side", [1, 0])
def test_a_joint_far_outside_its_range_steps_back_at_its_speed_limit(side):
    from motionkit.retarget.ik_terms import StackedLimits

    conf, _, _ = _case(7, near=0.0)
    model = conf.model
    position = mink.ConfigurationLimit(model)
    velocity = mink.VelocityLimit(model, dict.fromkeys(load_h1().joint_names, 1.0))
    stacked = StackedLimits(position, velocity)
    q = conf.q.copy()
    j = model.joint("left_knee")
    past = 0.5 if side == 1 else -0.5
    q[model.jnt_qposadr[j.id]] = model.jnt_range[j.id][side] + past  # 0.5 rad past its upper (lower) limit
    conf.update(q)
    lower, upper = stacked.bounds(conf, 0.01)
    d = model.jnt_dofadr[j.id]
    assert np.all(lower <= upper)
    back = -0.01 if side == 1 else 0.01  # back at 1 rad/s
    assert lower[d] == pytest.approx(back) and upper[d] == pytest.approx(back)
    inside = np.setdiff1d(np.arange(6, model.nv), [d])  # the joints inside their range keep both limits' rows
    assert np.all(lower[inside] <= 0.0) and np.all(upper[inside] >= 0.0)


def test_a_predicted_start_advances_joints_and_base_position_within_the_joint_limits():
    h1 = load_h1()
    prev2, prev = default_qpos(h1), default_qpos(h1)
    prev[:3] += [0.1, 0.0, 0.02]
    prev[3:7] = quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), 0.3)
    prev[7:] += 0.2
    prev[7] = h1.joint_limits[0, 1] - 0.01  # near its upper limit, moving up
    prev2[7] = prev[7] - 0.2
    q, spent = predicted_start(prev, prev2, 0.5, h1.joint_limits)
    np.testing.assert_allclose(q[:3], prev[:3] + 0.5 * (prev[:3] - prev2[:3]))
    np.testing.assert_array_equal(q[3:7], prev[3:7])  # the base orientation is the previous frame's
    assert q[7] == h1.joint_limits[0, 1]  # clipped to the range
    np.testing.assert_allclose(q[8:], prev[8:] + 0.1)
    assert spent.shape == (h1.nq - 1,) and not spent[:6].any()
    np.testing.assert_allclose(spent[6:], q[7:] - prev[7:])


def test_motion_spent_before_a_step_shifts_its_speed_box():
    conf, _, _ = _case(7, near=0.0)
    h1 = load_h1()
    limits = StackedLimits(
        mink.ConfigurationLimit(conf.model), mink.VelocityLimit(conf.model, dict.fromkeys(h1.joint_names, 2.0))
    )
    spent = np.zeros(conf.model.nv)
    spent[6:] = 0.01
    lo0, hi0 = limits.bounds(conf, 0.02)
    lo, hi = limits.bounds(conf, 0.02, spent)
    speed_bound = np.isclose(hi0, 0.04)  # joints whose upper bound is the speed box, not their range
    assert speed_bound[6:].any()
    np.testing.assert_allclose(hi[speed_bound], 0.03)
    np.testing.assert_allclose(lo[6:][np.isclose(lo0[6:], -0.04)], -0.05)
    np.testing.assert_array_equal(hi[:6], hi0[:6])
