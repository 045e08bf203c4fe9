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
import os
import time
from pathlib import Path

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


def teacher_and_student(ds, out: Path, minutes: float, envs: int) -> tuple[Path, Path]:
    """The shipped teacher (or a tiny one if missing) and a short GAD student from it on the synthetic styles."""
    from dataclasses import replace

    from gad.distill.student import StudentConfig, train_student
    from gad.distill.teacher_data import TeacherDataConfig
    from gad.rl.runner import RunConfig

    runs = out / "runs"
    teacher = TEACHER
    if not teacher.is_file():
        from gad.rl.teacher import smoke_config, train_teacher

        print(f"     ({TEACHER} missing: training a tiny teacher instead; it will not walk)")
        train_teacher(smoke_config(str(runs / "teacher"), envs=envs, iterations=4))
        teacher = runs / "teacher" / "last.pt"
    base = StudentConfig()
    styles = tuple(ds.styles)
    scfg = StudentConfig(
        method="gad",
        env=replace(base.env, num_envs=envs),
        clips=styles,
        teacher_data=TeacherDataConfig(num_envs=16, steps_per_iter=24, prefill_steps=50),
        run=RunConfig(
            iterations=10**6,
            time_limit_s=60 * minutes,
            steps_per_env=24,
            log_dir=str(runs / "gad"),
            save_every=20,
            stage2="never",
        ),
        warmstart_iters=80,  # a DAgger warm start (most of the default minute), then GAD
        warmstart_fade=20,
    )
    train_student(scfg, teacher=str(teacher), dataset=str(ds.path))
    return teacher, runs / "gad" / "last.pt"


def style_notes(teacher: Path, student: Path, loaded) -> dict[tuple[str, str], str]:
    """(policy name, style) -> the style metric of that policy at that style's command, as markdown (1 seed,
    3 envs, 150 steps per style: a quick reading; ``gad.style_gap`` runs the full one)."""
    from gad.metrics.style_report import report_rows, style_reports

    pols = {"teacher": str(teacher), "gad": str(student)}
    reports, _, _ = style_reports(pols, str(loaded.path), tuple(loaded.styles), (12345,), 3, 150, 50)
    notes = {}
    print(f"     style metric   {'style':7s} {'FD':>7s} {'posture':>8s} {'movement':>9s} {'G':>6s}  nearest")
    for r in report_rows(reports, "teacher"):
        print(
            f"     {r['policy']:14s} {r['style']:7s} {r['fd']:7.1f} {r['fd_mean']:8.1f} {r['fd_cov']:9.1f} {r['g']:+6.2f}  {r['nearest']}"
        )
        notes[(r["policy"], r["style"])] = (
            f"**{r['policy']} at the {r['style']} command ({r['command_vx']:+.2f} m/s)**\n\n"
            f"style metric against the {r['style']} clips: FD {r['fd']:.1f} (posture {r['fd_mean']:.1f}, movement "
            f"{r['fd_cov']:.1f}), gap closed against the teacher G {r['g']:+.2f}, nearest style {r['nearest']}"
        )
    return notes


def source_of(loaded, sources: dict[str, Path]):
    """A clip's manifest entry -> the human take's frames it was cut from (the retarget records its first frame)."""
    from motionkit.data.formats import read_motion
    from motionkit.source.ingest import load_bvh

    def get(entry: dict):
        name = entry["source"].removesuffix(".npz")
        if name not in sources:
            return None
        first = int(read_motion(loaded.path.parent.parent / "retargeted" / entry["source"]).meta.get("source_start_frame", 0))
        return load_bvh(sources[name]).slice(first + entry["start"], first + entry["end"])

    return get


def evaluate_and_show(teacher: Path, student: Path, loaded, out: Path, sources: dict[str, Path]) -> list:
    from gad.metrics.evaluation import HEADER, evaluate_policy
    from gad.policy import load_policy
    from gad.views.showcase import style_showcase

    t, s = load_policy(str(teacher)), load_policy(str(student))
    print("     " + HEADER)
    for name, pol in (("Teacher", t), ("GAD student", s)):
        r, _ = evaluate_policy(pol, episodes=8, max_steps=500)
        print("     " + r.row(name))
    notes = style_notes(teacher, student, loaded)
    shows = []
    teacher_styles = [x for x in loaded.styles if x == "medium"] or list(loaded.styles)[:1]  # the teacher once: docs show it
    for pol, styles in ((t, teacher_styles), (s, list(loaded.styles))):
        for style in styles:
            note = notes.get(("teacher" if pol.kind == "teacher" else "gad", style))
            try:
                shows.append(style_showcase(pol, loaded, style, out / "showcase", 300, source_of(loaded, sources), note))
            except Exception as exc:  # noqa: BLE001 - offscreen GL missing: the .rrd still gets written by viz
                print(f"     (showcase {pol.name}/{style} skipped: {type(exc).__name__}: {exc})")
    for sh in shows:
        print(
            f"     {sh.png.stem:22s} command vx {sh.command_vx:+.2f}  walked {sh.mean_vx:.2f} m/s  for {sh.survival:.0f} steps  {sh.rrd}"
        )
    return shows


def limp_figure(out: Path) -> None:
    """The paper's limping figure on synthetic data: the committed limp student (a walking teacher plus limping
    clips) beside its clip, its asymmetry and style metric against the teacher's."""
    from gad.distill.limp import make_dataset, measure
    from gad.metrics.style_report import report_rows, style_reports
    from gad.policy import load_policy
    from gad.views.showcase import style_showcase
    from motionkit.data.dataset import load_dataset

    if not LIMP_STUDENT.is_file():
        print(f"     ({LIMP_STUDENT} missing: `python -m gad.limp train` makes it)")
        return
    ds_path = make_dataset(out / "limp")
    r = measure(str(LIMP_STUDENT), str(ds_path), str(TEACHER))
    print(f"     at vx {r.command_vx:+.2f} m/s      stance ratio L/R   knee range ratio L/R")
    for name, x in (("limp clips", r.clips), ("teacher", r.teacher), ("limp student", r.student)):
        print(f"     {name:14s} {x.stance_ratio:18.2f} {x.knee_range_ratio:21.2f}")
    print(f"     moved toward the clips {r.moved('stance_ratio'):12.2f} {r.moved('knee_range_ratio'):21.2f}")
    reports, _, _ = style_reports(
        {"teacher": str(TEACHER), "limp student": str(LIMP_STUDENT)}, str(ds_path), ("slow",), (12345,), 2, 150, 50
    )
    for row in report_rows(reports, "teacher"):
        print(
            f"     style metric {row['policy']:14s} FD {row['fd']:7.2f} (mean {row['fd_mean']:6.2f}, cov {row['fd_cov']:6.2f})  G {row['g']:+.2f}"
        )
    sh = style_showcase(load_policy(str(LIMP_STUDENT)), load_dataset(ds_path), "slow", out / "limp" / "showcase", steps=300)
    print(f"     {sh.png.stem:22s} command vx {sh.command_vx:+.2f}  walked {sh.mean_vx:.2f} m/s  {sh.rrd}  {sh.png}")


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
    teacher, student = teacher_and_student(loaded, out, a.student_minutes, a.envs)
    t0 = _step(f"4. teacher {teacher} and a {a.student_minutes:g}-minute GAD student from it -> {student}", t0)
    evaluate_and_show(teacher, student, loaded, out, sources)
    t0 = _step(f"5. evaluation and views (Rerun + PNG): {out / 'showcase'}", t0)
    limp_figure(out)
    t0 = _step(f"6. the limp student ({LIMP_STUDENT.name}) beside its synthetic clip", t0)
    print(f"done in {time.perf_counter() - t_start:.0f} s. Open a view with: motionkit view {out / 'showcase'}/<name>.rrd")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
