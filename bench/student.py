"""Student training throughput: wall time per iteration by phase, for variants of one recipe, same run.

    python bench/student.py --dataset ID [--iterations 40] [--variants base,stream24,threads2]

Each variant trains a GAD student from the committed teacher for ``--iterations`` iterations with a
5-iteration warm start (so the timed iterations run the RL objective, as most of a 30-minute run does) and
reads its log: the teacher stream (``before_s``), collection and the updates (PPO and discriminators), and
policy steps per second of wall time, over the iterations after the first 10. With ``--overlap`` (collection
beside the update, :mod:`gad.rl.overlap`) the first column is the wait for the collection in flight, and the
teacher stream counts in the update's time; with ``--collector-updates`` (``process1c``, ``processc``) the teacher stream and
the discriminators count in the collection's.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

VARIANTS: dict[str, list[str]] = {
    "base": [],
    "stream24": ["--set", "teacher_data.steps_per_iter=24", "--set", "teacher_data.prefill_steps=100"],
    "threads2": ["--update-threads", "2"],
    "overlap": ["--overlap"],
    "overlap1": ["--overlap", "--threads", "1"],
    "overlap1u2": ["--overlap", "--threads", "1", "--update-threads", "2"],
    "process": ["--overlap", "--collector", "process"],
    "process1": ["--overlap", "--collector", "process", "--threads", "1"],
    "base-numpy": ["--set", "env.compiled=false"],
    "process1-numpy": ["--overlap", "--collector", "process", "--threads", "1", "--set", "env.compiled=false"],
    "process1u2": ["--overlap", "--collector", "process", "--threads", "1", "--update-threads", "2"],
    "process1i2": ["--overlap", "--collector", "process", "--threads", "1", "--idle-threads", "2"],
    "process1c": ["--overlap", "--collector", "process", "--threads", "1", "--collector-updates"],
    "processc": ["--overlap", "--collector", "process", "--collector-updates"],
}
"""Variant name -> extra ``gad.train`` arguments (``base`` is the default recipe)."""


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--dataset", required=True, help="dataset id (motionkit dataset list)")
    p.add_argument("--iterations", type=int, default=40)
    p.add_argument("--envs", type=int, default=128)
    p.add_argument("--variants", default="base,stream24,threads2", help=f"comma-separated, of {sorted(VARIANTS)}")
    a = p.parse_args()
    from gad.rl.logger import read_log

    print(f"{'variant':>10s} {'stream s':>9s} {'collect s':>9s} {'update s':>9s} {'steps/s':>8s}")
    for name in a.variants.split(","):
        with tempfile.TemporaryDirectory() as d:
            cmd = [sys.executable, "-m", "gad.train", "--dataset", a.dataset, "--envs", str(a.envs)]
            cmd += ["--iterations", str(a.iterations), "--log-dir", d, "--set", "warmstart_iters=5", *VARIANTS[name]]
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
            log = read_log(Path(d) / "log.csv")
        cols = {k: np.asarray(v[10:]) for k, v in log.items()}
        print(
            f"{name:>10s} {cols['before_s'].mean():9.3f} {cols['collect_s'].mean():9.3f} {cols['update_s'].mean():9.3f} "
            f"{cols['steps_per_s'].mean():8.0f}"
        )


if __name__ == "__main__":
    main()
