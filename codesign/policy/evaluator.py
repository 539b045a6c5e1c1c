"""The frozen policy as a black box: performance scores of design-task pairs (SPEC §5).

``PolicyEvaluator.evaluate(pairs)`` runs N rollouts of the frozen universal policy on
each pair δ = (d, h) under the disturbance σ_ε and returns, per pair,

    S_w(δ) = w · mean(q_suc) + (1 − w) · mean(q_rob)

with q_suc the per-rollout success indicator and q_rob the per-rollout mean of the step
robustness over the steps where the object is engaged with the tool (robustness > 0),
0 if never engaged; standard errors come with every mean.

Seeds (common random numbers): rollout j of a pair on task h is seeded by
``SeedSequence([seed, stream, key(h), j])`` — the evaluator's seed, the rollout index
and the task, but *not* the design. Two designs on the same task therefore meet the same
initial states and the same disturbance draws, so their difference is the design's
effect, not noise; and evaluating the same pair twice gives identical scores.

Actions: the optimisers use the deterministic (mean) action by default. The stochastic
policy was useful for exploration during training; for scoring designs its action noise
only adds variance to S_w (the GP's observation noise) without reflecting the design,
while the disturbance σ_ε keeps the rollouts random. ``deterministic=False`` samples
``loc + scale·ε`` from a per-rollout generator, so results stay reproducible however the
rollouts are batched.

q_rob can cost more than the rest of a rollout (Scoop's energy-margin estimates: about
2.8x the CPU per step of a trained policy's rollouts). With ``w = 1`` the score does not
read it, and ``robustness=False`` skips it (the env's ``robustness_off_kwargs``): the
same successes and scores, with q_rob and each rollout's robustness NaN (and returns
without the robustness reward term). :func:`~codesign.experiments.optimize_design`
does this for ``w = 1``.

Every rollout is counted: :attr:`PolicyEvaluator.rollouts` for ``evaluate`` (the
currency in which optimisers are compared) and :attr:`PolicyEvaluator.test_rollouts`
for :meth:`PolicyEvaluator.test_success` and :meth:`PolicyEvaluator.test_results`.
:meth:`PolicyEvaluator.record` (not counted) renders one of ``evaluate``'s rollouts
again, frame by frame, to watch what a score means.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import weakref
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any, cast

import gymnasium as gym
import numpy as np

# Importing codesign.envs registers the envs.
from codesign._checks import validate_seed
from codesign.envs import env_class, own_env_id, same_env
from codesign.envs.base import CodesignEnv
from codesign.policy.universal import UniversalPolicy
from codesign.spaces import DesignLike, TaskLike

__all__ = ["PairScore", "PolicyEvaluator", "Recording", "Rollout"]

EVAL_STREAM = 0
TEST_STREAM = 1


@dataclass(frozen=True)
class Rollout:
    """One finished rollout.

    Attributes:
        success: ``info["is_success"]`` at the last step.
        robustness: Mean step robustness over the engaged steps (0 if never engaged;
            NaN if the evaluator does not compute it).
        ret: Undiscounted return.
        length: Steps.
    """

    success: bool
    robustness: float
    ret: float
    length: int


@dataclass(frozen=True)
class PairScore:
    """The performance score of one design-task pair, with its ingredients.

    Attributes:
        design: The design (physical units).
        task: The canonical task (index or value).
        score: S_w = w·q_suc + (1 − w)·q_rob, in [0, 1].
        score_se: Standard error of ``score`` (over the rollouts).
        q_suc: Success rate.
        q_suc_se: Its standard error.
        q_rob: Mean robustness (NaN if the evaluator does not compute it).
        q_rob_se: Its standard error.
        n_rollouts: Rollouts behind these numbers.
    """

    design: np.ndarray
    task: int | float
    score: float
    score_se: float
    q_suc: float
    q_suc_se: float
    q_rob: float
    q_rob_se: float
    n_rollouts: int


@dataclass(frozen=True)
class Recording:
    """One rollout with its rendered frames (:meth:`PolicyEvaluator.record`).

    Attributes:
        rollout: The rollout, equal to the one :meth:`PolicyEvaluator.evaluate`
            scores for the same pair and index.
        frames: ``H x W x 3`` uint8 images: the reset state, then every ``every``-th
            step and the last one.
        design: The design (physical units).
        task: The canonical task (index or value).
        env_id: The environment.
    """

    rollout: Rollout
    frames: list[np.ndarray]
    design: np.ndarray
    task: int | float
    env_id: str

    def save(self, path: str | Path, *, frame_ms: int = 60) -> dict[str, str]:
        """Write the frames as a GIF at ``path`` and a filmstrip PNG beside it
        (:func:`~codesign.envs.rendering.save_animation`); returns the two paths."""
        from codesign.envs.rendering import save_animation

        return save_animation(self.frames, path, frame_ms=frame_ms)


def _se(x: np.ndarray) -> float:
    return float(x.std(ddof=1) / math.sqrt(len(x))) if len(x) > 1 else 0.0


def _task_key(task: int | float) -> int:
    if isinstance(task, int):
        return task
    return int(np.float64(task).view(np.uint64))


class PolicyEvaluator:
    """Scores design-task pairs by rolling out a frozen universal policy.

    Args:
        policy: A :class:`UniversalPolicy`, or a checkpoint path.
        env_id: The environment, a full id or one of codesign's short names
            (``"Catch"``); defaults to the policy's. A policy for another env is
            refused.
        n_rollouts: N, rollouts per evaluated pair (>= 1).
        w: Weight of the success rate in S_w, in [0, 1].
        sigma: Disturbance σ_ε during evaluation; ``None`` takes the env's default
            (the paper's value).
        seed: The evaluator's seed (common random numbers; see the module docstring).
        deterministic: Mean actions (default) or sampled actions.
        n_envs: Environments stepped in lockstep (one batched policy call per step).
        env_kwargs: Further env constructor arguments.
        robustness: Compute q_rob. ``False`` (only with ``w = 1``, where S_w does not
            read it) passes the env's ``robustness_off_kwargs``: same successes and
            scores, q_rob NaN.
        n_workers: Processes that share a batch of rollouts, this one included
            (default 1: none is started). Each further one is spawned at the first
            batch that needs it, and imports torch and codesign first (about 8 s on
            a 2-core VM); :meth:`close` stops them. The results are the same for any
            number (tested).
    """

    def __init__(
        self,
        policy: UniversalPolicy | str | Path,
        env_id: str | None = None,
        *,
        n_rollouts: int = 15,
        w: float = 1.0,
        sigma: float | None = None,
        seed: int = 0,
        deterministic: bool = True,
        n_envs: int = 32,
        env_kwargs: dict[str, Any] | None = None,
        robustness: bool = True,
        n_workers: int = 1,
    ) -> None:
        if env_id is not None:
            env_id = own_env_id(env_id) or env_id  # "Catch" as the CLI takes it
        if not isinstance(policy, UniversalPolicy):
            policy = UniversalPolicy.load(policy, env_id=env_id)
        self.env_id = env_id or policy.env_id
        if not same_env(policy.env_id, self.env_id):
            env_class(self.env_id)  # an id nothing registers: say so first
            raise ValueError(
                f"the policy was trained on {policy.env_id!r}, not {self.env_id!r}; "
                f"pass a policy for {self.env_id!r}"
            )
        if (
            isinstance(n_rollouts, bool)
            or not isinstance(n_rollouts, int)
            or n_rollouts < 1
        ):
            raise ValueError(f"n_rollouts must be an integer >= 1, got {n_rollouts!r}")
        if not (isinstance(w, int | float) and 0.0 <= w <= 1.0):
            raise ValueError(f"w must lie in [0, 1], got {w!r}")
        if sigma is not None and not (math.isfinite(sigma) and sigma >= 0):
            raise ValueError(f"sigma must be >= 0, got {sigma!r}")
        if n_envs < 1:
            raise ValueError(f"n_envs must be >= 1, got {n_envs}")
        if (
            isinstance(n_workers, bool)
            or not isinstance(n_workers, int)
            or n_workers < 1
        ):
            raise ValueError(f"n_workers must be an integer >= 1, got {n_workers!r}")
        if not isinstance(robustness, bool):
            raise ValueError(f"robustness must be True or False, got {robustness!r}")
        if not robustness and w != 1:
            raise ValueError(
                f"robustness=False needs w = 1 (S_w reads q_rob when w < 1), got w={w}"
            )
        self.policy = policy
        self.n_rollouts = n_rollouts
        self.w = float(w)
        self.seed = validate_seed(seed)
        self.deterministic = bool(deterministic)
        self.env_kwargs = dict(env_kwargs or {})
        if sigma is not None:
            self.env_kwargs["disturbance_sigma"] = float(sigma)
        self.robustness = robustness
        if not robustness:
            self.env_kwargs.update(env_class(self.env_id).robustness_off_kwargs)
        self.n_envs = int(n_envs)
        self.n_workers = n_workers
        self._workers: list[_Worker] = []
        # Stops the workers if the evaluator is collected without close().
        self._finalizer = weakref.finalize(self, _stop_workers, self._workers)
        self._envs: list[gym.Env] = []
        probe = gym.make(self.env_id, disable_env_checker=True, **self.env_kwargs)
        policy.check_env(probe)
        base = cast(CodesignEnv, probe.unwrapped)
        self.design_space = base.design_space
        self.task_space = base.task_space
        self.sigma = base.disturbance_sigma
        self._envs.append(probe)
        self.rollouts = 0
        self.test_rollouts = 0

    # -- public API --------------------------------------------------------------
    def evaluate(self, pairs: Iterable[tuple[DesignLike, TaskLike]]) -> list[PairScore]:
        """S_w and its ingredients for each ``(design, task)`` pair (N rollouts each).

        Raises:
            ValueError: a design or task outside the env's spaces (names the parameter
                and its bounds), or no pairs.
        """
        checked = [
            (self.design_space.validate(d), self.task_space.validate(h))
            for d, h in pairs
        ]
        if not checked:
            raise ValueError("evaluate needs at least one (design, task) pair")
        jobs = [
            (d, h, self._seed(EVAL_STREAM, h, j))
            for d, h in checked
            for j in range(self.n_rollouts)
        ]
        results = self.run(jobs)
        self.rollouts += len(jobs)
        out = []
        for i, (d, h) in enumerate(checked):
            chunk = results[i * self.n_rollouts : (i + 1) * self.n_rollouts]
            out.append(self._score(d, h, chunk))
        return out

    def test_success(self, design: DesignLike, n: int = 25) -> tuple[float, float]:
        """Test success rate of a design over tasks from H, and its standard error.

        Tasks are stratified over H (finite: each task in turn; interval: ``n``
        equally spaced values), rollouts use a separate seed stream from
        :meth:`evaluate`, and they are counted in :attr:`test_rollouts` only.
        """
        suc = np.array([r.success for r in self.test_results(design, n)], dtype=float)
        return float(suc.mean()), _se(suc)

    def test_results(self, design: DesignLike, n: int = 25) -> list[Rollout]:
        """The ``n`` rollouts behind :meth:`test_success`, one :class:`Rollout` each
        (success, q_rob, return, length), in task order.

        Counted in :attr:`test_rollouts`. q_rob is NaN when the evaluator was built
        with ``robustness=False``.

        Raises:
            ValueError: ``n`` below 1, or a design outside the env's space.
        """
        jobs = self._test_jobs(design, n)
        results = self.run(jobs)
        self.test_rollouts += len(jobs)
        return results

    def _test_jobs(
        self, design: DesignLike, n: int
    ) -> list[tuple[np.ndarray, int | float, int]]:
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise ValueError(f"n must be an integer >= 1, got {n!r}")
        d = self.design_space.validate(design)
        grid = self.task_space.grid(None if self.task_space.is_finite else max(2, n))
        tasks = [grid[j % len(grid)] for j in range(n)]
        return [(d, h, self._seed(TEST_STREAM, h, j)) for j, h in enumerate(tasks)]

    def record(
        self, design: DesignLike, task: TaskLike, *, rollout: int = 0, every: int = 2
    ) -> Recording:
        """Roll out a pair once more, rendering it: rollout ``rollout`` of the ones
        :meth:`evaluate` scores for ``(design, task)`` (same seed, disturbances and
        actions), for a look at what a score means. Not counted in
        :attr:`rollouts`.

        Args:
            design: The design (physical units).
            task: The task (name, index or value).
            rollout: Which of the pair's rollouts, ``0 <= rollout < n_rollouts``
                (any index >= 0 is allowed: the seeds go on).
            every: Keep every ``every``-th frame (and the first and last).

        Raises:
            ValueError: a design or task outside the env's spaces, or a negative
                ``rollout`` or ``every`` below 1.
        """
        if isinstance(rollout, bool) or not isinstance(rollout, int) or rollout < 0:
            raise ValueError(f"rollout must be an integer >= 0, got {rollout!r}")
        d = self.design_space.validate(design)
        h = self.task_space.validate(task)
        return self._record(d, h, self._seed(EVAL_STREAM, h, rollout), every)

    def record_test(
        self, design: DesignLike, index: int, *, n: int = 25, every: int = 2
    ) -> Recording:
        """Roll out one of a design's test rollouts once more, rendering it: rollout
        ``index`` of the ``n`` that :meth:`test_results` runs (same task, seed,
        disturbances and actions), for instance to see why a test rollout failed.
        Not counted in :attr:`test_rollouts`.

        Args:
            design: The design (physical units).
            index: Which test rollout, ``0 <= index < n``; its task follows from it
                (finite H: each task in turn; an interval: ``n`` equally spaced
                values).
            n: The number of test rollouts ``index`` is one of.
            every: Keep every ``every``-th frame (and the first and last).

        Raises:
            ValueError: a design outside the env's space, ``n`` below 1, ``index``
                outside ``[0, n)`` or ``every`` below 1.
        """
        jobs = self._test_jobs(design, n)
        if isinstance(index, bool) or not isinstance(index, int | np.integer):
            raise ValueError(f"index must be an integer, got {index!r}")
        if not 0 <= index < n:
            raise ValueError(f"index must be in [0, {n}) (n={n}), got {index}")
        d, h, seed = jobs[int(index)]
        return self._record(d, h, seed, every)

    def _record(
        self, d: np.ndarray, h: int | float, seed: int, every: int
    ) -> Recording:
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise ValueError(f"every must be an integer >= 1, got {every!r}")
        env = gym.make(
            self.env_id,
            disable_env_checker=True,
            render_mode="rgb_array",
            **self.env_kwargs,
        )
        try:
            obs, _ = env.reset(seed=seed, options={"design": d, "task": h})
            rng = None if self.deterministic else _action_rng(seed)
            frames = [np.asarray(env.render())]
            ret = rob_sum = 0.0
            steps = engaged = 0
            while True:
                noise = None
                if rng is not None:
                    noise = rng.standard_normal(self.policy.action_dim)[None]
                action = self.policy.act(obs[None], noise=noise)[0]
                obs, r, term, trunc, info = env.step(action)
                ret += float(r)
                steps += 1
                if info["robustness"] > 0.0:
                    rob_sum += info["robustness"]
                    engaged += 1
                done = term or trunc
                if done or steps % every == 0:
                    frames.append(np.asarray(env.render()))
                if done:
                    break
        finally:
            env.close()
        rob = rob_sum / engaged if engaged else 0.0
        result = Rollout(
            success=bool(info["is_success"]),
            robustness=rob if self.robustness else math.nan,
            ret=ret,
            length=steps,
        )
        return Recording(result, frames, d.copy(), h, self.env_id)

    def run(self, jobs: Sequence[tuple[np.ndarray, int | float, int]]) -> list[Rollout]:
        """Roll out ``(design, task, seed)`` jobs in lockstep batches (not counted).

        With ``n_workers > 1`` the jobs are split into contiguous chunks, one per
        process (this one included). A rollout depends on its job only, never on its
        batch mates, so the results are the same as in one process.
        """
        parts = min(self.n_workers, len(jobs))
        if parts <= 1:
            return self._run_here(jobs)
        self._start_workers(parts - 1)
        size = -(-len(jobs) // parts)
        chunks = [list(jobs[k : k + size]) for k in range(0, len(jobs), size)]
        busy = self._workers[: len(chunks) - 1]
        for worker, chunk in zip(busy, chunks[1:], strict=True):
            worker.send(chunk)
        error: BaseException | None = None
        try:
            mine = self._run_here(chunks[0])
        except BaseException as exc:
            error, mine = exc, []
        theirs = []
        for worker in busy:  # every answer is read, so none is left for the next run
            try:
                theirs.append(worker.receive())
            except RuntimeError as exc:
                error = error or exc
        if error is not None:
            raise error
        return [r for chunk in (mine, *theirs) for r in chunk]

    def _start_workers(self, n: int) -> None:
        """Start worker processes until there are ``n`` (a spawned process imports
        torch and codesign first: seconds, once per evaluator)."""
        spec = dict(
            policy=self.policy,
            env_id=self.env_id,
            n_rollouts=self.n_rollouts,
            w=self.w,
            seed=self.seed,
            deterministic=self.deterministic,
            n_envs=self.n_envs,
            env_kwargs=self.env_kwargs,
            robustness=self.robustness,
        )
        while len(self._workers) < n:
            self._workers.append(_Worker(spec))

    def _run_here(
        self, jobs: Sequence[tuple[np.ndarray, int | float, int]]
    ) -> list[Rollout]:
        """:meth:`run` in this process."""
        results: list[Rollout | None] = [None] * len(jobs)
        n_slots = min(self.n_envs, len(jobs))
        while len(self._envs) < n_slots:
            self._envs.append(
                gym.make(self.env_id, disable_env_checker=True, **self.env_kwargs)
            )
        obs = np.zeros((n_slots, self.policy.obs_dim), dtype=np.float32)
        slot_job = [-1] * n_slots
        acc = np.zeros((n_slots, 4))  # return, length, robustness sum, engaged steps
        rngs: list[np.random.Generator | None] = [None] * n_slots
        next_job = 0

        def start(slot: int) -> None:
            nonlocal next_job
            if next_job >= len(jobs):
                slot_job[slot] = -1
                return
            d, h, s = jobs[next_job]
            obs[slot], _ = self._envs[slot].reset(
                seed=s, options={"design": d, "task": h}
            )
            if not self.deterministic:
                rngs[slot] = _action_rng(s)
            slot_job[slot] = next_job
            acc[slot] = 0.0
            next_job += 1

        for slot in range(n_slots):
            start(slot)
        act_dim = self.policy.action_dim
        while True:
            live = [i for i in range(n_slots) if slot_job[i] >= 0]
            if not live:
                break
            noise = None
            if not self.deterministic:
                noise = np.stack([rngs[i].standard_normal(act_dim) for i in live])  # type: ignore[union-attr]
            actions = self.policy.act(obs[live], noise=noise)
            for k, i in enumerate(live):
                o, r, term, trunc, info = self._envs[i].step(actions[k])
                obs[i] = o
                acc[i, 0] += r
                acc[i, 1] += 1
                q = info["robustness"]
                if q > 0.0:
                    acc[i, 2] += q
                    acc[i, 3] += 1
                if term or trunc:
                    rob = float(acc[i, 2] / acc[i, 3]) if acc[i, 3] else 0.0
                    results[slot_job[i]] = Rollout(
                        success=bool(info["is_success"]),
                        robustness=rob if self.robustness else math.nan,
                        ret=float(acc[i, 0]),
                        length=int(acc[i, 1]),
                    )
                    start(i)
        return [r for r in results if r is not None]

    def close(self) -> None:
        """Close the environments and stop the worker processes."""
        _stop_workers(self._workers)
        for env in self._envs:
            env.close()
        self._envs = []

    def __enter__(self) -> PolicyEvaluator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- internals ---------------------------------------------------------------
    def _seed(self, stream: int, task: int | float, j: int) -> int:
        ss = np.random.SeedSequence([self.seed, stream, _task_key(task), j])
        return int(ss.generate_state(1)[0])

    def _score(self, d: np.ndarray, h: int | float, chunk: list[Rollout]) -> PairScore:
        suc = np.array([r.success for r in chunk], dtype=float)
        rob = np.array([r.robustness for r in chunk], dtype=float)
        # w = 1 reads success only (q_rob may be NaN, uncomputed): S_w = q_suc exactly.
        s = suc if self.w == 1.0 else self.w * suc + (1.0 - self.w) * rob
        return PairScore(
            design=d.copy(),
            task=h,
            score=float(s.mean()),
            score_se=_se(s),
            q_suc=float(suc.mean()),
            q_suc_se=_se(suc),
            q_rob=float(rob.mean()),
            q_rob_se=_se(rob),
            n_rollouts=len(chunk),
        )


def _action_rng(seed: int) -> np.random.Generator:
    """The generator of a rollout's sampled actions (``deterministic=False``)."""
    return np.random.default_rng(np.random.SeedSequence([seed, 1]))


def _stop_workers(workers: list[_Worker]) -> None:
    """Stop and forget every worker in the list (emptied in place)."""
    while workers:
        workers.pop().stop()


def _worker_main(conn: Connection, spec: dict[str, Any]) -> None:
    """A worker of :meth:`PolicyEvaluator.run`: an evaluator of its own that runs the
    chunks of jobs it is sent, until it is sent ``None``."""
    import torch

    torch.set_num_threads(1)  # one core a process, as in the runner's workers
    try:
        evaluator = PolicyEvaluator(**spec)
    except BaseException as exc:
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
        return
    try:
        while (jobs := conn.recv()) is not None:
            try:
                conn.send(("ok", evaluator._run_here(jobs)))
            except Exception as exc:
                conn.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        evaluator.close()


class _Worker:
    """One spawned worker process of an evaluator and its end of the pipe."""

    def __init__(self, spec: dict[str, Any]) -> None:
        ctx = mp.get_context("spawn")
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(
            target=_worker_main, args=(child, spec), daemon=True, name="evaluator"
        )
        self.process.start()
        child.close()

    def send(self, jobs: list[tuple[np.ndarray, int | float, int]]) -> None:
        try:
            self.conn.send(jobs)
        except (BrokenPipeError, OSError):
            pass  # the worker has ended: receive reports why

    def receive(self) -> list[Rollout]:
        try:
            status, payload = self.conn.recv()
        except EOFError:
            self.process.join(timeout=5)
            raise RuntimeError(
                f"an evaluator worker died (exit code {self.process.exitcode})"
            ) from None
        if status != "ok":
            raise RuntimeError(f"an evaluator worker failed: {payload}")
        return cast("list[Rollout]", payload)

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except (BrokenPipeError, OSError):
            pass
        self.process.join(timeout=10)
        if self.process.is_alive():
            self.process.terminate()
            self.process.join()
        self.conn.close()
