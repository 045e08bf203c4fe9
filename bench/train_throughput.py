"""Teacher training throughput with the update: serial, a second update thread, and collection beside the update
(on a thread or in a process); the ``-numpy`` variants run the env's per-step code in numpy instead of compiled.

    python bench/train_throughput.py [--envs 256] [--iterations 15] [--rounds 2] [--variants serial,overlap,...] [--resume CKPT]

Each variant is a short ``python -m gad.train teacher`` run from scratch (or resumed from ``--resume``, a trained
teacher whose episodes rarely end) in its own process; the variants take
turns for ``--rounds`` rounds so that each sees the same machine load, and each run's first 3 iterations
(start-up) are left out. Printed per variant: policy steps per second of wall time with the update, the
collection's and the update's seconds per iteration, and the ratio to the first variant of the same run.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

VARIANTS: dict[str, list[str]] = {
    "serial": ["--threads", "2", "--update-threads", "1"],
    "serial-2-update-threads": ["--threads", "2", "--update-threads", "2"],
    "overlap": ["--threads", "2", "--overlap"],
    "overlap-1-sim-thread": ["--threads", "1", "--overlap"],
    "overlap-1-sim-2-torch": ["--threads", "1", "--update-threads", "2", "--overlap"],
    "process": ["--threads", "2", "--overlap", "--collector", "process"],
    "process-1-sim-thread": ["--threads", "1", "--overlap", "--collector", "process"],
    "process-1-sim-2-torch": ["--threads", "1", "--update-threads", "2", "--overlap", "--collector", "process"],
    "process-1-sim-2-idle": ["--threads", "1", "--idle-threads", "2", "--overlap", "--collector", "process"],
    "serial-numpy": ["--threads", "2", "--update-threads", "1", "--set", "env.compiled=false"],
    "process-1-sim-thread-numpy": ["--threads", "1", "--overlap", "--collector", "process", "--set", "env.compiled=false"],
}
"""Variant name -> its ``gad.train teacher`` flags (the first one given is the baseline of the ratios)."""


def run_variant(flags: list[str], envs: int, iterations: int, resume: str | None = None) -> dict[str, float]:
    """One short teacher run (from scratch, or ``iterations`` more from the checkpoint ``resume``): mean steps/s,
    collect s and update s per iteration after the first 3."""
    from gad.checkpoint import load_checkpoint
    from gad.rl.logger import read_log

    start = ["--resume", resume] if resume else []
    total = iterations + (int(load_checkpoint(resume)["iteration"]) if resume else 0)
    with tempfile.TemporaryDirectory() as d:
        cmd = [sys.executable, "-m", "gad.train", "teacher", "--envs", str(envs), "--iterations", str(total), *start]
        subprocess.run([*cmd, "--log-dir", d, *flags], check=True, stdout=subprocess.DEVNULL)
        log = {k: np.asarray(v[3:], dtype=float) for k, v in read_log(Path(d) / "log.csv").items()}
    return {k: float(log[k].mean()) for k in ("steps_per_s", "collect_s", "update_s")}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--envs", type=int, default=256)
    p.add_argument("--iterations", type=int, default=15)
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--variants", default=",".join(VARIANTS), help=f"from {', '.join(VARIANTS)}")
    p.add_argument("--resume", default=None, help="time a trained teacher's iterations (e.g. checkpoints/teacher_h1.pt)")
    a = p.parse_args()
    names = a.variants.split(",")
    unknown = [n for n in names if n not in VARIANTS]
    if unknown:
        sys.exit(f"bench/train_throughput.py: unknown variant(s) {', '.join(unknown)}; choose from {', '.join(VARIANTS)}")
    results: dict[str, list[dict[str, float]]] = {n: [] for n in names}
    for _ in range(a.rounds):
        for n in names:
            results[n].append(run_variant(VARIANTS[n], a.envs, a.iterations, a.resume))
    mean = {n: {k: float(np.mean([r[k] for r in rs])) for k in rs[0]} for n, rs in results.items()}
    base = mean[names[0]]["steps_per_s"]
    start = f"from {a.resume}" if a.resume else "from scratch"
    print(
        f"teacher PPO {start}, {a.envs} envs x 24 steps, {a.iterations} iterations ({a.iterations - 3} timed), {a.rounds} rounds"
    )
    print(f"{'variant':26s} {'steps/s':>9s} {'collect s/it':>13s} {'update s/it':>12s} {'x ' + names[0]:>16s}")
    for n in names:
        m = mean[n]
        print(f"{n:26s} {m['steps_per_s']:9.0f} {m['collect_s']:13.3f} {m['update_s']:12.3f} {m['steps_per_s'] / base:16.2f}")


if __name__ == "__main__":
    main()
