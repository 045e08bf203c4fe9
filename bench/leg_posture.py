"""The legs' posture by construction, untrained: does the committed teacher walk in the clips' leg posture?

    python bench/leg_posture.py --dataset ID [--shares 0,0.5,1] [--mode lean|legs] [--observed]

The clips walk lower and lean further forward with speed than any student (``gad.style_gap --terms``): at
medium and fast their root pitch, hip and knee flexion and root height are what keep a student from its own
style's clips. This bench adds to the committed teacher's upper-body style posture (:mod:`gad.distill.posture`)
a per-style offset of the legs, a share of the clips' mean pose:

- ``lean``: the hip pitches flex by share x the clips' mean root pitch, so that the pelvis and trunk pitch
  forward by it with the thighs where the teacher puts them;
- ``legs``: hip pitch, knee and ankle take share x (the clips' mean - the default pose).

With ``--observed`` the policy also observes its pitch (and its base velocities) around the lean, as it
observes its joints around the posture: it sees itself upright when it leans as the clips do.
Rolled untrained (seed 12345, 8 envs, 200 steps per style, the first second left out), per style: mean forward
speed against the command, root pitch and height against the clips', FD to the own clips and the nearest style.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

import gad.env.h1_env as h1_env
from gad.checkpoint import PRETRAINED_TEACHER
from gad.distill.posture import StylePosture, joint_indices
from gad.distill.styles import StyleTable
from gad.env import EnvConfig
from gad.metrics.style_metric import DESCRIPTOR_NAMES, descriptor, frechet_frames, standardiser
from gad.metrics.style_report import clip_frames, rollout_transitions, style_commands
from gad.policy import load_policy
from motionkit.data.dataset import load_dataset
from motionkit.data.features import layout_slices
from motionkit.robot.h1 import NUM_JOINTS

CLIPS = ("slow", "medium", "fast", "back")
HIPS = joint_indices(("left_hip_pitch", "right_hip_pitch"))
LEGS = joint_indices(("left_hip_pitch", "right_hip_pitch", "left_knee", "right_knee", "left_ankle", "right_ankle"))
PITCH, HEIGHT = DESCRIPTOR_NAMES.index("pitch"), DESCRIPTOR_NAMES.index("root_height")


def pitched_back(v: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """(N, 3) base-frame vectors expressed in the frame pitched back by ``theta`` (N,) about the base's y axis."""
    c, s = np.cos(theta), np.sin(theta)
    out = v.copy()
    out[:, 0], out[:, 2] = c * v[:, 0] - s * v[:, 2], s * v[:, 0] + c * v[:, 2]
    return out


def observe_around(lean: np.ndarray):
    """An ``H1Env._observe`` whose policy sees its pitch and base velocities around each style's ``lean`` (S,)."""
    observe = h1_env.H1Env._observe

    def wrapped(self, k, gait=None):
        theta = lean[self.posture.table.index_of(self.commands)]
        rp = k.roll_pitch.copy()
        rp[:, 1] -= theta
        k = replace(k, roll_pitch=rp, lin_vel_b=pitched_back(k.lin_vel_b, theta), ang_vel_b=pitched_back(k.ang_vel_b, theta))
        return observe(self, k, gait)

    return wrapped


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--dataset", required=True, help="motionkit dataset id or folder")
    p.add_argument("--shares", default="0,0.5,1", help="shares of the clips' leg posture, comma-separated")
    p.add_argument("--mode", choices=("lean", "legs"), default="lean")
    p.add_argument("--observed", action="store_true", help="the policy observes its pitch around the lean")
    a = p.parse_args()
    ds = load_dataset(a.dataset)
    frames = clip_frames(ds, CLIPS)
    std = standardiser(list(frames.values()))
    cmd, fps = style_commands(ds, CLIPS), float(ds.info.feature_fps)
    table = StyleTable.from_info(ds.info, CLIPS)
    q = {c: ds.amp[f"{c}/s"][:, :NUM_JOINTS] for c in table.names}
    q_default = np.asarray(EnvConfig().default_pose)
    arms = StylePosture.from_clips(table, q, q_default)
    pitch = np.array([frames[c][:, PITCH].mean() for c in table.names])
    legs = np.array([q[c][:, LEGS].mean(0) - q_default[LEGS] for c in table.names])
    pol = load_policy(str(PRETRAINED_TEACHER))
    vx = layout_slices()["root_lin_vel_b"].start
    observe = h1_env.H1Env._observe
    for share in (float(x) for x in a.shares.split(",")):
        off = arms.offsets.copy()
        if a.mode == "lean":
            off[:, HIPS] -= share * pitch[:, None]
        else:
            off[:, LEGS] += share * legs
        if a.observed:
            h1_env.H1Env._observe = observe_around(share * pitch)  # type: ignore[method-assign]
        try:
            print(f"{a.mode} share {share}{' observed' if a.observed else ''}")
            for c in CLIPS:
                r = rollout_transitions(pol, cmd[c], (12345,), 8, 200, 50, StylePosture(table, off))
                d = descriptor(r.s, r.s_next, fps)
                if len(d) < 2:
                    print(f"  {c:7s} fell")
                    continue
                fd = {o: frechet_frames(d, frames[o], *std).total for o in CLIPS}
                print(f"  {c:7s} vx {r.s[:, vx].mean():+.2f} (command {cmd[c]:+.2f})  pitch {d[:, PITCH].mean():+.3f} "
                      f"(clips {frames[c][:, PITCH].mean():+.3f})  height {d[:, HEIGHT].mean():.3f} (clips "
                      f"{frames[c][:, HEIGHT].mean():.3f})  FD own {fd[c]:.1f}  nearest {min(fd, key=fd.__getitem__)}")  # fmt: skip
        finally:
            h1_env.H1Env._observe = observe  # type: ignore[method-assign]


if __name__ == "__main__":
    main()
