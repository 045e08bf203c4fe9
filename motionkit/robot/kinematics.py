"""Forward kinematics of a MuJoCo model over batches of configurations, in numpy.

One FK for every stage: retarget quality, exporters (body positions of a clip),
viewers and the simulator's post-step foot readings all call
:func:`forward_kinematics` (and :func:`body_velocities` for twists) instead of
looping ``mj_kinematics`` frame by frame.

Supported joints: free and hinge (the H1 has exactly these). Quaternions are wxyz.
The result matches ``mj_kinematics`` (``xpos``, ``xquat``) to float64 round-off and
``mj_objectVelocity`` for the twists; tests check both.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from motionkit.rotations import cross, matrix_from_quat, quat_from_matrix

Array = NDArray[np.float64]

_FREE, _HINGE = 0, 3  # mjtJoint values


@dataclass(frozen=True)
class JointSpec:
    """One joint of a body, as FK needs it."""

    kind: int  # mjtJoint (0 free, 3 hinge)
    qpos_adr: int
    dof_adr: int
    axis_b: Array  # (3,) hinge axis in the body frame
    pos_b: Array  # (3,) anchor in the body frame


@dataclass(frozen=True)
class KinematicTree:
    """The arrays of a compiled ``MjModel`` that FK reads (bodies in MuJoCo's topological order)."""

    body_names: tuple[str, ...]
    parent: NDArray[np.int64]  # (nbody,)
    pos_b: Array  # (nbody, 3) body offset in the parent frame
    quat_b: Array  # (nbody, 4) body rotation in the parent frame
    joints: tuple[tuple[JointSpec, ...], ...]  # per body
    site_body: NDArray[np.int64]  # (nsite,)
    site_pos_b: Array  # (nsite, 3)
    site_names: tuple[str, ...]
    geom_body: NDArray[np.int64]  # (ngeom,)
    geom_pos_b: Array  # (ngeom, 3) geom offset in its body frame
    geom_quat_b: Array  # (ngeom, 4)
    nq: int
    nv: int

    @classmethod
    def from_model(cls, model) -> KinematicTree:
        """Read the tree of a compiled ``mujoco.MjModel``; raises ValueError on unsupported joints."""
        joints: list[list[JointSpec]] = [[] for _ in range(model.nbody)]
        for j in range(model.njnt):
            kind = int(model.jnt_type[j])
            if kind not in (_FREE, _HINGE):
                raise ValueError(f"joint {model.joint(j).name!r}: type {kind} is not supported (free and hinge only)")
            joints[int(model.jnt_bodyid[j])].append(
                JointSpec(
                    kind, int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j]), model.jnt_axis[j].copy(), model.jnt_pos[j].copy()
                )
            )
        return cls(
            body_names=tuple(model.body(b).name for b in range(model.nbody)),
            parent=np.asarray(model.body_parentid, dtype=np.int64).copy(),
            pos_b=model.body_pos.copy(),
            quat_b=model.body_quat.copy(),
            joints=tuple(tuple(js) for js in joints),
            site_body=np.asarray(model.site_bodyid, dtype=np.int64).copy(),
            site_pos_b=model.site_pos.copy(),
            site_names=tuple(model.site(s).name for s in range(model.nsite)),
            geom_body=np.asarray(model.geom_bodyid, dtype=np.int64).copy(),
            geom_pos_b=model.geom_pos.copy(),
            geom_quat_b=model.geom_quat.copy(),
            nq=int(model.nq),
            nv=int(model.nv),
        )

    def body_id(self, name: str) -> int:
        try:
            return self.body_names.index(name)
        except ValueError:
            raise KeyError(f"no body {name!r}; bodies: {list(self.body_names)}") from None

    def site_id(self, name: str) -> int:
        try:
            return self.site_names.index(name)
        except ValueError:
            raise KeyError(f"no site {name!r}; sites: {list(self.site_names)}") from None


@dataclass(frozen=True)
class BodyPoses:
    """World poses of the computed bodies, batched.

    ``pos_w`` (..., nbody, 3) and ``rot_w`` (..., nbody, 3, 3); bodies outside the requested
    subset are left at the origin. ``quat_w`` converts to wxyz on demand.
    """

    pos_w: Array
    rot_w: Array
    axes_w: dict[int, Array]  # joint qpos_adr -> (..., 3) world axis of each computed hinge
    anchors_w: dict[int, Array]  # joint qpos_adr -> (..., 3) world anchor of each computed hinge
    bodies: tuple[int, ...]  # the bodies that were computed, in tree order

    @property
    def quat_w(self) -> Array:
        return quat_from_matrix(self.rot_w)


def ancestors(tree: KinematicTree, bodies: list[int] | tuple[int, ...] | None) -> tuple[int, ...]:
    """The given bodies and all their ancestors (world excluded), in tree order; all bodies for None."""
    if bodies is None:
        return tuple(range(1, len(tree.body_names)))
    need: set[int] = set()
    for b in bodies:
        while b > 0 and b not in need:
            need.add(int(b))
            b = int(tree.parent[b])
    return tuple(sorted(need))


@functools.lru_cache(maxsize=256)
def _skew(ax: float, ay: float, az: float) -> tuple[Array, Array]:
    """(K, K @ K) of the cross-product matrix of an axis."""
    k = np.array([[0.0, -az, ay], [az, 0.0, -ax], [-ay, ax, 0.0]])
    return k, k @ k


def _hinge_matrix(axis: Array, angle: Array) -> Array:
    """Rotation matrices (..., 3, 3) about a fixed unit axis (3,) by angles (...,) (Rodrigues)."""
    c, s = np.cos(angle)[..., None, None], np.sin(angle)[..., None, None]
    k, kk = _skew(float(axis[0]), float(axis[1]), float(axis[2]))
    return np.eye(3) + s * k + (1.0 - c) * kk


def forward_kinematics(tree: KinematicTree, qpos: Array, bodies: list[int] | tuple[int, ...] | None = None) -> BodyPoses:
    """Body poses for configurations ``qpos`` (..., nq); only ``bodies`` and their ancestors if given."""
    qpos = np.asarray(qpos, dtype=np.float64)
    lead = qpos.shape[:-1]
    nb = len(tree.body_names)
    pos = np.zeros((*lead, nb, 3))
    rot = np.zeros((*lead, nb, 3, 3))
    rot[..., 0, :, :] = np.eye(3)
    rot_b = matrix_from_quat(tree.quat_b)
    axes: dict[int, Array] = {}
    anchors: dict[int, Array] = {}
    todo = ancestors(tree, bodies)
    for b in todo:
        p = int(tree.parent[b])
        rb = rot[..., p, :, :] @ rot_b[b]
        xb = pos[..., p, :] + rot[..., p, :, :] @ tree.pos_b[b]
        for js in tree.joints[b]:
            if js.kind == _FREE:
                q = qpos[..., js.qpos_adr + 3 : js.qpos_adr + 7]
                xb = qpos[..., js.qpos_adr : js.qpos_adr + 3]
                rb = matrix_from_quat(q / np.linalg.norm(q, axis=-1, keepdims=True))
                continue
            anchor = xb + rb @ js.pos_b if js.pos_b.any() else xb
            axes[js.qpos_adr] = rb @ js.axis_b
            anchors[js.qpos_adr] = anchor
            rb = rb @ _hinge_matrix(js.axis_b, qpos[..., js.qpos_adr])
            if js.pos_b.any():
                xb = anchor - rb @ js.pos_b
        pos[..., b, :] = xb
        rot[..., b, :, :] = rb
    return BodyPoses(pos, rot, axes, anchors, todo)


@dataclass(frozen=True)
class BodyTwists:
    """World linear velocity of each body's origin and world angular velocity: (..., nbody, 3) each."""

    lin_w: Array
    ang_w: Array


def body_velocities(tree: KinematicTree, poses: BodyPoses, qvel: Array) -> BodyTwists:
    """Twists of the bodies computed in ``poses`` for joint velocities ``qvel`` (..., nv).

    MuJoCo's free joint: ``qvel[0:3]`` is the world linear velocity of the body origin,
    ``qvel[3:6]`` the angular velocity in the body frame.
    """
    qvel = np.asarray(qvel, dtype=np.float64)
    lin = np.zeros_like(poses.pos_w)
    ang = np.zeros_like(poses.pos_w)
    for b in poses.bodies:
        p = int(tree.parent[b])
        w = ang[..., p, :]
        v = lin[..., p, :] + cross(w, poses.pos_w[..., b, :] - poses.pos_w[..., p, :])
        for js in tree.joints[b]:
            if js.kind == _FREE:
                v = qvel[..., js.dof_adr : js.dof_adr + 3]
                w = (poses.rot_w[..., b, :, :] @ qvel[..., js.dof_adr + 3 : js.dof_adr + 6, None])[..., 0]
                continue
            wj = poses.axes_w[js.qpos_adr] * qvel[..., js.dof_adr, None]
            w = w + wj
            if js.pos_b.any():
                v = v + cross(wj, poses.pos_w[..., b, :] - poses.anchors_w[js.qpos_adr])
        lin[..., b, :] = v
        ang[..., b, :] = w
    return BodyTwists(lin, ang)


def site_positions(tree: KinematicTree, poses: BodyPoses, sites: list[int] | NDArray[np.int64]) -> Array:
    """(..., len(sites), 3) world positions of the given site ids."""
    sites = np.asarray(sites, dtype=np.int64)
    b = tree.site_body[sites]
    return poses.pos_w[..., b, :] + (poses.rot_w[..., b, :, :] @ tree.site_pos_b[sites][..., None])[..., 0]


def geom_poses(tree: KinematicTree, poses: BodyPoses, geoms: list[int] | NDArray[np.int64]) -> tuple[Array, Array]:
    """World positions (..., G, 3) and wxyz orientations (..., G, 4) of the given geom ids."""
    geoms = np.asarray(geoms, dtype=np.int64)
    b = tree.geom_body[geoms]
    pos = poses.pos_w[..., b, :] + (poses.rot_w[..., b, :, :] @ tree.geom_pos_b[geoms][..., None])[..., 0]
    rot = poses.rot_w[..., b, :, :] @ matrix_from_quat(tree.geom_quat_b[geoms])
    return pos, quat_from_matrix(rot)


def site_velocities(tree: KinematicTree, poses: BodyPoses, twists: BodyTwists, sites: list[int] | NDArray[np.int64]) -> Array:
    """(..., len(sites), 3) world linear velocities of the given site ids."""
    sites = np.asarray(sites, dtype=np.int64)
    b = tree.site_body[sites]
    r = site_positions(tree, poses, sites) - poses.pos_w[..., b, :]
    return twists.lin_w[..., b, :] + cross(twists.ang_w[..., b, :], r)
