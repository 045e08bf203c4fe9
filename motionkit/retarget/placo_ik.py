"""The same IK problem with placo (on the exported URDF), to compare backends.

Costs map to placo's soft-task weights as weight = cost**2 (mink minimises
||cost * error||^2, placo weight * ||error||^2).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from motionkit.retarget.config import FrameHook, RetargetConfig
from motionkit.robot.h1 import H1Model, default_qpos
from motionkit.robot.urdf import cached_urdf_path
from motionkit.rotations import matrix_from_quat, quat_from_matrix

Array = NDArray[np.float64]


class PlacoSolver:
    """Sequential IK over a clip with placo. ``solve(pos, quat, fps)`` -> (T, nq) MuJoCo qpos."""

    def __init__(self, h1: H1Model, cfg: RetargetConfig) -> None:
        import placo

        self.h1 = h1
        self.cfg = cfg
        self.robot = placo.RobotWrapper(str(cached_urdf_path()), placo.Flags.ignore_collisions)
        self.solver = placo.KinematicsSolver(self.robot)
        self.solver.mask_fbase(False)
        self.solver.enable_joint_limits(True)
        self.pos_tasks = []
        self.ori_tasks = []
        for t in cfg.targets:
            pt = self.solver.add_position_task(t.robot_frame, np.zeros(3)) if t.position_weight > 0 else None
            if pt is not None:
                pt.configure(f"{t.robot_frame}_pos", "soft", t.position_weight**2)
            ot = self.solver.add_orientation_task(t.robot_frame, np.eye(3)) if t.orientation_weight > 0 else None
            if ot is not None:
                ot.configure(f"{t.robot_frame}_ori", "soft", t.orientation_weight**2)
            self.pos_tasks.append(pt)
            self.ori_tasks.append(ot)
        self.posture = self.solver.add_joints_task()
        self.posture.set_joints({**{n: 0.0 for n in h1.joint_names}, **dict(cfg.neutral_pose)})
        self.posture.configure("posture", "soft", cfg.posture_weight**2)
        for name, c in cfg.posture_overrides:
            extra = self.solver.add_joints_task()
            extra.set_joints({name: 0.0})
            extra.configure(f"posture_{name}", "soft", c**2 - cfg.posture_weight**2)
        self.solver.add_regularization_task(cfg.damping)
        names = [t.robot_frame for t in cfg.targets]
        self.pelvis = names.index("pelvis") if "pelvis" in names else 0

    def set_targets(self, pos: Array, quat: Array) -> None:
        rot = matrix_from_quat(quat)
        for pt, ot, p, r in zip(self.pos_tasks, self.ori_tasks, pos, rot, strict=True):
            if pt is not None:
                pt.target_world = p
            if ot is not None:
                ot.R_world_frame = r

    def _set_qpos(self, q: Array) -> None:
        t = np.eye(4)
        t[:3, :3] = matrix_from_quat(q[3:7])
        t[:3, 3] = q[:3]
        self.robot.set_T_world_fbase(t)
        for n, v in zip(self.h1.joint_names, q[7:], strict=True):
            self.robot.set_joint(n, float(v))
        self.robot.update_kinematics()

    def _qpos(self) -> Array:

        t = self.robot.get_T_world_fbase()
        q = np.zeros(self.h1.nq)
        q[:3] = t[:3, 3]
        q[3:7] = quat_from_matrix(t[:3, :3])
        q[7:] = [self.robot.get_joint(n) for n in self.h1.joint_names]
        return q

    def _iterate(self, n: int, dt: float, velocity_limits: bool) -> None:
        self.solver.dt = dt
        self.solver.enable_velocity_limits(velocity_limits)
        for _ in range(n):
            self.solver.solve(True)
            self.robot.update_kinematics()

    def solve(self, pos: Array, quat: Array, fps: float, on_frame: FrameHook | None = None, prev: Array | None = None) -> Array:
        """IK over a clip. pos (T, K, 3), quat (T, K, 4) -> qpos (T, nq); ``on_frame(i, T - 1)`` after each frame.
        ``prev``: the frames this solver solved last, just before ``pos[0]`` (a take solved a window at a time);
        without it ``pos[0]`` starts a take."""
        t = pos.shape[0]
        for n, v in zip(self.h1.joint_names, self.h1.velocity_limits * self.cfg.velocity_limit_scale, strict=True):
            self.robot.set_velocity_limit(n, float(v))
        out = np.zeros((t, self.h1.nq))
        first = 0
        if prev is None or prev.shape[0] == 0:
            q0 = default_qpos(self.h1)
            q0[:3] = pos[0, self.pelvis]
            q0[3:7] = quat[0, self.pelvis]
            self._set_qpos(q0)
            self.set_targets(pos[0], quat[0])
            self._iterate(self.cfg.first_frame_iterations, 1.0, False)
            out[0] = self._qpos()
            first = 1
        h = 1.0 / fps / self.cfg.iterations
        for i in range(first, t):
            self.set_targets(pos[i], quat[i])
            self._iterate(self.cfg.iterations, h, True)
            out[i] = self._qpos()
            if on_frame is not None:
                on_frame(i, t - 1)
        return out
