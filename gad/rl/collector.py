"""Where an overlapped run's next collection runs: a worker thread, or a forked worker process.

Both collectors take the same requests (the behaviour weights, the env's curriculum settings, the method's
collector state) and give the same :class:`Collected` record; :func:`make_collector` picks one by
``RunConfig.collector``.

- :class:`ThreadCollector`: a thread of this process. MuJoCo's rollout and torch's kernels release the GIL,
  but the env's numpy work and the update's Python code take turns holding it.
- :class:`ProcessCollector`: a child forked from the runner once, with its own interpreter, so neither waits
  for the other's Python. The child owns the env from the fork on: every request carries what the learner's
  side moves (the weights, :class:`~gad.rl.curricula.CurriculumSettings`, ``Method.collector_state``), and
  every result carries the env's random state back for the checkpoints. The rollout's threads are started again
  in the child (a fork copies only the forking thread). CPU backend, platforms that fork (Linux); the child runs
  torch on one thread. With ``RunConfig.collector_updates`` the child also runs the method's own updates
  (``Method.collector_update``, before each collection but its first) and its ``learner_reward``, so the learner's
  update is PPO alone; :meth:`ProcessCollector.method_state` fetches the child's method state for a checkpoint.
"""

from __future__ import annotations

import copy
import multiprocessing as mp
import os
import signal
import time
import traceback
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import torch

from gad.env.backend import CPUBackend
from gad.env.records import Transition
from gad.errors import TrainingError
from gad.rl.curricula import CurriculumSettings, apply_settings, settings_of
from gad.rl.method import Method
from gad.rl.run_config import IterationStats
from motionkit.data.features import AMP_DIM

if TYPE_CHECKING:
    from multiprocessing.connection import Connection

    from gad.rl.networks import ActorCritic
    from gad.rl.ppo import Storage
    from gad.rl.runner import OnPolicyRunner  # the runner imports the overlapped loop, which imports this module


@dataclass
class Collected:
    """What one collection gives the learner."""

    storage: Storage
    last_values: torch.Tensor  # (N,) or (N, heads): the critic's values of the state after the last step
    stats: IterationStats
    transitions: list[Transition]  # each step's AMP transition, for the method's learner_reward
    seconds: float  # the collection's own wall time
    env_rng: dict | None  # a process collector's env random state after it (None: the runner's own env)
    method_logs: dict[str, float] = field(default_factory=dict)  # the logs of a collector_update before it


@dataclass(frozen=True)
class Request:
    """What a collection is to act with: the learner's side of the state it reads."""

    weights: dict[str, torch.Tensor]  # the behaviour network's state dict
    settings: CurriculumSettings  # the env's curriculum settings
    method_state: dict  # ``Method.collector_state()``


class Collector(Protocol):
    def submit(self, request: Request) -> None:
        """Start the next collection."""
        ...

    def result(self) -> Collected:
        """Wait for the collection in flight."""
        ...

    def done(self) -> bool:
        """Whether the collection in flight has finished (its result would not wait)."""
        ...

    def close(self) -> None: ...


def behaviour_copy(ac: ActorCritic) -> ActorCritic:
    """A gradient-free copy of ``ac`` to act with while ``ac`` trains."""
    return copy.deepcopy(ac).requires_grad_(False)


def request_of(runner: OnPolicyRunner) -> Request:
    """The request for a collection by ``runner``'s current weights (copied: the update goes on changing them), env
    settings and method."""
    weights = {k: v.detach().clone() for k, v in runner.ac.state_dict().items()}
    return Request(weights, settings_of(runner.env), runner.method.collector_state())


def add_learner_reward(method: Method, collected: Collected) -> None:
    """Add ``method``'s ``learner_reward`` of the collection's transitions to its rewards and shaping logs."""
    extra, shaping = method.learner_reward(collected.transitions)
    if extra is not None:
        collected.storage.rewards += extra.to(collected.storage.rewards.device)
        collected.stats.shaping.update(shaping)


def _collect(
    runner: OnPolicyRunner, behaviour: ActorCritic, gen: torch.Generator, request: Request, storage: Storage | None = None
) -> Collected:
    behaviour.load_state_dict(request.weights)
    t0 = time.perf_counter()
    deferred: list[Transition] = []
    st, last_v, stats = runner.collect(behaviour, deferred, gen, storage)
    return Collected(st, last_v, stats, deferred, time.perf_counter() - t0, None)


class ThreadCollector:
    """Collections on one worker thread of this process (see the module doc)."""

    def __init__(self, runner: OnPolicyRunner, gen: torch.Generator) -> None:
        self.runner, self.gen = runner, gen
        self.behaviour = behaviour_copy(runner.ac)
        self.pool = ThreadPoolExecutor(1, thread_name_prefix="collect")
        self.pending: Future[Collected] | None = None

    def submit(self, request: Request) -> None:
        self.pending = self.pool.submit(_collect, self.runner, self.behaviour, self.gen, request)

    def result(self) -> Collected:
        assert self.pending is not None, "result() before submit()"
        return self.pending.result()

    def done(self) -> bool:
        return self.pending is not None and self.pending.done()

    def close(self) -> None:
        self.pool.shutdown(wait=True)


METHOD_STATE = "method_state"
"""The request ``(METHOD_STATE, last)`` for the child's ``Method.state_dict()`` (between collections), after the run's
last ``Method.collector_update`` where ``last``; the answer is the state and that update's logs."""


@dataclass(frozen=True)
class Reply:
    """A collector process's answer beside the shared buffers it wrote."""

    last_values: torch.Tensor
    stats: IterationStats
    transitions: int  # how many transitions it wrote
    seconds: float
    env_rng: dict
    method_logs: dict[str, float]


@dataclass
class SharedBuffers:
    """A collection's storage and AMP transitions in shared memory, written by the child in place (two of them
    alternate: the child fills one while the learner reads the other)."""

    storage: Storage
    amp_s: torch.Tensor  # (T, N, 47)
    amp_s_next: torch.Tensor  # (T, N, 47)
    command: torch.Tensor  # (T, N, 3) float64

    @staticmethod
    def of(runner: OnPolicyRunner) -> SharedBuffers:
        st = runner.new_storage()
        for value in vars(st).values():
            if isinstance(value, torch.Tensor):
                value.share_memory_()
        t, n = st.rewards.shape[:2]
        z = lambda *shape, dtype=torch.float32: torch.zeros(*shape, dtype=dtype).share_memory_()
        return SharedBuffers(st, z(t, n, AMP_DIM), z(t, n, AMP_DIM), z(t, n, 3, dtype=torch.float64))

    def put(self, transitions: list[Transition]) -> None:
        """Write a collection's transitions (child)."""
        for k, tr in enumerate(transitions):
            self.amp_s[k], self.amp_s_next[k] = tr.amp_s, tr.amp_s_next
            self.command[k] = torch.as_tensor(tr.command)

    def taken(self, count: int) -> tuple[Storage, list[Transition]]:
        """The learner's view: a storage record of its own over the shared tensors (the learner may replace its
        fields), and copies of the first ``count`` transitions (a replay may keep them)."""
        st = copy.copy(self.storage)
        trs = [
            Transition(self.amp_s[k].clone(), self.amp_s_next[k].clone(), self.command[k].numpy().copy()) for k in range(count)
        ]
        return st, trs


def _die_with_parent() -> None:
    """Linux: the kernel ends this process when its parent dies (a learner killed by a signal or out of memory)."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass  # elsewhere the closed pipe ends it at its next request


def _serve(runner: OnPolicyRunner, gen: torch.Generator, conn: Connection, buffers: tuple[SharedBuffers, ...]) -> None:
    """The child's loop: a collection per request until ``None``, into the buffers in turn."""
    for sig in (signal.SIGINT, signal.SIGTERM):  # the learner stops the child: a Ctrl-C reaches the process group
        signal.signal(sig, signal.SIG_IGN)
    _die_with_parent()
    torch.set_num_threads(1)
    backend = runner.env.backend
    if isinstance(backend, CPUBackend):
        backend.restart_threads()
    behaviour = behaviour_copy(runner.ac)
    method, updates = runner.method, runner.run.collector_updates
    if updates:
        method.side = "collector"
        method.forked()
    ships = method.reads_transitions and not updates
    k = 0  # collections so far: the buffer of the next
    while True:
        request = conn.recv()
        if request is None:
            return
        if isinstance(request, tuple) and request[0] == METHOD_STATE:
            last_logs = method.collector_update(None) if request[1] else {}  # the run's last update, after its last collection
            conn.send(("ok", (method.state_dict(), last_logs)))
            continue
        buf = buffers[k % len(buffers)]
        apply_settings(runner.env, request.settings)  # a thread shares the learner's env and method; the child does not
        method.load_collector_state(request.method_state)
        logs = method.collector_update(request.weights) if updates and k > 0 else {}
        out = _collect(runner, behaviour, gen, request, buf.storage)
        if updates:
            add_learner_reward(method, out)
        count = len(out.transitions) if ships else 0
        buf.put(out.transitions[:count])
        rng = dict(runner.env.rng.bit_generator.state)
        conn.send(("ok", Reply(out.last_values, out.stats, count, out.seconds, rng, logs)))
        k += 1


class ProcessCollector:
    """Collections in a child forked from ``runner`` now (see the module doc). After the run, ``runner.env`` is the
    env as it was at the fork (its settings and random state excepted): the child stepped its own copy."""

    def __init__(self, runner: OnPolicyRunner, gen: torch.Generator) -> None:
        if not isinstance(runner.env.backend, CPUBackend):
            raise TrainingError("run.collector=process needs the CPU backend (JAX does not survive a fork)")
        if runner.device.type != "cpu":
            raise TrainingError("run.collector=process needs the learner on the CPU (its batches are shared CPU memory)")
        if "fork" not in mp.get_all_start_methods():
            raise TrainingError("run.collector=process forks the runner, which this platform cannot: use run.collector=thread")
        self.buffers = (SharedBuffers.of(runner), SharedBuffers.of(runner))
        self.k = self.in_flight = 0
        self.state_asked = False
        ctx = mp.get_context("fork")
        self.conn, child = ctx.Pipe()
        args = (runner, gen, child, self.conn, self.buffers)
        self.proc = ctx.Process(target=self._child, args=args, daemon=True, name="gad-collector")
        self.proc.start()
        child.close()

    @staticmethod
    def _child(
        runner: OnPolicyRunner, gen: torch.Generator, conn: Connection, parent_end: Connection, buffers: tuple[SharedBuffers, ...]
    ) -> None:
        parent_end.close()  # the fork copied it: closed here, the pipe ends when the learner does
        code = 0
        try:
            _serve(runner, gen, conn, buffers)
        except EOFError:
            code = 1  # the learner is gone
        except BaseException:
            code = 1
            try:
                conn.send(("error", traceback.format_exc(limit=8)))
            except OSError:
                pass
        finally:
            conn.close()
            os._exit(code)  # no destructors: the parent's simulator threads and loggers were copied, not started

    def submit(self, request: Request) -> None:
        self.conn.send(request)
        self.in_flight += 1

    def _receive(self):
        while not self.conn.poll(1.0):  # not one blocking recv: a child that died is noticed
            if not self.proc.is_alive():
                raise TrainingError(f"the collector process ended (exit code {self.proc.exitcode})")
        try:
            status, out = self.conn.recv()
        except EOFError:
            self.proc.join(timeout=5)  # its pipe closed as it ended: wait for the exit code (negative: the signal)
            raise TrainingError(f"the collector process ended (exit code {self.proc.exitcode})") from None
        if status != "ok":
            raise TrainingError(f"the collector process failed:\n{out}")
        return out

    def result(self) -> Collected:
        self.in_flight -= 1
        out = self._receive()
        buf = self.buffers[self.k % len(self.buffers)]
        self.k += 1
        st, transitions = buf.taken(out.transitions)
        return Collected(st, out.last_values, out.stats, transitions, out.seconds, out.env_rng, out.method_logs)

    def ask_method_state(self, last: bool = False) -> None:
        """Ask for the child's ``Method.state_dict()`` (between collections), after the run's last
        ``Method.collector_update`` where ``last`` (it runs beside the learner's update); :meth:`method_state` takes it."""
        if self.in_flight or self.state_asked:
            raise TrainingError("the collector's method state was asked for during a collection")
        self.conn.send((METHOD_STATE, last))
        self.state_asked = True

    def method_state(self) -> tuple[dict, dict[str, float]]:
        """The child's ``Method.state_dict()`` and the logs of the last update :meth:`ask_method_state` asked for ({}
        without one; asked for now unless it was)."""
        if not self.state_asked:
            self.ask_method_state()
        self.state_asked = False
        return self._receive()

    def done(self) -> bool:
        return self.in_flight > 0 and self.conn.poll(0)

    def close(self) -> None:
        if self.proc.is_alive():
            try:
                if self.in_flight and self.conn.poll(60):  # a collection the learner stopped waiting for
                    self.conn.recv()
                if self.state_asked and self.conn.poll(60):  # a method state it did not take
                    self.conn.recv()
                self.conn.send(None)
            except (BrokenPipeError, EOFError, OSError):
                pass
            self.proc.join(timeout=10)
            if self.proc.is_alive():
                self.proc.kill()  # it ignores SIGTERM
        self.proc.join()
        self.conn.close()


def make_collector(runner: OnPolicyRunner, gen: torch.Generator) -> Collector:
    """The collector ``runner.run.collector`` names (``RunConfig`` checked the name)."""
    return ProcessCollector(runner, gen) if runner.run.collector == "process" else ThreadCollector(runner, gen)
