"""The committed teacher's reading on this machine (the paper's metrics, 32 episodes per seed).

    python bench/teacher.py [--seeds 12345,1,2]

Evaluations differ across CPUs in their last digits (floating-point paths), so exact figures live here,
not in the tests (which assert a floor).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

TEACHER = Path(__file__).resolve().parents[1] / "checkpoints" / "teacher_h1.pt"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", default="12345,1,2")
    p.add_argument("--episodes", type=int, default=32)
    a = p.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    from gad.metrics.evaluation import HEADER, evaluate_policy
    from gad.policy import load_policy

    pol = load_policy(str(TEACHER))
    print(f"{'seed':>6s} " + HEADER + f" {'seconds':>8s}")
    for seed in (int(s) for s in a.seeds.split(",")):
        t = time.perf_counter()
        r, _ = evaluate_policy(pol, a.episodes, seed)
        print(f"{seed:6d} " + r.row("Teacher") + f" {time.perf_counter() - t:8.1f}")


if __name__ == "__main__":
    main()
