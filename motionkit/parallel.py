"""Run a function over items in this process, a process pool or Ray tasks, results as they complete.

The batch retarget and the dataset build share it. Pool workers end with their parent
(``PR_SET_PDEATHSIG`` on Linux) and ignore Ctrl-C, which is the parent's to handle.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import TypeVar

from motionkit.errors import MotionkitError
from motionkit.progress import NO_PROGRESS_ENV

EXECUTORS = ("local", "process", "ray")
"""Where :func:`parallel_map` runs: this process, a process pool, Ray tasks."""

T = TypeVar("T")
R = TypeVar("R")


def _die_with_parent() -> None:
    """Pool initializer: the kernel sends SIGTERM to this worker when its parent dies (Linux); no progress lines
    (several workers would draw over each other)."""
    os.environ[NO_PROGRESS_ENV] = "1"
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG = 1
        except OSError:
            pass
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle


def parallel_map(
    fn: Callable[[T], R],
    items: list[T],
    lost: Callable[[T, str], R],
    executor: str = "local",
    workers: int = 1,
    address: str | None = None,
) -> Iterator[R]:
    """``fn(item)`` for each item, results as they complete (any order), in this process, a process
    pool or Ray tasks (one per item, retried on worker loss). ``fn`` must be a module-level function
    that never raises; ``lost(item, why)`` makes the result of an item whose worker died."""
    if executor not in EXECUTORS:
        raise MotionkitError(f"unknown executor {executor!r}; choose from {', '.join(EXECUTORS)}")
    if executor == "local" or (executor == "process" and (workers <= 1 or len(items) <= 1)):
        for it in items:
            yield fn(it)
        return
    if executor == "process":
        with ProcessPoolExecutor(min(workers, len(items)), initializer=_die_with_parent) as ex:
            futs = {ex.submit(fn, it): it for it in items}
            for f in as_completed(futs):
                try:
                    yield f.result()
                except Exception as exc:  # noqa: BLE001 - a worker killed by the OS (memory, signal)
                    yield lost(futs[f], f"worker lost: {type(exc).__name__}: {exc}")
        return
    yield from _run_ray(fn, items, lost, workers, address)


def _run_ray(fn: Callable[[T], R], items: list[T], lost: Callable[[T, str], R], workers: int, address: str | None) -> Iterator[R]:
    try:
        import ray
    except ImportError:
        raise MotionkitError("the ray executor needs Ray: pip install 'motionkit[ray]'") from None
    started = False
    if not ray.is_initialized():
        kw: dict = {"address": address} if address else {"num_cpus": max(1, workers)}
        ray.init(include_dashboard=False, log_to_driver=False, configure_logging=False, **kw)
        started = True
    try:
        remote = ray.remote(num_cpus=1, max_retries=3, retry_exceptions=False)(fn)
        pending = {remote.remote(it): it for it in items}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            ref = done[0]
            it = pending.pop(ref)
            try:
                yield ray.get(ref)
            except Exception as exc:  # noqa: BLE001 - a task whose worker died past its retries
                yield lost(it, f"ray task failed: {type(exc).__name__}: {exc}")
    finally:
        if started:
            ray.shutdown()
