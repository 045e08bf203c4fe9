"""Batched H1 velocity-tracking environment on MuJoCo (CPU threads via ``mujoco.rollout``).

All N environments step together: the policy's actions set PD targets (MuJoCo
actuators do the PD at the physics rate, with torque limits), one multi-threaded
rollout call advances every env by ``decimation`` physics steps, then
observations, rewards and resets are computed with numpy over the batch.
Positions and velocities after the step (base, soles) come from the state and
:mod:`motionkit.robot.kinematics`; contact and actuator forces from the sensors of the
last physics step. Torch tensors come out of :meth:`H1Env.step` as a :class:`StepResult`.
"""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import torch
from numpy.typing import NDArray

import gad.env.observations as ob
from gad.env.aids import assist_controls, push_kicks
from gad.env.backend import make_backend
from gad.env.commands import CommandSource, CurriculumSampler
from gad.env.compiled import compiled_path
from gad.env.compiled import gait as compiled_gait
from gad.env.compiled import observations as compiled_obs
from gad.env.compiled import rewards as compiled_rewards
from gad.env.config import EnvConfig
from gad.env.gait import SWEEP_RMS_INIT, GaitClock, leg_sweep, stance_and_reference, swing_signal, update_sweep_rms
from gad.env.kinematics import merge_rows, state_kinematics
from gad.env.model import model_variants
from gad.env.records import EpisodeStats, Kinematics, PostureSource, StepInfo, StepResult, Transition
from gad.env.reference_init import ReferenceStates, state_from_amp
from gad.env.rewards import StepData, compute_rewards, feet_contact_number
from motionkit.data.features import amp_features_from_body
from motionkit.robot.feet import FootGeometry, standing_base_height
from motionkit.robot.h1 import NUM_JOINTS, SOLE_SITES, load_h1
from motionkit.robot.kinematics import KinematicTree
from motionkit.rotations import yaw_quat

Array = NDArray[np.float64]


CONTACT_FORCE_N = 5.0
"""A foot whose touch sensor reads more than this (N) is in contact."""

__all__ = ["CONTACT_FORCE_N", "EpisodeStats", "H1Env", "Kinematics", "PostureSource", "StepInfo", "StepResult", "Transition"]


class H1Env:
    """N H1 robots tracking (vx, vy, wz) commands. See the module doc.

    ``command_source`` gives new commands (default: a :class:`CurriculumSampler` over
    ``cfg.commands`` with ``cfg.curriculum``). ``posture`` (optional) offsets, per env and by its
    command, the pose that actions, observed joint positions, resets and the gait reference are taken
    around (style posture by construction). ``reference_states`` (optional) starts a share of episodes
    from mocap frames (reference state initialisation).
    """

    def __init__(
        self,
        cfg: EnvConfig | None = None,
        command_source: CommandSource | None = None,
        posture: PostureSource | None = None,
        reference_states: ReferenceStates | None = None,
    ) -> None:
        cfg = cfg or EnvConfig()
        self.n = cfg.num_envs
        self.rng = np.random.default_rng(cfg.seed)
        models, fr, ms, self.layout = model_variants(cfg, self.rng)
        variant = np.arange(self.n) % len(models)
        self.models = [models[v] for v in variant]
        self.friction, self.added_mass = fr[variant], ms[variant]
        self.m0 = models[0]
        self.nq, self.nv = self.m0.nq, self.m0.nv
        self.tree = KinematicTree.from_model(self.m0)
        self.feet = FootGeometry.from_model(self.m0)
        self._soles = [self.tree.site_id(s) for s in SOLE_SITES]
        self.q_default = np.array(cfg.default_pose)
        self.nominal_height = nominal = float(standing_base_height(self.m0, self.q_default))
        rew = cfg.rewards if cfg.rewards.base_height_target is not None else replace(cfg.rewards, base_height_target=nominal)
        self.cfg = replace(cfg, init_height=cfg.init_height, rewards=rew)
        self.command_source: CommandSource = command_source or CurriculumSampler(
            cfg.commands, cfg.curriculum, cfg.standing_fraction
        )
        self.posture, self.reference_states = posture, reference_states
        self.pose_offset, self.pose_swing = np.zeros((self.n, NUM_JOINTS)), np.zeros((self.n, NUM_JOINTS))
        self.sweep_rms = np.full(self.n, SWEEP_RMS_INIT)
        self.swings = posture is not None and posture.swing is not None
        """The posture has an arm swing: only then is the legs' sweep tracked and read."""
        self.from_reference = np.zeros(self.n, bool)
        self.nstate = mujoco.mj_stateSize(self.m0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self.datas = [mujoco.MjData(self.m0) for _ in range(max(1, cfg.nthread))]
        self.backend = make_backend(cfg, models, variant, self.layout)
        self.kinematics_from_sensors = bool(getattr(self.backend, "kinematic_sensors", False))
        """Foot poses and sole velocities from the backend's sensors (CPU) rather than FK of the state (MJX)."""
        fast = compiled_path(cfg.compiled)  # the per-step functions, compiled or numpy (gad.env.compiled)
        self._gait_of = compiled_gait.stance_and_reference if fast else stance_and_reference
        self._observe_of = compiled_obs.observe if fast else ob.observe
        self._rewards_of = compiled_rewards.compute_rewards if fast else compute_rewards
        self.q_limits = load_h1().joint_limits
        self.dt, self.stage, self.stage2_scale, self.assist_scale = cfg.dt, cfg.stage, 1.0, 0.0
        self.nu = self.m0.nu
        self._ctrl = np.zeros((self.n, cfg.decimation, self.nu))  # each step's substep controls: one buffer
        self.state, self.sens = np.zeros((self.n, self.nstate)), np.zeros((self.n, self.m0.nsensordata))
        z = lambda *s: np.zeros((self.n, *s))
        self.actions, self.actions_last, self.actions_last2 = z(NUM_JOINTS), z(NUM_JOINTS), z(NUM_JOINTS)
        self.tau_last, self.tau_last2, self.qd_last = z(NUM_JOINTS), z(NUM_JOINTS), z(NUM_JOINTS)
        self.commands, self.episode_return = z(3), z()
        self.step_count = np.zeros(self.n, dtype=np.int64)
        self.clock = GaitClock(cfg.rewards.cycle_time, cfg.rewards.step_rate, z())
        self._gait_memo: tuple[Array, Array, tuple[Array, Array]] | None = None
        self.air_time, self.push = z(2), z(2)
        self.contact_last = np.zeros((self.n, 2), bool)
        self.history: ob.History = np.zeros((self.n, cfg.history, ob.STUDENT_DIM), np.float32)  # replaced, never written in place
        self.term_names: tuple[str, ...] = ()
        self.episode_sums = np.zeros((0, self.n))
        """(T, N) each env's episode sum of each weighted reward term, in ``term_names`` order."""
        self.reset_all()

    # ------------------------------------------------------------------ state access
    @property
    def qpos(self) -> Array:
        return self.state[:, 1 : 1 + self.nq]

    @property
    def qvel(self) -> Array:
        return self.state[:, 1 + self.nq : 1 + self.nq + self.nv]

    @property
    def obs(self) -> ob.Observation:
        return self._obs_cache

    def set_assist(self, scale: float) -> None:
        """Strength of the balance aid (0 = none, the default and what evaluation uses; 1 = full gains)."""
        self.assist_scale = float(max(scale, 0.0))

    def set_stage(self, stage: int, stage2_scale: float = 1.0) -> None:
        """Reward curriculum: stage 1 (stability) or 2 (mobility, its terms scaled by ``stage2_scale``)."""
        if stage not in (1, 2):
            raise ValueError(f"stage must be 1 or 2, not {stage}")
        self.stage, self.stage2_scale = stage, float(stage2_scale)

    # ------------------------------------------------------------------ resets
    def _sample_commands(self, ids: NDArray[np.int64]) -> None:
        if len(ids):
            self.commands[ids] = self.command_source.sample(self.rng, len(ids))
            if self.posture is not None:
                self.pose_offset[ids] = self.posture(self.commands[ids])
                self.pose_swing[ids] = self.posture.swing_of(self.commands[ids])

    def _standing(self) -> NDArray[np.bool_]:
        return np.sqrt(np.add.reduce(self.commands * self.commands, axis=1)) < self.cfg.rewards.stand_still_threshold

    @property
    def posture_now(self) -> Array:
        """(N, 19) each env's posture offset now: the constant part plus the swing with its legs' sweep."""
        if not self.swings:
            return self.pose_offset
        return self.pose_offset + self.pose_swing * swing_signal(leg_sweep(self.qpos[:, 7:]), self.sweep_rms)[:, None]

    @property
    def q_base(self) -> Array:
        """(N, 19) the pose actions are taken around: the default pose plus each env's posture now."""
        return self.q_default + self.posture_now

    def _reset_ids(self, ids: NDArray[np.int64]) -> None:
        if len(ids) == 0:
            return
        k = len(ids)
        joints = self.q_default + self.rng.uniform(-0.05, 0.05, (k, NUM_JOINTS))
        qpos = np.zeros((k, self.nq))
        qpos[:, 2] = (
            self.cfg.init_height
            if self.cfg.init_height is not None
            else standing_base_height(self.m0, joints, self.feet, self.datas[0])
        )
        qpos[:, 3:7] = yaw_quat(self.rng.uniform(-np.pi, np.pi, k))
        qpos[:, 7:] = joints
        qvel = np.zeros((k, self.nv))
        qvel[:, :2] = self.rng.uniform(-0.1, 0.1, (k, 2))
        st = np.zeros((k, self.nstate))
        st[:, 1 : 1 + self.nq] = qpos
        st[:, 1 + self.nq : 1 + self.nq + self.nv] = qvel
        self.state[ids] = st
        for buf in (self.actions, self.actions_last, self.actions_last2, self.tau_last, self.tau_last2, self.qd_last):
            buf[ids] = 0.0
        self.step_count[ids] = 0
        self.clock.phase[ids] = 0.0
        self.sweep_rms[ids] = SWEEP_RMS_INIT
        self.air_time[ids] = 0
        self.contact_last[ids] = True
        self.push[ids] = 0
        self._sample_commands(ids)
        if self.posture is not None:
            self.state[ids, 8 : 1 + self.nq] += self.posture_now[ids]
        self.from_reference[ids] = False
        if self.reference_states is not None:
            self._reference_init(ids)
        self.sens[ids] = self._sensors_at(ids)
        self.history = self.history.copy()  # the last observation's tensor holds the old array
        self.history[ids] = 0.0
        self.episode_return[ids] = 0.0

    def _reference_init(self, ids: NDArray[np.int64]) -> None:
        """Start a share of envs ``ids`` from mocap frames of their command's style (random heading)."""
        assert self.reference_states is not None
        use, frames = self.reference_states.draw(self.rng, self.commands[ids])
        if not use.any():
            return
        rows = ids[use]
        qpos, qvel = state_from_amp(frames, self.rng.uniform(-np.pi, np.pi, len(rows)), self.nq, self.nv)
        self.state[rows, 1 : 1 + self.nq] = qpos
        self.state[rows, 1 + self.nq : 1 + self.nq + self.nv] = qvel
        self.from_reference[rows] = True

    def _sensors_at(self, ids: NDArray[np.int64]) -> Array:
        """Sensor values of the current state of envs ``ids``, each with its own model, PD at the default pose."""
        d = self.datas[0]
        out = np.zeros((len(ids), self.m0.nsensordata))
        for r, i in enumerate(ids):
            m = self.models[i]
            mujoco.mj_setState(m, d, self.state[i], mujoco.mjtState.mjSTATE_FULLPHYSICS)
            d.ctrl[:NUM_JOINTS] = self.q_base[i]
            d.ctrl[NUM_JOINTS:] = 0.0
            mujoco.mj_forward(m, d)
            out[r] = d.sensordata
        return out

    def reset_all(self) -> ob.Observation:
        self._reset_ids(np.arange(self.n))
        if self.cfg.random_start_step:
            self.step_count[:] = self.rng.integers(0, self.cfg.episode_steps, self.n)
            self.clock.phase[:] = (self.step_count * self.dt / self.clock.cycles(self.commands[:, 0])) % 1.0
        self.term_names, self.episode_sums = (), np.zeros((0, self.n))
        k = self._kinematics()
        self._obs_cache = self._observe(k)
        self._amp = self.amp_features(k=k)
        return self._obs_cache

    # ------------------------------------------------------------------ derived quantities
    def _gait(self) -> tuple[Array, Array]:
        """Stance mask (N, 2) and reference pose (N, 19) now; kept while commands and clocks stay (not with arm swing)."""
        memo = self._gait_memo
        if memo is not None and np.array_equal(memo[0], self.commands) and np.array_equal(memo[1], self.clock.phase):
            return memo[2]
        rc = self.cfg.rewards
        vx = self.commands[:, 0]
        scale = self.clock.cycles(vx) / rc.cycle_time  # a longer cycle strides further
        stance, ref = self._gait_of(
            self.clock.phase, self._standing(), self.q_default, rc.ref_joint_scale, vx, rc.ref_stride_gain, rc.ref_stride_max, scale
        )  # fmt: skip
        gait = stance, ref + self.posture_now
        self._gait_memo = None if self.swings else (self.commands.copy(), self.clock.phase.copy(), gait)
        return gait

    def _kinematics(self, ids: NDArray[np.int64] | None = None) -> Kinematics:
        """Kinematics of all envs, or of envs ``ids`` only (rows in that order); see :func:`state_kinematics`."""
        qpos, qvel = (self.qpos, self.qvel) if ids is None else (self.qpos[ids], self.qvel[ids])
        sens = self.sens if ids is None else self.sens[ids]
        fk = None if self.kinematics_from_sensors else (self.tree, self._soles)
        return state_kinematics(qpos, qvel, sens, self.layout, self.feet, fk, self.cfg.compiled)

    def amp_features(self, ids: NDArray[np.int64] | None = None, k: Kinematics | None = None) -> Array:
        """(N, 47) AMP features of the current state (motionkit's definition); of envs ``ids`` only if given
        (``k``: the kinematics of those rows, when at hand)."""
        qpos, qvel = (self.qpos, self.qvel) if ids is None else (self.qpos[ids], self.qvel[ids])
        k = k if k is not None else self._kinematics(ids)
        return amp_features_from_body(qpos[:, 7:], qvel[:, 6:], k.lin_vel_b, k.ang_vel_b, k.roll_pitch, qpos[:, 2])

    def _observe(self, k: Kinematics, gait: tuple[Array, Array] | None = None) -> ob.Observation:
        stance, ref = gait if gait is not None else self._gait()
        q = self.qpos[:, 7:]
        x = ob.ObservationInputs(
            self.commands, q - self.q_base, self.qvel[:, 6:], self.actions, k.ang_vel_b, k.roll_pitch, self.clock.phase,
            q - ref, k.lin_vel_b, self.push, self.friction, self.added_mass, stance, k.contact_force,
        )  # fmt: skip
        scale = self.cfg.randomization.obs_noise
        obs, self.history = self._observe_of(x, ob.noise_draws(self.rng, (self.n, ob.STUDENT_DIM), scale), scale, self.history)
        return obs

    # ------------------------------------------------------------------ step
    def reference_offset(self) -> Array:
        """(N, 19) action that moves the PD targets from the default pose to the gait reference now.

        With ``action_reference`` the env adds it to every action; a student acting around the
        default pose imitates ``teacher action + reference_offset()``."""
        return (self._gait()[1] - self.q_base) / self.cfg.action_scale

    def _simulate(self, a: Array) -> None:
        """Shift the action history, push, and advance every env by ``decimation`` physics steps."""
        cfg = self.cfg
        base = self._gait()[1] if cfg.action_reference else self.q_base
        self.actions_last2, self.actions_last, self.actions = self.actions_last, self.actions, a
        ctrl = self._ctrl
        ctrl[:, :, :NUM_JOINTS] = (base + cfg.action_scale * a)[:, None, :]
        if self.assist_scale > 0:
            aid = assist_controls(self.cfg.assist, self.qpos, self.qvel, self.nominal_height)
            ctrl[:, :, NUM_JOINTS:] = (self.assist_scale * aid)[:, None, :]
        else:
            ctrl[:, :, NUM_JOINTS:] = 0.0
        self.push, kick = push_kicks(self.rng, self.push, self.dt, self.cfg.randomization)
        self.state[:, 1 + self.nq : 1 + self.nq + 2] += kick
        self.state, self.sens = self.backend.rollout(self.state, ctrl)
        self.step_count += 1
        self.clock.advance(self.dt, self.commands[:, 0], self.step_count)
        if self.swings:
            self.sweep_rms = update_sweep_rms(self.sweep_rms, leg_sweep(self.qpos[:, 7:]), self.dt)

    def _step_data(self, k: Kinematics, gait: tuple[Array, Array], fell: NDArray[np.bool_]) -> StepData:
        """Contact bookkeeping (air time, first contacts) and the reward inputs of this step."""
        contact = k.contact_force > CONTACT_FORCE_N
        first = contact & ~self.contact_last
        self.air_time += self.dt
        air_at_contact = self.air_time * first
        self.air_time[contact] = 0.0
        self.contact_last = contact
        qd = self.qvel[:, 6:]
        return StepData(
            command=self.commands, lin_vel_b=k.lin_vel_b, ang_vel_b=k.ang_vel_b, lin_vel_h=k.lin_vel_h, ang_vel_w=k.ang_vel_w,
            projected_gravity=k.gravity_b, roll_pitch=k.roll_pitch, base_height=self.qpos[:, 2], feet_z=k.feet_z,
            feet_vel_xy=k.sole_vel_w[:, :, :2], feet_y_h=k.feet_y_h, contact=contact, contact_force=k.contact_force,
            first_contact=first, air_time=air_at_contact, stance_mask=gait[0], q=self.qpos[:, 7:], qd=qd,
            qdd=(qd - self.qd_last) / self.dt, q_default=self.q_default, q_ref=gait[1], q_limits=self.q_limits, tau=k.tau,
            tau_last=self.tau_last, tau_last2=self.tau_last2, action=self.actions, action_last=self.actions_last,
            action_last2=self.actions_last2, fell=fell,
        )  # fmt: skip

    def _close_episodes(self, ids: NDArray[np.int64]) -> EpisodeStats | None:
        if len(ids) == 0:
            return None
        horizon = self.cfg.episode_steps * self.dt
        stats = EpisodeStats(
            self.step_count[ids].astype(float),
            self.episode_return[ids].copy(),
            {n: self.episode_sums[i, ids] / horizon for i, n in enumerate(self.term_names)},
        )
        self.episode_sums[:, ids] = 0.0
        return stats

    def step(self, actions: torch.Tensor | Array) -> StepResult:
        cfg = self.cfg
        a = np.clip(np.asarray(actions, dtype=np.float64), -cfg.action_clip, cfg.action_clip)
        amp_s = self._amp  # features of the current (post-reset) state, cached by the last step
        self._simulate(a)
        k = self._kinematics()
        gait = self._gait()
        fell = (self.qpos[:, 2] < cfg.fall_height) | (np.abs(k.roll_pitch) > cfg.fall_tilt).any(axis=1)
        timeout = (self.step_count >= cfg.episode_steps) & ~fell
        d = self._step_data(k, gait, fell)
        reward, terms, diag = self._rewards_of(d, cfg.rewards, self.stage, self.dt, self.stage2_scale)
        self.tau_last2, self.tau_last, self.qd_last = self.tau_last, k.tau, d.qd.copy()
        names = tuple(terms)
        stacked = np.stack([terms[n] for n in names])  # (T, N)
        if names != self.term_names:  # the first step, or a new reward stage: the sums carry over by name
            old = dict(zip(self.term_names, self.episode_sums, strict=True))
            self.term_names, self.episode_sums = names, np.stack([old.get(n, np.zeros(self.n)) for n in names])
        self.episode_sums += stacked
        self.episode_return += reward
        amp_next = self.amp_features(k=k)  # before resets: no pair straddles a reset
        done = fell | timeout
        ids = np.flatnonzero(done)
        info = StepInfo(
            self.commands.copy(), k.lin_vel_h, k.ang_vel_w, k.tau, d.qd, feet_contact_number(d, cfg.rewards),
            dict(zip(names, (stacked.sum(axis=1) / self.n).tolist(), strict=True)), diag, self._close_episodes(ids),
        )  # fmt: skip
        self._reset_ids(ids)
        resample = (self.step_count % int(round(cfg.command_resample_s / self.dt)) == 0) & (self.step_count > 0)
        resampled = np.flatnonzero(resample)
        self._sample_commands(resampled)
        if len(ids) == 0:  # state unchanged since the rewards: reuse kinematics and AMP features
            self._obs_cache = self._observe(k, None if len(resampled) else gait)
            self._amp = amp_next
        else:  # only the reset envs changed
            fresh = self._kinematics(ids)
            self._obs_cache = self._observe(merge_rows(k, ids, fresh))
            self._amp = amp_next.copy()
            self._amp[ids] = self.amp_features(ids, fresh)
        f32 = lambda x: torch.from_numpy(x.astype(np.float32))
        return StepResult(
            self._obs_cache, f32(reward), torch.from_numpy(done), torch.from_numpy(timeout), f32(amp_s), f32(amp_next), info
        )
