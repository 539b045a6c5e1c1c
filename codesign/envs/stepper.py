"""Step many instances of one registered env, in this process or split over workers.

A stepper owns ``n`` Gymnasium envs made with ``gymnasium.make(env_id)`` (their time
limit included) and steps them all with one call, writing observations, rewards, flags,
robustness and success into preallocated numpy arrays. :class:`LocalStepper` loops in
the calling process; :class:`ShardedStepper` splits the envs over worker processes that
communicate through shared memory and pipes, so a 2-core machine steps physics on both
cores. Both give identical results for the same seeds.

No torch here: workers import only numpy, gymnasium and the env modules (started with
``spawn``, a worker costs about half a second to start).
"""

from __future__ import annotations

import itertools
import multiprocessing as mp
import pickle
from collections.abc import Sequence
from multiprocessing.connection import Connection
from multiprocessing.shared_memory import SharedMemory
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = ["LocalStepper", "ShardedStepper", "StepBuffers", "make_stepper"]


class StepBuffers:
    """The arrays one batched step writes: ``obs`` (n x obs_dim, float32), ``reward``
    (float32), ``terminated``, ``truncated``, ``success`` (bool), ``robustness``
    (float64), all of length n. They live in shared memory when ``shm`` is given."""

    FIELDS = ("reward", "terminated", "truncated", "success", "robustness")

    def __init__(
        self, n: int, obs_dim: int, act_dim: int, shm: SharedMemory | None = None
    ):
        specs = [
            ("obs", (n, obs_dim), np.float32),
            ("action", (n, act_dim), np.float32),
            ("reward", (n,), np.float32),
            ("terminated", (n,), np.bool_),
            ("truncated", (n,), np.bool_),
            ("success", (n,), np.bool_),
            ("robustness", (n,), np.float64),
        ]
        sizes = [int(np.prod(shape)) * np.dtype(dt).itemsize for _, shape, dt in specs]
        self.nbytes = sum(-(-s // 8) * 8 for s in sizes)
        buf = None if shm is None else shm.buf
        offset = 0
        for (name, shape, dt), size in zip(specs, sizes, strict=True):
            if buf is None:
                arr: np.ndarray = np.zeros(shape, dtype=dt)
            else:
                arr = np.ndarray(shape, dtype=dt, buffer=buf, offset=offset)
            setattr(self, name, arr)
            offset += -(-size // 8) * 8

    obs: np.ndarray
    action: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    success: np.ndarray
    robustness: np.ndarray


def _make_envs(env_id: str, n: int, kwargs: dict[str, Any]) -> list[gym.Env]:
    import codesign.envs  # noqa: F401  (registers the environments in workers too)

    return [gym.make(env_id, disable_env_checker=True, **kwargs) for _ in range(n)]


def _step_range(envs: Sequence[gym.Env], b: StepBuffers, lo: int) -> None:
    for k, env in enumerate(envs):
        i = lo + k
        o, r, te, tr, info = env.step(b.action[i])
        b.obs[i] = o
        b.reward[i] = r
        b.terminated[i] = te
        b.truncated[i] = tr
        b.success[i] = info["is_success"]
        b.robustness[i] = info["robustness"]


def _reset_range(
    envs: Sequence[gym.Env],
    b: StepBuffers,
    lo: int,
    jobs: Sequence[tuple[int, int | None]],
    options: dict[str, Any] | None,
) -> None:
    for i, seed in jobs:
        o, _ = envs[i - lo].reset(seed=seed, options=options)
        b.obs[i] = o


class LocalStepper:
    """Steps ``n`` envs in the calling process.

    Args:
        env_id: Registered env id.
        n: Number of envs.
        env_kwargs: Constructor keyword arguments for every env.
    """

    def __init__(self, env_id: str, n: int, env_kwargs: dict[str, Any] | None = None):
        self.envs = _make_envs(env_id, n, dict(env_kwargs or {}))
        base = self.envs[0].unwrapped
        self.obs_dim = int(np.prod(base.observation_space.shape or (1,)))
        self.act_dim = int(np.prod(base.action_space.shape or (1,)))
        self.n = n
        self.buffers = StepBuffers(n, self.obs_dim, self.act_dim)

    def step(self) -> None:
        """Step every env with ``buffers.action``; results land in ``buffers``."""
        _step_range(self.envs, self.buffers, 0)

    def reset(
        self,
        jobs: Sequence[tuple[int, int | None]],
        options: dict[str, Any] | None = None,
    ) -> None:
        """Reset envs ``i`` with seeds: ``jobs = [(i, seed or None), ...]``."""
        _reset_range(self.envs, self.buffers, 0, jobs, options)

    def snapshot(self) -> list[bytes]:
        return [pickle.dumps(env) for env in self.envs]

    def restore(self, states: Sequence[bytes]) -> None:
        for env in self.envs:
            env.close()
        self.envs = [pickle.loads(s) for s in states]

    def close(self) -> None:
        for env in self.envs:
            env.close()


def _worker(
    conn: Connection,
    shm_name: str,
    env_id: str,
    n: int,
    obs_dim: int,
    act_dim: int,
    lo: int,
    hi: int,
    env_kwargs: dict[str, Any],
) -> None:
    shm = SharedMemory(name=shm_name)
    b = None
    try:
        b = StepBuffers(n, obs_dim, act_dim, shm)
        envs = _make_envs(env_id, hi - lo, env_kwargs)
        conn.send(("ready", None))
        while True:
            cmd, arg = conn.recv()
            if cmd == "step":
                _step_range(envs, b, lo)
                conn.send(("ok", None))
            elif cmd == "reset":
                jobs, options = arg
                _reset_range(envs, b, lo, jobs, options)
                conn.send(("ok", None))
            elif cmd == "snapshot":
                conn.send(("ok", [pickle.dumps(env) for env in envs]))
            elif cmd == "restore":
                for env in envs:
                    env.close()
                envs = [pickle.loads(s) for s in arg]
                conn.send(("ok", None))
            elif cmd == "close":
                for env in envs:
                    env.close()
                conn.send(("ok", None))
                return
    except Exception as exc:  # report, then let the parent raise
        try:
            conn.send(("error", f"{type(exc).__name__}: {exc}"))
        except (BrokenPipeError, OSError):
            pass
    finally:
        del b
        shm.close()


class ShardedStepper:
    """Steps ``n`` envs split over ``n_workers`` processes (shared-memory buffers).

    The interface is :class:`LocalStepper`'s. Close it (or use it as a context
    manager): workers are daemons, but their shared memory is freed by ``close``.
    """

    def __init__(
        self,
        env_id: str,
        n: int,
        n_workers: int,
        env_kwargs: dict[str, Any] | None = None,
    ):
        if not 1 <= n_workers <= n:
            raise ValueError(f"n_workers must lie in [1, n={n}], got {n_workers}")
        probe = _make_envs(env_id, 1, dict(env_kwargs or {}))[0]
        self.obs_dim = int(np.prod(probe.unwrapped.observation_space.shape or (1,)))
        self.act_dim = int(np.prod(probe.unwrapped.action_space.shape or (1,)))
        probe.close()
        self.n = n
        size = StepBuffers(n, self.obs_dim, self.act_dim).nbytes
        self._shm = SharedMemory(create=True, size=max(8, size))
        self.buffers = StepBuffers(n, self.obs_dim, self.act_dim, self._shm)
        bounds = np.linspace(0, n, n_workers + 1).round().astype(int)
        self._ranges = [(int(a), int(b)) for a, b in itertools.pairwise(bounds)]
        ctx = mp.get_context("spawn")
        self._conns: list[Connection] = []
        self._procs = []
        for lo, hi in self._ranges:
            parent, child = ctx.Pipe()
            proc = ctx.Process(
                target=_worker,
                daemon=True,
                args=(
                    child,
                    self._shm.name,
                    env_id,
                    n,
                    self.obs_dim,
                    self.act_dim,
                    lo,
                    hi,
                    dict(env_kwargs or {}),
                ),
            )
            proc.start()
            child.close()
            self._conns.append(parent)
            self._procs.append(proc)
        self._closed = False
        self._gather()

    def _gather(self) -> list[Any]:
        out = []
        for conn in self._conns:
            status, payload = conn.recv()
            if status == "error":
                self.close()
                raise RuntimeError(f"env worker failed: {payload}")
            out.append(payload)
        return out

    def step(self) -> None:
        for conn in self._conns:
            conn.send(("step", None))
        self._gather()

    def reset(
        self,
        jobs: Sequence[tuple[int, int | None]],
        options: dict[str, Any] | None = None,
    ) -> None:
        for (lo, hi), conn in zip(self._ranges, self._conns, strict=True):
            conn.send(("reset", ([j for j in jobs if lo <= j[0] < hi], options)))
        self._gather()

    def snapshot(self) -> list[bytes]:
        for conn in self._conns:
            conn.send(("snapshot", None))
        return [s for part in self._gather() for s in part]

    def restore(self, states: Sequence[bytes]) -> None:
        for (lo, hi), conn in zip(self._ranges, self._conns, strict=True):
            conn.send(("restore", list(states[lo:hi])))
        self._gather()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for conn in self._conns:
            try:
                conn.send(("close", None))
                conn.recv()
            except (BrokenPipeError, EOFError, OSError):
                pass
        for proc in self._procs:
            proc.join(timeout=5)
            if proc.is_alive():
                proc.kill()
        del self.buffers
        self._shm.close()
        self._shm.unlink()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: best effort
            pass


def make_stepper(
    env_id: str, n: int, n_workers: int = 1, env_kwargs: dict[str, Any] | None = None
) -> LocalStepper | ShardedStepper:
    """A :class:`LocalStepper` for one worker, else a :class:`ShardedStepper`."""
    if n_workers <= 1:
        return LocalStepper(env_id, n, env_kwargs)
    return ShardedStepper(env_id, n, n_workers, env_kwargs)
