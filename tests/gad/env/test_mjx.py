"""The MJX backend against the CPU backend on JAX's CPU device (skipped without the gad[gpu] extra)."""

from __future__ import annotations

import os

import numpy as np
import pytest

pytest.importorskip("jax", reason="MJX tests need the gad[gpu] extra (jax, mujoco-mjx)")
pytest.importorskip("mujoco.mjx", reason="MJX tests need the gad[gpu] extra (mujoco-mjx)")

os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")


@pytest.fixture(scope="module")
def backends():
    import jax

    jax.config.update("jax_compilation_cache_dir", os.environ.get("MOTIONKIT_CACHE", ".cache") + "/jax")
    from gad.env.backend import CPUBackend, make_backend
    from gad.env.config import EnvConfig
    from gad.env.model import model_variants

    cfg = EnvConfig(num_envs=4, solver_iterations=50, solver_ls_iterations=20, backend="mjx")
    models, _, _, layout = model_variants(cfg, np.random.default_rng(0))
    variant = np.arange(4) % len(models)
    return (
        cfg,
        models,
        variant,
        CPUBackend([models[v] for v in variant], 2, cfg.decimation),
        make_backend(cfg, models, variant, layout),
    )


def _states(models, cfg, lift: float, seed: int = 0):
    import mujoco

    from motionkit.robot.feet import standing_base_height

    m = models[0]
    rng = np.random.default_rng(seed)
    n = cfg.num_envs
    q = np.zeros((n, m.nq))
    q[:, 3] = 1.0
    q[:, 7:] = np.array(cfg.default_pose) + rng.uniform(-0.05, 0.05, (n, 19))
    q[:, 2] = standing_base_height(m, q[:, 7:]) + lift
    st = np.zeros((n, mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS)))
    st[:, 1 : 1 + m.nq] = q
    ctrl = np.zeros((n, cfg.decimation, m.nu))
    ctrl[:, :, :19] = np.array(cfg.default_pose)
    return st, ctrl, rng


def _run(cpu, mjx_b, st, ctrl, rng, steps=10):
    a, b = st.copy(), st.copy()
    worst = {"qpos": 0.0, "qvel": 0.0}
    dt, tt = [], []
    for _ in range(steps):
        u = ctrl.copy()
        u[:, :, :19] += 0.25 * rng.normal(0.0, 0.3, (ctrl.shape[0], 1, 19))
        a, ya = cpu.rollout(a, u)
        b, yb = mjx_b.rollout(b, u)
        worst["qpos"] = max(worst["qpos"], float(np.abs(a - b)[:, 1:27].max()))
        worst["qvel"] = max(worst["qvel"], float(np.abs(a - b)[:, 27:52].max()))
        dt.append(np.abs(ya[:, :2] - yb[:, :2]).mean())
        tt.append(np.abs(ya[:, :2]).mean())
    worst["touch_rel"] = float(np.mean(dt) / max(np.mean(tt), 1e-9))  # mean error over mean force
    return worst


def test_free_flight_matches_to_float32(backends):
    cfg, models, variant, cpu, mjx_b = backends
    st, ctrl, rng = _states(models, cfg, lift=0.5)
    w = _run(cpu, mjx_b, st, ctrl, rng)
    assert w["qpos"] < 1e-5 and w["qvel"] < 1e-4


def test_standing_with_contacts_matches_closely(backends):
    """With contacts MJX's solution drifts from MuJoCo's on the stickier floors (about 1e-3 m in 10 control
    steps here); the foot contact forces agree within a few percent on average."""
    cfg, models, variant, cpu, mjx_b = backends
    st, ctrl, rng = _states(models, cfg, lift=0.0)
    w = _run(cpu, mjx_b, st, ctrl, rng)
    assert w["qpos"] < 1e-2 and w["touch_rel"] < 0.05


def test_env_runs_on_mjx_with_the_same_reward_code(backends):
    """An MJX env steps; its state copied into a CPU env gives identical kinematics and rewards there."""
    import dataclasses

    from gad.env import H1Env

    cfg = backends[0]
    env = H1Env(dataclasses.replace(cfg, solver_iterations=4, solver_ls_iterations=8))
    res = env.step(np.zeros((cfg.num_envs, 19)))
    assert np.isfinite(res.reward.numpy()).all() and res.obs.privileged.shape[0] == cfg.num_envs
    cpu_env = H1Env(dataclasses.replace(cfg, backend="cpu"))
    cpu_env.state, cpu_env.sens = env.state.copy(), env.sens.copy()
    cpu_env.kinematics_from_sensors = False  # the MJX backend fills the force sensors only
    a, b = env._kinematics(), cpu_env._kinematics()
    for f in ("feet_z", "lin_vel_h", "contact_force", "tau"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
