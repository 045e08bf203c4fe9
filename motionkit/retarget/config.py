"""Retarget configuration: named body correspondences and solver settings.

One :class:`RetargetConfig` per source skeleton is shipped in :data:`PRESETS`
(``lafan1``, ``bandai``, ``cmu``); variants are made with ``dataclasses.replace``.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field

from motionkit.robot.h1 import H1_NOMINAL_POSE, PELVIS_FROM_HIP_CENTER_B

FrameHook = Callable[[int, int], None]
"""Called by the IK after each frame with (frames done, frames in all): progress display at the edges."""

KEYPOINTS = (
    "pelvis",
    "hip_center",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "head",
)
"""Source points a target can follow: canonical joints plus ``hip_center`` (mid-hips)."""

ORIENTATIONS = ("none", "pelvis", "torso", "left_foot", "right_foot")
"""Source frames a target's orientation can follow (built from keypoint geometry)."""


@dataclass(frozen=True)
class BodyTarget:
    """One robot frame driven by one source keypoint.

    The target position of the robot frame is ``p_source + R_target @ offset_b``:
    the offset is expressed in the target orientation frame (robot body axes).
    """

    robot_frame: str
    """Body or site name in the H1 model."""
    frame_type: str
    """``"body"`` or ``"site"``."""
    source: str
    """Keypoint name from :data:`KEYPOINTS`."""
    position_weight: float
    """Cost of the position error (1/m)."""
    orientation_weight: float = 0.0
    """Cost of the orientation error (1/rad); 0 = position only."""
    orientation: str = "none"
    """Source frame in :data:`ORIENTATIONS` that gives the target orientation."""
    offset_b: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Position offset from the source point to the robot frame, in the target frame (m)."""
    group: str = "other"
    """Body group (legs, arms, trunk). Leg keypoints (knees, ankles) are scaled with the leg scale from the
    floor, the others with the body scale from the hip centre (:func:`motionkit.retarget.targets.build_targets`)."""


H1_TARGETS: tuple[BodyTarget, ...] = (
    BodyTarget("pelvis", "body", "hip_center", 4.0, 2.0, "pelvis", PELVIS_FROM_HIP_CENTER_B, "trunk"),
    BodyTarget("torso_link", "body", "hip_center", 0.0, 2.0, "torso", (0.0, 0.0, 0.0), "trunk"),
    BodyTarget("left_knee_link", "body", "left_knee", 3.0, 0.0, group="legs"),
    BodyTarget("right_knee_link", "body", "right_knee", 3.0, 0.0, group="legs"),
    BodyTarget("left_ankle_link", "body", "left_ankle", 20.0, 0.5, "left_foot", group="legs"),
    BodyTarget("right_ankle_link", "body", "right_ankle", 20.0, 0.5, "right_foot", group="legs"),
    BodyTarget("left_shoulder_roll_link", "body", "left_shoulder", 1.0, 0.0, group="arms"),
    BodyTarget("right_shoulder_roll_link", "body", "right_shoulder", 1.0, 0.0, group="arms"),
    BodyTarget("left_elbow_link", "body", "left_elbow", 1.0, 0.0, group="arms"),
    BodyTarget("right_elbow_link", "body", "right_elbow", 1.0, 0.0, group="arms"),
    BodyTarget("left_hand", "site", "left_wrist", 1.0, 0.0, group="arms"),
    BodyTarget("right_hand", "site", "right_wrist", 1.0, 0.0, group="arms"),
)
"""The default 12 frame tasks of the H1."""


@dataclass(frozen=True)
class ContactConfig:
    """Stance detection on the source and foot locking on the robot."""

    height_margin: float = 0.05
    """A foot point is low when within this height (m, source scale) of its floor level."""
    speed_threshold: float = 0.3
    """A foot point is still when slower than this (m/s, source scale)."""
    speed_threshold_body: float = 0.0
    """... or than this share of the body's horizontal speed, where that is higher (0 = the fixed threshold only)."""
    one_sided_speed: bool = False
    """Foot speed as the slower of the backward and forward differences (a frame a foot lands or lifts on is still)."""
    min_stance_frames: int = 3
    """Shorter stance runs are dropped (flicker)."""
    max_gap_frames: int = 2
    """Shorter swing gaps inside stance are filled."""
    blend_frames: int = 2
    """Frames over which a locked foot target blends back into the free target."""
    hold_frames: int = 2
    """Frames the horizontal lock outlasts the vertical one at each end of a stance (lift, then move on)."""
    lock: bool = True
    """Lock stance feet (flat, on the ground, fixed horizontally)."""
    swing_clearance: float = 0.035
    """Height (m) of the lowest foot point above the floor that a swing foot keeps (0 = the floor only; with ``lock``)."""
    swing_ramp_frames: int = 1
    """Frames after (and before) a stance over which that clearance rises from 0 (:func:`~motionkit.retarget.contacts.swing_floor`)."""
    swing_ceiling: float = 2.0
    """Most a swing foot's lowest point rises, in multiples of the scaled human foot's lowest point (0 = no ceiling; with ``lock``)."""
    swing_ceiling_min: float = 0.045
    """Lowest ceiling (m), above ``swing_clearance`` so the IK's tracking error does not bring a low swing foot into skimming."""


@dataclass(frozen=True)
class RetargetConfig:
    """Everything that decides a retarget. Defaults are the LaFAN1 preset."""

    name: str = "lafan1"
    """Preset name (source skeleton)."""
    targets: tuple[BodyTarget, ...] = H1_TARGETS
    """Robot frame <- source keypoint correspondences."""
    scale: float | None = None
    """Body scale (robot / human); None = H1 height / measured human height."""
    leg_scale: float | None = None
    """Leg scale for root translation and legs; None = H1 leg / measured human leg length."""
    backend: str = "mink"
    """IK backend: ``mink`` (default) or ``placo``."""
    iterations: int = 1
    """IK iterations per frame (warm-started from the previous frame, or from a prediction on fast frames)."""
    fast_travel: float = 0.1
    """Travel (m per frame, unscaled by :func:`at_fps`: what one IK step must cover) of the farthest target against
    the pelvis target, above which a frame's IK starts from a prediction (mink backend only)."""
    warm_start_velocity: float = 0.5
    """Share of the previous frame's joint and base motion added to the previous pose to start a fast frame's IK
    (0: no prediction; mink backend only); the joint speed limits still bound the whole change from the previous frame."""
    first_frame_iterations: int = 30
    """IK iterations on the first frame (from the default pose)."""
    posture_weight: float = 0.02
    """Cost pulling joints towards ``neutral_pose`` (regularisation)."""
    neutral_pose: tuple[tuple[str, float], ...] = tuple(H1_NOMINAL_POSE.items())
    """Posture target (other joints 0; the H1's nominal pose): slightly bent knees keep the IK away from the
    straight-knee limit."""
    posture_overrides: tuple[tuple[str, float], ...] = (("left_shoulder_yaw", 0.3), ("right_shoulder_yaw", 0.3))
    """Per-joint posture costs: the arm twist is not fixed by elbow/hand positions, so it is held near zero."""
    damping: float = 1e-3
    """Levenberg-Marquardt damping of the IK step."""
    velocity_limit_scale: float = 1.0
    """Fraction of the H1 joint speed limits the IK may use per frame."""
    target_smoothing_sigma: float = 1.0
    """Gaussian smoothing of the source keypoints before IK, in frames (0 = none)."""
    smoothing_sigma: float = 1.0
    """Gaussian smoothing of the IK result in frames (0 = none); kept small so locked feet stay locked."""
    contact: ContactConfig = field(default_factory=ContactConfig)
    """Stance detection and foot locking."""
    trunk_up: str = "neck"
    """Up axis of the pelvis and torso targets: from the hip centre to the ``neck`` (the whole trunk, upright in
    a neutral stance) or to the ``spine`` joint (skeleton-specific: LaFAN1's spine joint sits behind the hips, so
    that frame leans back about 33 deg even in the T-pose). The H1's torso joint only yaws, so its trunk pitch
    is its pelvis pitch."""
    arms: str = "shoulder"
    """Arm targets: ``shoulder`` re-roots each arm at the H1's own shoulder (placed on the human trunk frame)
    and scales it by the arm-length ratio, so elbow and hand directions follow the human's; ``hips`` scales
    shoulders, elbows and hands from the hip centre with the body scale (the H1's shoulders then sit about
    14 cm from their targets and the arm tasks lose to the legs')."""
    arm_root_blend: float = 0.0
    """With ``arms="shoulder"``: share of the way the root the arm targets hang from moves from the H1's shoulder to
    the scaled human's, which sits lower (0: the human's arm directions from the H1's shoulder; 1: hung from the
    scaled human's shoulder, so the elbow aims at the human's elbow and the arm swings less)."""
    toe_down_gain: float = 0.0
    """Share of the human foot's toe-down pitch (toe-off) the H1 foot copies. The H1 foot has no toes: pitching
    it toe-down drives its front into the floor and keeps it low in swing, so by default it stays flat and
    lifts with the heel instead; toe-up pitch (heel strike) is always copied."""
    valid_max_error: float = 0.15
    """A frame is marked invalid (``RobotMotion.valid``) when a position target of ``valid_groups`` is missed by
    more than this (m): the IK could not follow the source there (a person on the ground, say)."""
    valid_groups: tuple[str, ...] = ("trunk", "legs")
    """Target groups whose misses mark a frame invalid (the arms' reach differs from a human's anyway)."""
    skip_tpose: bool = True
    """Drop a leading T-pose frame (and the transition out of it) when present."""
    tpose_transition_s: float = 1.0
    """Seconds after a T-pose frame that are dropped with it."""

    def to_json(self) -> str:
        """Canonical JSON (sorted keys), the input of the config hash."""
        return json.dumps(dataclasses.asdict(self), sort_keys=True, separators=(",", ":"))


PRESETS: dict[str, RetargetConfig] = {
    "lafan1": RetargetConfig(),
    # Bandai's runs are sprints at 30 fps: stance lasts 3-4 frames and its feet move more per frame.
    "bandai": RetargetConfig(
        name="bandai", skip_tpose=False, contact=ContactConfig(speed_threshold_body=0.25, one_sided_speed=True)
    ),
    "cmu": RetargetConfig(name="cmu", skip_tpose=False),
}
"""The shipped configs per source skeleton, each as its recipe at :data:`PRESET_FPS` (:func:`preset_for` scales it)."""

PRESET_FPS = 30.0
"""Frame rate the per-frame widths of the presets (smoothing, stance and lock frame counts) are tuned for."""

NATIVE_FPS: dict[str, float] = {"cmu": 120.0}
"""Frame rate a preset is scaled to when :func:`preset_for` is given none (the skeleton's usual capture rate)."""


def at_fps(cfg: RetargetConfig, fps: float) -> RetargetConfig:
    """``cfg`` (tuned at :data:`PRESET_FPS`) with every width in frames scaled to ``fps``: the smoothing sigmas
    and the stance, gap, blend, hold and swing-ramp frame counts span the same time (counts rounded; a count
    of 0, a feature off, stays 0, any other is at least 1). ``fast_travel`` stays per frame: it is the distance
    one IK step has to cover."""
    k = fps / PRESET_FPS
    if abs(k - 1.0) < 1e-6:
        return cfg

    def n(frames: int) -> int:  # 0 (a feature off) stays 0; others at least 1, halves rounded up
        return 0 if frames == 0 else max(1, math.floor(frames * k + 0.5))

    c = cfg.contact
    contact = dataclasses.replace(
        c,
        min_stance_frames=n(c.min_stance_frames),
        max_gap_frames=n(c.max_gap_frames),
        blend_frames=n(c.blend_frames),
        hold_frames=n(c.hold_frames),
        swing_ramp_frames=n(c.swing_ramp_frames),
    )
    return dataclasses.replace(
        cfg, target_smoothing_sigma=cfg.target_smoothing_sigma * k, smoothing_sigma=cfg.smoothing_sigma * k, contact=contact
    )


def preset_for(source_name: str | None, fps: float | None = None) -> RetargetConfig:
    """The shipped config for a source skeleton name (LaFAN1's for an unknown one, an inferred mapping), scaled to
    ``fps`` (:func:`at_fps`; without ``fps``, to the skeleton's :data:`NATIVE_FPS` or left at 30 fps). A config
    file or override applied on top gives its frame counts at the take's own rate, unscaled."""
    name = source_name if source_name in PRESETS else "lafan1"
    fps = fps if fps is not None else NATIVE_FPS.get(name, PRESET_FPS)
    return at_fps(PRESETS[name], fps)
