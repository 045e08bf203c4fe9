"""Configuration of the H1 velocity-tracking task (frozen dataclasses, defaults run)."""

from __future__ import annotations

from dataclasses import dataclass, field

from motionkit.robot import H1_JOINTS


def _per_joint(values: dict[str, float]) -> tuple[float, ...]:
    """Expand {joint-name suffix: value} to the 19 joints (e.g. 'hip_yaw', 'knee')."""
    out = []
    for j in H1_JOINTS:
        key = j.replace("left_", "").replace("right_", "")
        match = [v for k, v in values.items() if key.startswith(k)]
        if not match:
            raise KeyError(f"no value for joint {j}")
        out.append(match[0])
    return tuple(out)


# unitree_rl_gym H1 gains and default pose
H1_KP = _per_joint({"hip": 150.0, "knee": 200.0, "ankle": 40.0, "torso": 300.0, "shoulder": 150.0, "elbow": 100.0})
H1_KD = _per_joint({"hip": 2.0, "knee": 4.0, "ankle": 2.0, "torso": 6.0, "shoulder": 2.0, "elbow": 2.0})
H1_DEFAULT_POSE = _per_joint(
    {"hip_yaw": 0.0, "hip_roll": 0.0, "hip_pitch": -0.1, "knee": 0.3, "ankle": -0.2, "torso": 0.0, "shoulder": 0.0, "elbow": 0.0}
)


@dataclass(frozen=True)
class CommandRanges:
    """Uniform command ranges (paper Table loco_cmd_range)."""

    vx: tuple[float, float] = (-1.0, 3.5)
    """Forward velocity in the heading frame (m/s)."""
    vy: tuple[float, float] = (-0.8, 0.8)
    """Lateral velocity (m/s)."""
    wz: tuple[float, float] = (-1.0, 1.0)
    """Yaw rate (rad/s)."""


TEACHER_COMMANDS = CommandRanges()
DISTILL_COMMANDS = CommandRanges()
STYLELOCO_COMMANDS = CommandRanges(vx=(-1.0, 4.5), vy=(-1.0, 1.0), wz=(-1.5, 1.5))


@dataclass(frozen=True)
class DomainRandomization:
    """Randomisation of physics and observations."""

    friction: tuple[float, float] = (0.3, 1.5)
    """Floor/foot sliding friction range (per env, at creation)."""
    added_mass: tuple[float, float] = (-2.0, 5.0)
    """Mass added to the pelvis (kg, per env, at creation)."""
    push_interval_s: float = 8.0
    """Mean seconds between pushes (velocity kicks of the base); 0 disables."""
    push_max_vel: float = 0.5
    """Largest horizontal base velocity change of a push (m/s)."""
    obs_noise: float = 1.0
    """Scale of the student's observation noise (0 = none)."""
    num_model_variants: int = 8
    """Distinct randomised models shared round-robin across the envs."""


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the paper's teacher reward terms (Table teacher_reward) and their parameters.

    Every term is multiplied by its weight and by the policy dt (as in legged_gym).
    A weight of 0 disables a term. ``stage2`` terms are added after the curriculum switch.
    """

    stage1: dict[str, float] = field(
        default_factory=lambda: {
            "termination": -1000.0,
            "tracking_lin_vel": 10.0,
            "tracking_ang_vel": 10.0,
            "lin_vel_z": -1.0,
            "ang_vel_xy": -0.5,
            "orientation": -1.0,
            "base_height": 0.5,
            "action_rate": -0.01,
            "energy_square": -5e-6,
            "stand_still": -1.0,
            "feet_clearance": 2.5,
            "feet_contact_number": 1.0,
            "default_joint_pos": 0.5,
            "action_smoothness": -0.001,
            "feet_slip": -0.05,
            "ref_joint_pos": 10.0,
            "pelvis_ankle_y": -5.0,
            "upper_joint_constraints": -5.0,
        }
    )
    """First (stability) stage."""
    stage2: dict[str, float] = field(
        default_factory=lambda: {
            "joint_torque": -2e-5,
            "joint_acc": -1e-6,
            "feet_contact_forces": -0.01,
            "torque_stand_still": -1e-3,
            "body_pitch": -5.0,
            "body_roll": -10.0,
            "track_vel_hard": 50.0,
            "ankle_air_time": 100.0,
            "ankle_limits": -200.0,
        }
    )
    """Second (mobility) stage, added to the first."""
    tracking_sigma: float = 0.1
    """r_task = exp(-||e||^2 / sigma) for the tracking terms."""
    base_height_target: float = 0.98
    """Target pelvis height above the feet (m)."""
    feet_height_target: float = 0.08
    """Swing-foot clearance target (m)."""
    max_contact_force: float = 550.0
    """F_max of the contact-force penalty (N)."""
    cycle_time: float = 0.8
    """Gait cycle of the phase clock (s)."""
    ref_joint_scale: float = 0.17
    """Amplitude of the phase-based reference hip-pitch swing (rad)."""
    stand_still_threshold: float = 0.1
    """Commands smaller than this (norm) count as 'stand still'."""
    only_positive_rewards: bool = True
    """Clip the sum of all terms but termination at 0 (legged_gym / humanoid-gym practice): with the
    stage-2 penalties (Track Velocity Hard is negative for large errors) an unclipped sum makes
    falling early the better strategy."""


@dataclass(frozen=True)
class EnvConfig:
    """The H1 locomotion task."""

    num_envs: int = 64
    """Parallel environments."""
    sim_dt: float = 0.005
    """Physics step (s)."""
    decimation: int = 4
    """Physics steps per policy step (50 Hz control)."""
    episode_steps: int = 1000
    """Policy steps per episode (20 s)."""
    kp: tuple[float, ...] = H1_KP
    """PD stiffness per joint (N m / rad)."""
    kd: tuple[float, ...] = H1_KD
    """PD damping per joint (N m s / rad)."""
    default_pose: tuple[float, ...] = H1_DEFAULT_POSE
    """Joint targets for zero action (rad)."""
    action_scale: float = 0.25
    """q_target = default_pose + action_scale * action."""
    action_clip: float = 10.0
    """Actions are clipped to +-this."""
    init_height: float = 1.0
    """Base height at reset (m)."""
    commands: CommandRanges = TEACHER_COMMANDS
    """Command sampling ranges."""
    command_resample_s: float = 5.0
    """Commands are resampled every this many seconds."""
    standing_fraction: float = 0.05
    """Fraction of command samples that are zero (stand still)."""
    history: int = 5
    """Frames of student observation history."""
    fall_height: float = 0.6
    """Episode ends when the pelvis is lower than this (m)."""
    fall_tilt: float = 1.0
    """... or tilted more than this (rad, roll or pitch)."""
    rewards: RewardConfig = field(default_factory=RewardConfig)
    """Reward terms and weights."""
    stage: int = 1
    """Curriculum stage (1: stability, 2: mobility)."""
    randomization: DomainRandomization = field(default_factory=DomainRandomization)
    """Domain randomisation."""
    nthread: int = 2
    """Simulator threads."""
    seed: int = 0
    """Seed of commands, resets, randomisation."""

    @property
    def dt(self) -> float:
        return self.sim_dt * self.decimation
