"""Style reports of policies against a dataset's clips, and their AMP states' gaps feature by feature.

:func:`style_reports` rolls policies at each style's command and scores them with :mod:`gad.metrics.style_metric`.

A least-squares discriminator (:mod:`gad.distill.discriminator`) that can tell every student transition from
the mocap puts them at D = -1, where the style reward max(0, 1 - 0.25 (D - 1)^2) is 0: the student
gets no style signal. This module measures that gap directly on the 47 AMP features, without a
discriminator:

- :func:`feature_gaps`: per feature, the standardised mean difference (policy - mocap) / pooled std
  (Cohen's d), largest first;
- :func:`separability`: held-out balanced accuracy of a least-squares linear classifier on all
  features and on each feature group of :data:`motionkit.data.features.AMP_LAYOUT` (0.5 = indistinguishable,
  1.0 = separable by a hyperplane, which a discriminator MLP then finds at once).

``python -m gad.style_gap POLICY.pt [MORE.pt ...] --dataset ID`` rolls each policy at each style's command
and prints the style metric of :mod:`gad.metrics.style_metric` (Frechet distance to the clips, gap closed against
the teacher, nearest style, arm posture and gait amplitudes); ``--features`` adds the per-feature gaps and
linear separability above.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import torch
from numpy.typing import NDArray

from gad.distill.posture import StylePosture
from gad.distill.student_config import StudentConfig
from gad.distill.styles import StyleSampler, StyleTable, check_dataset
from gad.env import EnvConfig, H1Env
from gad.env.commands import LOCO_COMMANDS, fixed_sampler
from gad.env.gait import leg_sweep
from gad.errors import GadError
from gad.metrics.style_metric import StyleScore, descriptor, gap_closed, score_style, standardiser, step_rate
from gad.policy import Policy, load_policy
from motionkit.data.dataset import load_dataset
from motionkit.data.features import AMP_DIM, AMP_LAYOUT, layout_slices
from motionkit.data.segment import velocity_profile
from motionkit.progress import Progress
from motionkit.robot.h1 import H1_JOINTS, NUM_JOINTS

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


def style_commands(dataset, clips: tuple[str, ...]) -> dict[str, float]:
    """Each style's command: the frame-weighted mean forward speed (heading frame) of its clips, clipped to
    the distillation range."""
    out = {}
    for style in clips:
        v = [velocity_profile(dataset.clip(e), 0.0)[:, 0] for e in dataset.manifest["clips"] if e["style"] == style]
        if not v:
            raise GadError(f"dataset {dataset.dataset_id} has no clip of style {style!r}")
        out[style] = float(np.clip(np.concatenate(v).mean(), *LOCO_COMMANDS.vx))
    return out


@dataclass(frozen=True)
class Rollouts:
    """A policy's rollouts at one command: its AMP transitions, pooled, and each env's joint positions in time."""

    s: Array  # (N, 47) AMP states
    s_next: Array  # (N, 47) the states after them
    joint_pos: list[Array]  # per env and seed, (T_i, 19) over the same steps, in order


def rollout_transitions(
    policy: Policy, vx: float, seeds: tuple[int, ...], envs: int, steps: int, skip: int, posture: StylePosture | None = None
) -> Rollouts:
    """:class:`Rollouts` of ``policy`` at the fixed command (vx, 0, 0), no pushes, ``envs`` envs per seed; the
    first ``skip`` steps and every step from an env's first fall on are left out. The policy's own style
    posture applies, else ``posture``."""
    s, s2, tracks = [], [], []
    joints = layout_slices()["joint_pos"]
    progress = Progress(len(seeds) * steps, f"rolling {policy.name} at {vx:+.2f} m/s")
    for seed in seeds:
        base = EnvConfig()
        cfg = policy.env_config(replace(
            base, num_envs=envs, seed=seed, episode_steps=steps + 1, random_start_step=False,
            randomization=replace(base.randomization, push_interval_s=0.0),
        ))  # fmt: skip
        env = H1Env(cfg, fixed_sampler((vx, 0.0, 0.0)), posture=policy.posture or posture)
        alive, kept = np.ones(envs, bool), np.zeros(envs, int)
        q = np.zeros((max(steps - skip, 0), envs, NUM_JOINTS))  # the kept steps of each env
        with torch.no_grad():
            for t in range(steps):
                progress.advance()
                res = env.step(policy.act(env.obs))
                alive &= ~res.done.numpy()
                if t >= skip and alive.any():
                    s.append(res.amp_s.numpy()[alive])
                    s2.append(res.amp_s_next.numpy()[alive])
                    q[t - skip] = res.amp_s.numpy()[:, joints]
                    kept += alive
        tracks += [q[: kept[e], e] for e in range(envs)]
    progress.close()
    if not s:
        return Rollouts(np.zeros((0, AMP_DIM)), np.zeros((0, AMP_DIM)), [])
    return Rollouts(np.concatenate(s), np.concatenate(s2), tracks)


def clip_step_rates(dataset, clips: tuple[str, ...]) -> dict[str, float]:
    """Style -> :func:`~gad.metrics.style_metric.step_rate` of the dataset's clips of that style."""
    out = {}
    for style in clips:
        motions = [dataset.clip(e) for e in dataset.manifest["clips"] if e["style"] == style]
        out[style] = step_rate([leg_sweep(m.joint_pos) for m in motions], motions[0].fps) if motions else float("nan")
    return out


@dataclass(frozen=True)
class StyleReport:
    """One policy scored at every style's command (``scores`` in style order)."""

    name: str
    scores: tuple[StyleScore, ...]


@dataclass(frozen=True)
class StyleRun:
    """What :func:`style_reports` measured: each policy's report, and what the policies were scored against."""

    reports: list[StyleReport]
    """One per policy, in the order given."""
    frames: dict[str, Array]
    """Style -> (M, 41) descriptor frames of its clips."""
    commands: dict[str, float]
    """Style -> the forward command (m/s) its rollouts ran at."""


def clip_frames(dataset, clips: tuple[str, ...]) -> dict[str, Array]:
    """Style -> (M, 41) descriptor frames of the dataset's transitions of that style."""
    fps = float(dataset.info.feature_fps)
    return {c: descriptor(dataset.amp[f"{c}/s"], dataset.amp[f"{c}/s_next"], fps) for c in clips}


def style_reports(
    policies: dict[str, str], dataset: str, clips: tuple[str, ...], seeds, envs, steps, skip, clip_posture: bool = False
) -> StyleRun:
    """The reports of every named policy checkpoint on ``dataset``'s ``clips``. With
    ``clip_posture``, policies without a style posture of their own are rolled with the clips' upper-body posture
    (posture by construction, untrained)."""
    ds = load_dataset(dataset)
    check_dataset(ds.info, EnvConfig().dt, clips)
    frames = clip_frames(ds, clips)
    std = standardiser(list(frames.values()))
    commands = style_commands(ds, clips)
    fps = float(ds.info.feature_fps)
    table = StyleTable.from_info(ds.info, clips)
    q = {c: ds.amp[f"{c}/s"][:, :NUM_JOINTS] for c in clips}
    posture = StylePosture.from_clips(table, q, np.asarray(EnvConfig().default_pose), swing=True) if clip_posture else None
    reports = []
    for name, path in policies.items():
        pol = load_policy(path)
        scores = []
        for c in clips:
            r = rollout_transitions(pol, commands[c], seeds, envs, steps, skip, posture)
            if len(r.s) < 2:
                raise GadError(f"{path}: fell before {skip} steps at the {c} command ({commands[c]:+.2f} m/s)")
            rate = step_rate([leg_sweep(q) for q in r.joint_pos], 1.0 / EnvConfig().dt)
            scores.append(score_style(c, commands[c], descriptor(r.s, r.s_next, fps), frames, std, rate))
        reports.append(StyleReport(name, tuple(scores)))
    return StyleRun(reports, frames, commands)


def report_rows(reports: list[StyleReport], baseline: str | None) -> list[dict]:
    """One plain row per policy and style, with G against the ``baseline`` policy's FD where given."""
    base = {sc.style: sc for r in reports if r.name == baseline for sc in r.scores}
    rows = []
    for r in reports:
        for sc in r.scores:
            row = {"policy": r.name, "style": sc.style, "command_vx": sc.command_vx, "frames": sc.frames}
            row.update({"fd": sc.fd.total, "fd_mean": sc.fd.mean, "fd_cov": sc.fd.cov, "nearest": sc.nearest})
            if sc.style in base:
                b = base[sc.style].fd
                row.update(g=gap_closed(sc.fd.total, b.total), g_mean=gap_closed(sc.fd.mean, b.mean))
                row["g_cov"] = gap_closed(sc.fd.cov, b.cov)
            row.update(sc.gait)
            row["fd_by_style"] = sc.fd_by_style
            rows.append(row)
    return rows


def policy_states(
    policy_path: str, dataset: str, clips: tuple[str, ...], envs: int, steps: int, skip: int, seed: int
) -> tuple[Array, Array]:
    """(real (N, 47), fake (M, 47)): the dataset's states of ``clips``, and the policy's AMP states at
    commands drawn inside those styles' ranges (mean action; the first ``skip`` steps after reset dropped)."""
    ds = load_dataset(dataset)
    check_dataset(ds.info, EnvConfig().dt, clips)
    real = np.concatenate([ds.amp[f"{c}/s"] for c in clips])
    policy = load_policy(policy_path)
    env_cfg = policy.env_config(replace(StudentConfig().env, num_envs=envs, seed=seed))
    sampler = StyleSampler(StyleTable.from_info(ds.info, clips), env_cfg.commands, prob=1.0)
    env = H1Env(env_cfg, sampler, posture=policy.posture)
    fake = []
    with torch.no_grad():
        for t in range(steps):
            res = env.step(policy.act(env.obs))
            if t >= skip:
                fake.append(res.amp_s.numpy())
    return real, np.concatenate(fake)
