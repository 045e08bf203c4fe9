"""Importing gad picks MuJoCo's offscreen GL backend when there is no display (and leaves a chosen one alone)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

PROBE = "import os, gad, mujoco; print(os.environ.get('MUJOCO_GL', '<unset>'))"


def _gl_after_import(**env: str) -> str:
    base = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "MUJOCO_GL", "PYOPENGL_PLATFORM")}
    r = subprocess.run([sys.executable, "-c", PROBE], env={**base, **env}, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip()


def test_no_display_selects_egl_before_mujoco_is_imported():
    assert _gl_after_import() == "egl"


@pytest.mark.parametrize(("env", "expected"), [({"DISPLAY": ":0"}, "<unset>"), ({"MUJOCO_GL": "osmesa"}, "osmesa")])
def test_a_display_or_a_chosen_backend_is_left_alone(env, expected):
    assert _gl_after_import(**env) == expected
