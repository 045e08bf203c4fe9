"""Batched H1 velocity-tracking environment on MuJoCo (CPU threads via ``mujoco.rollout``).

All N environments step together: the policy's actions set PD targets (MuJoCo
actuators do the PD at the physics rate, with torque limits), one multi-threaded
rollout call advances every env by ``decimation`` physics steps, then
observations, rewards and resets are computed with numpy over the batch.
Torch tensors go in and out of :meth:`H1Env.step`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np
import torch
from mujoco import rollout

from gad.env import observations as obs_mod
from gad.env.config import EnvConfig
from gad.env.model import model_variants
from gad.env.rewards import StepData, compute_rewards
from motionkit.features import amp_features_from_state
from motionkit.robot import load_h1
from motionkit.rotations import quat_rotate, quat_rotate_inv, roll_pitch_of, yaw_of, yaw_quat


@dataclass
class StepResult:
    """What :meth:`H1Env.step` returns (torch tensors, batch first)."""

    obs: dict[str, torch.Tensor]  # observation groups after resets
    reward: torch.Tensor  # (N,)
    done: torch.Tensor  # (N,) bool, fall or timeout
    timeout: torch.Tensor  # (N,) bool, episode length reached (bootstrap)
    amp_s: torch.Tensor  # (N, 47) AMP state before the step
    amp_s_next: torch.Tensor  # (N, 47) AMP state after the step, before any reset
    info: dict


class H1Env:
    """N H1 robots tracking (vx, vy, wz) commands. See the module doc."""

    def __init__(self, cfg: EnvConfig | None = None) -> None:
        cfg = cfg or EnvConfig()
        self.cfg = cfg
        self.n = cfg.num_envs
        self.rng = np.random.default_rng(cfg.seed)
        models, fr, ms, self.layout = model_variants(cfg, self.rng)
        variant = np.arange(self.n) % len(models)
        self.models = [models[v] for v in variant]
        self.friction = fr[variant]
        self.added_mass = ms[variant]
        m0 = models[0]
        self.m0 = m0
        self.nq, self.nv = m0.nq, m0.nv
        self.nstate = mujoco.mj_stateSize(m0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self.datas = [mujoco.MjData(m0) for _ in range(cfg.nthread)]
        self.pool = rollout.Rollout(nthread=cfg.nthread)
        h1 = load_h1()
        self.q_limits = h1.joint_limits
        self.q_default = np.array(cfg.default_pose)
        self.dt = cfg.dt
        self.stage = cfg.stage
        self.stage2_scale = 1.0
        self.state = np.zeros((self.n, self.nstate))
        self._state_out = np.zeros((self.n, cfg.decimation, self.nstate))
        self._sens_out = np.zeros((self.n, cfg.decimation, m0.nsensordata))
        self._warmstart = np.zeros((self.n, self.nv))
        self.sens = np.zeros((self.n, m0.nsensordata))
        self.actions = np.zeros((self.n, 19))
        self.actions_last = np.zeros((self.n, 19))
        self.actions_last2 = np.zeros((self.n, 19))
        self.tau_last = np.zeros((self.n, 19))
        self.tau_last2 = np.zeros((self.n, 19))
        self.qd_last = np.zeros((self.n, 19))
        self.commands = np.zeros((self.n, 3))
        self.step_count = np.zeros(self.n, dtype=np.int64)
        self.air_time = np.zeros((self.n, 2))
        self.contact_last = np.zeros((self.n, 2), bool)
        self.push = np.zeros((self.n, 2))
        self.history = np.zeros((self.n, cfg.history, obs_mod.STUDENT_DIM))
        self.episode_sums: dict[str, np.ndarray] = {}
        self.episode_return = np.zeros(self.n)
        self.reset_all()

    # ------------------------------------------------------------------ state access
    @property
    def qpos(self) -> np.ndarray:
        return self.state[:, 1 : 1 + self.nq]

    @property
    def qvel(self) -> np.ndarray:
        return self.state[:, 1 + self.nq : 1 + self.nq + self.nv]

    command_sampler: Callable[[np.random.Generator, int], np.ndarray] | None = None
    """Optional ``f(rng, k) -> (k, 3)`` replacing uniform command sampling (style-aware students)."""

    def _sample_commands(self, ids: np.ndarray) -> None:
        c = self.cfg.commands
        k = len(ids)
        if k and self.command_sampler is not None:
            self.commands[ids] = self.command_sampler(self.rng, k)
            return
        cmd = np.stack([self.rng.uniform(*c.vx, k), self.rng.uniform(*c.vy, k), self.rng.uniform(*c.wz, k)], -1)
        stand = self.rng.random(k) < self.cfg.standing_fraction
        cmd[stand] = 0.0
        self.commands[ids] = cmd

    def _reset_ids(self, ids: np.ndarray) -> None:
        if len(ids) == 0:
            return
        k = len(ids)
        st = np.zeros((k, self.nstate))
        qpos = np.zeros((k, self.nq))
        qpos[:, 2] = self.cfg.init_height
        yaw = self.rng.uniform(-np.pi, np.pi, k)
        qpos[:, 3:7] = yaw_quat(yaw)
        qpos[:, 7:] = self.q_default + self.rng.uniform(-0.05, 0.05, (k, 19))
        st[:, 1 : 1 + self.nq] = qpos
        qvel = np.zeros((k, self.nv))
        qvel[:, :2] = self.rng.uniform(-0.1, 0.1, (k, 2))
        st[:, 1 + self.nq : 1 + self.nq + self.nv] = qvel
        self.state[ids] = st
        self.actions[ids] = 0
        self.actions_last[ids] = 0
        self.actions_last2[ids] = 0
        self.tau_last[ids] = 0
        self.tau_last2[ids] = 0
        self.qd_last[ids] = 0
        self.step_count[ids] = 0
        self.air_time[ids] = 0
        self.contact_last[ids] = True
        self.push[ids] = 0
        self._sample_commands(ids)
        self.sens[ids] = self._sensors_at_rest(qpos)
        self.history[ids] = 0.0
        self.episode_return[ids] = 0.0

    def _sensors_at_rest(self, qpos: np.ndarray) -> np.ndarray:
        d = self.datas[0]
        out = np.zeros((qpos.shape[0], self.m0.nsensordata))
        for i, q in enumerate(qpos):
            d.qpos[:] = q
            d.qvel[:] = 0
            mujoco.mj_forward(self.m0, d)
            out[i] = d.sensordata
        return out

    def reset_all(self) -> dict[str, torch.Tensor]:
        self._reset_ids(np.arange(self.n))
        self.episode_sums = {}
        self._obs_cache = self._observe()
        self._amp = self.amp_features()
        return self._obs_cache

    # ------------------------------------------------------------------ derived quantities
    def _phase(self) -> np.ndarray:
        return (self.step_count * self.dt / self.cfg.rewards.cycle_time) % 1.0

    def _stance_and_ref(self) -> tuple[np.ndarray, np.ndarray]:
        s = np.sin(2 * np.pi * self._phase())
        stance = np.stack([s >= 0, s < 0], -1).astype(float)
        double = np.abs(s) < 0.1
        standing = np.linalg.norm(self.commands, axis=1) < self.cfg.rewards.stand_still_threshold
        stance[double | standing] = 1.0
        a = self.cfg.rewards.ref_joint_scale
        sl = np.minimum(s, 0.0)  # left swing when s < 0
        sr = np.maximum(s, 0.0)  # right swing when s > 0
        ref = np.tile(self.q_default, (self.n, 1))
        ref[:, 2] += a * sl
        ref[:, 3] += -2 * a * sl
        ref[:, 4] += a * sl
        ref[:, 7] += -a * sr
        ref[:, 8] += 2 * a * sr
        ref[:, 9] += -a * sr
        ref[double | standing] = self.q_default
        return stance, ref

    def _kinematics(self) -> dict[str, np.ndarray]:
        qpos, qvel = self.qpos, self.qvel
        quat = qpos[:, 3:7]
        lin_w = qvel[:, 0:3]
        ang_b = qvel[:, 3:6]
        ang_w = quat_rotate(quat, ang_b)
        hq = yaw_quat(yaw_of(quat))
        sl = self.layout
        sole = self.sens[:, sl.sole_pos].reshape(self.n, 2, 3)
        rel = sole - qpos[:, None, :3]
        rel_h = quat_rotate_inv(np.repeat(hq[:, None], 2, 1), rel)
        return {
            "quat": quat,
            "lin_vel_w": lin_w,
            "lin_vel_b": quat_rotate_inv(quat, lin_w),
            "lin_vel_h": quat_rotate_inv(hq, lin_w),
            "ang_vel_b": ang_b,
            "ang_vel_w": ang_w,
            "gravity_b": quat_rotate_inv(quat, np.broadcast_to([0.0, 0.0, -1.0], (self.n, 3))),
            "roll_pitch": roll_pitch_of(quat),
            "feet_z": sole[:, :, 2],
            "feet_y_h": rel_h[:, :, 1],
            "feet_vel_xy": self.sens[:, sl.sole_vel].reshape(self.n, 2, 3)[:, :, :2],
            "contact_force": self.sens[:, sl.touch],
            "tau": self.sens[:, sl.torque],
        }

    def amp_features(self) -> np.ndarray:
        """(N, 47) AMP features of the current state (motionkit's definition)."""
        qpos, qvel = self.qpos, self.qvel
        ang_w = quat_rotate(qpos[:, 3:7], qvel[:, 3:6])
        return amp_features_from_state(qpos[:, 7:], qvel[:, 6:], qvel[:, :3], ang_w, qpos[:, 3:7], qpos[:, 2])

    def _observe(self, k: dict[str, np.ndarray] | None = None, stance_ref: tuple | None = None) -> dict[str, torch.Tensor]:
        k = k if k is not None else self._kinematics()
        stance, ref = stance_ref if stance_ref is not None else self._stance_and_ref()
        contact = k["contact_force"] > 5.0
        student = obs_mod.student_obs(self, k)
        noisy = student + obs_mod.student_noise(self.rng, student.shape, self.cfg.randomization.obs_noise)
        self.history = np.concatenate([self.history[:, 1:], noisy[:, None]], axis=1)
        teacher = obs_mod.privileged_obs(self, k, stance, ref, contact)
        return {
            "student": torch.as_tensor(noisy, dtype=torch.float32),
            "student_history": torch.as_tensor(self.history.reshape(self.n, -1), dtype=torch.float32),
            "privileged": torch.as_tensor(teacher, dtype=torch.float32),
            "command": torch.as_tensor(self.commands, dtype=torch.float32),
        }

    @property
    def obs(self) -> dict[str, torch.Tensor]:
        return self._obs_cache

    # ------------------------------------------------------------------ step
    def step(self, actions: torch.Tensor | np.ndarray) -> StepResult:
        cfg = self.cfg
        a = np.clip(np.asarray(actions, dtype=np.float64), -cfg.action_clip, cfg.action_clip)
        amp_s = self._amp  # features of the current (post-reset) state, cached by the last step
        self.actions_last2, self.actions_last, self.actions = self.actions_last, self.actions, a
        ctrl = np.repeat((self.q_default + cfg.action_scale * a)[:, None, :], cfg.decimation, axis=1)
        self._push_some()
        self.pool.rollout(
            self.models,
            self.datas,
            self.state,
            ctrl,
            nstep=cfg.decimation,
            state=self._state_out,
            sensordata=self._sens_out,
            initial_warmstart=self._warmstart,  # explicit zeros: results do not depend on thread scheduling
            skip_checks=True,
        )
        self.state = self._state_out[:, -1].copy()
        self.sens = self._sens_out[:, -1].copy()
        self.step_count += 1
        k = self._kinematics()
        stance, ref = self._stance_and_ref()
        contact = k["contact_force"] > 5.0
        first = contact & ~self.contact_last
        self.air_time += self.dt
        air_at_contact = self.air_time * first
        self.air_time[contact] = 0.0
        self.contact_last = contact
        qd = self.qvel[:, 6:]
        rp = k["roll_pitch"]
        fell = (self.qpos[:, 2] < cfg.fall_height) | (np.abs(rp) > cfg.fall_tilt).any(axis=1)
        timeout = (self.step_count >= cfg.episode_steps) & ~fell
        d = StepData(
            command=self.commands,
            lin_vel_b=k["lin_vel_b"],
            ang_vel_b=k["ang_vel_b"],
            lin_vel_h=k["lin_vel_h"],
            ang_vel_w=k["ang_vel_w"],
            projected_gravity=k["gravity_b"],
            roll_pitch=rp,
            base_height=self.qpos[:, 2],
            feet_z=k["feet_z"],
            feet_vel_xy=k["feet_vel_xy"],
            feet_y_h=k["feet_y_h"],
            contact=contact,
            contact_force=k["contact_force"],
            first_contact=first,
            air_time=air_at_contact,
            stance_mask=stance,
            q=self.qpos[:, 7:],
            qd=qd,
            qdd=(qd - self.qd_last) / self.dt,
            q_default=self.q_default,
            q_ref=ref,
            q_limits=self.q_limits,
            tau=k["tau"],
            tau_last=self.tau_last,
            tau_last2=self.tau_last2,
            action=self.actions,
            action_last=self.actions_last,
            action_last2=self.actions_last2,
            fell=fell,
        )
        reward, terms = compute_rewards(d, cfg.rewards, self.stage, self.dt, self.stage2_scale)
        self.tau_last2, self.tau_last, self.qd_last = self.tau_last, k["tau"], qd.copy()
        for name, v in terms.items():
            self.episode_sums.setdefault(name, np.zeros(self.n))
            self.episode_sums[name] += v
        self.episode_return += reward
        amp_next = self.amp_features()  # before resets: no pair straddles a reset
        done = fell | timeout
        ids = np.flatnonzero(done)
        info: dict = {
            "terms": {n: float(v.mean()) for n, v in terms.items()},
            "lin_vel_h": k["lin_vel_h"],
            "ang_vel_w": k["ang_vel_w"],
            "commands": self.commands.copy(),
            "tau": k["tau"],
            "qd": qd,
        }
        if len(ids):
            info["episode"] = {
                "length": self.step_count[ids].astype(float),
                "return": self.episode_return[ids].copy(),
                **{f"rew_{n}": v[ids] / (cfg.episode_steps * self.dt) for n, v in self.episode_sums.items()},
            }
            for v in self.episode_sums.values():
                v[ids] = 0.0
        self._reset_ids(ids)
        resample = (self.step_count % int(round(cfg.command_resample_s / self.dt)) == 0) & (self.step_count > 0)
        resampled = np.flatnonzero(resample)
        self._sample_commands(resampled)
        if len(ids) == 0:  # state unchanged since the rewards: reuse kinematics and AMP features
            self._obs_cache = self._observe(k, None if len(resampled) else (stance, ref))
            self._amp = amp_next
        else:
            self._obs_cache = self._observe()
            self._amp = self.amp_features()
        return StepResult(
            obs=self._obs_cache,
            reward=torch.as_tensor(reward, dtype=torch.float32),
            done=torch.as_tensor(done),
            timeout=torch.as_tensor(timeout),
            amp_s=torch.as_tensor(amp_s, dtype=torch.float32),
            amp_s_next=torch.as_tensor(amp_next, dtype=torch.float32),
            info=info,
        )

    def _push_some(self) -> None:
        dr = self.cfg.randomization
        if dr.push_interval_s <= 0:
            return
        hit = self.rng.random(self.n) < self.dt / dr.push_interval_s
        if not hit.any():
            return
        kick = self.rng.uniform(-dr.push_max_vel, dr.push_max_vel, (int(hit.sum()), 2))
        self.state[hit, 1 + self.nq : 1 + self.nq + 2] += kick
        self.push[hit] = kick
        self.push[~hit] *= 0.9  # decays in the privileged observation
