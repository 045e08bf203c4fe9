"""One discriminator step of each of a GAD student's discriminators, one thread: milliseconds per step.

    python bench/discriminator.py [--batch 512] [--repeats 5] [--threads 1]

The teacher discriminator is the recipe's least-squares form (penalty on the real samples) on the features the
recipe gives it (:func:`gad.distill.student.teacher_features`: the legs' velocities, torso and root); the dataset discriminator the bounded Wasserstein critic conditioned on four styles (penalty on
interpolates). A student takes ``DiscConfig.steps_per_iter`` (4) steps of each per iteration. Printed: the best
of ``--repeats`` means over 10 steps, on random inputs (the cost does not depend on the values).
"""

from __future__ import annotations

import argparse
import time

import torch

from gad.distill.discriminator import DiscConfig, Discriminator
from gad.distill.posture import joint_indices
from gad.distill.student import teacher_features
from gad.distill.student_config import StudentConfig
from motionkit.data.features import AMP_DIM

STYLES = 4
"""Condition size of the dataset discriminator (one-hot styles)."""


def _time_step(d: Discriminator, batch: int, cond: int, repeats: int) -> float:
    c = torch.randn(batch, cond) if cond else None
    real = (torch.randn(batch, AMP_DIM), torch.randn(batch, AMP_DIM), c)
    fake = (torch.randn(batch, AMP_DIM), torch.randn(batch, AMP_DIM), c)
    for _ in range(5):
        d.update(real, fake)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(10):
            d.update(real, fake)
        best = min(best, (time.perf_counter() - t0) / 10)
    return best


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--batch", type=int, default=DiscConfig().batch_size)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--threads", type=int, default=1, help="torch threads (a student's updates run on one)")
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    cfg = StudentConfig()
    teacher_feats = teacher_features(cfg, joint_indices(cfg.style_posture))
    for name, dc, cond, feats in (
        ("teacher (lsq)", cfg.disc, 0, teacher_feats),
        ("dataset (wasserstein)", cfg.dataset_disc, STYLES, None),
    ):
        ms = 1e3 * _time_step(Discriminator(dc, cond_dim=cond, features=feats), a.batch, cond, a.repeats)
        print(f"{name:>22s} {ms:6.2f} ms per step")


if __name__ == "__main__":
    main()
