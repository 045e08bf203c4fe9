"""End-to-end demo: synthetic (or real LaFAN1) mocap -> H1 -> style dataset -> tiny GAD run -> views.

    python -m motionkit.demo [--out processed/demo] [--lafan1 DIR] [--iterations 8]

Everything it needs it makes itself (a synthetic LaFAN1-style walker at several
speeds, forward and backward); with ``--lafan1`` (or $MOTIONKIT_SHARED_DATA) it
also runs on real LaFAN1 takes. It prints where each output went and a short
quality and timing summary.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

SPEEDS = {"slow": 0.6, "medium": 1.5, "fast": 3.0, "back": -0.7}
REAL_TAKES = ("walk3_subject4_walk", "walk1_subject1_walk", "run2_subject4_run")


def _step(title: str, t0: float) -> float:
    t = time.perf_counter()
    print(f"  [{t - t0:6.1f} s] {title}", flush=True)
    return t


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m motionkit.demo", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--out", default="processed/demo")
    p.add_argument("--lafan1", default=None, help="folder with real LaFAN1 BVH (default: $MOTIONKIT_SHARED_DATA/lafan1 if set)")
    p.add_argument("--iterations", type=int, default=8, help="teacher and student iterations of the tiny GAD run")
    p.add_argument("--envs", type=int, default=32)
    p.add_argument("--seconds", type=float, default=8.0, help="length of each synthetic clip")
    a = p.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    import numpy as np

    from gad.env import EnvConfig
    from gad.evaluate import HEADER, evaluate_policy
    from gad.runner import RunConfig
    from gad.student import StudentConfig, load_student, train_student
    from gad.teacher import TeacherConfig, load_teacher, train_teacher
    from motionkit.dataset import build_dataset, input_entry
    from motionkit.formats import write_motion
    from motionkit.retarget import retarget
    from motionkit.retarget.quality import evaluate
    from motionkit.robot_motion import RobotMotion
    from motionkit.segment import SegmentConfig
    from motionkit.skeleton import human_height, load_bvh
    from motionkit.synthetic import GaitConfig, write_gait_bvh

    out = Path(a.out)
    t_start = t0 = time.perf_counter()
    print(f"motionkit demo -> {out}")
    bvh_dir, rt_dir = out / "bvh", out / "retargeted"
    sources: dict[str, Path] = {}
    for name, v in SPEEDS.items():
        sources[f"synthetic_{name}"] = write_gait_bvh(
            bvh_dir / f"synthetic_{name}.bvh", GaitConfig(speed=v, duration=a.seconds, seed=len(name))
        )
    lafan = (
        Path(a.lafan1)
        if a.lafan1
        else (Path(os.environ["MOTIONKIT_SHARED_DATA"]) / "lafan1" if os.environ.get("MOTIONKIT_SHARED_DATA") else None)
    )
    if lafan is not None and lafan.is_dir():
        for take in REAL_TAKES:
            if (lafan / f"{take}.bvh").is_file():
                sources[take] = lafan / f"{take}.bvh"
    t0 = _step(f"1. sources: {len(sources)} BVH ({', '.join(sources)})", t0)

    motions, robot, quality = {}, {}, {}
    frames = 0
    t_rt = 0.0
    for name, path in sources.items():
        m = load_bvh(path)
        motions[name] = m
        t = time.perf_counter()
        r = retarget(m)
        t_rt += time.perf_counter() - t
        frames += r.num_frames
        robot[name] = write_motion(r, rt_dir / f"{name}.npz")
        quality[name] = evaluate(r, m)
    write_motion(retarget(motions["synthetic_medium"]), rt_dir / "synthetic_medium.csv", "unitree-csv")
    t0 = _step(f"2. ingest + retarget (mink): {frames} frames at {frames / t_rt:.0f} frames/s -> {rt_dir}", t0)
    print(
        f"     {'clip':24s} {'height':>6s} {'viol':>5s} {'pen cm':>7s} {'slide m/s':>9s} {'float %':>7s} {'jerk p95':>9s} {'kp err m':>8s}"
    )
    for name, q in quality.items():
        print(
            f"     {name:24s} {human_height(motions[name]):6.2f} {int(q['limit_violations']):5d} {q['penetration_max_m'] * 100:7.2f} "
            f"{q['foot_slide_mps']:9.3f} {q['floating_frac_gt_2cm'] * 100:7.1f} {q['jerk_p95']:9.0f} {q['keypoint_err_all_m']:8.3f}"
        )

    ds = build_dataset([input_entry(p) for p in robot.values()], SegmentConfig(min_duration_s=1.5), root=out / "datasets")
    t0 = _step(f"3. segment + AMP features: dataset {ds.dataset_id} -> {ds.path}", t0)
    for line in ds.summary_text.splitlines():
        print("     " + line)
    styles = tuple(s for s, v in ds.manifest["styles"].items() if v["clips"])

    runs = out / "runs"
    env = EnvConfig(num_envs=a.envs)
    run = RunConfig(
        iterations=a.iterations, steps_per_env=24, log_dir=str(runs / "teacher"), save_every=max(1, a.iterations), stage2_iter=-1
    )
    train_teacher(TeacherConfig(env=env, run=run))
    t0 = _step(f"4. tiny teacher ({a.iterations} PPO iterations x {a.envs} envs) -> {runs / 'teacher'}", t0)
    scfg = StudentConfig(
        method="gad",
        env=env,
        clips=styles,
        teacher_buffer_steps=100,
        run=RunConfig(
            iterations=a.iterations, steps_per_env=24, log_dir=str(runs / "gad"), save_every=max(1, a.iterations), stage2_iter=-1
        ),
    )
    train_student(scfg, teacher=str(runs / "teacher" / "last.pt"), dataset=str(ds.path))
    t0 = _step(f"5. tiny GAD student (two discriminators, styles {','.join(styles)}) -> {runs / 'gad'}", t0)

    teacher = load_teacher(str(runs / "teacher" / "last.pt"))
    student, _ = load_student(str(runs / "gad" / "last.pt"))
    rt, _ = evaluate_policy(teacher, "privileged", episodes=8, max_steps=250)
    rs, rec = evaluate_policy(student, "student", episodes=8, max_steps=250, record_env=0)
    t0 = _step("6. evaluation (8 episodes, 250 steps; tiny budgets, so expect falls)", t0)
    print("     " + HEADER)
    print("     " + rt.row("Teacher"))
    print("     " + rs.row("GAD student"))

    from motionkit import render, viz
    from motionkit.io_utils import atomic_write_bytes, npz_bytes

    assert rec is not None
    q = rec["qpos"]
    rollout = RobotMotion(50.0, q[:, :3], q[:, 3:7], q[:, 7:], contacts=rec["contacts"])
    roll_path = out / "rollout_gad.npz"
    atomic_write_bytes(
        roll_path,
        npz_bytes(
            {
                "fps": np.array(50.0),
                "root_pos_w": q[:, :3],
                "root_quat_w": q[:, 3:7],
                "joint_pos": q[:, 7:],
                "joint_names": np.array(rollout.joint_names),
                "command": rec["command"],
                "contacts": rec["contacts"],
            }
        ),
    )
    name = "synthetic_medium"
    from motionkit.formats import read_motion

    ret = read_motion(robot[name])
    start = int(ret.meta["source_start_frame"])
    res = viz.record(
        out / "view.rrd",
        source=motions[name].slice(start, start + ret.num_frames),
        retargeted=ret,
        rollout=rollout,
        rollout_command=rec["command"],
    )
    pngs = []
    for label, motion in (("retargeted", ret), ("policy", rollout)):
        try:
            atomic_write_bytes(out / f"{label}.png", render.png_bytes(render.filmstrip(motion, 6)))
            pngs.append(str(out / f"{label}.png"))
        except Exception as exc:  # offscreen GL missing on this machine
            print(f"     (PNG render skipped: {exc})")
    t0 = _step(
        f"7. views: {out / 'view.rrd'} ({res['frames']} frames in {res['seconds']:.2f} s); PNG: {', '.join(pngs) or 'none'}", t0
    )
    print(f"done in {time.perf_counter() - t_start:.0f} s. Open the side-by-side view with: motionkit view {out / 'view.rrd'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
