"""Where a policy's style distance comes from, dimension by dimension, and the teacher's shoulder-yaw chatter.

    python bench/arm_chatter.py --dataset ID [POLICY.pt ...]

1. Per policy and style (slow, fast): the largest per-dimension terms of the style descriptor's distance to
   the clips, (mean difference)^2 + (std difference)^2 in the mocap's standardised units (the diagonal part
   of the Frechet distance of :mod:`gad.metrics.style_metric`), with the policy's and the clips' stds.
2. The committed teacher at the slow command: each arm joint's action std, the std of its step-to-step
   change (larger than the action's own when successive actions are anti-correlated) and its joint velocity
   std, under the policy and under a zero action.
3. The teacher with the clips' upper-body posture, rolled untrained (one seed, 8 envs, 200 steps, the first
   second left out): as it is, with the shoulder yaws held at the posture (action 0), and with the arm targets
   low-passed (coefficient 0.3 per step).
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np
import torch

from gad.checkpoint import PRETRAINED_TEACHER
from gad.distill.posture import UPPER_BODY, joint_indices
from gad.env import EnvConfig, H1Env
from gad.env.commands import fixed_sampler
from gad.metrics.style_metric import descriptor, dimension_terms, standardiser
from gad.metrics.style_report import clip_frames, report_rows, rollout_transitions, style_commands, style_reports
from gad.policy import load_policy
from motionkit.data.dataset import load_dataset
from motionkit.robot.h1 import H1_JOINTS, NUM_JOINTS

CLIPS = ("slow", "medium", "fast", "back")


def largest_terms(path: str, dataset: str, top: int = 6) -> None:
    ds = load_dataset(dataset)
    frames = clip_frames(ds, CLIPS)
    mu, sd = standardiser(list(frames.values()))
    cmd = style_commands(ds, CLIPS)
    pol = load_policy(path)
    for style in ("slow", "fast"):
        r = rollout_transitions(pol, cmd[style], (12345,), 8, 200, 50)
        p = descriptor(r.s, r.s_next, float(ds.info.feature_fps))
        terms = dimension_terms(p.mean(0), p.std(0, ddof=1), frames[style], mu, sd)
        parts = ", ".join(f"{t.name} {t.mean + t.spread:.1f}" for t in terms[:top])
        print(f"{pol.name:8s} {style:5s} diagonal sum {sum(t.mean + t.spread for t in terms):6.1f}: {parts}")


def teacher_arm_actions(vx: float) -> None:
    pol = load_policy(str(PRETRAINED_TEACHER))
    base = EnvConfig()
    cfg = pol.env_config(replace(base, num_envs=4, seed=1, episode_steps=400, random_start_step=False,
                  randomization=replace(base.randomization, push_interval_s=0.0)))  # fmt: skip
    arms = joint_indices(UPPER_BODY)
    for mode in ("policy", "zero action"):
        env = H1Env(cfg, fixed_sampler((vx, 0.0, 0.0)))
        acts, qd = [], []
        with torch.no_grad():
            for _ in range(200):
                a = pol.act(env.obs) if mode == "policy" else np.zeros((4, NUM_JOINTS))
                env.step(a)
                acts.append(np.asarray(a))
                qd.append(env.qvel[:, 6:].copy())
        a, v = np.array(acts)[50:], np.array(qd)[50:]
        for j in arms:
            print(f"  {mode:11s} {H1_JOINTS[j]:22s} action std {a[..., j].std():.2f}  step change std "
                  f"{np.diff(a, axis=0)[..., j].std():.2f}  velocity std {v[..., j].std():.2f} rad/s")  # fmt: skip


def untrained_variants(dataset: str) -> None:
    yaw = joint_indices(("left_shoulder_yaw", "right_shoulder_yaw"))
    arms = joint_indices(UPPER_BODY)
    simulate = H1Env._simulate

    def held(self, a):
        a = np.array(a, dtype=np.float64)
        a[:, yaw] = -self.reference_offset()[:, yaw] if self.cfg.action_reference else 0.0
        return simulate(self, a)

    def low_passed(self, a):
        a = np.array(a, dtype=np.float64)
        prev = getattr(self, "_filtered", None)
        if prev is not None and prev.shape == a.shape:
            a[:, arms] = prev[:, arms] + 0.3 * (a[:, arms] - prev[:, arms])
        self._filtered = a.copy()
        return simulate(self, a)

    for label, sim in (("as it is", simulate), ("shoulder yaws held", held), ("arm targets low-passed", low_passed)):
        H1Env._simulate = sim  # type: ignore[method-assign]
        try:
            reports = style_reports({"teacher": str(PRETRAINED_TEACHER)}, dataset, CLIPS, (12345,), 8, 200, 50, True).reports
        finally:
            H1Env._simulate = simulate  # type: ignore[method-assign]
        rows = report_rows(reports, None)
        print(
            f"  {label:24s} FD "
            + " / ".join(f"{r['fd']:.1f}" for r in rows)
            + "  nearest "
            + " ".join(r["nearest"] for r in rows)
        )


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("policies", nargs="*", help="checkpoints (default: the committed teacher)")
    p.add_argument("--dataset", required=True, help="motionkit dataset id or folder")
    a = p.parse_args()
    torch.set_num_threads(1)
    print("1. largest per-dimension terms (standardised units)")
    for path in a.policies or [str(PRETRAINED_TEACHER)]:
        largest_terms(path, a.dataset)
    vx = style_commands(load_dataset(a.dataset), CLIPS)["slow"]
    print(f"2. the committed teacher's arm actions at {vx:+.2f} m/s")
    teacher_arm_actions(vx)
    print("3. the teacher with the clips' posture, untrained (slow / medium / fast / back)")
    untrained_variants(a.dataset)


if __name__ == "__main__":
    main()
