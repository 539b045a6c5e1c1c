"""Design optimisation with a frozen policy: the one place envs, policy, evaluator and
optimiser are wired together (Algorithm 1, lines 8–15).

* :class:`PolicyDesignProblem` presents a :class:`~codesign.policy.PolicyEvaluator` to
  :mod:`codesign.bo` as a :class:`~codesign.bo.DesignProblem`: one evaluated pair is N
  rollouts and returns S_w; the test success of a design comes from separate rollouts
  over tasks from H and is not charged.
* :func:`optimize_design` is the package's entry point (re-exported as
  ``codesign.optimize_design``): environment in, optimised design out, with the shipped
  policy when the user brings none.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from codesign.bo import (
    METHODS,
    DesignProblem,
    OptimizationResult,
    check_fraction,
    optimize,
)
from codesign.bo.problem import Task
from codesign.envs import same_env
from codesign.policy import PolicyEvaluator, UniversalPolicy

__all__ = [
    "DEFAULT_SETTINGS",
    "PAPER_SETTINGS",
    "PaperSettings",
    "PolicyDesignProblem",
    "optimize_design",
    "record_final_design",
]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PaperSettings:
    """Per-environment defaults of the design optimisation (reference-notes §8–§10).

    Attributes:
        n_rollouts: Rollouts N behind one evaluated pair (the reference's
            rollouts per query: Catch 15, VPush 15, Panda 20, Scoop 10).
        test_rollouts: Rollouts behind the test success of each d_i* (25).
        iterations: The reference's MTBO iterations (50, Scoop 30).
        w: Weight of success in S_w for the w < 1 runs. The reference scored
            q_suc + c·q_rob with robustness terms that reached about the size of the
            success term (Catch, VPush, Scoop), about a fifth of it for Panda; with
            q_rob normalised to [0, 1] that is w ≈ 0.5 and w ≈ 0.8.
    """

    n_rollouts: int
    test_rollouts: int
    iterations: int
    w: float


#: The paper's settings of each of its envs (:class:`PaperSettings`), by env id.
PAPER_SETTINGS: dict[str, PaperSettings] = {
    "codesign/Catch-v0": PaperSettings(15, 25, 50, 0.5),
    "codesign/VPush-v0": PaperSettings(15, 25, 50, 0.5),
    "codesign/PandaUPush-v0": PaperSettings(20, 25, 50, 0.8),
    "codesign/Scoop-v0": PaperSettings(10, 25, 30, 0.5),
}


#: The settings of an env outside the paper (a user's own): those of Catch and VPush.
DEFAULT_SETTINGS = PaperSettings(15, 25, 50, 0.5)


class PolicyDesignProblem(DesignProblem):
    """A frozen universal policy as the black-box design problem of :mod:`codesign.bo`.

    Args:
        evaluator: Scores pairs with N rollouts each (its ``w``, σ_ε and seed).
        test_rollouts: Rollouts behind :meth:`test_success` (not charged).
    """

    def __init__(self, evaluator: PolicyEvaluator, *, test_rollouts: int = 25) -> None:
        super().__init__(rollouts_per_pair=evaluator.n_rollouts, w=evaluator.w)
        if (
            isinstance(test_rollouts, bool)
            or not isinstance(test_rollouts, int | np.integer)
            or test_rollouts < 1
        ):
            raise ValueError(
                f"test_rollouts must be an integer >= 1, got {test_rollouts!r}"
            )
        self.evaluator = evaluator
        self.design_space = evaluator.design_space
        self.task_space = evaluator.task_space
        self.test_rollouts = int(test_rollouts)
        self._test_cache: dict[bytes, float] = {}

    @property
    def name(self) -> str:
        return f"PolicyDesignProblem[{self.evaluator.env_id}]"

    def describe(self) -> dict[str, Any]:
        out = super().describe()
        ev = self.evaluator
        out.update(
            env_id=ev.env_id,
            sigma=ev.sigma,
            evaluator_seed=ev.seed,
            deterministic_actions=ev.deterministic,
            test_rollouts=self.test_rollouts,
            policy_source=ev.policy.source,
            policy_frames=ev.policy.frames,
        )
        return out

    def _evaluate(
        self, designs: np.ndarray, tasks: tuple[Task, ...]
    ) -> tuple[np.ndarray, np.ndarray | None]:
        scores = self.evaluator.evaluate(list(zip(designs, tasks, strict=True)))
        return (
            np.array([s.score for s in scores]),
            np.array([s.score_se for s in scores]),
        )

    def test_success(self, design: Any) -> float:
        # Test rollouts are seeded by design-independent streams (common random
        # numbers), so the test success of a design is a deterministic function of it:
        # cache it, d_i* often stays the same for several iterations.
        d = self.design_space.validate(design)
        key = d.tobytes()
        if key not in self._test_cache:
            rate, _ = self.evaluator.test_success(d, n=self.test_rollouts)
            self._test_cache[key] = rate
        return self._test_cache[key]


def _resolve_policy(
    env_id: str, policy: UniversalPolicy | str | Path | None
) -> UniversalPolicy:
    if policy is None:
        return UniversalPolicy.pretrained(env_id)
    if not isinstance(policy, UniversalPolicy):
        policy = UniversalPolicy.load(policy)
    if not same_env(policy.env_id, env_id):
        raise ValueError(
            f"the policy was trained on {policy.env_id!r}, not {env_id!r}; pass a "
            f"policy for {env_id!r} or leave policy=None for the shipped one"
        )
    return policy


def optimize_design(
    env: str,
    method: str = "mtbo",
    *,
    policy: UniversalPolicy | str | Path | None = None,
    budget: int | None = None,
    w: float | None = None,
    beta: float = 1.0,
    sigma: float | None = None,
    seed: int = 0,
    n_rollouts: int | None = None,
    test_rollouts: int | None = None,
    out_dir: str | Path | None = None,
    resume: bool = False,
    config: Any = None,
    progress: bool = False,
    deterministic: bool = True,
    n_envs: int = 32,
    n_workers: int = 1,
) -> OptimizationResult:
    """Optimise the tool design of an environment with a frozen universal policy.

    Args:
        env: Environment, e.g. ``"VPush"`` or ``"codesign/VPush-v0"``, or the id of
            any registered :class:`~codesign.envs.base.CodesignEnv`, such as
            ``"my_envs:my/Reach-v0"`` (``module:id`` imports the module that
            registers it; docs/extending.md). Such an env needs ``policy`` and takes
            :data:`DEFAULT_SETTINGS` where the paper has none.
        method: ``"mtbo"`` (the paper's multi-task BO), ``"bo"`` (Ax BO on the task
            mean), ``"ga"`` (genetic algorithm) or ``"random"``.
        policy: A :class:`UniversalPolicy` or checkpoint path; ``None`` uses the policy
            shipped with codesign for ``env``.
        budget: Optimiser iterations (see :func:`codesign.bo.optimize`); default the
            paper's (:data:`PAPER_SETTINGS`).
        w: Weight of success in S_w = w·q_suc + (1 − w)·q_rob, in [0, 1]; default the
            env's w < 1 setting. ``w=1`` scores success only (and skips computing
            q_rob in the rollouts: the same scores, up to ~2.8x faster on Scoop).
        beta: Design-score weight β ∈ [0, 1] for d_i* (1: task mean, 0: worst task).
        sigma: Disturbance σ_ε during evaluation; ``None`` is the paper's value.
        seed: Seed of the optimiser and of the evaluator's rollouts.
        n_rollouts: Rollouts N per evaluated pair (default: the paper's).
        test_rollouts: Rollouts behind the test success of each d_i* (default 25).
        out_dir: Folder for ``<method>-seed<seed>.json`` (written after every
            iteration) and a plot; ``None`` saves nothing.
        resume: Continue the run saved in ``out_dir``.
        config: The method's config (``MTBOConfig``, ``BOConfig``, ``GAConfig``...);
            ``None`` takes its defaults (for MTBO: the count rule for λ_h on a finite
            H, ``lambda_rule="auto"``, the same as in an ``MTBOConfig`` you pass).
        progress: Draw a progress bar.
        deterministic: Mean policy actions (default) or sampled ones.
        n_envs: Environments the evaluator steps in lockstep.
        n_workers: Processes that share each batch of rollouts, this one included
            (:class:`~codesign.policy.PolicyEvaluator`); the result is the same for
            any number. Worth it where rollouts dominate an iteration (GA's
            populations, Scoop and Panda UPush); each extra process costs a few
            seconds to start.

    Returns:
        The :class:`~codesign.bo.OptimizationResult` (``result.final_design`` is d*).

    Raises:
        ValueError: an unknown env or method, w or β outside [0, 1], a budget < 1, a
            policy for another env — each message says what to pass instead.
        FileNotFoundError: ``policy=None`` for an env without a shipped policy.
    """
    from codesign.cli import resolve_env_id

    try:
        env_id = resolve_env_id(env)
    except SystemExit as exc:
        raise ValueError(str(exc)) from None
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {sorted(METHODS)}")
    settings = PAPER_SETTINGS.get(env_id, DEFAULT_SETTINGS)
    w = settings.w if w is None else check_fraction("w", w)
    beta = check_fraction("beta", beta)
    budget = settings.iterations if budget is None else budget
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise ValueError(f"budget must be an integer >= 1 (iterations), got {budget!r}")
    pol = _resolve_policy(env_id, policy)
    evaluator = PolicyEvaluator(
        pol,
        env_id,
        n_rollouts=settings.n_rollouts if n_rollouts is None else n_rollouts,
        w=w,
        sigma=sigma,
        seed=seed,
        deterministic=deterministic,
        n_envs=n_envs,
        n_workers=n_workers,
        # S_1 = q_suc: skip q_rob (most of a Scoop rollout's cost); same scores.
        robustness=w < 1,
    )
    problem = PolicyDesignProblem(
        evaluator,
        test_rollouts=(
            settings.test_rollouts if test_rollouts is None else test_rollouts
        ),
    )
    out_path = None
    if out_dir is not None:
        out_path = Path(out_dir) / f"{method}-seed{seed}.json"
        out_path.parent.mkdir(parents=True, exist_ok=True)
    callback, bar = None, None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=budget, unit="it", desc=f"{method} {env_id.split('/')[-1]}")

        def callback(record: Any, result: OptimizationResult) -> None:
            bar.n = len(result.iterations)
            best = record.best_value
            bar.set_postfix(
                rollouts=record.rollouts_total,
                rho=f"{best:.3f}" if best is not None and math.isfinite(best) else "-",
                test=f"{record.test_success:.2f}",
                refresh=False,
            )
            bar.refresh()  # once an iteration (set_postfix would refresh too)

    try:
        result = optimize(
            problem,
            method,
            budget=budget,
            beta=beta,
            seed=seed,
            out_path=out_path,
            resume=resume,
            config=config,
            callback=callback,
        )
    finally:
        if bar is not None:
            bar.close()
        evaluator.close()
    if out_path is not None:
        from codesign.experiments.plots import plot_optimization

        plot_optimization(result, out_path.with_suffix(".png"))
    return result


def record_final_design(
    result: OptimizationResult,
    out: str | Path,
    *,
    policy: UniversalPolicy | str | Path | None = None,
    every: int = 2,
) -> dict[str, Any]:
    """Render the test of d*, the run's final design: its first successful and its
    first failed test rollout, as GIFs and filmstrips (for a look at what its test
    success means).

    The test rollouts are those behind the last iteration's test success (the
    run's σ_ε, evaluator seed, action mode and test rollouts, read from
    ``result.problem``; :meth:`~codesign.policy.PolicyEvaluator.record_test`).

    Args:
        result: A finished or partial run of :func:`optimize_design`.
        out: The files' stem: ``<out>-test<j>-success.gif`` (and ``.png``), and
            ``<out>-test<j>-failure...`` for the failed one.
        policy: The policy the run used; ``None`` loads the one the run records
            (``result.problem["policy_source"]``) where that file is here, else the
            env's shipped policy (with a warning if the run used another).
        every: Keep every ``every``-th frame (and the first and last).

    Returns:
        ``test_success`` (as measured again), and ``success`` and ``failure``: each
        the rollout's ``index``, ``task``, ``length`` and the two files, or
        ``None`` where every test rollout failed or every one succeeded.

    Raises:
        ValueError: a run without iterations, or not of :func:`optimize_design`
            (its problem names no env), or a policy for another env.
    """
    problem = result.problem
    if "env_id" not in problem or "test_rollouts" not in problem:
        raise ValueError(
            "the run's problem names no env: record_final_design renders runs of "
            "optimize_design (a PolicyDesignProblem)"
        )
    if not result.iterations:
        raise ValueError("the run has no iterations yet: there is no d* to record")
    env_id = str(problem["env_id"])
    n = int(problem["test_rollouts"])
    design = result.iterations[-1].best_design
    if policy is None and problem.get("policy_source"):
        source = Path(str(problem["policy_source"]))
        if source.is_file():
            policy = source
        elif source.parent.parts[-2:] != ("codesign", "policies"):  # not a shipped
            log.warning(
                "the run's policy %s is not here: rendering with the shipped policy; "
                "pass policy= for the run's",
                source,
            )
    with PolicyEvaluator(
        _resolve_policy(env_id, policy),
        env_id,
        sigma=problem["sigma"],
        seed=int(problem["evaluator_seed"]),
        deterministic=bool(problem["deterministic_actions"]),
        robustness=False,
    ) as ev:
        rollouts = ev.test_results(design, n)
        rate = float(np.mean([r.success for r in rollouts]))
        recorded = result.iterations[-1].test_success
        if rate != recorded:
            log.warning(
                "d*'s test success is %.3f here against %.3f in the run: another "
                "policy, or another machine's arithmetic (docs/reproduction.md)",
                rate,
                recorded,
            )
        summary: dict[str, Any] = {"test_success": rate}
        stem = Path(out)
        stem.parent.mkdir(parents=True, exist_ok=True)
        for key, wanted in (("success", True), ("failure", False)):
            j = next((j for j, r in enumerate(rollouts) if r.success is wanted), None)
            if j is None:
                summary[key] = None
                continue
            rec = ev.record_test(design, j, n=n, every=every)
            files = rec.save(stem.with_name(f"{stem.name}-test{j}-{key}"))
            summary[key] = {
                "index": j,
                "task": ev.task_space.label(rec.task),
                "length": rec.rollout.length,
                **files,
            }
    return summary
