"""Collection beside the update (``RunConfig.overlap``): one iteration of policy lag; methods that cannot refuse it;
the update's threads once the collection is back (``RunConfig.idle_threads``)."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from gad.checkpoint import load_checkpoint
from gad.env import EnvConfig, H1Env
from gad.env.observations import PRIVILEGED_DIM
from gad.errors import TrainingError
from gad.rl.collector import ThreadCollector
from gad.rl.method import Method
from gad.rl.networks import mlp_actor_critic
from gad.rl.overlap import IdleThreads
from gad.rl.ppo import PPO
from gad.rl.run_config import RunConfig
from gad.rl.runner import OnPolicyRunner
from gad.rl.teacher import smoke_config, train_teacher


def _fingerprint(module: torch.nn.Module) -> float:
    return float(sum(p.double().sum() for p in module.state_dict().values() if p.is_floating_point()))


def test_overlapped_collections_act_with_the_weights_of_one_update_before(tmp_path, monkeypatch):
    acted, trained, reference = [], [], []
    collect, update = OnPolicyRunner.collect, PPO.update

    def recording_collect(self, ac=None, deferred=None, gen=None, storage=None):
        acted.append(_fingerprint(ac if ac is not None else self.ac))
        return collect(self, ac, deferred, gen, storage)

    def recording_update(self, st, *a, **k):
        trained.append(_fingerprint(self.ac))  # the learner's weights before update j
        t, n = st.rewards.shape
        with torch.no_grad():  # the KL reference is the learner's own distribution, not the lagged collector's
            reference.append(torch.equal(st.mu, self.ac.distribution(st.actor_obs.reshape(t * n, -1)).mean.reshape(t, n, -1)))
        return update(self, st, *a, **k)

    monkeypatch.setattr(OnPolicyRunner, "collect", recording_collect)
    monkeypatch.setattr(PPO, "update", recording_update)
    cfg = smoke_config(str(tmp_path / "t"), envs=4, iterations=4)
    runner = train_teacher(replace(cfg, run=replace(cfg.run, overlap=True)))
    assert runner.it == 4 and len(trained) == 4
    assert len(acted) == 4  # no collection is started after the last update
    assert len(set(trained)) == 4  # every update changed the weights
    # batch 0 by the initial weights, batch k by the weights before update k - 1
    assert acted == pytest.approx([trained[0], trained[0], trained[1], trained[2]], rel=0, abs=0)
    assert all(reference)
    ck = load_checkpoint(tmp_path / "t" / "last.pt")
    assert int(ck["iteration"]) == 4
    assert _fingerprint_state(ck["model"]) == pytest.approx(_fingerprint(runner.ac), rel=1e-12)


def _fingerprint_state(state: dict[str, torch.Tensor]) -> float:
    return float(sum(p.double().sum() for p in state.values() if p.is_floating_point()))


def test_serial_collections_act_with_the_latest_weights(tmp_path, monkeypatch):
    acted, trained = [], []
    collect, update = OnPolicyRunner.collect, PPO.update
    monkeypatch.setattr(
        OnPolicyRunner, "collect", lambda self, ac=None: (acted.append(_fingerprint(self.ac)), collect(self, ac))[1]
    )
    monkeypatch.setattr(PPO, "update", lambda self, *a, **k: (trained.append(_fingerprint(self.ac)), update(self, *a, **k))[1])
    train_teacher(smoke_config(str(tmp_path / "t"), envs=4, iterations=3))
    assert acted == trained


def test_a_method_whose_rewards_read_its_updates_refuses_overlap(tmp_path):
    class Shaped(Method):
        concurrent_collection = False

    env = H1Env(EnvConfig(num_envs=2))
    ac = mlp_actor_critic(PRIVILEGED_DIM, PRIVILEGED_DIM, 19, (8,))
    with pytest.raises(TrainingError, match="overlap"):
        OnPolicyRunner(env, ac, Shaped(), RunConfig(log_dir=str(tmp_path), overlap=True))
    OnPolicyRunner(env, ac, Method(), RunConfig(log_dir=str(tmp_path), overlap=True))  # the teacher's PPO may


def test_overlapped_runs_of_one_seed_are_identical(tmp_path):
    runs = []
    for k in range(2):
        cfg = smoke_config(str(tmp_path / str(k)), envs=4, iterations=4)
        runs.append(train_teacher(replace(cfg, run=replace(cfg.run, overlap=True, keep_every=4))).ac.state_dict())
        assert (tmp_path / str(k) / "model_4.pt").exists()  # the last iteration's kept checkpoint is written
    assert all(torch.equal(runs[0][k], runs[1][k]) for k in runs[0])


class _Collection:
    """A collector whose collection in flight is done when the test says."""

    def __init__(self) -> None:
        self.finished = False

    def done(self) -> bool:
        return self.finished


def test_idle_threads_rise_only_once_the_collection_is_back_and_fall_at_the_next_one():
    before = torch.get_num_threads()
    collection = _Collection()
    threads = IdleThreads(collection, busy=1, idle=2)  # type: ignore[arg-type]
    try:
        threads.start()
        threads()
        assert torch.get_num_threads() == 1  # the collection still runs beside the update
        collection.finished = True
        threads()
        assert torch.get_num_threads() == 2
        collection.finished = False
        threads.start()  # the next collection submitted
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)


def test_an_overlapped_update_goes_on_with_the_idle_threads_after_its_collection(tmp_path, monkeypatch):
    seen: list[int] = []  # torch's threads at each PPO minibatch step
    step = PPO._step
    monkeypatch.setattr(PPO, "_step", lambda self, loss: (seen.append(torch.get_num_threads()), step(self, loss))[1])
    monkeypatch.setattr(ThreadCollector, "done", lambda self: True)  # each collection back before the first step ends
    cfg = smoke_config(str(tmp_path / "t"), envs=4, iterations=3)
    train_teacher(replace(cfg, run=replace(cfg.run, overlap=True, update_threads=1, idle_threads=2)))
    per_update = len(seen) // 3
    assert per_update == cfg.ppo.epochs * cfg.ppo.minibatches
    for k in range(3):
        assert seen[k * per_update] == 1  # started beside the collection
        assert set(seen[k * per_update + 1 : (k + 1) * per_update]) == {2}
    assert torch.get_num_threads() == cfg.run.torch_threads  # the run's own count after the loop
    with pytest.raises(ValueError, match="overlap"):
        RunConfig(idle_threads=2)
