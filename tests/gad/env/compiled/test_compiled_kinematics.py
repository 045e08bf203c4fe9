"""The compiled kinematics equal the numpy ones, field by field (the quaternion formulas are tested for both
paths in ``tests/gad/env/test_state_kinematics.py``)."""

from __future__ import annotations

import numpy as np
import pytest

from gad.env import EnvConfig, H1Env
from gad.env.compiled import HAVE_NUMBA
from gad.env.kinematics import state_kinematics

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="numba is not installed")


def test_compiled_kinematics_equal_the_numpy_ones_field_by_field():
    env = H1Env(EnvConfig(num_envs=8, seed=4))
    rng = np.random.default_rng(1)
    for _ in range(10):
        env._simulate(rng.uniform(-1, 1, (8, 19)))
    ref, fast = (state_kinematics(env.qpos, env.qvel, env.sens, env.layout, env.feet, compiled=c) for c in (False, True))
    for name in vars(ref):
        np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), rtol=1e-12, atol=1e-12, err_msg=name)
