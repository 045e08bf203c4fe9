"""Configuration of the H1 velocity-tracking task (frozen dataclasses, defaults run)."""

from __future__ import annotations

from dataclasses import dataclass, field

from gad.env.commands import LOCO_COMMANDS, CommandCurriculum, CommandRanges
from motionkit.robot.h1 import H1_KD, H1_KP, H1_NOMINAL_POSE, per_joint

EVAL_TRACKING_SIGMA = 0.1
"""The paper's reading of the tracking terms (the "(+-0.1)" of Tables distill and comparison):
r = exp(-|e|^2 / 0.1). Evaluation always uses it, whatever the training sigma."""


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
class AssistConfig:
    """A training aid: roll/pitch torques and an upward harness force on the pelvis that hold the robot up while it learns to step,
    faded to zero by the runner (:attr:`gad.rl.run_config.RunConfig.assist_iterations`). Like training wheels:
    the policy never observes it, and every evaluation runs without it."""

    kp: float = 800.0
    """Torque per radian of pelvis roll/pitch at full assistance (N m / rad); about the H1's gravity torque."""
    kd: float = 80.0
    """Torque per rad/s of pelvis roll/pitch rate (N m s / rad)."""
    max_torque: float = 300.0
    """Bound of each aid torque (N m)."""
    lift_kp: float = 0.0
    """Upward force per metre the pelvis is below its nominal standing height (N / m), a harness that only pulls
    up. Off by default: a policy learns to hang in it (crouched and pitched forward) instead of to walk."""
    lift_kd: float = 200.0
    """... per m/s of downward pelvis speed (N s / m)."""


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the paper's teacher reward terms (Table teacher_reward) and their parameters.

    Every term is multiplied by its weight and by the policy dt (as in legged_gym).
    A weight of 0 disables a term. ``stage2`` terms are added after the curriculum switch.
    How the weighted terms are summed is :attr:`form` (see :func:`gad.env.rewards.combine`).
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
    tracking_sigma: float = 0.25
    """Training reading of the tracking terms, r = exp(-|e|^2 / sigma). Wider than the paper's
    evaluation reading (:data:`EVAL_TRACKING_SIGMA`) so that a policy far from the command still
    has a gradient towards it (legged_gym, unitree_rl_gym and mjlab train with 0.25)."""
    base_height_target: float | None = None
    """Target pelvis height above the stance sole (m); None = the nominal standing height from FK."""
    feet_height_target: float = 0.08
    """Swing-foot clearance target (m)."""
    max_contact_force: float = 550.0
    """F_max of the contact-force penalty (N)."""
    cycle_time: float = 0.8
    """Gait cycle of the phase clock (s), unless ``step_rate`` sets it from the command."""
    step_rate: tuple[float, float] = (0.0, 0.0)
    """(a, b): a clock at a + b |vx| steps per second (a cycle of 2 / (a + b |vx|) s, vx the commanded forward
    speed in m/s), the cadence of human gait; (0, 0) = the fixed ``cycle_time``."""
    step_rate_from: tuple[float, float] = (0.0, 0.0)
    """(a, b) the clock starts from when ``RunConfig.clock_iterations`` moves it to ``step_rate`` over training (a
    teacher is led from its own cadence to a new one)."""
    air_time_min: float = 0.2
    """Air time (s) above which ``ankle_air_time`` pays at a touch-down (below it, it costs)."""
    ref_joint_scale: float = 0.17
    """Amplitude of the phase-based reference hip-pitch swing (rad)."""
    ref_stride_gain: float = 0.25
    """Hip-pitch sweep of the reference per m/s of commanded forward speed at a cycle of ``cycle_time`` (rad s/m;
    0 = step in place as humanoid-gym's reference does): about half the step length over the leg length. A longer
    cycle (``step_rate``) sweeps in proportion: the same angle per metre of step."""
    ref_stride_max: float = 0.5
    """Cap of that sweep (rad)."""
    stand_still_threshold: float = 0.1
    """Commands smaller than this (norm) count as 'stand still'."""
    default_joint_deadband: float = 0.1
    """Hip yaw/roll deviation (rad, per-leg norm) that the default-joint-pos term ignores (humanoid-gym)."""
    form: str = "multiplicative"
    """How weighted terms combine (see :func:`gad.env.rewards.combine`): ``multiplicative`` (default),
    r = P exp(N / b) with P the positive and N the negative parts and b = ``penalty_budget`` * dt:
    positive by construction, no free alive bonus, and the paper's ratios at P ~ b; ``bounded``,
    P + b exp(N / b); ``clipped``, legged_gym's only_positive_rewards max(P + N, 0); ``raw``, P + N.
    Termination is added outside in every form."""
    penalty_budget: float = 30.0
    """b of the multiplicative and bounded forms, per second of episode (reward units / s): about the
    positive reward per second of a policy that walks and tracks."""

    def __post_init__(self) -> None:
        if self.form not in REWARD_FORMS:
            raise ValueError(f"rewards.form must be one of {REWARD_FORMS}, not {self.form!r}")


REWARD_FORMS = ("multiplicative", "bounded", "clipped", "raw")
"""Values of :attr:`RewardConfig.form`."""
BACKENDS = ("cpu", "mjx")
"""Values of :attr:`EnvConfig.backend`."""


@dataclass(frozen=True)
class EnvConfig:
    """The H1 locomotion task."""

    num_envs: int = 64
    """Parallel environments."""
    sim_dt: float = 0.005
    """Physics step (s)."""
    decimation: int = 4
    """Physics steps per policy step (50 Hz control)."""
    solver_iterations: int = 4
    """Constraint solver iterations per physics step (few: speed; tests of backend parity use many)."""
    solver_ls_iterations: int = 8
    """Line-search iterations of the solver."""
    backend: str = "cpu"
    """Simulator: ``cpu`` (MuJoCo, ``mujoco.rollout`` threads) or ``mjx`` (MJX on the default JAX device,
    the ``gad[gpu]`` extra); see :mod:`gad.env.backend`."""
    episode_steps: int = 1000
    """Policy steps per episode (20 s)."""
    kp: tuple[float, ...] = per_joint(H1_KP)
    """PD stiffness per joint (N m / rad)."""
    kd: tuple[float, ...] = per_joint(H1_KD)
    """PD damping per joint (N m s / rad)."""
    default_pose: tuple[float, ...] = per_joint(H1_NOMINAL_POSE, default=0.0)
    """Joint targets for zero action (rad)."""
    action_scale: float = 0.25
    """q_target = default_pose + action_scale * action."""
    action_clip: float = 10.0
    """Actions are clipped to +-this."""
    action_reference: bool = False
    """PD targets are offsets from the phase clock's reference pose q_ref (the gait of the
    ref-joint-pos term) instead of the default pose: zero action steps in place rather than
    stands. The teacher's parameterisation (it sees the phase); the student, which does not,
    always acts around the default pose, and distillation converts (:meth:`H1Env.reference_offset`)."""
    init_height: float | None = None
    """Base height at reset (m); None = feet exactly on the floor at the default pose (from FK)."""
    commands: CommandRanges = LOCO_COMMANDS
    """Final command sampling ranges."""
    curriculum: CommandCurriculum = field(default_factory=CommandCurriculum)
    """How the command ranges widen during training (``enabled=False`` for evaluation)."""
    random_start_step: bool = True
    """At creation, start every env at a random step of its episode (legged_gym's init_at_random_ep_len):
    resets and timeouts spread out instead of all envs ending together. Evaluation turns it off."""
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
    """Curriculum stage at creation (1: stability, 2: mobility); the runner moves it on."""
    randomization: DomainRandomization = field(default_factory=DomainRandomization)
    """Domain randomisation."""
    assist: AssistConfig = field(default_factory=AssistConfig)
    """Gains of the fading balance aid (its scale starts at 0 unless the runner raises it)."""
    nthread: int = 2
    """Simulator threads."""
    compiled: bool = True
    """Per-step rewards, observations and kinematics by compiled loops over the envs when numba is installed
    (:mod:`gad.env.compiled`); numpy otherwise. Both give the same values."""
    seed: int = 0
    """Seed of commands, resets, randomisation."""

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise ValueError(f"env.backend must be one of {BACKENDS}, not {self.backend!r}")

    @property
    def dt(self) -> float:
        return self.sim_dt * self.decimation
