"""The H1 environment: observation layouts, rewards by hand, resets, AMP pairs, determinism."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from gad.env import EnvConfig, H1Env
from gad.env.config import RewardConfig
from gad.env.observations import PRIVILEGED_DIM, PRIVILEGED_LAYOUT, STUDENT_DIM, STUDENT_LAYOUT
from gad.env.rewards import TERMS, StepData, active_weights, combine, compute_rewards
from gad.rl.logger import TIMING_COLUMNS
from motionkit.data.features import AMP_DIM
from motionkit.robot.feet import standing_base_height


def _data(n=3, **kw) -> StepData:
    z = lambda *s: np.zeros((n, *s))
    base = dict(
        command=z(3),
        lin_vel_b=z(3),
        ang_vel_b=z(3),
        lin_vel_h=z(3),
        ang_vel_w=z(3),
        projected_gravity=np.tile([0, 0, -1.0], (n, 1)),
        roll_pitch=z(2),
        base_height=np.full(n, 1.0),
        feet_z=z(2),
        feet_vel_xy=z(2, 2),
        feet_y_h=np.tile([0.2, -0.2], (n, 1)),
        contact=np.ones((n, 2), bool),
        contact_force=np.full((n, 2), 250.0),
        first_contact=np.zeros((n, 2), bool),
        air_time=z(2),
        stance_mask=np.ones((n, 2)),
        q=z(19),
        qd=z(19),
        qdd=z(19),
        q_default=np.zeros(19),
        q_ref=z(19),
        q_limits=np.tile([-1.0, 1.0], (19, 1)),
        tau=z(19),
        tau_last=z(19),
        tau_last2=z(19),
        action=z(19),
        action_last=z(19),
        action_last2=z(19),
        fell=np.zeros(n, bool),
    )
    base.update(kw)
    return StepData(**base)


def test_reward_terms_by_hand():
    c = RewardConfig()
    d = _data(
        command=np.array([[1.0, 0.0, 0.5]] * 3), lin_vel_h=np.array([[0.8, 0.1, 0.0]] * 3), ang_vel_w=np.array([[0, 0, 0.2]] * 3)
    )
    e2 = 0.2**2 + 0.1**2
    np.testing.assert_allclose(TERMS["tracking_lin_vel"](d, c), np.exp(-e2 / c.tracking_sigma))
    np.testing.assert_allclose(TERMS["tracking_ang_vel"](d, c), np.exp(-(0.3**2) / c.tracking_sigma))
    d2 = _data(action=np.ones((3, 19)), action_last=np.zeros((3, 19)), action_last2=np.ones((3, 19)))
    np.testing.assert_allclose(TERMS["action_rate"](d2, c), 19.0)
    np.testing.assert_allclose(TERMS["action_smoothness"](d2, c), 19 * (1 - 0 + 1) ** 2)
    d3 = _data(contact_force=np.array([[600.0, 100.0]] * 3))
    np.testing.assert_allclose(TERMS["feet_contact_forces"](d3, c), 50.0)
    c4 = dataclasses.replace(c, base_height_target=0.98)
    d4 = _data(base_height=np.full(3, 1.0), feet_z=np.array([[0.02, 0.10]] * 3))  # stance foot 2 cm up, swing foot 10 cm
    np.testing.assert_allclose(TERMS["base_height"](d4, c4), 1.0)  # measured above the lower (stance) foot only
    with pytest.raises(ValueError, match="resolved"):
        TERMS["base_height"](d4, c)
    d5 = _data(fell=np.array([True, False, False]))
    raw_c = dataclasses.replace(c, form="raw", base_height_target=1.0)
    total, terms, _ = compute_rewards(d5, raw_c, stage=1, dt=0.02)
    assert terms["termination"][0] == pytest.approx(-1000 * 0.02) and terms["termination"][1] == 0
    assert set(terms) == set(active_weights(c, 1))
    assert set(active_weights(c, 2)) > set(active_weights(c, 1))
    half = active_weights(c, 2, stage2_scale=0.5)
    assert half["track_vel_hard"] == pytest.approx(25.0) and half["tracking_lin_vel"] == pytest.approx(10.0)
    np.testing.assert_allclose(total, np.sum(list(terms.values()), axis=0))


def test_reward_forms_by_hand():
    """multiplicative = P exp(N/b), bounded = P + b exp(N/b), clipped = max(P + N, 0), raw = P + N; termination outside."""
    terms = {
        "tracking_lin_vel": np.array([0.2, 0.2, 0.0]),
        "action_rate": np.array([-0.05, -1.0, 0.0]),
        "ref_joint_pos": np.array([0.1, -0.1, 0.0]),
        "termination": np.array([0.0, -20.0, 0.0]),
    }
    dt = 0.02
    c = RewardConfig(penalty_budget=10.0)
    b = 10.0 * dt
    pos = np.array([0.3, 0.2, 0.0])
    neg = np.array([-0.05, -1.1, 0.0])
    mult, diag = combine(terms, c, dt)
    assert c.form == "multiplicative"
    np.testing.assert_allclose(mult, pos * np.exp(neg / b) + terms["termination"])
    assert (mult - terms["termination"] >= 0).all()
    c = dataclasses.replace(c, form="bounded")
    total, _ = combine(terms, c, dt)
    np.testing.assert_allclose(total, pos + b * np.exp(neg / b) + terms["termination"])
    assert (total - terms["termination"] > 0).all()
    assert diag.negative_fraction == pytest.approx(1 / 3) and diag.saturated_fraction == pytest.approx(1 / 3)
    # small penalties: the paper's sum plus the constant budget, to first order
    small = {"tracking_lin_vel": np.array([0.2]), "action_rate": np.array([-1e-4])}
    np.testing.assert_allclose(combine(small, c, dt)[0], 0.2 - 1e-4 + b, atol=1e-7)
    clipped, _ = combine(terms, dataclasses.replace(c, form="clipped"), dt)
    np.testing.assert_allclose(clipped, np.maximum(pos + neg, 0) + terms["termination"])
    raw, _ = combine(terms, dataclasses.replace(c, form="raw"), dt)
    np.testing.assert_allclose(raw, pos + neg + terms["termination"])
    with pytest.raises(ValueError, match="form"):
        combine(terms, dataclasses.replace(c, form="nope"), dt)


def test_default_joint_pos_dead_band():
    c = RewardConfig()
    q = np.zeros((2, 19))
    q[0, 1] = 0.08  # left hip roll inside the 0.1 rad band
    q[1, 1] = 0.15  # outside it
    d = _data(n=2, q=q)
    r = TERMS["default_joint_pos"](d, c)
    assert r[0] == pytest.approx(1.0 - 0.01 * 0.08)
    assert r[1] == pytest.approx(np.exp(-100 * 0.05) - 0.01 * 0.15)


def test_observation_layouts_and_history():
    env = H1Env(EnvConfig(num_envs=4, history=3))
    o = env.obs
    assert STUDENT_DIM == sum(n for _, n in STUDENT_LAYOUT) == 65
    assert PRIVILEGED_DIM == sum(n for _, n in PRIVILEGED_LAYOUT)
    assert o.student.shape == (4, 65) and o.student_history.shape == (4, 3 * 65) and o.privileged.shape == (4, PRIVILEGED_DIM)
    r = env.step(np.zeros((4, 19)))
    h = r.obs.student_history.reshape(4, 3, 65)
    assert torch.allclose(h[:, -1], r.obs.student)
    r2 = env.step(np.zeros((4, 19)))
    h2 = r2.obs.student_history.reshape(4, 3, 65)
    assert torch.allclose(h2[:, -2], h[:, -1])


@pytest.mark.parametrize("compiled", [False, True])
def test_an_observation_stays_as_returned_through_later_steps_and_resets(compiled):
    env = H1Env(EnvConfig(num_envs=6, history=3, seed=2, compiled=compiled))
    rng = np.random.default_rng(0)
    kept, resets = [], 0
    for _ in range(80):  # random actions: envs fall and reset, and their history rows are cleared
        r = env.step(rng.uniform(-1, 1, (6, 19)))
        resets += int(r.done.sum())
        kept.append((r.obs.student_history, r.obs.student_history.clone()))
    assert resets > 0
    for held, copy in kept:
        assert torch.equal(held, copy)
    cleared = np.flatnonzero(r.done.numpy())
    if len(cleared):  # a reset env's history starts from zeros, its current frame last
        assert torch.all(r.obs.student_history.reshape(6, 3, 65)[cleared, 0] == 0)


def test_amp_pairs_never_straddle_a_reset():
    env = H1Env(EnvConfig(num_envs=8, seed=1))
    seen_done = False
    for _ in range(150):
        s_before = torch.as_tensor(env.amp_features(), dtype=torch.float32)
        r = env.step(np.random.default_rng(0).uniform(-1, 1, (8, 19)))
        assert r.amp_s.shape == (8, AMP_DIM)
        assert torch.allclose(r.amp_s, s_before)
        if r.done.any():
            seen_done = True
            k = int(torch.nonzero(r.done)[0])
            after = env.amp_features()[k]
            # the pair ends in the pre-reset state; the env now holds a fresh standing state
            assert not np.allclose(r.amp_s_next[k].numpy(), after, atol=1e-4)
            assert abs(after[-1] - standing_base_height(env.m0, env.qpos[k, 7:])) < 1e-9
    assert seen_done


def test_timeouts_are_flagged_separately():
    env = H1Env(EnvConfig(num_envs=2, episode_steps=5, seed=0, random_start_step=False))
    for _ in range(5):
        r = env.step(np.zeros((2, 19)))
    assert r.done.all() and r.timeout.all()


def test_same_seed_same_first_iterations(tmp_path):
    from gad.rl.teacher import smoke_config, train_teacher

    logs = []
    for k in range(2):
        cfg = smoke_config(str(tmp_path / f"r{k}"), envs=4, iterations=2)
        train_teacher(cfg)
        logs.append((tmp_path / f"r{k}" / "log.csv").read_text().splitlines())
    strip = lambda lines: [",".join(c for j, c in enumerate(row.split(",")) if j not in _timing_cols(lines[0])) for row in lines]
    assert strip(logs[0]) == strip(logs[1])


def _timing_cols(header: str) -> set[int]:
    return {j for j, n in enumerate(header.split(",")) if n in TIMING_COLUMNS}


def test_teacher_smoke_and_resume(tmp_path):
    from gad.rl.teacher import smoke_config, train_teacher

    cfg = smoke_config(str(tmp_path / "t"), envs=4, iterations=2)
    train_teacher(cfg)
    import dataclasses

    cfg2 = dataclasses.replace(cfg, run=dataclasses.replace(cfg.run, iterations=3))
    runner = train_teacher(cfg2, resume=str(tmp_path / "t" / "last.pt"))
    assert runner.it == 3
    rows = (tmp_path / "t" / "log.csv").read_text().splitlines()
    assert len(rows) == 1 + 3


def test_random_start_steps_spread_the_resets():
    """legged_gym's init_at_random_ep_len: envs start at random episode steps, so timeouts do not all come together."""
    env = H1Env(
        EnvConfig(
            num_envs=16, episode_steps=50, seed=0, randomization=dataclasses.replace(EnvConfig().randomization, push_interval_s=0)
        )
    )
    assert len(set(env.step_count.tolist())) > 8
    timeouts = [int(env.step(np.zeros((16, 19))).timeout.sum()) for _ in range(50)]
    assert max(timeouts) < 16 and sum(timeouts) >= 8


def test_reference_offset_turns_teacher_actions_into_default_pose_actions():
    """With action_reference a zero action holds the gait reference; the same targets in the student's
    convention are teacher action + reference_offset()."""
    a = H1Env(EnvConfig(num_envs=4, seed=2, action_reference=True, random_start_step=False))
    b = H1Env(EnvConfig(num_envs=4, seed=2, action_reference=False, random_start_step=False))
    for _ in range(30):  # walk the phase clock into a swing
        a.step(np.zeros((4, 19)))
        b.step(b.reference_offset())
    np.testing.assert_allclose(a.qpos, b.qpos, atol=1e-9)
    assert np.abs(a.reference_offset()).max() > 0.1


def test_balance_aid_holds_the_robot_up_and_is_off_by_default():
    from gad.env.config import AssistConfig, DomainRandomization

    cfg = EnvConfig(
        num_envs=8,
        seed=4,
        action_reference=True,
        randomization=DomainRandomization(push_interval_s=0),
        assist=AssistConfig(lift_kp=3000.0),
    )
    falls = {}
    for scale in (0.0, 1.0):
        env = H1Env(cfg)
        assert env.assist_scale == 0.0
        env.set_assist(scale)
        rng = np.random.default_rng(0)
        falls[scale] = sum(int((r.done & ~r.timeout).sum()) for r in (env.step(rng.normal(0, 0.3, (8, 19))) for _ in range(200)))
    assert falls[1.0] == 0 and falls[0.0] > 0


def test_env_amp_features_are_the_dataset_features_of_its_own_rollout():
    """Seam between gad and motionkit: a rollout recorded as a RobotMotion gives the env's features
    (positions exactly; velocities up to the dataset's central differences)."""
    from motionkit.data.features import layout_slices, motion_features
    from motionkit.robot.motion import RobotMotion

    env = H1Env(EnvConfig(num_envs=1, seed=3, random_start_step=False))
    qs, feats = [], []
    for t in range(60):
        qs.append(env.qpos[0].copy())
        feats.append(env.amp_features()[0])
        assert not env.step(0.3 * np.sin(0.2 * t) * np.ones((1, 19))).done.any()
    q, f_env = np.array(qs), np.array(feats)
    f_ds = motion_features(RobotMotion(1.0 / env.dt, q[:, :3], q[:, 3:7], q[:, 7:]))
    for name, sl in layout_slices().items():
        err = np.abs(f_ds[1:-1, sl] - f_env[1:-1, sl])
        if name in ("joint_pos", "roll_pitch", "root_height"):
            assert err.max() < 1e-9, name
        else:
            assert np.median(err) < 0.1 * np.abs(f_env[1:-1, sl]).mean(), name


def test_foot_sensors_agree_with_fk_of_the_last_physics_step():
    """The foot poses and sole velocities the env reads from the rollout's sensors are FK of the state one
    physics step before the returned one (the forward pass of the last step); after a reset, of the state."""
    env = H1Env(EnvConfig(num_envs=4, seed=2))
    assert env.kinematics_from_sensors
    rng = np.random.default_rng(0)
    for k in range(12):
        env._simulate(rng.uniform(-1, 1, (4, 19)))
        before_last = env.backend._state_out[:, -2]
        from_sensors = env._kinematics()
        env.kinematics_from_sensors = False
        saved = env.state
        env.state = before_last.copy()
        from_fk = env._kinematics()
        env.state = saved
        env.kinematics_from_sensors = True
        for f in ("feet_z", "sole_vel_w"):
            np.testing.assert_allclose(getattr(from_sensors, f), getattr(from_fk, f), atol=1e-9, err_msg=f"step {k}: {f}")
        # the lateral sole offset mixes the sensor instant (soles) with the returned state (pelvis)
        assert np.abs(from_sensors.feet_y_h - from_fk.feet_y_h).max() < 0.01
    env._reset_ids(np.arange(4))
    reset = env._kinematics()
    env.kinematics_from_sensors = False
    np.testing.assert_allclose(reset.feet_z, env._kinematics().feet_z, atol=1e-9)
    np.testing.assert_allclose(reset.sole_vel_w, env._kinematics().sole_vel_w, atol=1e-9)


def test_episode_sums_carry_over_a_reward_stage_switch_by_name():
    from gad.env.rewards import active_weights

    env = H1Env(EnvConfig(num_envs=2, seed=1, random_start_step=False))
    zero = np.zeros((2, 19))
    for _ in range(3):
        env.step(zero)
    before = dict(zip(env.term_names, env.episode_sums.copy(), strict=True))
    env.set_stage(2)
    res = env.step(zero)
    assert set(env.term_names) == set(active_weights(env.cfg.rewards, 2)) and set(res.info.terms) == set(env.term_names)
    assert not res.done.any()
    for name, row in zip(env.term_names, env.episode_sums, strict=True):  # stage 1's sums go on, stage 2's start at 0
        assert np.isclose((row - before.get(name, 0.0)).mean(), res.info.terms[name], rtol=1e-9, atol=1e-12)
    stats = env._close_episodes(np.array([0]))
    assert stats is not None and set(stats.terms) == set(env.term_names)
    assert np.all(env.episode_sums[:, 0] == 0.0) and np.any(env.episode_sums[:, 1] != 0.0)


def test_an_env_without_the_visual_meshes_steps_as_one_with_them(monkeypatch):
    """The env's models leave out the H1's visual meshes (contype 0, massless): every state, sensor, reward and
    observation is the same, bit for bit, through falls and resets."""
    import gad.env.model as model

    spec = model.h1_spec
    monkeypatch.setattr(model, "h1_spec", lambda *a, **k: spec(*a, **{**k, "visual": True}))
    full = H1Env(EnvConfig(num_envs=16, seed=3))
    monkeypatch.setattr(model, "h1_spec", spec)
    bare = H1Env(EnvConfig(num_envs=16, seed=3))
    assert bare.m0.nmesh == 0 < full.m0.nmesh
    rng, ended = np.random.default_rng(0), 0
    for _ in range(80):
        a = torch.as_tensor(rng.uniform(-1, 1, (16, 19)).astype(np.float32))
        r_full, r_bare = full.step(a), bare.step(a)
        assert np.array_equal(full.state, bare.state) and np.array_equal(full.sens, bare.sens)
        assert torch.equal(r_full.reward, r_bare.reward) and torch.equal(r_full.obs.student, r_bare.obs.student)
        ended += int(r_full.done.sum())
    assert ended > 0
