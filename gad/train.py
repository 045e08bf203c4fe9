"""``python -m gad.train``: train the teacher or a student.

python -m gad.train teacher --envs 64 --iterations 1000
python -m gad.train --clips slow,medium,fast,back --dataset processed/datasets/ID --teacher runs/teacher/last.pt
python -m gad.train --method dagger --teacher runs/teacher/last.pt
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

from gad.methods import METHODS


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    kind = "teacher" if argv[:1] == ["teacher"] else "student"
    if kind == "teacher":
        argv = argv[1:]
    p = argparse.ArgumentParser(
        prog="python -m gad.train", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--envs", type=int, default=64, help="parallel environments")
    p.add_argument("--iterations", type=int, default=1000, help="PPO iterations")
    p.add_argument("--steps", type=int, default=24, help="steps per env per iteration")
    p.add_argument("--device", default="cpu", choices=("cpu", "cuda"))
    p.add_argument("--threads", type=int, default=2, help="simulator threads")
    p.add_argument("--log-dir", default=None)
    p.add_argument("--resume", default=None, help="checkpoint to resume from")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--stage2-iter", type=int, default=None, help="curriculum switch iteration")
    p.add_argument("--time-limit", type=float, default=0.0, help="stop after this many seconds")
    p.add_argument("--torch-threads", type=int, default=2, help="torch threads during updates")
    if kind == "student":
        p.add_argument("--method", default="gad", choices=METHODS)
        p.add_argument("--teacher", required=True, help="teacher checkpoint")
        p.add_argument("--dataset", default=None, help="motionkit dataset id or folder (styles)")
        p.add_argument("--clips", default="slow,medium,fast,back", help="styles to use from the dataset")
        p.add_argument("--w-teacher", type=float, default=None)
        p.add_argument("--w-dataset", type=float, default=None)
    a = p.parse_args(argv)
    from gad.env import EnvConfig
    from gad.runner import RunConfig

    env = EnvConfig(num_envs=a.envs, nthread=a.threads, seed=a.seed)
    run = RunConfig(
        iterations=a.iterations,
        steps_per_env=a.steps,
        device=a.device,
        seed=a.seed,
        time_limit_s=a.time_limit,
        torch_threads=a.torch_threads,
        log_dir=a.log_dir or (f"runs/{kind}" if kind == "teacher" else f"runs/{a.method}"),
    )
    if a.stage2_iter is not None:
        run = dataclasses.replace(run, stage2_iter=a.stage2_iter)
    elif kind == "student":
        run = dataclasses.replace(run, stage2_iter=-1)  # env reward stages only matter to the teacher
    if kind == "teacher":
        from gad.teacher import TeacherConfig, train_teacher

        train_teacher(TeacherConfig(env=env, run=run), resume=a.resume)
        return 0
    from gad.student import StudentConfig, train_student

    cfg = StudentConfig(method=a.method, env=env, run=run, clips=tuple(c for c in a.clips.split(",") if c))
    if a.w_teacher is not None:
        cfg = dataclasses.replace(cfg, w_teacher=a.w_teacher)
    if a.w_dataset is not None:
        cfg = dataclasses.replace(cfg, w_dataset=a.w_dataset)
    train_student(cfg, teacher=a.teacher, dataset=a.dataset, resume=a.resume)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
