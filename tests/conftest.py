"""Shared fixtures. Real data comes only from $MOTIONKIT_SHARED_DATA (set by .ci/run)."""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # before anything imports mujoco: offscreen rendering on CPU

import pytest

SHARED_ENV = "MOTIONKIT_SHARED_DATA"


def shared_data_dir() -> Path | None:
    p = os.environ.get(SHARED_ENV)
    return Path(p) if p else None


@pytest.fixture(scope="session")
def shared() -> Path:
    p = shared_data_dir()
    if p is None or not p.is_dir():
        if os.environ.get("CI"):
            pytest.fail(f"${SHARED_ENV} must point at the shared data folder in CI (got {p!r})")
        pytest.skip(f"${SHARED_ENV} not set: real-data test skipped")
    return p


@pytest.fixture(autouse=True)
def _cache_dir(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("MOTIONKIT_CACHE", str(tmp_path_factory.getbasetemp() / "cache"))


@pytest.fixture(scope="session")
def two_style_dataset(tmp_path_factory) -> Path:
    """A tiny synthetic motionkit dataset with styles ``slow`` (0.6 m/s) and ``fast`` (3 m/s)."""
    import numpy as np

    from motionkit.data.dataset import build_dataset, input_entry
    from motionkit.data.formats import write_motion
    from motionkit.data.segment import SegmentConfig
    from motionkit.robot.motion import RobotMotion
    from motionkit.rotations import yaw_quat

    root = tmp_path_factory.mktemp("two_style")
    inputs = []
    for name, v in (("slow", 0.6), ("fast", 3.0)):
        n = 120
        t = np.arange(n) / 30.0
        pos = np.stack([v * t, np.zeros(n), np.full(n, 1.0)], -1)
        m = RobotMotion(30.0, pos, yaw_quat(np.zeros(n)), 0.2 * np.sin(t)[:, None] * np.ones(19))
        inputs.append(input_entry(write_motion(m, root / f"{name}.npz")))
    return build_dataset(inputs, SegmentConfig(), root=root / "ds").path
