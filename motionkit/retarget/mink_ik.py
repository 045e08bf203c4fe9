"""Differential IK with mink on the H1 MJCF (the default backend).

One QP per iteration: the weighted frame targets, a posture task, joint position
limits and joint speed limits as hard constraints (mink's tasks and limits, each
assembled once per QP: :mod:`motionkit.retarget.ik_terms`). Frames are solved in order,
each warm-started from the previous solution, or on fast frames from a prediction
(:func:`~motionkit.retarget.ik_terms.predicted_start`) whose motion comes off the speed limits.

The QP is mink's ``solve_ik`` problem (same H, c, G, h). Its limits are boxes on the step, so DAQP takes
them as simple bounds (:func:`ik_velocity`), not as general rows through qpsolvers. Where the limit rows
contradict each other (a joint more than one speed-limited step outside its range), mink would find no
solution; the bounds then step the joint back at its speed limit. Where numba is installed the QP is built
in one compiled call from the configuration alone (:mod:`motionkit.retarget.ik_kernel`, the same problem;
``compiled=False`` takes mink's path).
"""

from __future__ import annotations

from typing import Any

import daqp
import numpy as np
from numpy.typing import NDArray

from motionkit.compiled import compiled_path
from motionkit.errors import RetargetError
from motionkit.retarget.config import FrameHook, RetargetConfig
from motionkit.retarget.ik_kernel import KernelLimits, KernelModel, KernelStep
from motionkit.retarget.ik_terms import FrameTargets, PostureResidual, StackedLimits, predicted_start
from motionkit.robot.h1 import H1Model, default_qpos

Array = NDArray[np.float64]

DAQP_INF = 1e30
"""DAQP's infinity: bounds at or beyond it are not constraints."""


def ik_velocity(
    residuals: list[tuple[Array, Array]],
    limits: StackedLimits,
    configuration: Any,
    dt: float,
    damping: float,
    spent: Array | None = None,
    qp: BoxQP | None = None,
) -> Array:
    """(nv,) tangent velocity solving mink's ``solve_ik`` QP for weighted residuals (W (R, nv), e (R,)), the
    stacked limits and Levenberg-Marquardt ``damping``: min 1/2 dq^T H dq + c^T dq, H = W^T W + damping I,
    c = -W^T e, subject to the limits (their speed box less the motion ``spent`` since the step's start); v = dq / dt."""
    w = np.concatenate([r[0] for r in residuals])
    e = np.concatenate([r[1] for r in residuals])
    h = w.T @ w
    h.flat[:: h.shape[0] + 1] += damping
    lower, upper = limits.bounds(configuration, dt, spent)
    return (qp or BoxQP(len(h))).solve(h, -(e @ w), lower, upper) / dt


class BoxQP:
    """argmin 1/2 x^T H x + c^T x subject to lower <= x <= upper over n variables (DAQP; +-inf: no bound), with DAQP's
    inputs allocated once."""

    def __init__(self, n: int) -> None:
        self._rows, self._sense = np.zeros((0, n)), np.zeros(n, dtype=np.intc)
        self._lower, self._upper = np.empty(n), np.empty(n)

    def solve(self, h: Array, c: Array, lower: Array, upper: Array) -> Array:
        np.minimum(upper, DAQP_INF, out=self._upper)
        np.maximum(lower, -DAQP_INF, out=self._lower)
        x, _, flag, _ = daqp.solve(h, c, self._rows, self._upper, self._lower, self._sense)
        if flag <= 0:
            raise RetargetError(f"the IK step has no solution within the joint limits (DAQP exit flag {flag})")
        return x


class MinkSolver:
    """Sequential IK over a clip. ``solve(targets_pos, targets_quat, fps)`` -> (T, nq) qpos. ``compiled``: build each
    step's QP with :mod:`~motionkit.retarget.ik_kernel` where numba is installed and the model has free and hinge joints
    only (else through mink's tasks)."""

    def __init__(self, h1: H1Model, cfg: RetargetConfig, *, velocity_limits: bool = True, compiled: bool = True) -> None:
        import mink

        self.h1 = h1
        self.cfg = cfg
        self.configuration = mink.Configuration(h1.model)
        frames = [(t.robot_frame, t.frame_type) for t in cfg.targets]
        pos_cost, ori_cost = (
            np.array([t.position_weight for t in cfg.targets]),
            np.array([t.orientation_weight for t in cfg.targets]),
        )
        self.frames = FrameTargets(h1.model, frames, pos_cost, ori_cost)
        cost = np.full(h1.model.nv, cfg.posture_weight)
        for name, c in cfg.posture_overrides:
            cost[h1.model.jnt_dofadr[h1.model.joint(name).id]] = c
        q0 = default_qpos(h1)
        target = q0.copy()
        for name, v in cfg.neutral_pose:
            target[h1.model.jnt_qposadr[h1.model.joint(name).id]] = v
        self.posture = PostureResidual(h1.model, cost, target)  # none on the floating base
        position = mink.ConfigurationLimit(h1.model)
        self.reset_limits = StackedLimits(position)
        """Joint position limits only (the first frame's convergence)."""
        velocity = None
        if velocity_limits:
            vel = {n: float(v) * cfg.velocity_limit_scale for n, v in zip(h1.joint_names, h1.velocity_limits, strict=True)}
            velocity = mink.VelocityLimit(h1.model, vel)
        self.limits = StackedLimits(position, velocity)
        names = [t.robot_frame for t in cfg.targets]
        self.pelvis = names.index("pelvis") if "pelvis" in names else 0
        self.configuration.update(q0)
        self.qp = BoxQP(h1.model.nv)
        self.kernel: KernelStep | None = None
        self._q = q0.copy()  # the configuration on the compiled path
        if compiled_path(compiled) and KernelModel.supports(h1.model):
            row_cost = np.repeat(np.stack([pos_cost, ori_cost], -1), 3, axis=-1)  # (K, 6)
            self.kernel = KernelStep(KernelModel.build(h1.model, frames, row_cost, cost, target), cfg.damping)
            self._kernel_limits = {id(x): KernelLimits.from_stacked(x) for x in (self.limits, self.reset_limits)}

    @property
    def q(self) -> Array:
        """(nq,) the current configuration."""
        return self._q if self.kernel is not None else self.configuration.q

    def set_q(self, q: Array) -> None:
        if self.kernel is not None:
            self._q[:] = q
        else:
            self.configuration.update(q)

    def set_targets(self, pos: Array, quat: Array) -> None:
        self.frames.set_targets(quat, pos)

    def step(self, dt: float, iterations: int, spent: Array | None = None) -> None:
        """Run ``iterations`` IK steps towards the current targets, each of duration dt/iterations; ``spent`` (nv,),
        motion already made this frame (a predicted start), comes off the steps' speed budgets in equal parts."""
        h = dt / iterations
        conf = self.configuration
        share = None if spent is None else spent / iterations
        for _ in range(iterations):
            if self.kernel is not None:
                qp = self.kernel.problem(self._q, self.frames.targets, self._kernel_limits[id(self.limits)], h, share)
                self.kernel.integrate(self._q, self.qp.solve(*qp) / h, h)
                continue
            residuals = [self.frames.compute_qp_residual(conf)[:2], self.posture.compute_qp_residual(conf)[:2]]
            conf.integrate_inplace(ik_velocity(residuals, self.limits, conf, h, self.cfg.damping, share, self.qp), h)

    def reset(self, pos: Array, quat: Array) -> None:
        """Start a clip: put the base on the first pelvis target and converge without speed limits."""
        k = self.pelvis
        q0 = default_qpos(self.h1)
        q0[:3] = pos[k]
        q0[3:7] = quat[k]
        self.set_q(q0)
        self.set_targets(pos, quat)
        saved = self.limits
        self.limits = self.reset_limits
        try:
            self.step(1.0, self.cfg.first_frame_iterations)
        finally:
            self.limits = saved

    def solve(
        self,
        pos: Array,
        quat: Array,
        fps: float,
        on_frame: FrameHook | None = None,
        fast: NDArray[np.bool_] | None = None,
        prev: Array | None = None,
    ) -> Array:
        """IK over a clip. pos (T, K, 3), quat (T, K, 4) -> qpos (T, nq); ``on_frame(i, T - 1)`` after each frame;
        ``fast`` (T,): frames whose IK starts from :func:`~motionkit.retarget.ik_terms.predicted_start` (from the
        take's third frame on; the first two start from the previous pose). ``prev`` (P, nq), P <= 2: the frames
        this solver solved last, just before ``pos[0]`` (a take solved a window at a time); without it ``pos[0]``
        starts a take (:meth:`reset`)."""
        t, p = pos.shape[0], 0 if prev is None else prev.shape[0]
        out = np.zeros((p + t, self.h1.nq))
        if prev is None:
            self.reset(pos[0], quat[0])
            out[0] = self.q
        else:
            out[:p] = prev
        dt = 1.0 / fps
        for i in range(max(p, 1), p + t):
            j = i - p
            self.frames.set_targets(quat[j], pos[j])
            spent = None
            if fast is not None and fast[j] and i >= 2:
                q, spent = predicted_start(out[i - 1], out[i - 2], self.cfg.warm_start_velocity, self.h1.joint_limits)
                self.set_q(q)
            self.step(dt, self.cfg.iterations, spent)
            out[i] = self.q
            if on_frame is not None:
                on_frame(j, t - 1)
        return out[p:]
