"""``python -m gad.train``: train the teacher or a student.

python -m gad.train teacher --envs 256 --time-limit 3600
python -m gad.train --clips slow,medium,fast,back            (committed teacher, the only local dataset)
python -m gad.train --clips slow,fast --dataset ID --teacher runs/teacher/last.pt
python -m gad.train --method dagger --teacher runs/teacher/last.pt
torchrun --nproc_per_node 2 -m gad.train teacher --device cuda --envs 4096   (data-parallel PPO)

User errors (unknown method or style, missing dataset or checkpoint, a dataset that does not
fit the env) are one line on stderr and exit code 2. SIGINT/SIGTERM save a resumable checkpoint.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from gad.argtypes import add_version, non_negative_int, positive_int
from gad.checkpoint import PRETRAINED_TEACHER
from gad.distill.methods import METHODS
from gad.errors import GadError


def build_parser(kind: str = "student") -> argparse.ArgumentParser:
    """The command line of ``python -m gad.train`` (``kind`` teacher: ``python -m gad.train teacher``)."""
    p = argparse.ArgumentParser(
        prog="python -m gad.train" + (" teacher" if kind == "teacher" else ""),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_version(p)
    positive = positive_int
    p.add_argument("--envs", type=positive, default=256 if kind == "teacher" else 128, help="parallel environments")
    p.add_argument("--iterations", type=positive, default=100_000, help="PPO iterations (see also --time-limit)")
    p.add_argument("--steps", type=positive, default=24, help="steps per env per iteration")
    p.add_argument("--device", default="cpu", choices=("cpu", "cuda"), help="learner device")
    p.add_argument("--threads", type=positive, default=2, help="simulator threads")
    p.add_argument("--backend", default="cpu", choices=("cpu", "mjx"), help="simulator: MuJoCo on CPU threads, or MJX (gad[gpu])")
    p.add_argument("--log-dir", default=None, help="checkpoints and logs (default runs/teacher or runs/METHOD)")
    p.add_argument("--resume", default=None, help="checkpoint to resume from")
    p.add_argument("--seed", type=int, default=0, help="training seed (default %(default)s)")
    p.add_argument("--stage2", default=None, choices=("auto", "iteration", "never"), help="reward-stage switch")
    p.add_argument("--stage2-iter", type=int, default=None, help="switch iteration (or the earliest, with auto)")
    p.add_argument("--time-limit", type=float, default=0.0, help="stop after this many seconds of wall time")
    p.add_argument(
        "--keep-every", type=non_negative_int, default=0, help="also keep model_<iteration>.pt every this many iterations"
    )
    p.add_argument("--torch-threads", type=positive, default=1, help="torch threads while collecting")
    p.add_argument(
        "--update-threads", type=non_negative_int, default=0, help="torch threads of the updates (0 = --torch-threads)"
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config field, e.g. env.rewards.penalty_budget=20 or ppo.entropy_coef=0.01",
    )
    if kind == "student":
        p.add_argument("--method", default="gad", choices=METHODS, help="student method (default %(default)s)")
        p.add_argument(
            "--teacher", default=str(PRETRAINED_TEACHER), help=f"teacher checkpoint (default: the committed {PRETRAINED_TEACHER})"
        )
        p.add_argument(
            "--dataset",
            default=None,
            help="motionkit dataset id (or unique prefix) or folder (default: the only dataset under $MOTIONKIT_DATASETS, $MOTIONKIT_HOME/datasets or processed/datasets)",
        )
        p.add_argument("--clips", default="slow,medium,fast,back", help="styles to use from the dataset")
        p.add_argument(
            "--preset",
            default="recommended",
            choices=("recommended", "paper"),
            help="recommended: the defaults (warm start, style posture, bounded style critic); paper: the paper's exact form",
        )
        p.add_argument("--w-teacher", type=float, default=None, help="weight of the teacher discriminator's reward")
        p.add_argument("--w-dataset", type=float, default=None, help="weight of the dataset (style) discriminator's reward")
        p.add_argument(
            "--warmstart", type=non_negative_int, default=None, help="DAgger warm-start iterations before the RL objective"
        )
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    kind = "teacher" if argv[:1] == ["teacher"] else "student"
    a = build_parser(kind).parse_args(argv[1:] if kind == "teacher" else argv)
    from motionkit.errors import MotionkitError

    try:
        run_from_args(kind, a)
    except (GadError, MotionkitError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


def run_from_args(kind: str, a: argparse.Namespace) -> None:
    from gad.rl import distributed
    from gad.rl.runner import RunConfig

    device = distributed.init_from_env(a.device)  # torchrun: one process per GPU (or CPU share), gradients averaged
    a.seed = a.seed + 1000 * distributed.rank()  # each replica its own envs

    base_run = RunConfig(assist="adaptive") if kind == "teacher" else RunConfig()
    run = dataclasses.replace(
        base_run,
        iterations=a.iterations,
        steps_per_env=a.steps,
        device=device,
        seed=a.seed,
        time_limit_s=a.time_limit,
        torch_threads=a.torch_threads,
        update_threads=a.update_threads,
        keep_every=a.keep_every,
        log_dir=a.log_dir or (f"runs/{kind}" if kind == "teacher" else f"runs/{a.method}"),
        stage2="auto" if kind == "teacher" else "never",
    )
    if a.resume is None and (Path(run.log_dir) / "last.pt").is_file():
        raise GadError(
            f"{run.log_dir} already holds a run (last.pt): --resume {Path(run.log_dir) / 'last.pt'} continues it, "
            "--log-dir DIR starts a new one"
        )
    if a.stage2_iter is not None:
        run = dataclasses.replace(run, stage2_iter=a.stage2_iter)
    if a.stage2 is not None:
        run = dataclasses.replace(run, stage2=a.stage2)
    if kind == "teacher":
        from gad.rl.teacher import TeacherConfig, train_teacher
        from motionkit.config_io import apply_overrides

        tcfg = TeacherConfig()
        tenv = dataclasses.replace(tcfg.env, num_envs=a.envs, nthread=a.threads, seed=a.seed, backend=a.backend)
        tcfg = apply_overrides(dataclasses.replace(tcfg, env=tenv, run=run), a.set)
        train_teacher(tcfg, resume=a.resume)
        return
    from gad.distill.methods import SPECS
    from gad.distill.student import StudentConfig, train_student

    base = StudentConfig().paper() if a.preset == "paper" else StudentConfig()
    env = dataclasses.replace(base.env, num_envs=a.envs, nthread=a.threads, seed=a.seed, backend=a.backend)
    cfg = dataclasses.replace(base, method=a.method, env=env, run=run, clips=tuple(c for c in a.clips.split(",") if c))
    for flag, name in (("w_teacher", "w_teacher"), ("w_dataset", "w_dataset"), ("warmstart", "warmstart_iters")):
        if getattr(a, flag) is not None:
            cfg = dataclasses.replace(cfg, **{name: getattr(a, flag)})
    from motionkit.config_io import apply_overrides

    dataset = a.dataset if a.dataset is not None or not SPECS[cfg.method].mocap else default_dataset()
    train_student(apply_overrides(cfg, a.set), teacher=a.teacher, dataset=dataset, resume=a.resume)


def default_dataset() -> str:
    """The only dataset under motionkit's default root; with none or several, a GadError saying what to pass."""
    from motionkit.data.catalog import dataset_root, list_datasets

    root = dataset_root()
    found, _broken = list_datasets(root)
    ids = [m["id"] for m in found]
    if len(ids) == 1:
        print(f"dataset: {ids[0]} (the only one under {root})")
        return ids[0]
    if not ids:
        elsewhere = sorted(str(p.parent) for p in root.parent.glob("*/datasets/*/manifest.json"))
        hint = f" (one elsewhere under {root.parent}: --dataset {elsewhere[0]})" if elsewhere else ""
        raise GadError(f"no dataset under {root}: make one with `motionkit segment --by velocity ...` or pass --dataset{hint}")
    raise GadError(f"{len(ids)} datasets under {root} ({', '.join(ids)}): pass --dataset ID")


if __name__ == "__main__":
    raise SystemExit(main())
