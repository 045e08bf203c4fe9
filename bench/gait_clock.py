"""Does a policy step at its gait clock's rate? Step rate and hip-pitch range at each clock period and speed.

    python bench/gait_clock.py [CKPT] [--cycles 0.8,1.2,1.6] [--speeds 0.65,1.57,3.06] [--seeds 7,8]

The teacher's privileged observations carry the phase of a gait clock (``rewards.cycle_time``, 0.8 s: 2.5
steps per second) and its reward pays for stance on the clock's schedule. Here the policy walks one push-free
episode per seed at each clock period and forward speed; each line gives the clock's rate beside the steps per
second it takes (:func:`gad.metrics.style_metric.step_rate`, after the first second), the touch-downs per second
of both feet together (each a step: the same rate read from the contacts) and its hip-pitch range.
A policy trained on a cadence clock (``rewards.step_rate``, recorded in its checkpoint) walks on that clock alone,
whose rate follows the speed (``--cycles`` is then not used).
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from gad.checkpoint import PRETRAINED_TEACHER
from gad.env import EnvConfig
from gad.env.gait import GaitClock, leg_sweep
from gad.metrics.style_metric import step_rate
from gad.policy import load_policy
from gad.views.playback import Schedule, play
from motionkit.robot.h1 import H1_JOINTS


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("checkpoint", nargs="?", default=str(PRETRAINED_TEACHER))
    p.add_argument("--cycles", default="0.8,1.2,1.6", help="gait clock periods, s")
    p.add_argument("--speeds", default="0.65,1.57,3.06", help="forward commands, m/s")
    p.add_argument("--seeds", default="7,8")
    p.add_argument("--steps", type=int, default=500)
    a = p.parse_args()
    policy = load_policy(a.checkpoint)
    hip = H1_JOINTS.index("left_hip_pitch")
    base = EnvConfig()
    print(
        f"{'cycle s':>8s} {'clock steps/s':>14s} {'vx':>6s} {'steps/s':>8s} {'touch-downs/s':>14s} {'stride m':>9s} {'hip range':>10s}"
        f" {'survived':>9s}"
    )
    own = policy.clocked(base).rewards
    cycles = [own.cycle_time] if own.step_rate != base.rewards.step_rate else [float(x) for x in a.cycles.split(",")]
    for cycle in cycles:
        env_cfg = replace(base, rewards=replace(base.rewards, cycle_time=cycle))
        for vx in (float(x) for x in a.speeds.split(",")):
            clock = GaitClock(cycle, own.step_rate, np.zeros(1)).cycles(np.array([vx]))[0]
            runs = [play(policy, Schedule.constant((vx, 0.0, 0.0)), a.steps, int(s), env_cfg) for s in a.seeds.split(",")]
            q = [r.motion.joint_pos[50:] for r in runs]
            rate = step_rate([leg_sweep(x) for x in q], 1.0 / runs[0].dt)
            rng = float(np.mean([np.percentile(x[:, hip], 95) - np.percentile(x[:, hip], 5) for x in q]))
            survived = min(r.survived for r in runs)
            down = [r.motion.contacts[50:] for r in runs if r.motion.contacts is not None]
            touch = float(np.mean([(c[1:] & ~c[:-1]).sum() / ((len(c) - 1) * runs[0].dt) for c in down]))
            print(
                f"{clock:8.2f} {2.0 / clock:14.2f} {vx:+6.2f} {rate:8.2f} {touch:14.2f} {abs(vx) / rate:9.2f} {rng:10.2f} {survived:9d}"
            )


if __name__ == "__main__":
    main()
