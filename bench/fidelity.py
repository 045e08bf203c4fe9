"""Retarget fidelity and speed on every shared locomotion take: ours and, where a CSV exists, Unitree's.

    python bench/fidelity.py [--takes walk1_subject1_walk,walk3_subject4_walk,walk4_subject1,run2_subject4_run]
    python bench/fidelity.py --commit 77f62cb     # the same takes with an earlier commit's retarget, same run
    python bench/fidelity.py --commit 77f62cb --repeat 3   # each side timed 3 times, the fastest kept (a shared machine)
    python bench/fidelity.py --commit HEAD --set contact.hold_frames=4   # a config change against the default
    python bench/fidelity.py --takes bandai/dataset-2_walk_normal_001,cmu/02_01   # other sources (DIR/NAME)

One process, one core (set ``OMP_NUM_THREADS=1`` so numpy's BLAS stays on it too). Per take: frames/s end to
end (BVH -> H1 motion), by wall time and by the process's CPU time (with ``--repeat``, the fastest of each,
possibly from different runs), and the evaluator's metrics
(``motionkit evaluate``): foot slide in geometry contact, skimming, swing clearance against the scaled
human's, keypoint errors (all, arms), trunk pitch error, limit violations, penetration, jerk. With
``--commit`` the retarget of that commit (a temporary git worktree) runs in a subprocess on the same takes
and is scored by this checkout's evaluator, so speed and quality of two versions compare in one run.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import shared_data

from motionkit.config_io import apply_overrides
from motionkit.data.formats import read_motion, read_unitree_csv, write_motion
from motionkit.retarget import preset_for, retarget
from motionkit.retarget.quality import evaluate
from motionkit.robot.h1 import load_h1
from motionkit.source.ingest import load_bvh

TAKES = ("walk1_subject1_walk", "walk3_subject4_walk", "walk4_subject1", "run2_subject4_run")
METRICS = (
    ("slide_geom_mps", "slide m/s"),
    ("skim_frac", "skim"),
    ("clearance_p90_m", "clear m"),
    ("clearance_ratio", "clear/human"),
    ("keypoint_err_all_m", "kp all m"),
    ("keypoint_err_arms_m", "kp arms m"),
    ("trunk_pitch_err_deg", "pitch deg"),
    ("limit_violations", "limits"),
    ("penetration_max_m", "pen m"),
    ("jerk_p95", "jerk p95"),
)
ROOT = Path(__file__).resolve().parents[1]

WARMUP_FRAMES = 30
"""Each timed retarget follows a retarget of the take's first frames in the same process (imports, model and
caches loaded), so the first take and a fresh subprocess time the same work as the others."""

_RETARGET_AT = """
import sys, time
WARMUP_FRAMES = {warmup}
sys.path.insert(0, {tree!r})
try:
    from motionkit.source.ingest import load_bvh
    from motionkit.data.formats import write_motion
    from motionkit.retarget import preset_for, retarget
    from motionkit.robot.h1 import load_h1
except ImportError:  # the flat layout of earlier commits
    from motionkit.ingest import load_bvh
    from motionkit.formats import write_motion
    from motionkit.retarget import preset_for, retarget
    from motionkit.robot import load_h1
h1 = load_h1()
head = load_bvh({src!r})
retarget(head.slice(0, WARMUP_FRAMES), None, h1)  # imports, model, caches; that commit's preset for the take
best = (float("inf"), float("inf"))
for _ in range({repeat}):
    t, c = time.perf_counter(), time.process_time()
    m = retarget(load_bvh({src!r}), None, h1)
    best = min(best[0], time.perf_counter() - t), min(best[1], time.process_time() - c)
write_motion(m, {out!r})
print(*best)
"""


def _ours(src: Path, out: Path, overrides: list[str], repeat: int) -> tuple[float, float]:
    """Retarget ``src`` to ``out`` with this checkout; the fastest of ``repeat`` runs, (wall, CPU) seconds."""
    h1 = load_h1()
    head = load_bvh(src)
    cfg = apply_overrides(preset_for(head.mapping.name if head.mapping else None, head.fps), overrides)
    retarget(head.slice(0, WARMUP_FRAMES), cfg, h1)  # imports, model, caches
    best = (float("inf"), float("inf"))
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        m = retarget(load_bvh(src), cfg, h1)
        best = min(best[0], time.perf_counter() - t), min(best[1], time.process_time() - c)
    write_motion(m, out)
    return best


def _at_commit(tree: Path, src: Path, out: Path, repeat: int) -> tuple[float, float]:
    """Retarget ``src`` to ``out`` with the commit checked out at ``tree``, in a subprocess; the fastest of
    ``repeat`` runs, (wall, CPU) seconds."""
    code = _RETARGET_AT.format(warmup=WARMUP_FRAMES, tree=str(tree), src=str(src), out=str(out), repeat=repeat)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=tree)
    wall, cpu = r.stdout.strip().splitlines()[-1].split()
    return float(wall), float(cpu)


def _row(name: str, q: dict, fps: tuple[float, float] | None) -> str:
    speed = f"{fps[0]:9.0f} {fps[1]:9.0f}" if fps else f"{'':9s} {'':9s}"
    return f"  {name:10s} {speed} " + " ".join(f"{q.get(k, float('nan')):>11.4f}" for k, _ in METRICS)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--takes", default=",".join(TAKES))
    p.add_argument("--commit", default=None, help="also retarget with this commit (git worktree), same takes, same run")
    p.add_argument("--json", default=None, help="write every take's metrics here")
    p.add_argument("--set", action="append", default=[], help="KEY=VALUE override of this checkout's config (repeatable)")
    p.add_argument("--repeat", type=int, default=1, help="time each retarget this many times and keep the fastest (>= 1)")
    a = p.parse_args()
    if a.repeat < 1:
        p.error("--repeat must be at least 1")
    data = shared_data()
    results: dict = {}
    with tempfile.TemporaryDirectory() as d:
        tree = None
        if a.commit:
            tree = Path(d) / "tree"
            subprocess.run(
                ["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree), a.commit], check=True, capture_output=True
            )
        try:
            print(f"  {'':10s} {'frames/s':>9s} {'CPU fr/s':>9s} " + " ".join(f"{label:>11s}" for _, label in METRICS))
            for take in a.takes.split(","):
                src = data / (take if "/" in take else f"lafan1/{take}")
                src = src.with_suffix(".bvh")
                print(take)
                rows: dict[str, tuple[dict[str, float], tuple[float, float] | None]] = {}
                out = Path(d) / f"{take}.npz"
                dt = _ours(src, out, a.set, a.repeat)
                ours = read_motion(out)
                rows["ours"] = (evaluate(ours, load_bvh(src)), (ours.num_frames / dt[0], ours.num_frames / dt[1]))
                if tree is not None:
                    old = Path(d) / f"{take}_old.npz"
                    dt_old = _at_commit(tree, src, old, a.repeat)
                    m_old = read_motion(old)
                    rows[a.commit[:10]] = (
                        evaluate(m_old, load_bvh(src)),
                        (m_old.num_frames / dt_old[0], m_old.num_frames / dt_old[1]),
                    )
                csv = data / "unitree_h1_csv" / f"{Path(take).name}.csv"
                if csv.is_file():
                    start = ours.meta["source_start_frame"]
                    theirs = read_unitree_csv(csv).slice(start, start + ours.num_frames)
                    rows["unitree"] = (evaluate(theirs, load_bvh(src), source_start=start), None)
                for name, (q, fps) in rows.items():
                    print(_row(name, q, fps))
                results[take] = {
                    name: {"metrics": q, "frames_per_s": fps[0] if fps else None, "cpu_frames_per_s": fps[1] if fps else None}
                    for name, (q, fps) in rows.items()
                }
        finally:
            if tree is not None:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], capture_output=True)
    if a.json:
        Path(a.json).write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
