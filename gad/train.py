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
import sys
from pathlib import Path

from gad.argtypes import add_version, non_negative_int, positive_int
from gad.checkpoint import PRETRAINED_TEACHER
from gad.distill.methods import METHODS
from gad.errors import GadError
from gad.rl.run_config import COLLECTORS

FLAG_FIELDS: dict[str, str] = {
    "envs": "env.num_envs",
    "threads": "env.nthread",
    "backend": "env.backend",
    "iterations": "run.iterations",
    "steps": "run.steps_per_env",
    "time_limit": "run.time_limit_s",
    "keep_every": "run.keep_every",
    "torch_threads": "run.torch_threads",
    "update_threads": "run.update_threads",
    "idle_threads": "run.idle_threads",
    "overlap": "run.overlap",
    "collector": "run.collector",
    "collector_updates": "run.collector_updates",
    "log_dir": "run.log_dir",
    "stage2": "run.stage2",
    "stage2_iter": "run.stage2_iter",
}
"""Each shortcut flag and the config field it sets: ``--envs 64`` is ``--set env.num_envs=64`` (given flags are
applied first, then every ``--set``, through the same override path)."""
STUDENT_FLAG_FIELDS: dict[str, str] = {
    "method": "method",
    "clips": "clips",
    "w_teacher": "w_teacher",
    "w_dataset": "w_dataset",
    "warmstart": "warmstart_iters",
}
"""The student's shortcut flags (as :data:`FLAG_FIELDS`)."""


def build_parser(kind: str = "student") -> argparse.ArgumentParser:
    """The command line of ``python -m gad.train`` (``kind`` teacher: ``python -m gad.train teacher``)."""
    p = argparse.ArgumentParser(
        prog="python -m gad.train" + (" teacher" if kind == "teacher" else ""),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_version(p)

    def field_flag(name: str, help: str, **kw) -> None:
        dest = name.removeprefix("--").replace("-", "_")
        field = {**FLAG_FIELDS, **STUDENT_FLAG_FIELDS}[dest]
        p.add_argument(name, help=f"{help} (sets {field})", **kw)

    positive = positive_int
    field_flag("--envs", "parallel environments", type=positive, default=256 if kind == "teacher" else 128)
    field_flag("--iterations", "PPO iterations; see also --time-limit", type=positive, default=100_000)
    field_flag("--steps", "steps per env per iteration", type=positive, default=None)
    field_flag("--threads", "simulator threads", type=positive, default=None)
    field_flag("--backend", "simulator: MuJoCo on CPU threads, or MJX (gad[gpu])", default=None, choices=("cpu", "mjx"))
    field_flag("--log-dir", "checkpoints and logs (default runs/teacher or runs/METHOD)", default=None)
    field_flag("--stage2", "reward-stage switch", default=None, choices=("auto", "iteration", "never"))
    field_flag("--stage2-iter", "switch iteration (or the earliest, with auto)", type=int, default=None)
    field_flag("--time-limit", "stop after this many seconds of wall time", type=float, default=None)
    field_flag("--keep-every", "also keep model_<iteration>.pt every this many iterations", type=non_negative_int, default=None)
    field_flag("--torch-threads", "torch threads while collecting", type=positive, default=None)
    switch = {"action": "store_const", "const": True, "default": None}  # on when given; unset keeps the config's value
    field_flag("--overlap", "collect the next iteration beside the update", **switch)
    field_flag("--collector", "with --overlap: collect on a thread or in a forked process", default=None, choices=COLLECTORS)
    field_flag("--collector-updates", "with --collector process: a student's discriminators in that process", **switch)
    field_flag("--update-threads", "torch threads of the updates (0 = --torch-threads)", type=non_negative_int, default=None)
    field_flag(
        "--idle-threads", "with --overlap: update threads once the collection is back", type=non_negative_int, default=None
    )
    p.add_argument("--device", default="cpu", choices=("cpu", "cuda"), help="learner device (sets run.device)")
    p.add_argument("--seed", type=int, default=0, help="training seed (sets run.seed and env.seed; default %(default)s)")
    p.add_argument("--resume", default=None, help="checkpoint to resume from")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override any config field, e.g. ppo.lr=3e-4")
    if kind == "student":
        field_flag("--method", "student method", default="gad", choices=METHODS)
        p.add_argument(
            "--teacher", default=str(PRETRAINED_TEACHER), help=f"teacher checkpoint (default: the committed {PRETRAINED_TEACHER})"
        )
        p.add_argument(
            "--dataset",
            default=None,
            help="motionkit dataset id (or unique prefix) or folder "
            "(default: the only dataset under $MOTIONKIT_DATASETS, $MOTIONKIT_HOME/datasets or processed/datasets)",
        )
        field_flag("--clips", "styles to use from the dataset", default="slow,medium,fast,back")
        p.add_argument(
            "--preset",
            default="recommended",
            choices=("recommended", "paper"),
            help="recommended: the defaults (warm start, style posture, bounded style critic); paper: the paper's exact form",
        )
        field_flag("--w-teacher", "weight of the teacher discriminator's reward", type=float, default=None)
        field_flag("--w-dataset", "weight of the dataset (style) discriminator's reward", type=float, default=None)
        field_flag("--warmstart", "DAgger warm-start iterations before the RL objective", type=non_negative_int, default=None)
    return p


def flag_overrides(a: argparse.Namespace, table: dict[str, str]) -> dict:
    """The nested config fields the given flags set (those left at None are not given)."""
    out: dict = {}
    for dest, path in table.items():
        v = getattr(a, dest, None)
        if v is None:
            continue
        if dest == "clips":
            v = tuple(c for c in str(v).split(",") if c)
        *parents, leaf = path.split(".")
        node = out
        for k in parents:
            node = node.setdefault(k, {})
        node[leaf] = v
    return out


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
    from motionkit.config_io import apply_overrides, replace_from_dict

    device = distributed.init_from_env(a.device)  # torchrun: one process per GPU (or CPU share), gradients averaged
    seed = a.seed + 1000 * distributed.rank()  # each replica its own envs
    if kind == "teacher":
        from gad.rl.teacher import TeacherConfig, train_teacher

        tcfg = TeacherConfig()
        tcfg = replace_from_dict(
            tcfg, {"run": {"device": device, "seed": seed, "log_dir": "runs/teacher"}, "env": {"seed": seed}}
        )
        tcfg = apply_overrides(replace_from_dict(tcfg, flag_overrides(a, FLAG_FIELDS), "flags"), a.set)
        _refuse_used_dir(tcfg.run.log_dir, a.resume)
        train_teacher(tcfg, resume=a.resume)
        return
    from gad.distill.methods import SPECS
    from gad.distill.student import StudentConfig, train_student

    cfg = StudentConfig().paper() if a.preset == "paper" else StudentConfig()
    cfg = replace_from_dict(cfg, {"run": {"device": device, "seed": seed, "log_dir": f"runs/{a.method}"}, "env": {"seed": seed}})
    cfg = replace_from_dict(cfg, flag_overrides(a, {**FLAG_FIELDS, **STUDENT_FLAG_FIELDS}), "flags")
    cfg = apply_overrides(cfg, a.set)
    _refuse_used_dir(cfg.run.log_dir, a.resume)
    dataset = a.dataset if a.dataset is not None or not SPECS[cfg.method].mocap else default_dataset()
    train_student(cfg, teacher=a.teacher, dataset=dataset, resume=a.resume)


def _refuse_used_dir(log_dir: str, resume: str | None) -> None:
    if resume is None and (Path(log_dir) / "last.pt").is_file():
        raise GadError(
            f"{log_dir} already holds a run (last.pt): --resume {Path(log_dir) / 'last.pt'} continues it, "
            "--log-dir DIR starts a new one"
        )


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
