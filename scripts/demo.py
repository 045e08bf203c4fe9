"""End-to-end demo (README command 1): synthetic (or real LaFAN1) mocap -> H1 -> style dataset ->
the pretrained teacher and a short GAD run from it -> views.

    python scripts/demo.py [--out processed/demo] [--lafan1 DIR] [--student-minutes 1.0]

Everything it needs it makes itself (a synthetic LaFAN1-style walker at four speeds, forward and
backward) or ships (``checkpoints/teacher_h1.pt``, a teacher trained by this project's own command on
no mocap); with ``--lafan1`` (or $MOTIONKIT_SHARED_DATA) it also runs on real LaFAN1 takes. It prints
where each output went, the retarget quality, the style table, the evaluation table, and writes a
Rerun recording and PNG filmstrips of the policies walking at each style's command beside the clip.
"""

from __future__ import annotations

import argparse
import contextlib
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

SPEEDS = {"slow": 0.6, "medium": 1.5, "fast": 3.0, "back": -0.7}
REAL_TAKES = ("walk3_subject4_walk", "walk1_subject1_walk", "run2_subject4_run")
ROOT = Path(__file__).resolve().parents[1]
TEACHER = ROOT / "checkpoints" / "teacher_h1.pt"
LIMP_STUDENT = ROOT / "checkpoints" / "limp_student.pt"


def _step(title: str, t0: float) -> float:
    t = time.perf_counter()
    print(f"  {title}  (took {t - t0:.1f} s)", flush=True)
    return t


def make_sources(out: Path, seconds: float, lafan1: str | None) -> dict[str, Path]:
    from motionkit.source.synthetic import GaitConfig, write_gait_bvh

    sources = {
        f"synthetic_{name}": write_gait_bvh(
            out / "bvh" / f"synthetic_{name}.bvh", GaitConfig(speed=v, duration=seconds, seed=len(name))
        )
        for name, v in SPEEDS.items()
    }
    shared = os.environ.get("MOTIONKIT_SHARED_DATA")
    lafan = Path(lafan1) if lafan1 else (Path(shared) / "lafan1" if shared else None)
    if lafan is not None and lafan.is_dir():
        sources.update({t: lafan / f"{t}.bvh" for t in REAL_TAKES if (lafan / f"{t}.bvh").is_file()})
    return sources


def retarget_all(sources: dict[str, Path], rt_dir: Path) -> tuple[dict, dict[str, Path]]:
    """Retarget and evaluate every source; prints the quality table."""
    from motionkit.data.formats import write_motion
    from motionkit.retarget import retarget
    from motionkit.retarget.quality import evaluate
    from motionkit.source.ingest import load_bvh
    from motionkit.source.measure import human_height

    motions, robot, rows = {}, {}, []
    t_rt, frames = 0.0, 0
    for name, path in sources.items():
        m = load_bvh(path)
        t = time.perf_counter()
        r = retarget(m)
        t_rt += time.perf_counter() - t
        frames += r.num_frames
        motions[name], robot[name] = m, write_motion(r, rt_dir / f"{name}.npz")
        rows.append((name, human_height(m), evaluate(r, m)))
    print(f"     ingest + retarget (mink): {frames} frames at {frames / t_rt:.0f} frames/s -> {rt_dir}")
    print(
        f"     {'clip':24s} {'height':>6s} {'viol':>5s} {'pen cm':>6s} {'clear cm':>8s} {'skim %':>6s} {'trunk deg':>9s} {'kp err m':>8s}"
    )
    for name, h, q in rows:
        print(
            f"     {name:24s} {h:6.2f} {int(q['limit_violations']):5d} {q['penetration_max_m'] * 100:6.2f} {q['clearance_p90_m'] * 100:8.1f} "
            f"{q['skim_frac'] * 100:6.1f} {q['trunk_pitch_err_deg']:9.1f} {q['keypoint_err_all_m']:8.3f}"
        )
    return motions, robot


def build(robot: dict[str, Path], out: Path):
    from motionkit.data.dataset import build_dataset, input_entry, load_dataset
    from motionkit.data.formats import read_motion
    from motionkit.data.segment import SegmentConfig
    from motionkit.views import plots

    cfg = SegmentConfig(min_duration_s=1.5)
    ds = build_dataset([input_entry(p) for p in robot.values()], cfg, root=out / "datasets")
    for line in ds.summary_text.splitlines():
        print("     " + line)
    plots.velocity_profile_plot(
        read_motion(robot["synthetic_medium"]), cfg, out / "profile_synthetic_medium.png", "synthetic_medium"
    )
    loaded = load_dataset(ds.path)
    plots.amp_feature_plot(loaded.amp, loaded.styles, out / "amp_features.png")
    return ds, loaded


def pick_teacher(out: Path, envs: int) -> Path:
    """The shipped teacher, or a tiny one trained here if it is missing (it will not walk)."""
    if TEACHER.is_file():
        return TEACHER
    from gad.rl.teacher import smoke_config, train_teacher

    print(f"     ({TEACHER} missing: training a tiny teacher instead; it will not walk)")
    train_teacher(smoke_config(str(out / "runs" / "teacher"), envs=envs, iterations=4))
    return out / "runs" / "teacher" / "last.pt"


def train_demo_student(teacher: Path, ds, out: Path, minutes: float, envs: int) -> Path:
    """A short GAD student from ``teacher`` on the synthetic styles."""
    from dataclasses import replace

    from gad.distill.student import StudentConfig, train_student
    from gad.distill.teacher_data import TeacherDataConfig
    from gad.rl.run_config import RunConfig

    base = StudentConfig()
    scfg = StudentConfig(
        method="gad",
        env=replace(base.env, num_envs=envs),
        clips=tuple(ds.styles),
        teacher_data=TeacherDataConfig(num_envs=16, steps_per_iter=24, prefill_steps=50),
        run=RunConfig(
            iterations=10**6,
            time_limit_s=60 * minutes,
            steps_per_env=24,
            log_dir=str(out / "runs" / "gad"),
            save_every=20,
            stage2="never",
        ),
        warmstart_iters=80,  # a DAgger warm start (most of the default minute), then GAD
        warmstart_fade=20,
    )
    train_student(scfg, teacher=str(teacher), dataset=str(ds.path))
    return out / "runs" / "gad" / "last.pt"


@dataclass
class Views:
    """What the demo shows of one policy: its evaluation row, its style report and its showcases."""

    eval_row: str
    report: Any  # gad.metrics.style_report.StyleReport (imported by the functions that run gad)
    notes: dict[str, str]  # style -> the style metric as markdown
    shows: list[Any]  # gad.views.showcase.Showcase records
    skipped: list[str]  # one line per showcase that could not be rendered


def source_of(ds_path: Path, sources: dict[str, Path]):
    """A clip's manifest entry -> the human take's frames it was cut from (the retarget records its first frame)."""
    from motionkit.data.formats import read_motion
    from motionkit.source.ingest import load_bvh

    def get(entry: dict):
        name = entry["source"].removesuffix(".npz")
        if name not in sources:
            return None
        first = int(read_motion(ds_path.parent.parent / "retargeted" / entry["source"]).meta.get("source_start_frame", 0))
        return load_bvh(sources[name]).slice(first + entry["start"], first + entry["end"])

    return get


def policy_readings(key: str, path: Path, ds_path: Path, baseline=None) -> Views:
    """Evaluate one policy (8 episodes) and its style metric at each style's command (1 seed, 3 envs, 150 steps: a
    quick reading; ``gad.style_gap`` runs the full one; G against ``baseline``'s report). Prints nothing: it may
    run beside the student's training."""
    import torch

    from gad.metrics.evaluation import evaluate_policy
    from gad.metrics.style_report import report_rows, style_reports
    from gad.policy import load_policy
    from motionkit.data.dataset import load_dataset

    torch.set_num_threads(1)
    with open(os.devnull, "w") as quiet, contextlib.redirect_stdout(quiet), contextlib.redirect_stderr(quiet):
        r, _ = evaluate_policy(load_policy(str(path)), episodes=8, max_steps=500)
        styles = tuple(load_dataset(ds_path).styles)
        reports = style_reports({key: str(path)}, str(ds_path), styles, (12345,), 3, 150, 50).reports
    rows = report_rows([baseline or reports[0], reports[0]] if key != "teacher" else reports, "teacher")
    notes = {r_["style"]: style_note(r_) for r_ in rows if r_["policy"] == key}
    return Views(r.row("Teacher" if key == "teacher" else "GAD student"), reports[0], notes, [], [])


def showcases(
    path: Path, ds_path: Path, out: Path, sources: dict[str, Path], styles: list[str], notes: dict
) -> tuple[list, list]:
    """(showcases, skip messages): the policy at each of ``styles`` beside its clip and source take (Rerun + PNG)."""
    import torch

    from gad.policy import load_policy
    from gad.views.showcase import style_showcase
    from motionkit.data.dataset import load_dataset

    torch.set_num_threads(1)
    pol, loaded = load_policy(str(path)), load_dataset(ds_path)
    shows, skipped = [], []
    with open(os.devnull, "w") as quiet, contextlib.redirect_stdout(quiet), contextlib.redirect_stderr(quiet):
        for style in styles:
            try:
                shows.append(style_showcase(pol, loaded, style, out / "showcase", 300, source_of(ds_path, sources), notes[style]))
            except Exception as exc:  # noqa: BLE001 - offscreen GL missing: the .rrd still gets written by viz
                skipped.append(f"(showcase {pol.name}/{style} skipped: {type(exc).__name__}: {exc})")
    return shows, skipped


def policy_views(key: str, path: Path, ds_path: Path, out: Path, sources: dict[str, Path], shown: list[str]) -> Views:
    """:func:`policy_readings` and :func:`showcases` of one policy, in one process."""
    v = policy_readings(key, path, ds_path)
    v.shows, v.skipped = showcases(path, ds_path, out, sources, shown, v.notes)
    return v


def style_note(r: dict) -> str:
    """The style metric of one policy at one style's command, as markdown for the recording's text panel."""
    return (
        f"**{r['policy']} at the {r['style']} command ({r['command_vx']:+.2f} m/s)**\n\n"
        f"style metric against the {r['style']} clips: FD {r['fd']:.1f} (posture {r['fd_mean']:.1f}, movement "
        f"{r['fd_cov']:.1f}), gap closed against the teacher G {r['g']:+.2f}, nearest style {r['nearest']}"
    )


def print_views(teacher: Views, student: Views) -> None:
    from gad.metrics.evaluation import HEADER
    from gad.metrics.style_report import report_rows

    print("     " + HEADER)
    print("     " + teacher.eval_row)
    print("     " + student.eval_row)
    print(f"     style metric   {'style':7s} {'FD':>7s} {'posture':>8s} {'movement':>9s} {'G':>6s}  nearest")
    for r in report_rows([teacher.report, student.report], "teacher"):
        print(
            f"     {r['policy']:14s} {r['style']:7s} {r['fd']:7.1f} {r['fd_mean']:8.1f} {r['fd_cov']:9.1f} {r['g']:+6.2f}  {r['nearest']}"
        )
    for line in teacher.skipped + student.skipped:
        print("     " + line)
    for sh in teacher.shows + student.shows:
        print(
            f"     {sh.png.stem:22s} command vx {sh.command_vx:+.2f}  walked {sh.mean_vx:.2f} m/s  for {sh.survival:.0f} steps  {sh.rrd}"
        )


def limp_figure(out: Path) -> list[str]:
    """The paper's limping figure on synthetic data: the committed limp student (a walking teacher plus limping
    clips) beside its clip, its asymmetry and style metric against the teacher's. Returns the lines to print."""
    import torch

    from gad.distill.limp import make_dataset, measure
    from gad.metrics.style_report import report_rows, style_reports
    from gad.policy import load_policy
    from gad.views.showcase import style_showcase
    from motionkit.data.dataset import load_dataset

    if not LIMP_STUDENT.is_file():
        return [f"({LIMP_STUDENT} missing: `python -m gad.limp train` makes it)"]
    torch.set_num_threads(1)
    with open(os.devnull, "w") as quiet, contextlib.redirect_stdout(quiet), contextlib.redirect_stderr(quiet):
        ds_path = make_dataset(out / "limp")
        r = measure(str(LIMP_STUDENT), str(ds_path), str(TEACHER))
        reports = style_reports(
            {"teacher": str(TEACHER), "limp student": str(LIMP_STUDENT)}, str(ds_path), ("slow",), (12345,), 2, 150, 50
        ).reports
        sh = style_showcase(load_policy(str(LIMP_STUDENT)), load_dataset(ds_path), "slow", out / "limp" / "showcase", steps=300)
    lines = [f"at vx {r.command_vx:+.2f} m/s      stance ratio L/R   knee range ratio L/R"]
    for name, x in (("limp clips", r.clips), ("teacher", r.teacher), ("limp student", r.student)):
        lines.append(f"{name:14s} {x.stance_ratio:18.2f} {x.knee_range_ratio:21.2f}")
    lines.append(f"moved toward the clips {r.moved('stance_ratio'):12.2f} {r.moved('knee_range_ratio'):21.2f}")
    for row in report_rows(reports, "teacher"):
        lines.append(
            f"style metric {row['policy']:14s} FD {row['fd']:7.2f} (mean {row['fd_mean']:6.2f}, cov {row['fd_cov']:6.2f})  G {row['g']:+.2f}"
        )
    lines.append(f"{sh.png.stem:22s} command vx {sh.command_vx:+.2f}  walked {sh.mean_vx:.2f} m/s  {sh.rrd}  {sh.png}")
    return lines


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="scripts/demo.py", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="processed/demo")
    p.add_argument("--lafan1", default=None, help="folder with real LaFAN1 BVH (default: $MOTIONKIT_SHARED_DATA/lafan1 if set)")
    p.add_argument("--seconds", type=float, default=8.0, help="length of each synthetic clip")
    p.add_argument("--student-minutes", type=float, default=1.0, help="wall time of the GAD run from the pretrained teacher")
    p.add_argument("--envs", type=int, default=32)
    a = p.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    out = Path(a.out)
    t_start = t0 = time.perf_counter()
    print(f"motionkit demo -> {out}")
    sources = make_sources(out, a.seconds, a.lafan1)
    t0 = _step(f"1. sources: {len(sources)} BVH ({', '.join(sources)})", t0)
    motions, robot = retarget_all(sources, out / "retargeted")
    t0 = _step("2. ingest + retarget + quality", t0)
    ds, loaded = build({k: v for k, v in robot.items() if k.startswith("synthetic")}, out)
    t0 = _step(f"3. segment + AMP features: dataset {ds.dataset_id} -> {ds.path}; plots in {out}", t0)
    teacher = pick_teacher(out, a.envs)
    shown = [x for x in loaded.styles if x == "medium"] or list(loaded.styles)[:1]  # the teacher once: docs show it
    # the teacher's views and the limp figure do not need the student: the second core makes them while it trains
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        teacher_job = pool.submit(policy_views, "teacher", teacher, loaded.path, out, sources, shown)
        limp_job = pool.submit(limp_figure, out)
        student = train_demo_student(teacher, loaded, out, a.student_minutes, a.envs)
        t0 = _step(f"4. teacher {teacher} and a {a.student_minutes:g}-minute GAD student from it -> {student}", t0)
        student_views = policy_readings("gad", student, loaded.path, teacher_job.result().report)
        styles = list(loaded.styles)
        half = pool.submit(showcases, student, loaded.path, out, sources, styles[: len(styles) // 2], student_views.notes)
        here = showcases(student, loaded.path, out, sources, styles[len(styles) // 2 :], student_views.notes)
        student_views.shows, student_views.skipped = half.result()[0] + here[0], half.result()[1] + here[1]
        print_views(teacher_job.result(), student_views)
        t0 = _step(f"5. evaluation and views (Rerun + PNG): {out / 'showcase'}", t0)
        for line in limp_job.result():
            print("     " + line)
        print(f"  6. the limp student ({LIMP_STUDENT.name}) beside its synthetic clip  (made beside step 4's training)")
    print(f"done in {time.perf_counter() - t_start:.0f} s. Open a view with: motionkit view {out / 'showcase'}/<name>.rrd")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
