"""Batch retargeting: one job per file, run in this process, a process pool, or Ray.

A job is plain data (paths, format, the retarget options as JSON) and :func:`run_job` never
raises: any exception becomes a failed :class:`JobResult` naming the file, so failures cross
process boundaries as text and a batch always finishes with a summary. Outputs are skipped when
their stamp (``<out_dir>/.motionkit/<name>.key``) records the same key: the SHA-256 of the input
file, the resolved options, the output format and the motionkit version (not file times).
Jobs run through :func:`motionkit.parallel.parallel_map`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path

from motionkit import __version__
from motionkit.config_io import apply_overrides, load_config_file
from motionkit.data.formats import SUFFIX, write_motion
from motionkit.errors import MotionkitError
from motionkit.io_utils import atomic_write_text, sha256_file
from motionkit.parallel import parallel_map
from motionkit.progress import Progress
from motionkit.retarget import PRESETS, preset_for, retarget
from motionkit.source.ingest import load_bvh

STAMP_DIR = ".motionkit"


@dataclass(frozen=True)
class RetargetOptions:
    """What the user chose for a batch (the per-file preset is resolved from the source skeleton)."""

    fmt: str = "npz"
    """Output format: npz, unitree-csv, gmr-pkl or mjlab-npz (:data:`motionkit.data.formats.FORMATS`)."""
    backend: str = "mink"
    """IK solver: mink or placo."""
    mapping: str | None = None
    """A skeleton mapping TOML (None: shipped or inferred from the file)."""
    scale: float | None = None
    """Body scale robot/human (None: measured per take)."""
    config_file: str | None = None
    """A TOML of RetargetConfig fields, applied over the preset."""
    overrides: tuple[str, ...] = ()
    """``key=value`` overrides, nested keys with dots, applied last."""
    allow_pickle: bool = False
    """Read pickle inputs (GMR) the user trusts."""

    def to_json(self) -> str:

        d = asdict(self)
        if self.config_file:  # the content decides the output, not the path
            d["config_file"] = sha256_file(self.config_file)
        if self.mapping and Path(self.mapping).is_file():
            d["mapping"] = sha256_file(self.mapping)
        return json.dumps(d, sort_keys=True)


@dataclass(frozen=True)
class Job:
    src: str
    out: str
    key: str
    options: RetargetOptions


@dataclass(frozen=True)
class JobResult:
    src: str
    out: str
    ok: bool
    frames: int = 0
    seconds: float = 0.0
    error: str = ""
    notes: tuple[str, ...] = ()


def config_hash(options: RetargetOptions) -> str:
    """SHA-256 of every preset's resolved RetargetConfig under ``options`` (a file gets one of them), of the
    options themselves and of the motionkit version: a changed default, file or override changes it."""

    resolved = {name: resolve_config(name, options).to_json() for name in sorted(PRESETS)}
    body = json.dumps({"options": options.to_json(), "resolved": resolved, "version": __version__}, sort_keys=True)
    return hashlib.sha256(body.encode()).hexdigest()


def job_key(src: Path, options: RetargetOptions, cfg_hash: str | None = None) -> str:
    """SHA-256 of the input file's content hash and :func:`config_hash`."""
    body = json.dumps({"input": sha256_file(src), "config": cfg_hash or config_hash(options)}, sort_keys=True)
    return hashlib.sha256(body.encode()).hexdigest()


def stamp_path(out: Path) -> Path:
    return out.parent / STAMP_DIR / (out.name + ".key")


def is_up_to_date(out: Path, key: str) -> bool:
    st = stamp_path(out)
    return out.is_file() and st.is_file() and st.read_text().strip() == key


def resolve_config(source_name: str | None, options: RetargetOptions, fps: float | None = None):
    """The RetargetConfig for a source skeleton (and frame rate, for inferred mappings): preset, then the
    config file, then overrides, then flags."""

    cfg = preset_for(source_name, fps)
    if options.config_file:
        cfg = load_config_file(options.config_file, cfg)
    if options.overrides:
        cfg = apply_overrides(cfg, options.overrides)
    cfg = dataclasses.replace(cfg, backend=options.backend)
    if options.scale is not None:
        cfg = dataclasses.replace(cfg, scale=options.scale)
    return cfg


def run_job(job: Job) -> JobResult:
    """Retarget one file and write it; never raises (the error text comes back in the result)."""
    t0 = time.perf_counter()
    try:
        motion = load_bvh(job.src, mapping=job.options.mapping)
        cfg = resolve_config(motion.mapping.name if motion.mapping else None, job.options, motion.fps)
        with Progress(motion.num_frames, f"retargeting {Path(job.src).name}, frame") as bar:

            def frame_done(i: int, n: int) -> None:
                bar.total = max(n, 1)  # the IK's own count (a leading T-pose is cut first)
                bar.advance()

            r = retarget(motion, cfg, on_frame=frame_done)
        out = Path(job.out)
        notes: list[str] = []
        write_motion(r, out, job.options.fmt, log=notes.append)
        atomic_write_text(stamp_path(out), job.key + "\n")
        return JobResult(job.src, job.out, True, r.num_frames, time.perf_counter() - t0, notes=tuple(notes))
    except MotionkitError as exc:
        return JobResult(job.src, job.out, False, seconds=time.perf_counter() - t0, error=str(exc))
    except Exception as exc:  # noqa: BLE001 - a crash on one file must not end the batch
        return JobResult(job.src, job.out, False, seconds=time.perf_counter() - t0, error=f"{type(exc).__name__}: {exc}")


def run_jobs(jobs: list[Job], executor: str = "local", workers: int = 1, address: str | None = None) -> Iterator[JobResult]:
    """Results as they complete (any order)."""

    def lost(j: Job, why: str) -> JobResult:
        return JobResult(j.src, j.out, False, error=why)

    yield from parallel_map(run_job, jobs, lost, executor, workers, address)


def parse_shard(text: str | None) -> tuple[int, int] | None:
    """'i/N' -> (i, N) with 0 <= i < N; None passes through."""
    if text is None:
        return None
    parts = text.split("/")
    try:
        i, n = (int(p) for p in parts)
    except ValueError:
        raise MotionkitError(f"--shard must be i/N with integers (e.g. 0/4), got {text!r}") from None
    if n < 1 or not 0 <= i < n:
        raise MotionkitError(f"--shard {text}: need N >= 1 and 0 <= i < N")
    return i, n


def plan_jobs(srcs: list[Path], out_dir: Path, options: RetargetOptions, force: bool = False) -> tuple[list[Job], int]:
    """Jobs for the sources whose outputs are missing or stale, and the number already up to date."""

    jobs, skipped = [], 0
    cfg_hash = config_hash(options)
    for s in srcs:
        out = out_dir / (s.stem + SUFFIX[options.fmt])
        if not s.is_file():
            jobs.append(Job(str(s), str(out), "", options))  # run_job reports the missing file
            continue
        key = job_key(s, options, cfg_hash)
        if not force and is_up_to_date(out, key):
            skipped += 1
            continue
        jobs.append(Job(str(s), str(out), key, options))
    # longest first: the batch ends when its last file does, so big files must not start last
    jobs.sort(key=lambda j: -(Path(j.src).stat().st_size if Path(j.src).is_file() else 0))
    return jobs, skipped


def check_writable(out_dir: Path) -> None:
    """Raise MotionkitError unless files can be created in ``out_dir`` (a per-run unique probe)."""

    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write_test.", dir=out_dir)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise MotionkitError(f"{out_dir}: output folder is not writable ({exc.strerror})") from None


def run_batch(
    srcs: list[Path],
    out_dir: Path,
    options: RetargetOptions,
    executor: str = "local",
    workers: int = 1,
    address: str | None = None,
    force: bool = False,
    progress: Callable[[int, int, JobResult], None] | None = None,
) -> tuple[list[JobResult], int]:
    """Plan, run and collect a batch; returns (results, skipped)."""
    check_writable(out_dir)
    jobs, skipped = plan_jobs(srcs, out_dir, options, force)
    results = []
    for k, r in enumerate(run_jobs(jobs, executor, workers, address), start=1):
        results.append(r)
        if progress is not None:
            progress(k, len(jobs), r)
    return results, skipped
