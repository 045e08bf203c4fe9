"""The simulated H1: Menagerie MJCF + floor, PD actuators, foot sensors, feet-only contacts."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from gad.env.config import EnvConfig
from motionkit.robot.h1 import FOOT_BODIES, H1_JOINTS, NUM_JOINTS, SOLE_SITES, h1_spec, load_h1


@dataclass(frozen=True)
class SensorLayout:
    """Slices of the sensordata vector. Sensors are computed in the forward pass before the last physics
    step's integration: they hold the contact and actuator forces *applied* during that step, and the foot
    poses and sole velocities of that same instant (one physics step before the returned state)."""

    touch: slice  # (2,) normal contact force per foot (N)
    torque: slice  # (19,) actuator forces (N m)
    foot_pos_w: slice  # (2 * 3,) world position of each foot body (left, right)
    foot_quat_w: slice  # (2 * 4,) world orientation of each foot body, wxyz
    sole_pos_w: slice  # (2 * 3,) world position of each sole site
    sole_vel_w: slice  # (2 * 3,) world linear velocity of each sole site


def _layout() -> SensorLayout:
    """The slices of the sensors :func:`build_model` adds, in the order it adds them."""
    sizes = {"touch": 2, "torque": NUM_JOINTS, "foot_pos_w": 6, "foot_quat_w": 8, "sole_pos_w": 6, "sole_vel_w": 6}
    start, out = 0, {}
    for name, size in sizes.items():
        out[name] = slice(start, start + size)
        start += size
    return SensorLayout(**out)


def build_model(cfg: EnvConfig, friction: float = 1.0, added_mass: float = 0.0) -> tuple[mujoco.MjModel, SensorLayout]:
    """Compile the simulation model for one randomisation variant (without the visual meshes: the same dynamics)."""
    spec = h1_spec(floor=True, visual=False)
    spec.option.timestep = cfg.sim_dt
    spec.option.iterations = cfg.solver_iterations
    spec.option.ls_iterations = cfg.solver_ls_iterations
    for g in spec.geoms:
        g.contype = 0
        g.conaffinity = 0
    floor = spec.geom("floor")
    floor.contype = 1
    floor.friction[0] = friction
    for b in FOOT_BODIES:
        body = spec.body(b)
        for g in body.geoms:
            if g.type == mujoco.mjtGeom.mjGEOM_CAPSULE:
                g.conaffinity = 1
                g.friction[0] = friction
        side = b.split("_")[0]
        body.add_site(name=f"{side}_touch", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0.05, 0.0, -0.06], size=[0.11, 0.05, 0.03])
    pelvis = spec.body("pelvis")
    pelvis.mass = pelvis.mass + added_mass
    limits = load_h1().effort_limits
    h1_actuators = list(spec.actuators)
    pelvis.add_site(name="assist", pos=[0.0, 0.0, 0.0], size=[0.01, 0.01, 0.01])
    for axis, gear in (
        ("roll", [0, 0, 0, 1, 0, 0]),
        ("pitch", [0, 0, 0, 0, 1, 0]),
        ("lift", [0, 0, 1, 0, 0, 0]),
    ):  # see AssistConfig
        spec.add_actuator(name=f"assist_{axis}", trntype=mujoco.mjtTrn.mjTRN_SITE, target="assist", gear=gear)
    for a in h1_actuators:
        k = H1_JOINTS.index(a.name)
        a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        a.gainprm[0] = cfg.kp[k]
        a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        a.biasprm[0] = 0.0
        a.biasprm[1] = -cfg.kp[k]
        a.biasprm[2] = -cfg.kd[k]
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.forcerange = [-limits[k], limits[k]]
    _add_sensors(spec)
    model = spec.compile()
    layout = _layout()
    if model.nsensordata != layout.sole_vel_w.stop:
        raise RuntimeError(f"sensor layout mismatch: {model.nsensordata} values")
    return model, layout


def _add_sensors(spec: mujoco.MjSpec) -> None:
    """The sensors of :class:`SensorLayout`, in its order."""
    for side in ("left", "right"):  # order fixes the SensorLayout slices
        spec.add_sensor(
            name=f"{side}_touch", type=mujoco.mjtSensor.mjSENS_TOUCH, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"{side}_touch"
        )
    for j in H1_JOINTS:
        spec.add_sensor(
            name=f"{j}_tau", type=mujoco.mjtSensor.mjSENS_ACTUATORFRC, objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname=j
        )
    frames = (
        (mujoco.mjtSensor.mjSENS_FRAMEPOS, mujoco.mjtObj.mjOBJ_XBODY, FOOT_BODIES),
        (mujoco.mjtSensor.mjSENS_FRAMEQUAT, mujoco.mjtObj.mjOBJ_XBODY, FOOT_BODIES),
        (mujoco.mjtSensor.mjSENS_FRAMEPOS, mujoco.mjtObj.mjOBJ_SITE, SOLE_SITES),
        (mujoco.mjtSensor.mjSENS_FRAMELINVEL, mujoco.mjtObj.mjOBJ_SITE, SOLE_SITES),
    )
    for kind, obj, names in frames:
        for name in names:
            spec.add_sensor(name=f"{name}_{int(kind)}", type=kind, objtype=obj, objname=name)


def model_variants(cfg: EnvConfig, rng: np.random.Generator) -> tuple[list[mujoco.MjModel], np.ndarray, np.ndarray, SensorLayout]:
    """``num_model_variants`` randomised models; returns models, frictions, added masses, layout."""
    dr = cfg.randomization
    n = max(1, dr.num_model_variants)
    fr = rng.uniform(*dr.friction, size=n) if dr.friction[1] > dr.friction[0] else np.full(n, dr.friction[0])
    ms = rng.uniform(*dr.added_mass, size=n) if dr.added_mass[1] > dr.added_mass[0] else np.full(n, dr.added_mass[0])
    models, layout = [], None
    for f, m in zip(fr, ms, strict=True):
        model, layout = build_model(cfg, float(f), float(m))
        models.append(model)
    assert layout is not None
    return models, fr, ms, layout
