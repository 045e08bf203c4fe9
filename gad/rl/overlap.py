"""Collection beside the update: the next iteration's steps are simulated while PPO updates on the last ones.

With ``RunConfig.overlap`` the runner keeps a collector (:mod:`gad.rl.collector`: a worker thread or a forked
process) that acts with a second copy of the actor-critic, the behaviour network. Each iteration waits for the
collection in flight, moves the curricula and writes the due checkpoints (the env is idle then), sends the trained
weights to the behaviour network, starts the next collection, and updates on the batch it waited for. The batch an update uses was therefore
collected by the weights of one update before: one iteration of policy lag, which PPO's ratio to the stored
log-probabilities (and its clip) accounts for. The KL that sets the adaptive learning rate is measured from the
weights the update starts from, as in a serial run (:func:`start_from_learner`), so the lag does not lower the rate.
The collector draws its actions from its own generator (seeded from the run's seed), so a run is reproducible;
a thread and a process (``RunConfig.collector``) train the same weights.

With ``RunConfig.idle_threads`` the update runs on ``update_threads`` while the collection beside it goes on and on
``idle_threads`` from the first check after it is back (:class:`IdleThreads`, checked after each PPO minibatch; the
method's updates that follow keep what the last check set): the collector's core would wait for the update otherwise. When the switch comes
depends on the machine's timing, so a run is reproducible bit for bit only where torch's kernels give the same
floats on both thread counts; torch's CPU build of the recipe's networks does on the machine of docs/benchmarks.md,
but BLAS libraries do not promise it.

With ``RunConfig.collector_updates`` (a collector process) the child also runs the method's own updates before each
collection (a student's teacher stream and discriminators) and pays its collection's discriminator rewards, in the
order the learner runs them otherwise, so the run trains the same weights and discriminators; the learner's update is
PPO alone, the run's last discriminator steps run in the child beside the last PPO update, and every save first takes
the child's method state (a non-finite discriminator loss stops the run before it). A discriminator's logs then come
with the collection after its update: one row later (the last row has the last update's). The child runs torch on one
thread, so the two schedules give the same floats where the update's threads (``update_threads``, ``idle_threads``) are
one too, or where torch's kernels give the same floats on both counts. After the run the learner's copy of the method
holds the child's discriminators and optimisers, not its replays or teacher stream.

In the log, ``collect_s`` is a collection's own time, ``before_s`` the wait for it, and ``steps_per_s`` counts
an iteration's steps over its whole wall time. A checkpoint holds the weights after ``iteration`` updates and the env's state at the start of the next
collection; a resumed run collects that batch again (and ``stage1_last.pt`` is written before the update of the
iteration that switched the stage).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import torch

from gad.rl.collector import Collector, ProcessCollector, add_learner_reward, make_collector, request_of
from gad.rl.logger import RunLogger

if TYPE_CHECKING:
    from gad.rl.networks import ActorCritic
    from gad.rl.ppo import Storage
    from gad.rl.runner import OnPolicyRunner  # the runner imports this module


def start_from_learner(st: Storage, ac: ActorCritic) -> None:
    """Set the batch's reference means ``mu`` (what the update's KL, and so its adaptive rate, is measured from with
    the learner's std) to the learner's own on the batch's observations, as in a serial run, where the two are the
    same. The collecting policy's log-probabilities stay: PPO's ratio is to them."""
    t, n = st.rewards.shape[:2]
    with torch.no_grad():
        st.mu = ac.distribution(st.actor_obs.reshape(t * n, -1)).mean.reshape(t, n, -1)


class IdleThreads:
    """Torch's threads during an update beside a collection: ``busy`` from :meth:`start`, ``idle`` from the first call
    after the collector is done."""

    def __init__(self, collector: Collector, busy: int, idle: int) -> None:
        self.collector, self.busy, self.idle = collector, busy, idle
        self.raised = False

    def start(self) -> None:
        """A collection has been submitted: the update shares the cores with it."""
        torch.set_num_threads(self.busy)
        self.raised = False

    def __call__(self) -> None:
        if not self.raised and self.collector.done():
            torch.set_num_threads(self.idle)
            self.raised = True


def learn_overlapped(runner: OnPolicyRunner, logger: RunLogger | None, t_start: float, it0: int) -> None:
    """The runner's loop with each collection beside the previous update (see the module doc)."""
    r = runner
    if r.it >= r.run.iterations or r._stop_signal is not None:
        return
    gen = torch.Generator().manual_seed(r.run.seed + 1 + r.it)  # the collector's own: draws in a fixed order
    r.method.before_collect(r.it)  # e.g. the students' warm-start std, before the collector copies the weights
    collector: Collector = make_collector(r, gen)
    updates = None
    if isinstance(collector, ProcessCollector) and r.run.collector_updates:
        updates = ChildUpdates(r, collector)
        r.method.side = "learner"  # the child forked above runs the method's own updates
        r.before_save = updates.sync
    busy = r.run.update_threads or r.run.torch_threads
    torch.set_num_threads(busy)  # one pool for both threads: it is process-wide
    threads = IdleThreads(collector, busy, r.run.idle_threads) if r.run.idle_threads else None
    try:
        collector.submit(request_of(r))
        _loop(r, collector, logger, t_start, it0, threads, updates)  # its last iteration takes the child's method state
    finally:
        r.method.side, r.before_save = "both", None
        collector.close()
        torch.set_num_threads(r.run.torch_threads)


class ChildUpdates:
    """The learner's side of ``RunConfig.collector_updates``: the method state of the collector process that runs the
    method's own updates."""

    def __init__(self, runner: OnPolicyRunner, collector: ProcessCollector) -> None:
        self.runner, self.collector = runner, collector

    def sync(self) -> dict[str, float]:
        """Load the child's method state into the learner's method (for a save), after checking the logs of the last
        update asked for; those logs."""
        state, logs = self.collector.method_state()
        self.runner._check_finite(logs)
        self.runner.method.load_state_dict(state)
        return logs


def _loop(
    r: OnPolicyRunner,
    collector: Collector,
    logger: RunLogger | None,
    t_start: float,
    it0: int,
    threads: IdleThreads | None,
    updates: ChildUpdates | None,
) -> None:
    while True:
        t_begin = time.perf_counter()
        got = collector.result()
        r._check_finite(got.method_logs)  # the collector process's updates, before a save can take them
        st, stats = got.storage, got.stats
        t_wait = time.perf_counter() - t_begin
        if got.env_rng is not None:  # a collector process's env: the checkpoints keep its random state
            r.env.rng.bit_generator.state = got.env_rng
        # the env is idle: checkpoints of the updates so far, the curricula of what was collected, the next start
        if r.it > it0:
            r.periodic_saves()
        curricula_row = r.curricula.update(r.env, r.it + 1, stats, lambda: r.save("stage1_last.pt"))
        timed_out = r.time_up(t_start, say=False)
        stop = r.it + 1 >= r.run.iterations or r._stop_signal is not None or timed_out
        t0 = time.perf_counter()
        if not stop:
            r.method.before_collect(r.it + 1)  # e.g. the students' teacher stream and their std handover
            collector.submit(request_of(r))
        elif updates is not None:
            updates.collector.ask_method_state(last=True)  # the last discriminator steps, beside this PPO update
        if threads is not None:
            threads.start()
        if updates is None:  # else the collector process paid it
            add_learner_reward(r.method, got)
        start_from_learner(st, r.ac)
        logs = r.update(st, got.last_values, threads)
        logs.update(got.method_logs)
        if stop and updates is not None:
            logs.update(updates.sync())
        t_update = time.perf_counter() - t0
        r.it += 1
        row = r._row(st, stats, logs, got.seconds, t_update, 0.0)
        row["steps_per_s"] = round(st.rewards.shape[0] * st.rewards.shape[1] / (time.perf_counter() - t_begin), 1)
        row["before_s"] = round(t_wait, 3)  # the wait for the collection in flight
        row.update(curricula_row)
        r.log_row(logger, row, t_start, it0)
        if stop:
            r.periodic_saves()  # the last iteration's, as a serial run writes them
            if timed_out:
                print(f"time limit reached at iteration {r.it}", flush=True)
            break
