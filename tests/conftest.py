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
