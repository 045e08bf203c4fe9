"""The retarget's IK terms as mink's solver takes them, each assembled once per QP with no per-task overhead.

- :class:`FrameTargets`: every frame target as one batched task.
- :class:`PostureResidual`: mink's ``PostureTask`` (gain 1, no LM damping) with its constant weighted Jacobian built once.
- :class:`StackedLimits`: mink's ``ConfigurationLimit`` and ``VelocityLimit`` as one constraint whose G is built once.

mink's ``FrameTask`` computes, per frame b with target t, the body twist error e = log(T_bt) and its
Jacobian -jlog(T_tb) J_b (J_b the body-frame Jacobian) and weighs both by the task's cost. With a dozen
frame tasks per QP, the per-task Python work costs more than the QP itself. :class:`FrameTargets` computes
the same quantities for all K frames at once (the Lie-group formulas of mink's ``SE3``/``SO3``, batched over
frames) and hands mink's solver one stacked weighted residual. Rows of zero cost (a position-only target's
orientation rows) are left out of the stack: they add nothing to the QP.

Shapes: K frames, nv velocity dofs; twists are (translation, rotation), as in mink.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from motionkit.errors import RetargetError
from motionkit.rotations import quat_conj, quat_mul, quat_rotate_inv, quat_to_rotvec

Array = NDArray[np.float64]

EPS = 1e-10
"""Small-angle threshold of mink's Lie-group code for float64 (compared with the angle or its square, as there)."""


def skew(v: Array) -> Array:
    """(K, 3) -> (K, 3, 3) cross-product matrices."""
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def se3_log(quat: Array, pos: Array) -> Array:
    """(K, 6) tangents (translation, rotation) of the transforms (K, 4) wxyz, (K, 3)."""
    omega = quat_to_rotvec(quat)
    t2 = np.einsum("ki,ki->k", omega, omega)
    theta = np.sqrt(t2)
    s = skew(omega)
    s2 = s @ s
    small = t2 < EPS
    half = 0.5 * np.where(small, 1.0, theta)
    coef = np.where(small, 1.0 / 12.0, (1.0 - half * np.cos(half) / np.sin(half)) / np.where(small, 1.0, t2))
    vinv = np.eye(3) - 0.5 * s + coef[:, None, None] * s2
    return np.concatenate([np.einsum("kij,kj->ki", vinv, pos), omega], axis=-1)


def so3_ljacinv(phi: Array) -> Array:
    """(K, 3, 3) inverse left Jacobians of SO(3) at rotation vectors (K, 3)."""
    t2 = np.einsum("ki,ki->k", phi, phi)
    theta = np.sqrt(t2)
    small = theta < EPS
    th = np.where(small, 1.0, theta)
    series = (1.0 / 12.0) * (1.0 + t2 / 60.0 * (1.0 + t2 / 42.0 * (1.0 + t2 / 40.0)))
    with np.errstate(divide="ignore", invalid="ignore"):  # 1 - cos(theta) vanishes below ~1e-8 (as in mink)
        beta = np.where(small, series, (1.0 - th * np.sin(th) / (2.0 * (1.0 - np.cos(th)))) / th**2)
    s = skew(phi)
    return np.eye(3) - 0.5 * s + beta[:, None, None] * (s @ s)


def se3_q(c: Array) -> Array:
    """(K, 3, 3) the translation-rotation coupling block Q of SE(3)'s left Jacobian at tangents (K, 6)."""
    t2 = np.einsum("ki,ki->k", c[:, 3:], c[:, 3:])
    small = t2 < EPS
    t2s = np.where(small, 1.0, t2)
    th = np.sqrt(t2s)
    t4, sin, cos = t2s * t2s, np.sin(th), np.cos(th)
    b = np.where(small, 1.0 / 6.0 + t2 / 120.0, (th - sin) / (t2s * th))
    cc = np.where(small, -1.0 / 24.0 + t2 / 720.0, (1.0 - 0.5 * t2s - cos) / t4)
    d = np.where(small, -1.0 / 60.0, (2.0 * th - 3.0 * sin + th * cos) / (2.0 * t4 * th))
    v, w = skew(c[:, :3]), skew(c[:, 3:])
    vw = v @ w
    wv = np.swapaxes(vw, 1, 2)
    wvw = wv @ w
    vww = vw @ w
    b3, c3, d3 = b[:, None, None], cc[:, None, None], d[:, None, None]
    return 0.5 * v + b3 * (wv + vw + wvw) - c3 * (vww - np.swapaxes(vww, 1, 2) - 3.0 * wvw) + d3 * (wvw @ w + w @ wvw)


def se3_ljacinv(c: Array) -> Array:
    """(K, 6, 6) inverse left Jacobians of SE(3) at tangents (K, 6); the identity where the squared rotation
    angle is below :data:`EPS` (as mink)."""
    ji = so3_ljacinv(c[:, 3:])
    out = np.zeros((len(c), 6, 6))
    out[:, :3, :3] = ji
    out[:, 3:, 3:] = ji
    with np.errstate(invalid="ignore", over="ignore"):  # rows below EPS are replaced by the identity next
        out[:, :3, 3:] = -ji @ se3_q(c) @ ji
    out[np.einsum("ki,ki->k", c[:, 3:], c[:, 3:]) < EPS] = np.eye(6)
    return out


class FrameTargets:
    """K frame tasks (mink ``FrameTask`` semantics: gain 1, no LM damping) solved as one.

    ``position_cost`` and ``orientation_cost`` (K,) are each frame's task costs; :meth:`set_targets` takes the
    (K, 4) wxyz and (K, 3) world target poses. mink's ``solve_ik`` calls :meth:`compute_qp_residual`. The
    twist errors and jlog come from mink's compiled Lie-group kernels when present (one call per frame),
    else from the batched formulas above (mink's Python formulas and thresholds, batched; slower on a dozen
    frames).
    """

    def __init__(self, model, frames: list[tuple[str, str]], position_cost: Array, orientation_cost: Array) -> None:
        import mujoco

        native: Any
        try:
            from mink.lie import _lie_ops_c as native
        except ImportError:  # a mink without its compiled kernels
            native = None
        self._mujoco, self._native = mujoco, native
        self.model = model
        kinds = {t for _, t in frames}
        if not kinds <= {"body", "site"}:
            raise RetargetError(f"frame types {sorted(kinds)}: body or site only")
        if np.any(np.asarray(position_cost) < 0) or np.any(np.asarray(orientation_cost) < 0):
            raise RetargetError("frame target costs must be >= 0")
        self.frames = frames
        ids = [mujoco.mj_name2id(model, getattr(mujoco.mjtObj, f"mjOBJ_{t.upper()}"), n) for n, t in frames]
        if min(ids) < 0:
            raise RetargetError(f"unknown frame(s) {[f for f, i in zip(frames, ids, strict=True) if i < 0]}")
        self.ids = np.array(ids)
        self.is_body = np.array([t == "body" for _, t in frames])
        self._body_rows, self._site_rows = np.flatnonzero(self.is_body), np.flatnonzero(~self.is_body)
        self._body_ids, self._site_ids = self.ids[self._body_rows], self.ids[self._site_rows]
        k = len(frames)
        cost = np.concatenate([np.repeat(np.asarray(position_cost, float)[:, None], 3, 1),
                               np.repeat(np.asarray(orientation_cost, float)[:, None], 3, 1)], axis=1)  # fmt: skip
        self.rows = np.flatnonzero(cost.reshape(-1) != 0.0)
        self.cost = cost.reshape(-1)[self.rows]
        self.targets = np.tile([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], (k, 1))  # (K, 7) wxyz + xyz
        self._jac = np.zeros((k, 6, model.nv))
        jac_of = {"body": mujoco.mj_jacBody, "site": mujoco.mj_jacSite}
        self._jac_calls = [
            (jac_of[t], self._jac[r, :3], self._jac[r, 3:], i) for r, ((_, t), i) in enumerate(zip(frames, ids, strict=True))
        ]

    def set_targets(self, quat: Array, pos: Array) -> None:
        self.set_poses(np.concatenate([quat, pos], axis=-1))

    def set_poses(self, wxyz_xyz: Array) -> None:
        """Targets from (K, 7) rows of quaternion wxyz + position."""
        self.targets = np.asarray(wxyz_xyz, dtype=np.float64)

    def poses(self, data) -> tuple[Array, Array, Array]:
        """(K, 4) wxyz, (K, 3) positions and (K, 3, 3) rotation matrices of the frames in ``data`` (world)."""
        b, s = self._body_rows, self._site_rows
        xmat, pos, quat = np.empty((len(self.ids), 9)), np.empty((len(self.ids), 3)), np.empty((len(self.ids), 4))
        xmat[b], pos[b], quat[b] = data.xmat[self._body_ids], data.xpos[self._body_ids], data.xquat[self._body_ids]
        xmat[s], pos[s] = data.site_xmat[self._site_ids], data.site_xpos[self._site_ids]
        for k in s:
            self._mujoco.mju_mat2Quat(quat[k], xmat[k])
        return quat, pos, xmat.reshape(-1, 3, 3)

    def compute_error(self, configuration) -> Array:
        """(K, 6) body twist errors log(T_bt), unweighted."""
        return self._error_and_jlog(*self.poses(configuration.data)[:2])[0]

    def _error_and_jlog(self, quat: Array, pos: Array) -> tuple[Array, Array]:
        """(K, 6) errors log(T_bt) and (K, 6, 6) jlog(T_tb) (log(T_tb) = -log(T_bt), and
        jlog(T) = rjacinv(log T) = ljacinv(-log T): jlog(T_tb) = ljacinv(e))."""
        n = self._native
        if n is None:
            q_bt = quat_mul(quat_conj(quat), self.targets[:, :4])
            e = se3_log(q_bt, quat_rotate_inv(quat, self.targets[:, 4:] - pos))
            return e, se3_ljacinv(e)
        frames = np.concatenate([quat, pos], axis=-1)
        e = np.empty((len(frames), 6))
        j = np.empty((len(frames), 6, 6))
        for k, (t, f) in enumerate(zip(self.targets, frames, strict=True)):
            e[k] = n.se3_rminus(t, f)
            j[k] = n.se3_jlog(n.se3_inverse_multiply(t, f))
        return e, j

    def compute_jacobian(self, configuration) -> Array:
        """(K, 6, nv) task Jacobians -jlog(T_tb) J_b."""
        quat, pos, rot = self.poses(configuration.data)
        return self._jacobian(configuration.data, rot, self._error_and_jlog(quat, pos)[1])

    def _jacobian(self, data, rot: Array, jlog: Array) -> Array:
        for jac, jacp, jacr, i in self._jac_calls:
            jac(self.model, data, jacp, jacr, i)
        rt = np.swapaxes(rot, 1, 2)  # world -> frame: J_b = blockdiag(R^T, R^T) J, folded into jlog first
        m = np.concatenate([jlog[:, :, :3] @ rt, jlog[:, :, 3:] @ rt], axis=2)
        return -(m @ self._jac)

    def compute_qp_residual(self, configuration) -> tuple[Array, Array, float]:
        """(weighted Jacobian (R, nv), weighted error (R,), 0): the stacked rows of nonzero cost."""
        quat, pos, rot = self.poses(configuration.data)
        e, jlog = self._error_and_jlog(quat, pos)
        j = self._jacobian(configuration.data, rot, jlog).reshape(-1, self.model.nv)[self.rows]
        return self.cost[:, None] * j, self.cost * -e.reshape(-1)[self.rows], 0.0


class PostureResidual:
    """mink's ``PostureTask`` (cost per dof, gain 1, no LM damping) as a residual with constant weighted Jacobian:
    error q (-) q_target (``mj_differentiatePos``), free-joint dofs and zero-cost dofs left out."""

    def __init__(self, model, cost: Array, target_q: Array) -> None:
        import mujoco

        self._mujoco, self.model = mujoco, model
        cost = np.asarray(cost, dtype=np.float64).copy()
        free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        for j in free:
            cost[model.jnt_dofadr[j] : model.jnt_dofadr[j] + 6] = 0.0
        self.rows = np.flatnonzero(cost != 0.0)
        self.cost = cost[self.rows]
        self.weighted_jacobian = np.eye(model.nv)[self.rows] * self.cost[:, None]
        self.target_q = np.asarray(target_q, dtype=np.float64).copy()
        self._e = np.empty(model.nv)

    def compute_qp_residual(self, configuration) -> tuple[Array, Array, float]:
        self._mujoco.mj_differentiatePos(self.model, self._e, 1.0, self.target_q, configuration.q)
        return self.weighted_jacobian, -self.cost * self._e[self.rows], 0.0


class StackedLimits:
    """mink's joint position limits (a ``ConfigurationLimit``) and, optionally, its joint speed limits (a
    ``VelocityLimit``) as one constraint: G is stacked once, h is two ``mj_differentiatePos`` and a copy."""

    def __init__(self, position, velocity=None) -> None:
        import mujoco
        from mink.limits.limit import Constraint

        if len(position._ball_qposadr) > 0 or position.projection_matrix is None:
            raise RetargetError("only hinge and slide joint limits are stacked (the H1 has no ball joint)")
        self._mujoco, self._constraint = mujoco, Constraint
        self.position, self.model = position, position.model
        p = position.projection_matrix
        blocks = [p, -p]
        self.speed = None if velocity is None or velocity.projection_matrix is None else np.asarray(velocity.limit)
        if self.speed is not None:
            blocks += [velocity.projection_matrix, -velocity.projection_matrix]
        self.G = np.vstack(blocks)
        self._up, self._down = np.empty(self.model.nv), np.empty(self.model.nv)
        dofs = np.asarray(position.indices)
        self._dofs, self._qadr = dofs, self.model.jnt_qposadr[self.model.dof_jntid[dofs]]
        self._q_upper, self._q_lower = position.upper[self._qadr], position.lower[self._qadr]
        self._speed_nv = np.full(self.model.nv, np.inf)
        if self.speed is not None:
            self._speed_nv[np.asarray(velocity.indices)] = self.speed

    def compute_qp_inequalities(self, configuration, dt: float):
        lim, q = self.position, configuration.q
        self._mujoco.mj_differentiatePos(self.model, self._up, 1.0, q, lim.upper)
        self._mujoco.mj_differentiatePos(self.model, self._down, 1.0, lim.lower, q)
        h = [lim.gain * self._up[lim.indices], lim.gain * self._down[lim.indices]]
        if self.speed is not None:
            h += [dt * self.speed, dt * self.speed]
        return self._constraint(G=self.G, h=np.concatenate(h))

    def bounds(self, configuration, dt: float, spent: Array | None = None) -> tuple[Array, Array]:
        """(nv,) lower and upper bounds on the step dq that G dq <= h states: its rows are boxes (+-inf on dofs
        without a limit). A hinge's or slide's position difference is a subtraction of its qpos. Where the rows
        contradict each other (a joint more than one speed-limited step outside its range, where G dq <= h has no
        solution), the bound is the speed-limited step back towards the range. ``spent`` (nv,): motion already
        made since the speed-limited step's start (a predicted warm start), so the speed box is
        [-dt v - spent, dt v - spent] and the whole change stays within the speed limits."""
        q = configuration.q[self._qadr]
        gain = self.position.gain
        step = dt * self._speed_nv
        hi, lo = (step, -step) if spent is None else (step - spent, -step - spent)
        upper, lower = hi.copy(), lo.copy()
        upper[self._dofs] = np.minimum(upper[self._dofs], gain * (self._q_upper - q))
        lower[self._dofs] = np.maximum(lower[self._dofs], gain * (self._q_lower - q))
        # a joint further outside its range than one speed-limited step: that step back towards the range
        return np.minimum(lower, hi), np.maximum(upper, lo)


def predicted_start(prev: Array, prev2: Array, share: float, joint_limits: Array) -> tuple[Array, Array]:
    """A frame's IK start from the two frames before it (nq qpos each, floating base first): ``prev`` advanced by
    ``share`` of its motion from ``prev2`` in base position and joints (base orientation as in ``prev``), the
    joints kept within ``joint_limits`` (J, 2). -> (qpos (nq,), the tangent motion it adds (nv,), zero on the
    base's six dofs)."""
    q = prev.copy()
    q[:3] += share * (prev[:3] - prev2[:3])
    q[7:] = np.clip(prev[7:] + share * (prev[7:] - prev2[7:]), joint_limits[:, 0], joint_limits[:, 1])
    spent = np.zeros(prev.shape[0] - 1)
    spent[6:] = q[7:] - prev[7:]
    return q, spent
