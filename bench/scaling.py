"""How cost grows with the work: the env and teacher training over 64-1024 envs, a dataset build and a retarget over 1k-100k
frames, a batch retarget over 1 and 2 workers. Each size runs in its own process, so peak memory (max RSS)
is its own.

    python bench/scaling.py [--what env,train,dataset,retarget,batch] [--envs 64,256,1024] [--frames 1000,10000,100000]

The dataset inputs are made here: an H1 motion that walks at the four style speeds in turn (50 Hz). The
retarget and batch inputs are synthetic BVH walks (``motionkit synth``); the retarget case times the
retarget alone (BVH parsed before, the one-off start-up of a first retarget in the process apart) and, in a
second untimed pass under ``tracemalloc``, the peak of the retarget's own allocations beside the size of its
output arrays; the ingest (BVH parse and forward kinematics) is measured the same way.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np


def _peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def env_case(envs: int, steps: int) -> dict:
    import torch

    from gad.env import EnvConfig, H1Env

    torch.set_num_threads(1)
    env = H1Env(EnvConfig(num_envs=envs, nthread=2))
    acts = np.random.default_rng(0).uniform(-1, 1, (steps, envs, 19)).astype(np.float32)
    for k in range(5):
        env.step(torch.as_tensor(acts[k]))
    t0 = time.perf_counter()
    for k in range(steps):
        env.step(torch.as_tensor(acts[k]))
    dt = time.perf_counter() - t0
    return {"steps_per_s": envs * steps / dt, "us_per_env_step": dt / (envs * steps) * 1e6, "peak_mib": _peak_mib()}


def walking_motion(frames: int):
    """An H1 motion of ``frames`` frames at 50 Hz walking at 0.7, 1.5, 3.0 and -0.6 m/s for 4 s each, in turn."""
    from motionkit.robot.h1 import H1_JOINTS, default_qpos, load_h1
    from motionkit.robot.motion import RobotMotion

    fps, t = 50.0, np.arange(frames) / 50.0
    speed = np.array([0.7, 1.5, 3.0, -0.6])[(t // 4.0).astype(int) % 4]
    q = np.tile(default_qpos(load_h1())[7:], (frames, 1))
    phase = 2 * np.pi * 1.8 * t
    for side, sign in (("left", 1.0), ("right", -1.0)):
        q[:, H1_JOINTS.index(f"{side}_hip_pitch")] += sign * 0.3 * np.sin(phase)
        q[:, H1_JOINTS.index(f"{side}_knee")] += 0.3 * (1 + sign * np.sin(phase))
    pos = np.zeros((frames, 3))
    pos[:, 0] = np.cumsum(speed) / fps
    pos[:, 2] = 0.98
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (frames, 1))
    return RobotMotion(fps, pos, quat, q)


def train_case(envs: int, iterations: int, update_threads: int = 1) -> dict:
    """Teacher PPO training (``gad.train teacher``) at ``envs``: policy steps per second of wall time with the
    update, collection and update seconds per iteration, over the iterations after the first 3."""
    from gad.rl.logger import read_log

    with tempfile.TemporaryDirectory() as d:
        cmd = [sys.executable, "-m", "gad.train", "teacher", "--envs", str(envs), "--iterations", str(iterations)]
        cmd += ["--log-dir", d, "--update-threads", str(update_threads)]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        log = {k: np.asarray(v[3:], dtype=float) for k, v in read_log(Path(d) / "log.csv").items()}
    return {
        "steps_per_s": float(log["steps_per_s"].mean()),
        "collect_s": float(log["collect_s"].mean()),
        "update_s": float(log["update_s"].mean()),
    }


def dataset_case(frames: int) -> dict:
    from motionkit.data.dataset import Input, build_dataset
    from motionkit.data.segment import SegmentConfig
    from motionkit.io_utils import sha256_bytes

    m = walking_motion(frames)
    inputs = [Input("walk", m, sha256_bytes(np.ascontiguousarray(m.joint_pos).tobytes()))]
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        r = build_dataset(inputs, SegmentConfig(), root=d)
        dt = time.perf_counter() - t0
        clips = len(r.manifest["clips"])
    return {"frames_per_s": frames / dt, "us_per_frame": dt / frames * 1e6, "clips": clips, "peak_mib": _peak_mib()}


def retarget_case(frames: int) -> dict:
    from motionkit.retarget import retarget
    from motionkit.robot.h1 import load_h1
    from motionkit.source.ingest import load_bvh
    from motionkit.source.synthetic import GaitConfig, write_gait_bvh

    h1 = load_h1()
    with tempfile.TemporaryDirectory() as d:
        path = write_gait_bvh(Path(d) / "walk.bvh", GaitConfig(speed=1.2, duration=frames / 30.0 + 1.0))
        tracemalloc.start()  # the ingest's own allocations at their peak: parse and forward kinematics
        src = load_bvh(path)
        ingest_peak = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
    t0 = time.perf_counter()
    retarget(src.slice(0, 60), None, h1)  # the one-off start-up (imports, model caches), reported apart
    startup = time.perf_counter() - t0
    t0 = time.perf_counter()
    m = retarget(src, None, h1)
    dt = time.perf_counter() - t0
    out_mib = sum(a.nbytes for a in (m.root_pos_w, m.root_quat_w, m.joint_pos)) / 2**20
    n = m.num_frames
    del m
    tracemalloc.start()  # a second, untimed pass: the retarget's own allocations at their peak
    retarget(src, None, h1)
    alloc_peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    return {
        "frames": n,
        "frames_per_s": n / dt,
        "us_per_frame": dt / n * 1e6,
        "alloc_peak_mib": alloc_peak,
        "out_mib": out_mib,
        "in_mib": (src.positions_w.nbytes + src.quats_w.nbytes) / 2**20,
        "ingest_peak_mib": ingest_peak,
        "startup_s": startup,
    }


def batch_case(workers: int, files: int) -> dict:
    from motionkit.retarget.batch import RetargetOptions, run_batch
    from motionkit.source.synthetic import GaitConfig, write_gait_bvh

    with tempfile.TemporaryDirectory() as d:
        src = [write_gait_bvh(Path(d) / f"walk{k}.bvh", GaitConfig(speed=0.8 + 0.2 * k)) for k in range(files)]
        t0 = time.perf_counter()
        res, _ = run_batch(src, Path(d) / "out", RetargetOptions(), executor="process", workers=workers)
        dt = time.perf_counter() - t0
    frames = sum(r.frames for r in res)
    return {"frames_per_s": frames / dt, "files": files, "peak_mib_parent": _peak_mib()}


def _child(what: str, size: int, extra: int, *more: int) -> dict:
    cmd = [sys.executable, __file__, "--child", what, str(size), str(extra), *map(str, more)]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def _growth(r: dict, last: dict | None, key: str) -> str:
    """Growth of ``r[key]`` (MiB) per frame from the size before, B; empty for the first size."""
    return "" if last is None else f"{(r[key] - last[key]) * 2**20 / (r['frames'] - last['frames']):.0f}"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--what", default="env,train,dataset,retarget,batch")
    p.add_argument("--envs", default="64,256,1024")
    p.add_argument("--steps", type=int, default=100, help="env steps per size")
    p.add_argument("--frames", default="1000,10000,100000")
    p.add_argument("--files", type=int, default=4, help="synthetic BVH files of the batch case")
    p.add_argument("--iterations", type=int, default=12, help="teacher PPO iterations per size (train case)")
    p.add_argument("--update-threads", type=int, default=1, help="torch threads of the PPO update (train case)")
    p.add_argument("--child", nargs="+", default=None, help=argparse.SUPPRESS)
    a = p.parse_args()
    if a.child:
        what, size, extra = a.child[0], int(a.child[1]), int(a.child[2])
        fn = {
            "env": lambda: env_case(size, extra),
            "dataset": lambda: dataset_case(size),
            "batch": lambda: batch_case(size, extra),
            "retarget": lambda: retarget_case(size),
            "train": lambda: train_case(size, extra, int(a.child[3]) if len(a.child) > 3 else 1),
        }
        print(json.dumps(fn[what]()))
        return
    whats = a.what.split(",")
    if "env" in whats:
        print(f"{'envs':>8s} {'steps/s':>10s} {'us/env-step':>12s} {'peak MiB':>9s}")
        for n in (int(x) for x in a.envs.split(",")):
            r = _child("env", n, a.steps)
            print(f"{n:8d} {r['steps_per_s']:10.0f} {r['us_per_env_step']:12.1f} {r['peak_mib']:9.0f}")
    if "train" in whats:
        print(f"{'envs':>8s} {'steps/s':>10s} {'collect s/it':>13s} {'update s/it':>12s}   (teacher PPO, with the update)")
        for n in (int(x) for x in a.envs.split(",")):
            r = _child("train", n, a.iterations, a.update_threads)
            print(f"{n:8d} {r['steps_per_s']:10.0f} {r['collect_s']:13.3f} {r['update_s']:12.3f}")
    if "dataset" in whats:
        print(f"{'frames':>8s} {'frames/s':>10s} {'us/frame':>12s} {'clips':>6s} {'peak MiB':>9s}")
        for n in (int(x) for x in a.frames.split(",")):
            r = _child("dataset", n, 0)
            print(f"{n:8d} {r['frames_per_s']:10.0f} {r['us_per_frame']:12.1f} {r['clips']:6d} {r['peak_mib']:9.0f}")
    if "retarget" in whats:
        head = (
            f"{'frames':>8s} {'frames/s':>10s} {'us/frame':>9s} {'start-up s':>11s} {'alloc peak MiB':>15s} {'output MiB':>11s}"
        )
        print(head + f" {'input MiB':>10s} {'peak growth B/frame':>20s} {'output B/frame':>15s} {'ingest growth B/frame':>22s}")
        last = None
        for n in (int(x) for x in a.frames.split(",")):
            r = _child("retarget", n, 0)
            print(
                f"{r['frames']:8d} {r['frames_per_s']:10.0f} {r['us_per_frame']:9.1f} {r['startup_s']:11.2f} "
                f"{r['alloc_peak_mib']:15.1f} {r['out_mib']:11.1f} {r['in_mib']:10.1f} {_growth(r, last, 'alloc_peak_mib'):>20s} "
                f"{r['out_mib'] * 2**20 / r['frames']:15.0f} {_growth(r, last, 'ingest_peak_mib'):>22s}"
            )
            last = r
    if "batch" in whats:
        print(f"{'workers':>8s} {'frames/s':>10s} {'files':>6s} {'parent MiB':>11s}")
        for w in (1, 2):
            r = _child("batch", w, a.files)
            print(f"{w:8d} {r['frames_per_s']:10.0f} {r['files']:6d} {r['peak_mib_parent']:11.0f}")


if __name__ == "__main__":
    main()
