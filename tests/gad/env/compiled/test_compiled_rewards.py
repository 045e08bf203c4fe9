"""The compiled reward terms equal the numpy terms, term by term, on random batches."""

from __future__ import annotations

import numpy as np
import pytest

from gad.env.compiled import HAVE_NUMBA
from gad.env.compiled import rewards as compiled
from gad.env.compiled.rewards import ORDER, weighted_terms
from gad.env.config import RewardConfig
from gad.env.rewards import TERMS, StepData, compute_rewards

needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason="numba is not installed")


def _random_data(rng: np.random.Generator, n: int = 400) -> StepData:
    """A batch that reaches every branch: standing and lateral commands, falls, touch-downs, feet at the
    clearance target, ankles past their limits, stance and contact disagreeing."""
    u = lambda lo, hi, *s: rng.uniform(lo, hi, (n, *s))
    command = u(-1.5, 1.5, 3)
    command[: n // 4] *= 0.05  # standing
    command[n // 8 : n // 3, 1] *= 0.05  # no lateral command
    feet_z = u(0.0, 0.12, 2)
    feet_z[: n // 5] = 0.08 + u(-0.009, 0.009, 2)[: n // 5]
    return StepData(
        command=command, lin_vel_b=u(-1, 1, 3), ang_vel_b=u(-2, 2, 3), lin_vel_h=u(-1.5, 1.5, 3), ang_vel_w=u(-1, 1, 3),
        projected_gravity=u(-0.3, 0.3, 3), roll_pitch=u(-0.4, 0.4, 2), base_height=u(0.8, 1.1), feet_z=feet_z,
        feet_vel_xy=u(-1, 1, 2, 2), feet_y_h=u(-0.3, 0.3, 2), contact=rng.random((n, 2)) < 0.5,
        contact_force=u(0, 900, 2), first_contact=rng.random((n, 2)) < 0.3, air_time=u(0, 0.6, 2),
        stance_mask=(rng.random((n, 2)) < 0.5).astype(float), q=u(-1.2, 1.2, 19), qd=u(-8, 8, 19), qdd=u(-200, 200, 19),
        q_default=rng.uniform(-0.3, 0.3, 19), q_ref=u(-1, 1, 19), q_limits=np.tile([-0.9, 0.6], (19, 1)),
        tau=u(-150, 150, 19), tau_last=u(-150, 150, 19), tau_last2=u(-150, 150, 19), action=u(-2, 2, 19),
        action_last=u(-2, 2, 19), action_last2=u(-2, 2, 19), fell=rng.random(n) < 0.1,
    )  # fmt: skip


@needs_numba
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_compiled_term_equals_its_numpy_term(seed):
    d = _random_data(np.random.default_rng(seed))
    cfg = RewardConfig(base_height_target=0.98)
    weights = {name: float(i + 1) for i, name in enumerate(reversed(ORDER))}  # every term, each its own weight
    dt = 0.02
    fast, pos, neg = weighted_terms(d, cfg, weights, dt)
    assert list(fast) == list(weights)
    ref = {name: w * TERMS[name](d, cfg) * dt for name, w in weights.items()}
    for name in weights:
        np.testing.assert_allclose(fast[name], ref[name], rtol=1e-10, atol=1e-12, err_msg=name)
    rest = np.stack([v for k, v in ref.items() if k != "termination"])
    np.testing.assert_allclose(pos, np.maximum(rest, 0).sum(0), rtol=1e-10)
    np.testing.assert_allclose(neg, np.minimum(rest, 0).sum(0), rtol=1e-10)


@needs_numba
@pytest.mark.parametrize("form", ["multiplicative", "bounded", "clipped", "raw"])
def test_compiled_rewards_sum_as_the_numpy_ones(form):
    d = _random_data(np.random.default_rng(5))
    cfg = RewardConfig(base_height_target=0.98, form=form)
    fast, ref = compiled.compute_rewards(d, cfg, 2, 0.02, 0.5), compute_rewards(d, cfg, 2, 0.02, 0.5)
    np.testing.assert_allclose(fast[0], ref[0], rtol=1e-10, atol=1e-12)
    assert fast[2] == ref[2]


def test_numpy_compute_rewards_is_the_weighted_numpy_terms():
    d = _random_data(np.random.default_rng(4), n=50)
    cfg = RewardConfig(base_height_target=0.98)
    total, terms, _ = compute_rewards(d, cfg, 2, 0.02)
    for name, v in terms.items():
        np.testing.assert_array_equal(v, cfg.stage1.get(name, cfg.stage2.get(name)) * TERMS[name](d, cfg) * 0.02)
    assert total.shape == (50,)
