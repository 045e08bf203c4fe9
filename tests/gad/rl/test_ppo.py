"""PPO pieces against hand-computed values; normaliser; checkpoint round trip."""

from __future__ import annotations

import math

import torch

from gad.rl.networks import RunningNorm, mlp_actor_critic
from gad.rl.ppo import PPO, compute_gae, ppo_losses


def test_gae_by_hand():
    # two steps, one env, episode ends after step 0
    r = torch.tensor([[1.0], [2.0]])
    v = torch.tensor([[0.5], [1.0]])
    d = torch.tensor([[True], [False]])
    last = torch.tensor([3.0])
    g, lam = 0.9, 0.8
    adv, ret = compute_gae(r, v, d, last, g, lam)
    # step 1: delta = 2 + 0.9*3 - 1 = 3.7 ; step 0 is terminal: delta = 1 - 0.5 = 0.5 (no bootstrap, no carry)
    assert torch.allclose(adv[:, 0], torch.tensor([0.5, 3.7]))
    # without the terminal: adv0 = 0.5 + 0.9*1.0 ... = (1 + 0.9*1 - 0.5) + 0.9*0.8*3.7
    adv2, _ = compute_gae(r, v, torch.zeros_like(d), last, g, lam)
    assert math.isclose(float(adv2[0, 0]), (1 + 0.9 * 1.0 - 0.5) + 0.9 * 0.8 * 3.7, rel_tol=1e-6)
    assert torch.allclose(ret, adv + v)


def test_ppo_losses_by_hand():
    old = torch.tensor([0.0, 0.0])
    new = torch.log(torch.tensor([1.5, 0.5]))  # ratios 1.5 and 0.5
    adv = torch.tensor([1.0, -1.0])
    v = torch.tensor([1.0, 0.0])
    v_old = torch.tensor([0.0, 0.0])
    ret = torch.tensor([2.0, 1.0])
    out = ppo_losses(new, old, adv, v, v_old, ret, clip=0.2, clip_value=True)
    # sample 0: min(1.5*1, 1.2*1) = 1.2 ; sample 1: min(0.5*-1, 0.8*-1) = -0.8 -> loss = -(1.2 - 0.8)/2
    assert math.isclose(float(out["surrogate"]), -0.2, rel_tol=1e-6)
    # value: clipped v0 = 0.2 -> max((1-2)^2, (0.2-2)^2) = 3.24 ; v1: max(1, 1) = 1 -> mean 2.12
    assert math.isclose(float(out["value"]), 2.12, rel_tol=1e-6)


def test_running_norm_converges_to_gaussian():
    torch.manual_seed(0)
    n = RunningNorm(3)
    for _ in range(50):
        n.update(torch.randn(1000, 3) * torch.tensor([1.0, 2.0, 0.5]) + torch.tensor([3.0, -1.0, 0.0]))
    assert torch.allclose(n.mean, torch.tensor([3.0, -1.0, 0.0]), atol=0.05)
    assert torch.allclose(n.var.sqrt(), torch.tensor([1.0, 2.0, 0.5]), atol=0.05)


def test_checkpoint_round_trip_restores_normalisation(tmp_path):
    ac = mlp_actor_critic(5, 7, 2, (16,))
    ac.actor_norm.update(torch.randn(100, 5) * 4 + 2)
    ac.critic_norm.update(torch.randn(100, 7) - 3)
    torch.save(ac.state_dict(), tmp_path / "ck.pt")
    ac2 = mlp_actor_critic(5, 7, 2, (16,))
    ac2.load_state_dict(torch.load(tmp_path / "ck.pt"))
    x = torch.randn(4, 5)
    assert torch.allclose(ac.act_mean(x), ac2.act_mean(x))
    assert torch.equal(ac.actor_norm.mean, ac2.actor_norm.mean) and torch.equal(ac.critic_norm.var, ac2.critic_norm.var)


def test_optimiser_state_of_an_unfused_optimiser_loads_fused():
    """A state saved without fused Adam (older checkpoints) loads into the fused optimisers with its moments
    and step counts, and they stay fused."""
    old = PPO(mlp_actor_critic(4, 4, 2))
    old.opt = torch.optim.Adam(old.actor_params, lr=1e-3)
    old.critic_opt = torch.optim.Adam(old.critic_params, lr=1e-3)
    for p in old.actor_params + old.critic_params:
        p.grad = torch.ones_like(p)
    old.opt.step()
    old.critic_opt.step()
    new = PPO(mlp_actor_critic(4, 4, 2))
    new.load_state_dict(old.state_dict())
    for opt in (new.opt, new.critic_opt):
        assert opt.param_groups[0]["fused"] is True
        first = opt.param_groups[0]["params"][0]
        assert float(opt.state[first]["step"]) == 1.0
        assert torch.allclose(opt.state[first]["exp_avg"], torch.full_like(first, 0.1))
    for p in new.actor_params:
        p.grad = torch.ones_like(p)
    new.opt.step()  # the fused kernel on the loaded moments
    assert float(new.opt.state[new.actor_params[0]]["step"]) == 2.0


def test_gae_per_value_head_is_the_one_head_gae_of_each_column():
    from gad.rl.ppo import compute_gae

    g = torch.Generator().manual_seed(0)
    r, v = torch.randn(6, 4, 3, generator=g), torch.randn(6, 4, 3, generator=g)
    dones = torch.zeros(6, 4, dtype=torch.bool)
    dones[2, 1] = dones[4, 3] = True
    last = torch.randn(4, 3, generator=g)
    adv, ret = compute_gae(r, v, dones, last, 0.9, 0.8)
    for k in range(3):
        a1, r1 = compute_gae(r[..., k], v[..., k], dones, last[:, k], 0.9, 0.8)
        torch.testing.assert_close(adv[..., k], a1)
        torch.testing.assert_close(ret[..., k], r1)


def test_combined_advantages_weigh_each_source_whatever_its_scale():
    from gad.rl.ppo import combine_advantages

    g = torch.Generator().manual_seed(1)
    a = torch.randn(50, 8, generator=g)
    adv = torch.stack([a, 100.0 * a + 3.0, torch.randn(50, 8, generator=g)], -1)  # a large-scale copy of the first source
    z = (a - a.mean()) / (a.std() + 1e-8)
    out = combine_advantages(adv, (0.5, 0.5, 0.0))
    torch.testing.assert_close(out, z, atol=1e-4, rtol=1e-4)  # the copy counts as much as the source, not 100 times
    try:
        combine_advantages(adv, (1.0, 1.0))
    except ValueError as e:
        assert "3 value heads but 2" in str(e)
    else:
        raise AssertionError("a weight per head is required")


def test_ppo_updates_a_critic_of_several_heads():
    from dataclasses import replace

    from gad.rl.ppo import PPOConfig, Storage

    ac = mlp_actor_critic(5, 5, 2, hidden=(16,))
    ac2 = type(ac)(ac.actor, 5, 5, 2, (16,), 1.0, value_heads=2)
    st = Storage(8, 4, 5, 5, 2, heads=2)
    g = torch.Generator().manual_seed(2)
    st.actor_obs, st.critic_obs = torch.randn(8, 4, 5, generator=g), torch.randn(8, 4, 5, generator=g)
    st.actions = torch.randn(8, 4, 2, generator=g)
    with torch.no_grad():
        d = ac2.distribution(st.actor_obs.reshape(32, 5))
        st.logp = d.log_prob(st.actions.reshape(32, 2)).sum(-1).reshape(8, 4)
        st.mu = d.mean.reshape(8, 4, 2)
        st.values = ac2.value(st.critic_obs.reshape(32, 5)).reshape(8, 4, 2)
    st.rewards = torch.stack([torch.ones(8, 4), 5.0 * torch.ones(8, 4)], -1)
    before = ac2.value(st.critic_obs.reshape(32, 5)).detach()
    ppo = PPO(ac2, replace(PPOConfig(), advantage_weights=(0.5, 0.5), epochs=20, critic_lr=1e-2))
    logs = ppo.update(st, torch.zeros(4, 2))
    after = ac2.value(st.critic_obs.reshape(32, 5)).detach()
    assert math.isfinite(logs["value"]) and after.shape == (32, 2)
    assert float(after[:, 1].mean() - after[:, 0].mean()) > float(before[:, 1].mean() - before[:, 0].mean()) + 1.0  # heads apart


def test_the_update_reads_each_observation_through_the_normalisers_as_collected():
    from dataclasses import replace

    from gad.rl.ppo import PPOConfig, Storage

    ac = mlp_actor_critic(6, 7, 3, hidden=(16,))
    with torch.no_grad():  # statistics far from the identity: a missing or doubled normalisation shows
        ac.actor_norm.mean.fill_(5.0)
        ac.actor_norm.var.fill_(9.0)
        ac.critic_norm.mean.fill_(-4.0)
        ac.critic_norm.var.fill_(0.25)
    g = torch.Generator().manual_seed(4)
    st = Storage(8, 4, 6, 7, 3)
    st.actor_obs = 5.0 + 3.0 * torch.randn(8, 4, 6, generator=g)
    st.critic_obs = -4.0 + 0.5 * torch.randn(8, 4, 7, generator=g)
    st.actions = torch.randn(8, 4, 3, generator=g)
    st.rewards = torch.randn(8, 4, generator=g)
    with torch.no_grad():
        d = ac.distribution(st.actor_obs.reshape(32, 6))
        st.logp = d.log_prob(st.actions.reshape(32, 3)).sum(-1).reshape(8, 4)
        st.mu = d.mean.reshape(8, 4, 3)
        st.values = ac.value(st.critic_obs.reshape(32, 7)).reshape(8, 4)
        ret = compute_gae(st.rewards, st.values, st.dones, torch.zeros(4), 0.99, 0.95)[1]
    frozen = replace(PPOConfig(), lr=0.0, critic_lr=0.0, entropy_coef=0.0)  # no step: the batch is read as it is
    logs = PPO(ac, frozen).update(st, torch.zeros(4))
    assert logs["kl"] < 1e-10  # the policy the update reads is the one that collected
    assert math.isclose(logs["value"], float(((st.values - ret) ** 2).mean()), rel_tol=1e-4)  # and so is the critic
