"""The H1's feet as the model has them: the collision capsules of the two foot bodies, the lowest point of each
foot from its pose, and the pelvis height at which a pose stands on the floor."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from motionkit.errors import RobotModelError
from motionkit.robot.h1 import FOOT_BODIES, NUM_JOINTS
from motionkit.rotations import quat_rotate

if TYPE_CHECKING:
    import mujoco


def foot_geoms(model: mujoco.MjModel) -> NDArray[np.int64]:
    """Collision geoms (group 3) of the two foot bodies."""
    feet = {model.body(b).id for b in FOOT_BODIES}
    return np.array([g for g in range(model.ngeom) if model.geom_bodyid[g] in feet and model.geom_group[g] == 3], dtype=np.int64)


@dataclass(frozen=True)
class FootGeometry:
    """The feet's collision capsules as segment end points in their body frames.

    The lowest point of a capsule is its lowest end point minus the radius, so
    the sole height of a foot is a function of the two foot-body poses alone.
    """

    bodies: tuple[int, int]  # body ids, left then right
    points_b: NDArray[np.float64]  # (2, P, 3) capsule end points in each foot body's frame
    radius: NDArray[np.float64]  # (2, P)

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> FootGeometry:
        import mujoco

        pts, rad = [], []
        for name in FOOT_BODIES:
            b = model.body(name).id
            p, r = [], []
            for g in foot_geoms(model):
                if model.geom_bodyid[g] != b:
                    continue
                if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_CAPSULE:
                    raise RobotModelError(f"foot geom {g} of {name} is not a capsule")
                half = quat_rotate(model.geom_quat[g], np.array([0.0, 0.0, model.geom_size[g][1]]))
                p += [model.geom_pos[g] + half, model.geom_pos[g] - half]
                r += [model.geom_size[g][0]] * 2
            pts.append(p)
            rad.append(r)
        return cls((model.body(FOOT_BODIES[0]).id, model.body(FOOT_BODIES[1]).id), np.array(pts), np.array(rad))

    def sole_heights(self, pos_w: NDArray[np.float64], rot_w: NDArray[np.float64]) -> NDArray[np.float64]:
        """(..., 2) lowest collision point of each foot from body poses (..., nbody, 3) / (..., nbody, 3, 3)."""
        b = list(self.bodies)
        return self.heights_of_feet(pos_w[..., b, :], rot_w[..., b, :, :])

    def lowest_offsets(self, side: int, foot_rot_w: NDArray[np.float64]) -> NDArray[np.float64]:
        """(...,) height of foot ``side``'s lowest collision point below (negative) its body origin, for body
        orientations (..., 3, 3)."""
        z = np.einsum("...j,pj->...p", foot_rot_w[..., 2, :], self.points_b[side])
        return np.min(z - self.radius[side], axis=-1)

    def heights_of_feet(self, foot_pos_w: NDArray[np.float64], foot_rot_w: NDArray[np.float64]) -> NDArray[np.float64]:
        """(..., 2) lowest collision point of each foot from the two foot poses (..., 2, 3) / (..., 2, 3, 3)."""
        return self.heights_from_up(foot_pos_w[..., 2], foot_rot_w[..., 2, :])

    def heights_from_up(self, foot_z_w: NDArray[np.float64], up_b: NDArray[np.float64]) -> NDArray[np.float64]:
        """(..., 2) lowest collision point of each foot from its origin heights (..., 2) and the world z axis
        in each foot's frame (..., 2, 3) (:func:`motionkit.rotations.world_z_in_body`)."""
        low = [np.min(up_b[..., f, :] @ self.points_b[f].T - self.radius[f], axis=-1) for f in range(2)]
        return foot_z_w + np.stack(low, -1)


def standing_base_height(
    model: mujoco.MjModel,
    joint_pos: NDArray[np.float64],
    feet: FootGeometry | None = None,
    data: mujoco.MjData | None = None,
) -> NDArray[np.float64]:
    """Pelvis height at which the lowest foot point of ``joint_pos`` (..., 19) touches z = 0 (upright base).

    The simulator's reset height and the nominal pelvis-to-sole height of the base-height reward. ``feet`` and
    ``data`` (built when None; ``data`` is overwritten) let a caller that resets often reuse them. MuJoCo's
    kinematics per pose, a few microseconds each: a batched FK costs 0.5 ms for the few poses a step resets.
    """
    import mujoco

    joint_pos = np.asarray(joint_pos, dtype=np.float64)
    flat = joint_pos.reshape(-1, NUM_JOINTS)
    feet = feet or FootGeometry.from_model(model)
    d = data if data is not None else mujoco.MjData(model)
    bodies = list(feet.bodies)
    pos, rot = np.empty((len(flat), 2, 3)), np.empty((len(flat), 2, 9))
    for i, q in enumerate(flat):
        d.qpos[:] = 0.0
        d.qpos[3] = 1.0
        d.qpos[7 : 7 + NUM_JOINTS] = q
        mujoco.mj_kinematics(model, d)
        pos[i], rot[i] = d.xpos[bodies], d.xmat[bodies]
    low = feet.heights_of_feet(pos, rot.reshape(-1, 2, 3, 3)).min(-1)
    return -low.reshape(joint_pos.shape[:-1])
