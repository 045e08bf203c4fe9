"""Simulation backends of the H1 env: one interface, MuJoCo on CPU threads or MJX (JAX) on any JAX device.

A backend advances N envs by ``decimation`` physics steps from MuJoCo full-physics state vectors
(N, nstate) under controls (N, decimation, nu) and returns the new states and the sensor values of the
last physics step. Everything else of the env (observations, rewards, resets, pushes, AMP features)
is the same code for both.

- :class:`CPUBackend`: ``mujoco.rollout`` over per-env model variants (threads).
- :class:`MJXBackend`: ``mjx.put_model`` of one model with per-env friction and pelvis mass,
  ``jax.jit(jax.vmap(...))`` over envs of a ``lax.scan`` over the substeps; the touch sensors are
  computed from MJX's contact forces and the actuator-force sensors from ``actuator_force``. Needs the
  ``gad[gpu]`` extra (``mujoco-mjx`` matching ``mujoco``, and ``jax``). Set
  ``XLA_PYTHON_CLIENT_PREALLOCATE=false`` so JAX leaves GPU memory to torch.
"""

from __future__ import annotations

import os
from typing import Protocol

import mujoco
import numpy as np
from numpy.typing import NDArray

from gad.env.config import BACKENDS, EnvConfig
from gad.env.model import SensorLayout
from gad.errors import GadError
from motionkit.robot.feet import foot_geoms
from motionkit.robot.h1 import FOOT_BODIES

Array = NDArray[np.float64]


class SimBackend(Protocol):
    def rollout(self, state: Array, ctrl: Array) -> tuple[Array, Array]:
        """(N, nstate) states after the last substep and (N, nsensordata) sensors of that substep."""
        ...


class CPUBackend:
    """Multi-threaded ``mujoco.rollout`` over one model per env (randomised variants shared round-robin)."""

    kinematic_sensors = True
    """Every sensor of the model is computed, the foot frame sensors included."""

    def __init__(self, models: list[mujoco.MjModel], nthread: int, decimation: int) -> None:
        from mujoco import rollout

        self.models, self.nthread = models, nthread
        self._stale_pools: list = []
        m0 = models[0]
        self.nstate = mujoco.mj_stateSize(m0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self.datas = [mujoco.MjData(m0) for _ in range(nthread)]
        self.pool = rollout.Rollout(nthread=nthread)
        n = len(models)
        self._state_out = np.zeros((n, decimation, self.nstate))
        self._sens_out = np.zeros((n, decimation, m0.nsensordata))
        self._warmstart = np.zeros((n, m0.nv))

    def restart_threads(self) -> None:
        """A new pool of simulator threads, in a forked child (whose copy of the old pool has no threads); the old
        pool is kept, never destroyed there, since its destructor would join threads the child does not have."""
        from mujoco import rollout

        self._stale_pools.append(self.pool)
        self.pool = rollout.Rollout(nthread=self.nthread)

    def rollout(self, state: Array, ctrl: Array) -> tuple[Array, Array]:
        self.pool.rollout(
            self.models,
            self.datas,
            state,
            ctrl,
            nstep=ctrl.shape[1],
            state=self._state_out,
            sensordata=self._sens_out,
            initial_warmstart=self._warmstart,  # explicit zeros: results do not depend on thread scheduling
            skip_checks=True,
        )
        return self._state_out[:, -1].copy(), self._sens_out[:, -1].copy()


class MJXBackend:
    """MJX on the default JAX device (see the module doc)."""

    kinematic_sensors = False
    """Only the touch and actuator-force sensors are filled; the env takes foot kinematics from FK."""

    def __init__(
        self, models: list[mujoco.MjModel], variant: NDArray[np.int64], layout: SensorLayout, foot_geoms: list[list[int]]
    ) -> None:
        """``models`` the randomised variants, ``variant`` (N,) which one each env uses (as the CPU backend)."""
        os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")
        try:
            import jax
            import jax.numpy as jnp
            from mujoco import mjx
        except ImportError as exc:
            raise GadError(
                f"the MJX backend needs the gad[gpu] extra: pip install 'motionkit[gpu]' (mujoco-mjx, jax): {exc}"
            ) from None
        self.jax, self.jnp, self.mjx = jax, jnp, mjx
        model = models[0]
        self.m = model
        self.layout = layout
        self.nq, self.nv, self.nu = model.nq, model.nv, model.nu
        self.nstate = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        mxs = [mjx.put_model(m) for m in models]
        mx = mxs[0]
        # batch exactly the fields in which the variants differ (friction, masses and what compile derived from them)
        leaves = [jax.tree_util.tree_flatten(m)[0] for m in mxs]
        treedef = jax.tree_util.tree_flatten(mx)[1]
        idx = jnp.asarray(variant)
        batched: list = []
        axes: list[int | None] = []
        for k, leaf in enumerate(leaves[0]):
            arrs = [np.asarray(lv[k]) for lv in leaves] if hasattr(leaf, "shape") else None
            if arrs is not None and any(a.shape != arrs[0].shape or not np.array_equal(a, arrs[0]) for a in arrs[1:]):
                batched.append(jnp.asarray(np.stack(arrs))[idx])
                axes.append(0)
            else:
                batched.append(leaf)
                axes.append(None)
        self.batch_model = jax.tree_util.tree_unflatten(treedef, batched)
        in_axes = jax.tree_util.tree_unflatten(treedef, axes)
        self._data0 = mjx.make_data(model)
        # MJX's contact slots are fixed at compile time: which slot touches which foot is read once, concretely
        from mujoco.mjx._src import support

        d0 = jax.jit(mjx.forward)(mx, self._data0)
        _, idx = support.contact_force_dim(mx, d0, 3)
        g1, g2 = np.asarray(d0._impl.contact.geom1)[idx], np.asarray(d0._impl.contact.geom2)[idx]
        self._foot_masks = [jnp.asarray(np.isin(g1, g) | np.isin(g2, g)) for g in foot_geoms]

        def substeps(m, qpos, qvel, ctrl):
            d = self._data0.replace(qpos=qpos, qvel=qvel)

            def body(d, u):
                return mjx.step(m, d.replace(ctrl=u)), None

            d, _ = jax.lax.scan(body, d, ctrl)
            # like mujoco.rollout's sensors: contact and actuator forces are those of the last step's
            # forward pass, before its integration (MJX's step keeps them in the returned data)
            return d.qpos, d.qvel, self._touch(m, d), d.actuator_force

        self._step = jax.jit(jax.vmap(substeps, in_axes=(in_axes, 0, 0, 0)))

    def _touch(self, m, d):
        """(2,) summed normal contact force on each foot's geoms (the env's touch sensors)."""
        from mujoco.mjx._src import support

        jnp = self.jnp
        forces, _ = support.contact_force_dim(m, d, 3)  # condim-3 contacts (all of the env's), contact frame
        return jnp.stack([jnp.sum(jnp.where(mask, forces[:, 0], 0.0)) for mask in self._foot_masks])

    def rollout(self, state: Array, ctrl: Array) -> tuple[Array, Array]:
        jnp = self.jnp
        nq, nv = self.nq, self.nv
        qpos = jnp.asarray(state[:, 1 : 1 + nq], dtype=jnp.float32)
        qvel = jnp.asarray(state[:, 1 + nq : 1 + nq + nv], dtype=jnp.float32)
        qp, qv, touch, tau = self._step(self.batch_model, qpos, qvel, jnp.asarray(ctrl, dtype=jnp.float32))
        out = np.array(state, copy=True)
        out[:, 1 : 1 + nq] = np.asarray(qp)
        out[:, 1 + nq : 1 + nq + nv] = np.asarray(qv)
        sens = np.zeros((state.shape[0], self.m.nsensordata))
        sens[:, self.layout.touch] = np.asarray(touch)
        sens[:, self.layout.torque] = np.asarray(tau)[:, : self.layout.torque.stop - self.layout.torque.start]
        return out, sens


def make_backend(cfg: EnvConfig, models: list[mujoco.MjModel], variant: NDArray[np.int64], layout: SensorLayout) -> SimBackend:
    """The backend ``cfg.backend`` names, over the env's model variants (``variant`` (N,) per env)."""
    if cfg.backend == "cpu":
        return CPUBackend([models[v] for v in variant], cfg.nthread, cfg.decimation)
    if cfg.backend == "mjx":
        m = models[0]
        feet = [[int(g) for g in foot_geoms(m) if m.geom_bodyid[g] == m.body(b).id] for b in FOOT_BODIES]
        return MJXBackend(models, variant, layout, feet)
    raise ValueError(f"unknown backend {cfg.backend!r}; choose from {BACKENDS}")
