"""Batch retargeting: typed per-file failures across process boundaries, hash-keyed up-to-date checks,
argument validation, and the Ray executor's outputs identical to the process pool's."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import motionkit.retarget.batch as batch
from motionkit.errors import MotionkitError
from motionkit.retarget.batch import Job, RetargetOptions, job_key, parse_shard, plan_jobs, run_batch, run_job
from motionkit.source.synthetic import GaitConfig, write_gait_bvh


def _inputs(tmp_path: Path, n: int = 3, bad: bool = True) -> Path:
    d = tmp_path / "in"
    for k in range(n):
        write_gait_bvh(d / f"walk{k}.bvh", GaitConfig(speed=0.6 + 0.4 * k, duration=1.5))
    if bad:
        (d / "crash.bvh").write_text(
            "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.0333\n0 0 0 0 0 0\n"
        )
    return d


def test_every_failure_is_named_and_the_rest_finish_with_two_workers(tmp_path, capsys):
    from motionkit.cli import main

    src = _inputs(tmp_path)
    out = tmp_path / "out"
    assert main(["retarget", str(src), "--out", str(out), "--workers", "2"]) == 1
    cap = capsys.readouterr()
    assert "FAILED" in cap.err and "crash.bvh" in cap.err
    assert sorted(p.name for p in out.glob("*.npz")) == ["walk0.npz", "walk1.npz", "walk2.npz"]
    assert "3 file(s)" in cap.out and "1 failed" in cap.out


def test_up_to_date_is_keyed_on_input_and_options_not_times(tmp_path):
    src = _inputs(tmp_path, n=1, bad=False)
    out = tmp_path / "out"
    files = sorted(src.glob("*.bvh"))
    res, skipped = run_batch(files, out, RetargetOptions())
    assert skipped == 0 and all(r.ok for r in res)
    assert plan_jobs(files, out, RetargetOptions())[1] == 1  # same input, same options: up to date
    assert plan_jobs(files, out, RetargetOptions(scale=0.9))[1] == 0  # other options: stale
    assert plan_jobs(files, out, RetargetOptions(backend="placo"))[1] == 0
    os.utime(out / "walk0.npz", (0, 0))  # an old file time alone does not make it stale
    assert plan_jobs(files, out, RetargetOptions())[1] == 1
    files[0].write_text(files[0].read_text().replace("Frame Time: 0.033333", "Frame Time: 0.033334"))
    assert plan_jobs(files, out, RetargetOptions())[1] == 0  # changed input: stale


@pytest.mark.parametrize("shard", ["0/0", "abc", "1/2/3", "5/2", "1/-2", "-1/2"])
def test_bad_shards_are_one_line_errors(shard, tmp_path, capsys):
    from motionkit.cli import main

    src = _inputs(tmp_path, n=1, bad=False)
    assert main(["retarget", str(src), "--out", str(tmp_path / "o"), f"--shard={shard}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "shard" in err[0]
    assert not (tmp_path / "o").exists() or not list((tmp_path / "o").glob("*.npz"))


@pytest.mark.parametrize("workers", ["0", "-3"])
def test_bad_worker_counts_are_errors(workers, tmp_path, capsys):
    from motionkit.cli import main

    src = _inputs(tmp_path, n=1, bad=False)
    assert main(["retarget", str(src), "--out", str(tmp_path / "o"), "--workers", workers]) == 2
    assert "--workers" in capsys.readouterr().err


def test_parse_shard():
    assert parse_shard("1/4") == (1, 4) and parse_shard(None) is None
    with pytest.raises(MotionkitError):
        parse_shard("4/4")


def test_workers_end_with_their_parent(tmp_path):
    """Kill the parent of a --workers 2 run: its pool workers exit instead of writing on."""
    src = tmp_path / "in"
    for k in range(4):
        write_gait_bvh(src / f"long{k}.bvh", GaitConfig(duration=20.0))
    code = "import sys; from motionkit.cli import main; sys.exit(main(['retarget', sys.argv[1], '--out', sys.argv[2], '--workers', '2']))"
    p = subprocess.Popen([sys.executable, "-c", code, str(src), str(tmp_path / "out")], start_new_session=True)
    kids: list[int] = []
    for _ in range(200):
        time.sleep(0.05)
        kids = _children(p.pid)
        if len(kids) >= 2:
            break
    assert kids, "no worker processes started"
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    deadline = time.time() + 10
    while time.time() < deadline and any(_alive(k) for k in kids):
        time.sleep(0.1)
    assert not any(_alive(k) for k in kids)


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if int((d / "stat").read_text().split(")")[1].split()[1]) == pid:
                    out.append(int(d.name))
            except (OSError, IndexError, ValueError):
                pass
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_ray_executor_matches_the_process_pool(tmp_path):
    pytest.importorskip("ray")
    src = _inputs(tmp_path)
    files = sorted(src.glob("*.bvh"))
    a, _ = run_batch(files, tmp_path / "pool", RetargetOptions(), executor="process", workers=2)
    b, _ = run_batch(files, tmp_path / "ray", RetargetOptions(), executor="ray", workers=2)
    assert {Path(r.src).name for r in a if not r.ok} == {Path(r.src).name for r in b if not r.ok} == {"crash.bvh"}
    for f in sorted((tmp_path / "pool").glob("*.npz")):
        assert (tmp_path / "ray" / f.name).read_bytes() == f.read_bytes()
    assert len(list((tmp_path / "ray").glob("*.npz"))) == 3
    # dataset build reads its inputs on the same executors: same failure report, byte-identical dataset
    from motionkit.cli import main

    (tmp_path / "pool" / "broken.npz").write_bytes(b"not an npz")
    (tmp_path / "seg.toml").write_text("min_duration_s = 0.5\n")
    roots = {}
    for ex in ("process", "ray"):
        roots[ex] = tmp_path / f"ds_{ex}"
        argv = ["dataset", "build", str(tmp_path / "pool"), "--root", str(roots[ex]), "--executor", ex, "--workers", "2"]
        argv += ["--config", str(tmp_path / "seg.toml")]
        assert main(argv) == 1  # broken.npz named, the rest built
    files = {ex: sorted(p.relative_to(r) for p in r.rglob("*") if p.is_file()) for ex, r in roots.items()}
    assert files["process"] == files["ray"] and any(f.name == "manifest.json" for f in files["ray"])
    for f in files["process"]:
        assert (roots["ray"] / f).read_bytes() == (roots["process"] / f).read_bytes()


def test_any_exception_in_a_job_becomes_a_named_failure(tmp_path, monkeypatch):
    """A crash that is no motionkit error (a bug, a library error) fails that file only, with its type."""
    src = _inputs(tmp_path, n=1, bad=False) / "walk0.bvh"

    def boom(*a, **k):
        raise ValueError("simulated crash inside the retarget")

    monkeypatch.setattr(batch, "retarget", boom)  # the retarget a job calls
    r = run_job(Job(str(src), str(tmp_path / "o.npz"), job_key(src, RetargetOptions()), RetargetOptions()))
    assert not r.ok and r.error.startswith("ValueError: simulated crash") and r.src == str(src)
    assert not (tmp_path / "o.npz").exists()


def test_a_changed_config_default_makes_outputs_stale(tmp_path, monkeypatch):
    """The key covers the resolved RetargetConfig, not just the command-line options."""
    import dataclasses

    import motionkit.retarget.config as rc

    src = _inputs(tmp_path, n=1, bad=False)
    files = sorted(src.glob("*.bvh"))
    run_batch(files, tmp_path / "out", RetargetOptions())
    assert plan_jobs(files, tmp_path / "out", RetargetOptions())[1] == 1
    monkeypatch.setitem(rc.PRESETS, "lafan1", dataclasses.replace(rc.PRESETS["lafan1"], smoothing_sigma=2.0))
    assert plan_jobs(files, tmp_path / "out", RetargetOptions())[1] == 0
