"""Retarget speed: the default pipeline (BVH -> CSV, end to end) vs a naive per-frame mink loop.

The naive loop is GMR-like: two-stage frame tasks iterated to convergence on every frame,
no contact handling, same targets, same process, same clip.

    python bench/retarget.py [--frames 1500] [--clip walk1_subject1_walk]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import tempfile
import time
from pathlib import Path

import numpy as np
from _common import shared_data

from motionkit.retarget.mink_ik import MinkSolver
from motionkit.robot.h1 import default_qpos

FEET_AND_PELVIS = ("pelvis", "left_ankle_link", "right_ankle_link")


def solve_naive(solver: MinkSolver, pos: np.ndarray, quat: np.ndarray, *, tol: float = 1e-4, max_iters: int = 50) -> np.ndarray:
    """The GMR-like baseline with the solver's targets as one mink ``FrameTask`` each: per frame, stage 1 drives
    pelvis and feet only, stage 2 every task, each iterated until the task error stops decreasing by ``tol``.
    No speed limits, no contacts. pos (T, K, 3), quat (T, K, 4) -> qpos (T, nq)."""
    import mink

    frame_tasks = [
        mink.FrameTask(t.robot_frame, t.frame_type, position_cost=t.position_weight, orientation_cost=t.orientation_weight, lm_damping=0.0)
        for t in solver.cfg.targets
    ]  # fmt: skip
    out = np.zeros((pos.shape[0], solver.h1.nq))
    q0 = default_qpos(solver.h1)
    q0[:3] = pos[0, solver.pelvis]
    solver.configuration.update(q0)
    stage1 = [k for k, tg in enumerate(solver.cfg.targets) if tg.robot_frame in FEET_AND_PELVIS]
    limits: list = [solver.reset_limits]  # mink takes any object with compute_qp_inequalities
    for i in range(pos.shape[0]):
        for task, p_i, q_i in zip(frame_tasks, pos[i], quat[i], strict=True):
            task.set_target(mink.SE3(np.concatenate([q_i, p_i])))
        for stage in (stage1, list(range(len(frame_tasks)))):
            tasks: list = [frame_tasks[k] for k in stage] + [solver.posture]
            prev = np.inf
            for _ in range(max_iters):
                v = mink.solve_ik(solver.configuration, tasks, 1.0, solver="daqp", damping=solver.cfg.damping, limits=limits)
                solver.configuration.integrate_inplace(v, 1.0)
                err = sum(float(np.linalg.norm(frame_tasks[k].compute_error(solver.configuration))) for k in stage)
                if prev - err < tol:
                    break
                prev = err
        out[i] = solver.configuration.q
    return out


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--clip", default="walk1_subject1_walk")
    p.add_argument("--frames", type=int, default=1500)
    p.add_argument("--profile", action="store_true")
    a = p.parse_args()
    from motionkit.data.formats import write_motion
    from motionkit.retarget import preset_for, retarget
    from motionkit.retarget.pipeline import trim_tpose
    from motionkit.retarget.targets import build_targets
    from motionkit.robot.h1 import load_h1
    from motionkit.source.ingest import load_bvh

    src = shared_data() / "lafan1" / f"{a.clip}.bvh"
    h1 = load_h1()
    cfg = preset_for("lafan1")
    retarget(load_bvh(src).slice(0, 30), cfg, h1)  # warm caches (imports, model, compiled kernels)
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        m = load_bvh(src).slice(0, a.frames)
        r = retarget(m, cfg, h1)
        write_motion(r, Path(d) / "out.csv", "unitree-csv")
        t_ours = time.perf_counter() - t0
    n = r.num_frames
    motion, _ = trim_tpose(load_bvh(src).slice(0, a.frames), cfg)
    tg = build_targets(motion, cfg, h1)
    solver = MinkSolver(h1, cfg)
    t0 = time.perf_counter()
    solve_naive(solver, tg.positions_w, tg.quats_w)
    t_naive = time.perf_counter() - t0
    print(f"clip {a.clip}, {n} frames, one process, one core")
    print(f"  default pipeline (BVH -> CSV): {n / t_ours:8.0f} frames/s  ({t_ours:.2f} s)")
    print(f"  naive per-frame mink loop    : {n / t_naive:8.0f} frames/s  ({t_naive:.2f} s)")
    print(f"  ratio: {t_naive / t_ours:.1f}x")
    if a.profile:
        pr = cProfile.Profile()
        pr.enable()
        retarget(load_bvh(src).slice(0, a.frames), cfg, h1)
        pr.disable()
        pstats.Stats(pr).sort_stats("cumtime").print_stats(15)


if __name__ == "__main__":
    main()
