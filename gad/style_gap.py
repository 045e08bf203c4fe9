"""How far a policy's AMP states are from a dataset's, feature by feature: why a style discriminator saturates.

A least-squares discriminator (:mod:`gad.discriminator`) that can tell every student transition from
the mocap puts them at D = -1, where the style reward max(0, 1 - 0.25 (D - 1)^2) is 0: the student
gets no style signal. This module measures that gap directly on the 47 AMP features, without a
discriminator:

- :func:`feature_gaps`: per feature, the standardised mean difference (policy - mocap) / pooled std
  (Cohen's d), largest first;
- :func:`separability`: held-out balanced accuracy of a least-squares linear classifier on all
  features and on each feature group of :data:`motionkit.features.AMP_LAYOUT` (0.5 = indistinguishable,
  1.0 = separable by a hyperplane, which a discriminator MLP then finds at once).

``python -m gad.style_gap POLICY.pt --dataset ID`` rolls the policy at commands inside the styles'
measured ranges and prints both.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, dataclass, replace

import numpy as np
from numpy.typing import NDArray

from gad.argtypes import non_negative_int, positive_int
from motionkit.features import AMP_DIM, AMP_LAYOUT, layout_slices
from motionkit.robot import H1_JOINTS

Array = NDArray[np.float64]


@dataclass(frozen=True)
class FeatureGap:
    """One AMP feature's statistics under the mocap (real) and the policy (fake)."""

    name: str
    """Feature name, e.g. ``joint_pos[left_shoulder_roll]`` or ``root_lin_vel_b[0]``."""
    real_mean: float
    real_std: float
    fake_mean: float
    fake_std: float
    effect: float
    """(fake_mean - real_mean) / sqrt((real_std^2 + fake_std^2) / 2); |effect| > 0.8 is a large gap."""


def feature_names() -> tuple[str, ...]:
    """The 47 feature names in :data:`AMP_LAYOUT` order (joints by H1 name, vectors by component)."""
    out: list[str] = []
    for group, n in AMP_LAYOUT:
        out += [f"{group}[{H1_JOINTS[i] if group.startswith('joint') else i}]" for i in range(n)]
    return tuple(out)


def _check(x: Array, what: str) -> Array:
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != AMP_DIM or x.shape[0] < 2:
        raise ValueError(f"{what}: expected (N >= 2, {AMP_DIM}) AMP states, got {x.shape}")
    return x


def feature_gaps(real: Array, fake: Array, eps: float = 1e-6) -> list[FeatureGap]:
    """Per-feature gaps between (N, 47) real and (M, 47) fake states, largest |effect| first."""
    real, fake = _check(real, "real"), _check(fake, "fake")
    mr, sr, mf, sf = real.mean(0), real.std(0), fake.mean(0), fake.std(0)
    effect = (mf - mr) / np.sqrt(np.maximum(0.5 * (sr**2 + sf**2), eps**2))
    names = feature_names()
    gaps = [FeatureGap(names[i], mr[i], sr[i], mf[i], sf[i], effect[i]) for i in range(AMP_DIM)]
    return sorted(gaps, key=lambda g: -abs(g.effect))


def _balanced_accuracy(x_fit: Array, y_fit: Array, x_test: Array, y_test: Array) -> float:
    """Class-weighted least-squares linear classifier (targets +-1, bias), scored on held-out rows."""

    def design(x: Array) -> Array:
        return np.c_[x, np.ones(len(x))]

    w_fit = np.where(y_fit > 0, 0.5 / max((y_fit > 0).sum(), 1), 0.5 / max((y_fit < 0).sum(), 1))
    sw = np.sqrt(w_fit)[:, None]
    coef = np.linalg.lstsq(design(x_fit) * sw, y_fit * sw[:, 0], rcond=None)[0]
    pred = design(x_test) @ coef > 0
    return 0.5 * (float(pred[y_test > 0].mean()) + float((~pred[y_test < 0]).mean()))


def separability(real: Array, fake: Array) -> dict[str, float]:
    """Held-out balanced accuracy of a linear real-vs-fake classifier: key ``all`` and one per feature group.

    Features are standardised by the real set's statistics; even rows fit, odd rows score.
    """
    real, fake = _check(real, "real"), _check(fake, "fake")
    mu, sd = real.mean(0), np.maximum(real.std(0), 1e-6)
    x = (np.concatenate([real, fake]) - mu) / sd
    y = np.r_[np.ones(len(real)), -np.ones(len(fake))]
    fit, test = np.arange(len(x)) % 2 == 0, np.arange(len(x)) % 2 == 1
    groups = {"all": slice(0, AMP_DIM), **layout_slices()}
    return {k: _balanced_accuracy(x[fit, s], y[fit], x[test, s], y[test]) for k, s in groups.items()}


def policy_states(policy_path: str, dataset: str, clips: tuple[str, ...], envs: int, steps: int, skip: int, seed: int):
    """(real (N, 47), fake (M, 47)): the dataset's states of ``clips``, and the policy's AMP states at
    commands drawn inside those styles' ranges (mean action; the first ``skip`` steps after reset dropped)."""
    import torch

    from gad.env import EnvConfig, H1Env
    from gad.policy import load_policy
    from gad.student import StudentConfig
    from gad.styles import StyleSampler, StyleTable, check_dataset
    from motionkit.dataset import load_dataset

    ds = load_dataset(dataset)
    check_dataset(ds.info, EnvConfig().dt, clips)
    real = np.concatenate([ds.amp[f"{c}/s"] for c in clips])
    env_cfg = replace(StudentConfig().env, num_envs=envs, seed=seed)
    env = H1Env(env_cfg, StyleSampler(StyleTable.from_info(ds.info, clips), env_cfg.commands, prob=1.0))
    policy = load_policy(policy_path)
    fake = []
    with torch.no_grad():
        for t in range(steps):
            res = env.step(policy.act(env.obs))
            if t >= skip:
                fake.append(res.amp_s.numpy())
    return real, np.concatenate(fake)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gad.style_gap", description=__doc__.split("\n\n")[0])
    p.add_argument("policy", help="a teacher or student checkpoint")
    p.add_argument("--dataset", required=True, help="motionkit dataset id or folder")
    p.add_argument("--clips", default="slow,medium,fast,back", help="styles to compare against")
    p.add_argument("--envs", type=positive_int, default=64)
    p.add_argument("--steps", type=positive_int, default=300, help="policy steps per env")
    p.add_argument("--skip", type=non_negative_int, default=50, help="steps after reset left out")
    p.add_argument("--seed", type=int, default=12345)
    p.add_argument("--top", type=positive_int, default=12, help="features listed")
    p.add_argument("--json", default=None, help="write gaps and separability here")
    a = p.parse_args(argv)
    if a.steps <= a.skip:
        p.error(f"--steps {a.steps} must exceed --skip {a.skip}")
    from gad.errors import GadError
    from motionkit.errors import MotionkitError

    try:
        real, fake = policy_states(a.policy, a.dataset, tuple(a.clips.split(",")), a.envs, a.steps, a.skip, a.seed)
    except (GadError, MotionkitError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    gaps, sep = feature_gaps(real, fake), separability(real, fake)
    print(f"{len(real)} mocap states, {len(fake)} policy states")
    print(f"{'feature':36s} {'effect':>7s} {'mocap':>15s} {'policy':>15s}")
    for g in gaps[: a.top]:
        print(f"{g.name:36s} {g.effect:+7.2f} {g.real_mean:+7.3f}±{g.real_std:.3f} {g.fake_mean:+7.3f}±{g.fake_std:.3f}")
    print("linear separability (held-out balanced accuracy; 0.5 = none):")
    print("  " + "  ".join(f"{k} {v:.3f}" for k, v in sep.items()))
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"gaps": [asdict(g) for g in gaps], "separability": sep}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
