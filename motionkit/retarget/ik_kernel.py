"""The retarget's IK step as one compiled call: the compiled twin of :mod:`motionkit.retarget.ik_terms`.

Per IK step the mink path (:class:`~motionkit.retarget.ik_terms.FrameTargets`, ``PostureResidual``,
``StackedLimits``) runs ``mj_kinematics``, a dozen ``mj_jacBody`` calls and about a hundred small numpy
operations: about 150 us a frame, most of it call overhead. :func:`qp_problem` computes the same QP
(H = W^T W + damping I, c = -W^T e, and the limits as boxes on the step) from the configuration alone, in
one numba call: forward kinematics of the tree, each frame target's twist error log(T_bt), its jlog and
body Jacobian, the posture residual and the bounds. :func:`integrate` is ``mj_integratePos``. The mink path
stays the definition; ``tests/motionkit/retarget/test_ik_kernel.py`` holds the two equal.

Shapes: nb bodies (MuJoCo's order, the world first), nj joints, nv dofs, nq coordinates, K frame targets.
Supported joints: free and hinge (the H1 has exactly these).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from motionkit.compiled import njit
from motionkit.errors import RetargetError
from motionkit.retarget.lie_kernel import hinge_matrix, mm, mv, quat_matrix, se3_ljacinv, se3_log
from motionkit.rotations import matrix_from_quat

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]

FREE, HINGE = 0, 3
"""mjtJoint values of the supported joints."""
MINVAL = 1e-15
"""MuJoCo's mjMINVAL: the norm below which ``mj_integratePos`` leaves a rotation out."""


@dataclass(frozen=True)
class KernelModel:
    """The arrays of a compiled ``MjModel``, its frame targets, posture task and limits that one IK step reads."""

    parent: IntArray  # (nb,) parent body
    pos_b: Array  # (nb, 3) body offset in the parent frame
    rot_b: Array  # (nb, 3, 3) body rotation in the parent frame
    jnt_start: IntArray  # (nb + 1,) joints of body b: jnt_start[b] .. jnt_start[b + 1] - 1
    jnt_kind: IntArray  # (nj,) FREE or HINGE
    jnt_qadr: IntArray  # (nj,) first qpos coordinate
    jnt_dadr: IntArray  # (nj,) first dof
    jnt_axis: Array  # (nj, 3) hinge axis in the body frame
    jnt_pos: Array  # (nj, 3) hinge anchor in the body frame
    body_dofs: IntArray  # (nb, nv) the dofs that move body b, ascending, in its first body_ndofs[b] entries
    body_ndofs: IntArray  # (nb,)
    tgt_body: IntArray  # (K,) body each frame target sits on
    tgt_point_b: Array  # (K, 3) the frame's origin in that body (a site's offset; 0 for a body)
    tgt_rot_b: Array  # (K, 3, 3) the frame's rotation in that body
    cost: Array  # (K, 6) each target's row costs: position x3, orientation x3
    posture_cost: Array  # (nv,) the posture task's cost per dof (0 on the floating base)
    posture_qadr: IntArray  # (nv,) the qpos coordinate of each hinge dof (-1 elsewhere)
    posture_target: Array  # (nq,) the posture task's configuration

    def tree(self) -> tuple:
        """The tree as :func:`qp_problem` takes it."""
        return (self.parent, self.pos_b, self.rot_b, self.jnt_start, self.jnt_kind, self.jnt_qadr, self.jnt_dadr,
                self.jnt_axis, self.jnt_pos, self.body_dofs, self.body_ndofs)  # fmt: skip

    def frames(self) -> tuple:
        """The frame targets as :func:`qp_problem` takes them."""
        return (self.tgt_body, self.tgt_point_b, self.tgt_rot_b, self.cost)

    def posture(self) -> tuple:
        """The posture task as :func:`qp_problem` takes it."""
        return (self.posture_cost, self.posture_qadr, self.posture_target)

    @staticmethod
    def supports(model) -> bool:
        """Whether the model's joints are all free or hinge joints (the others take mink's path)."""
        return bool(np.isin(model.jnt_type, (FREE, HINGE)).all())

    @classmethod
    def build(cls, model, frames: list[tuple[str, str]], cost: Array, posture_cost: Array, posture_target: Array) -> KernelModel:
        """From a compiled ``mujoco.MjModel``, frame targets (name, "body" | "site"), their (K, 6) row costs, the posture
        task's (nv,) costs and (nq,) target."""
        import mujoco

        nb, nv = model.nbody, model.nv
        order = np.argsort(model.jnt_bodyid, kind="stable")
        kinds = model.jnt_type[order].astype(np.int64)
        if not cls.supports(model):
            raise RetargetError("the compiled IK step takes free and hinge joints only")
        jnt_start = np.searchsorted(model.jnt_bodyid[order], np.arange(nb + 1)).astype(np.int64)
        moves = np.zeros((nb, nv), dtype=bool)
        for b in range(1, nb):
            moves[b] = moves[model.body_parentid[b]]
            for j in order[jnt_start[b] : jnt_start[b + 1]]:
                width = 6 if model.jnt_type[j] == FREE else 1
                moves[b, model.jnt_dofadr[j] : model.jnt_dofadr[j] + width] = True
        body, point, rot = [], [], []
        for name, kind in frames:
            if kind == "body":
                body.append(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name))
                point.append(np.zeros(3))
                rot.append(np.eye(3))
            else:
                s = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
                body.append(int(model.site_bodyid[s]))
                point.append(model.site_pos[s].copy())
                rot.append(matrix_from_quat(model.site_quat[s]))
        qadr = np.full(nv, -1, dtype=np.int64)
        for j in range(model.njnt):
            if model.jnt_type[j] == HINGE:
                qadr[model.jnt_dofadr[j]] = model.jnt_qposadr[j]
        pcost = np.where(qadr >= 0, np.asarray(posture_cost, dtype=np.float64), 0.0)
        body_ndofs = moves.sum(axis=1).astype(np.int64)
        body_dofs = np.zeros((nb, nv), dtype=np.int64)
        for b in range(nb):
            body_dofs[b, : body_ndofs[b]] = np.flatnonzero(moves[b])
        return cls(
            np.asarray(model.body_parentid, dtype=np.int64),
            model.body_pos.copy(),
            matrix_from_quat(model.body_quat),
            jnt_start,
            kinds,
            model.jnt_qposadr[order].astype(np.int64),
            model.jnt_dofadr[order].astype(np.int64),
            model.jnt_axis[order].copy(),
            model.jnt_pos[order].copy(),
            body_dofs,
            body_ndofs,
            np.asarray(body, dtype=np.int64),
            np.array(point).reshape(-1, 3),
            np.array(rot).reshape(-1, 3, 3),
            np.ascontiguousarray(cost, dtype=np.float64),
            pcost,
            qadr,
            np.asarray(posture_target, dtype=np.float64).copy(),
        )


@dataclass(frozen=True)
class KernelLimits:
    """Joint position limits and joint speed limits as boxes on the step (:meth:`~motionkit.retarget.ik_terms.StackedLimits.bounds`)."""

    dofs: IntArray  # (L,) limited dofs
    qadr: IntArray  # (L,) their qpos coordinates
    lower: Array  # (L,) position limits
    upper: Array  # (L,)
    gain: float  # share of the distance to a position limit one step may cover
    speed: Array  # (nv,) speed limit per dof (inf where none)

    @classmethod
    def from_stacked(cls, limits) -> KernelLimits:
        """The boxes of a :class:`~motionkit.retarget.ik_terms.StackedLimits`."""
        return cls(limits._dofs, limits._qadr, limits._q_lower, limits._q_upper, float(limits.position.gain), limits._speed_nv)

    def as_tuple(self) -> tuple:
        """What :func:`qp_problem` takes (numba takes tuples of arrays, not dataclasses)."""
        return (self.dofs, self.qadr, self.lower, self.upper, self.gain, self.speed)


@njit(cache=True, nogil=True)
def _forward(q, tree, xpos, xrot, axis_w, anchor_w, turns, m, v):  # pragma: no cover - compiled
    """Body poses (nb, 3), (nb, 3, 3) and each dof's world axis and anchor (nv, 3) at ``q``; ``turns[d]``: dof d rotates.
    ``tree``: :meth:`KernelModel.tree`; ``m`` (2, 3, 3), ``v`` (3,) scratch."""
    parent, pos_b, rot_b, jnt_start, jnt_kind, jnt_qadr, jnt_dadr, jnt_axis, jnt_pos = tree[:9]
    xpos[0] = 0.0
    xrot[0] = 0.0
    for i in range(3):
        xrot[0, i, i] = 1.0
    for b in range(1, parent.shape[0]):
        p = parent[b]
        mm(xrot[p], rot_b[b], xrot[b])
        mv(xrot[p], pos_b[b], v)
        for i in range(3):
            xpos[b, i] = xpos[p, i] + v[i]
        for j in range(jnt_start[b], jnt_start[b + 1]):
            qa, da = jnt_qadr[j], jnt_dadr[j]
            if jnt_kind[j] == FREE:
                quat_matrix(q[qa + 3 : qa + 7], xrot[b])
                xpos[b] = q[qa : qa + 3]
                for i in range(3):
                    axis_w[da + i] = 0.0
                    axis_w[da + i, i] = 1.0
                    for k in range(3):
                        axis_w[da + 3 + i, k] = xrot[b, k, i]
                    anchor_w[da + i] = xpos[b]
                    anchor_w[da + 3 + i] = xpos[b]
                    turns[da + i], turns[da + 3 + i] = False, True
                continue
            mv(xrot[b], jnt_pos[j], v)
            for i in range(3):
                anchor_w[da, i] = xpos[b, i] + v[i]
            mv(xrot[b], jnt_axis[j], axis_w[da])
            turns[da] = True
            hinge_matrix(jnt_axis[j], q[qa], m[0])
            mm(xrot[b], m[0], m[1])
            xrot[b] = m[1]
            mv(xrot[b], jnt_pos[j], v)
            for i in range(3):
                xpos[b, i] = anchor_w[da, i] - v[i]


@njit(cache=True, nogil=True)
def _frame_error(k, xpos, xrot, frames, targets, err, jlog, rf, pf, m):  # pragma: no cover - compiled
    """Target k's frame pose ``rf`` (3, 3), ``pf`` (3,), its error ``err`` (6,) = log(T_bt) and ``jlog`` (6, 6) =
    jlog(T_tb). ``m`` (18, 3, 3) scratch (its first 10 and 11, 12, 17 here)."""
    tgt_body, tgt_point_b, tgt_rot_b = frames[0], frames[1], frames[2]
    b = tgt_body[k]
    rt, rbt, vec = m[11], m[12], m[17]  # vec rows: target minus frame in the world, then in the frame
    mm(xrot[b], tgt_rot_b[k], rf)
    mv(xrot[b], tgt_point_b[k], pf)
    for i in range(3):
        pf[i] += xpos[b, i]
        vec[0, i] = targets[k, 4 + i] - pf[i]
    quat_matrix(targets[k, :4], rt)
    mm(rf.T, rt, rbt)
    mv(rf.T, vec[0], vec[1])
    se3_log(rbt, vec[1], err, m)
    se3_ljacinv(err, jlog, m)


@njit(cache=True, nogil=True)
def _add_frame(k, xpos, xrot, axis_w, anchor_w, turns, tree, frames, targets, h, c, m, jb, task):  # pragma: no cover - compiled
    """Adds target k's rows to H (its upper triangle) and c: mink's ``FrameTask`` (gain 1), its weighted Jacobian
    W = cost (-jlog(T_tb) J_b) and error cost (-log(T_bt)), over the dofs that move its body only.
    ``m`` (18, 3, 3), ``jb`` and ``task`` (6, nv) scratch."""
    body_dofs, body_ndofs, cost = tree[9], tree[10], frames[3]
    rf, jlog, pf = m[10], m[13:17].reshape(6, 6), m[17, 2]
    err = np.empty(6)
    _frame_error(k, xpos, xrot, frames, targets, err, jlog, rf, pf, m)
    b = frames[0][k]
    dofs, nd = body_dofs[b], body_ndofs[b]
    for n in range(nd):  # body-frame Jacobian of the frame: translation, rotation
        d = dofs[n]
        a = axis_w[d]
        if turns[d]:
            r0, r1, r2 = pf[0] - anchor_w[d, 0], pf[1] - anchor_w[d, 1], pf[2] - anchor_w[d, 2]
            jp0, jp1, jp2 = a[1] * r2 - a[2] * r1, a[2] * r0 - a[0] * r2, a[0] * r1 - a[1] * r0
            for i in range(3):
                jb[i, n] = rf[0, i] * jp0 + rf[1, i] * jp1 + rf[2, i] * jp2
                jb[3 + i, n] = rf[0, i] * a[0] + rf[1, i] * a[1] + rf[2, i] * a[2]
        else:
            for i in range(3):
                jb[i, n] = rf[0, i] * a[0] + rf[1, i] * a[1] + rf[2, i] * a[2]
                jb[3 + i, n] = 0.0
    for i in range(6):
        for n in range(nd):
            acc = 0.0
            for j in range(6):
                acc -= jlog[i, j] * jb[j, n]
            task[i, n] = acc
    for i in range(6):
        w2 = cost[k, i] * cost[k, i]
        if w2 == 0.0:
            continue
        for n in range(nd):
            c[dofs[n]] += w2 * err[i] * task[i, n]
            wn = w2 * task[i, n]
            for o in range(n, nd):  # dofs ascend: the upper triangle
                h[dofs[n], dofs[o]] += wn * task[i, o]


@njit(cache=True, nogil=True)
def _objective(q, tree, frames, posture, damping, targets, h, c):  # pragma: no cover - compiled
    """H = W^T W + damping I and c = -W^T e of the frame targets and the posture task at ``q``."""
    nb, nv = tree[0].shape[0], tree[9].shape[1]
    xpos, xrot = np.empty((nb, 3)), np.empty((nb, 3, 3))
    axis_w, anchor_w, turns = np.empty((nv, 3)), np.empty((nv, 3)), np.empty(nv, dtype=np.bool_)
    m, jb, task = np.empty((18, 3, 3)), np.empty((6, nv)), np.empty((6, nv))
    _forward(q, tree, xpos, xrot, axis_w, anchor_w, turns, m, jb[0, :3])
    h[:] = 0.0
    c[:] = 0.0
    for k in range(targets.shape[0]):
        _add_frame(k, xpos, xrot, axis_w, anchor_w, turns, tree, frames, targets, h, c, m, jb, task)
    for i in range(nv):
        for j in range(i + 1, nv):
            h[j, i] = h[i, j]
    cost, qadr, target = posture
    for d in range(nv):  # the posture task: cost^2 on the diagonal, cost^2 (q - q_target) in c
        h[d, d] += damping
        if qadr[d] >= 0 and cost[d] != 0.0:
            h[d, d] += cost[d] * cost[d]
            c[d] += cost[d] * cost[d] * (q[qadr[d]] - target[qadr[d]])


@njit(cache=True, nogil=True)
def _bounds(q, limits, dt, spent, lower, upper):  # pragma: no cover - compiled
    """The step's boxes: :meth:`~motionkit.retarget.ik_terms.StackedLimits.bounds`."""
    dofs, qadr, q_lower, q_upper, gain, speed = limits
    nv = lower.shape[0]
    for d in range(nv):
        upper[d] = dt * speed[d] - spent[d]
        lower[d] = -dt * speed[d] - spent[d]
    hi, lo = upper.copy(), lower.copy()
    for i in range(dofs.shape[0]):
        d = dofs[i]
        upper[d] = min(upper[d], gain * (q_upper[i] - q[qadr[i]]))
        lower[d] = max(lower[d], gain * (q_lower[i] - q[qadr[i]]))
    for d in range(nv):  # a joint further outside its range than one speed-limited step: that step back towards it
        lower[d], upper[d] = min(lower[d], hi[d]), max(upper[d], lo[d])


@njit(cache=True, nogil=True)
def qp_problem(q, tree, frames, posture, damping, limits, targets, dt, spent, h, c, lower, upper):  # pragma: no cover - compiled
    """The IK step's QP at ``q`` for the (K, 7) wxyz + xyz ``targets``: H (nv, nv), c (nv,) and the step's bounds (nv,)
    written into ``h``, ``c``, ``lower``, ``upper``; ``spent`` (nv,) comes off the speed box (zeros: none). ``tree``,
    ``frames``, ``posture``: :class:`KernelModel`'s tuples; ``limits``: :meth:`KernelLimits.as_tuple`."""
    _objective(q, tree, frames, posture, damping, targets, h, c)
    _bounds(q, limits, dt, spent, lower, upper)


@njit(cache=True, nogil=True)
def integrate(q, v, dt, jnt_kind, jnt_qadr, jnt_dadr) -> None:  # pragma: no cover - compiled
    """``mj_integratePos``: ``q`` (nq,) moved in place by velocity ``v`` (nv,) over ``dt``."""
    for j in range(jnt_kind.shape[0]):
        qa, da = jnt_qadr[j], jnt_dadr[j]
        if jnt_kind[j] != FREE:
            q[qa] += dt * v[da]
            continue
        for i in range(3):
            q[qa + i] += dt * v[da + i]
        ax = v[da + 3 : da + 6].copy()
        norm = np.sqrt(np.sum(ax * ax))
        if norm < MINVAL:
            ax[:] = 0.0
            ax[0] = 1.0
        else:
            ax /= norm
        angle = dt * norm
        if angle == 0.0:
            continue
        s = np.sin(0.5 * angle)
        rw, rx, ry, rz = np.cos(0.5 * angle), ax[0] * s, ax[1] * s, ax[2] * s
        w, x, y, z = q[qa + 3], q[qa + 4], q[qa + 5], q[qa + 6]
        nq = np.array(
            [
                w * rw - x * rx - y * ry - z * rz,
                w * rx + x * rw + y * rz - z * ry,
                w * ry - x * rz + y * rw + z * rx,
                w * rz + x * ry - y * rx + z * rw,
            ]
        )
        n = np.sqrt(np.sum(nq * nq))
        if n < MINVAL:
            nq[:] = 0.0
            nq[0] = 1.0
        elif abs(n - 1.0) > MINVAL:
            nq /= n
        q[qa + 3 : qa + 7] = nq


class KernelStep:
    """One IK step of :class:`~motionkit.retarget.mink_ik.MinkSolver` through :func:`qp_problem` and :func:`integrate`."""

    def __init__(self, model: KernelModel, damping: float) -> None:
        self.m, self.damping = model, damping
        nv = model.body_dofs.shape[1]
        self._none = np.zeros(nv)
        self._out = (np.empty((nv, nv)), np.empty(nv), np.empty(nv), np.empty(nv))  # H, c, lower, upper
        self._tree, self._frames, self._posture = model.tree(), model.frames(), model.posture()

    def problem(
        self, q: Array, targets: Array, limits: KernelLimits, dt: float, spent: Array | None
    ) -> tuple[Array, Array, Array, Array]:
        """(H, c, lower, upper) of the step at ``q`` towards the (K, 7) wxyz + xyz ``targets`` (arrays reused by the next call)."""
        spent = self._none if spent is None else spent
        qp_problem(q, self._tree, self._frames, self._posture, self.damping, limits.as_tuple(), targets, dt, spent, *self._out)
        return self._out

    def integrate(self, q: Array, v: Array, dt: float) -> None:
        """``q`` moved in place by ``v`` over ``dt`` (``mj_integratePos``)."""
        integrate(q, v, dt, self.m.jnt_kind, self.m.jnt_qadr, self.m.jnt_dadr)
