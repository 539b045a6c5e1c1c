"""Multi-task Bayesian optimisation (MTBO) of a design over tasks: Algorithm 1, 8-15.

One iteration evaluates one (design, task) pair:

1. the first ``n_init`` pairs come from a scrambled Sobol sequence over pairs (seeded;
   for a finite H the task coordinate is stratified: round-robin over the tasks in a
   seeded order, so each task is seen once in the first |H| pairs);
2. afterwards, the pair maximises Θ(δ) = f_μ(δ) + λ_h·f_σ(δ) (:mod:`.acquisition`) on
   the surrogate fitted to all pairs so far: for a finite H once per task with the task
   column fixed (``fixed_features``; the task is never relaxed), for an interval H
   jointly over design and task;
3. the pair is evaluated (``rollouts_per_pair`` rollouts are charged);
4. the surrogate is refitted (:mod:`.surrogate`: ``MultiTaskGP`` or a joint GP; capped,
   warm-started) and d_i* = argmax_d ρ_β(d) is found on it (:mod:`.design_score`).

The model of step 4 is the one step 2 of the next iteration uses, so an iteration costs
one fit, one acquisition optimisation and one ρ_β argmax (the "proposal time" of
``benchmarks/bo_proposal_time.py``). Each record saves the fitted hyperparameters, from
which a resumed run rebuilds exactly the model an uninterrupted run would hold.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np
import torch
from botorch.acquisition.acquisition import AcquisitionFunction
from botorch.models.model import Model
from botorch.utils.transforms import t_batch_mode_transform
from scipy.stats import qmc
from torch import Tensor

from codesign.bo._optim import feasibility, optimize_feasible, to_physical
from codesign.bo._seeding import (
    STREAM_INIT,
    STREAM_ITERATION,
    child_rng,
    child_seed,
    torch_seed,
)
from codesign.bo.acquisition import ContinuousTaskUCB, TaskUCB, count_based_lambdas
from codesign.bo.design_score import maximize_design_score
from codesign.bo.problem import DesignProblem
from codesign.bo.result import IterationRecord, OptimizationResult
from codesign.bo.surrogate import TASK_MODELS, fit_model, rebuild_model

__all__ = ["MTBOConfig", "run_mtbo"]


def _positive_int(name: str, value: int, minimum: int = 1) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")


@dataclass(frozen=True)
class MTBOConfig:
    """Settings of :func:`run_mtbo` (validated when built).

    Attributes:
        n_init: Sobol pairs before the first acquisition step; ``None`` means
            ``max(2, |H|)`` for a finite H and 3 for an interval. Counted in the budget.
        rank: Rank of the ICM task covariance (finite H; capped at |H|).
        task_model: The surrogate of a finite H (:data:`~codesign.bo.surrogate.
            TASK_MODELS`): ``"correlation"``, one prior mean and unit prior variance
            for every task and a task correlation matrix; ``"botorch"``, BoTorch's
            ``MultiTaskGP`` default (a mean per task, task variances relative to task
            0), whose task seen once collapses to σ = 0 and is then never explored
            (module doc of :mod:`codesign.bo.surrogate`). Runs saved before this
            field existed used ``"botorch"``.
        lambdas: Exploration weight λ: one value for every task, or one per task
            (finite H), or ``(λ at the low end, λ at the high end)`` (interval H,
            linear in between). Weights act on the standardised score scale.
        lambda_rule: ``"fixed"`` uses ``lambdas`` as given; ``"count"`` (finite H)
            scales them per task by the bounded count rule
            :func:`~codesign.bo.acquisition.count_based_lambdas`, so the tasks seen
            least are explored more (equal weights would reduce Θ to plain UCB);
            ``"auto"`` (the default) is ``"count"`` for a finite H and ``"fixed"``
            for an interval, where ``"count"`` is refused.
        lambda_max_ratio: The count rule's bound ``r`` (weights within [λ/r, rλ]).
        task_grid_size: Tasks over which ρ_β averages and minimises for an interval
            H (``TaskSpace.grid``, ends included).
        fit_maxiter: L-BFGS-B cap of a cold surrogate fit.
        warm_fit_maxiter: Cap of a fit warm-started from the previous hyperparameters.
        cold_refit_every: Every this many iterations a cold fit competes with the
            warm one (the higher marginal likelihood wins); 0 never.
        cold_fit_below: While there are fewer observations than this, a cold fit
            competes with the warm one at every iteration: early fits are cheap, and a
            warm start from hyperparameters fitted to a handful of points can hold
            the model in a poor optimum.
        task_search: How Θ is maximised over a finite H; the task is never relaxed.
            ``"enumerate"``: one multi-start optimisation over the design of
            max_h Θ(d, h), every task evaluated at each candidate design (one batched
            posterior), then the best task at the optimum; ``"per_task"``: one
            ``optimize_acqf`` per task with the task column fixed
            (``fixed_features``), the best of them. Both maximise the same
            max_d max_h Θ; enumerate is about |H| times cheaper.
        num_restarts: Acquisition restarts (per task for ``"per_task"``).
        raw_samples: Raw samples that choose the acquisition restarts.
        acq_maxiter: L-BFGS-B cap per acquisition restart.
        score_num_restarts: ρ_β argmax restarts.
        score_raw_samples: ρ_β argmax raw samples.
        score_maxiter: L-BFGS-B cap per ρ_β restart.
    """

    n_init: int | None = None
    rank: int = 1
    task_model: Literal["correlation", "botorch"] = "correlation"
    lambdas: float | tuple[float, ...] = 2.0
    lambda_rule: Literal["auto", "fixed", "count"] = "auto"
    lambda_max_ratio: float = 3.0
    task_grid_size: int = 11
    fit_maxiter: int = 200
    warm_fit_maxiter: int = 25
    cold_refit_every: int = 10
    cold_fit_below: int = 30
    task_search: Literal["enumerate", "per_task"] = "enumerate"
    num_restarts: int = 4
    raw_samples: int = 128
    acq_maxiter: int = 100
    score_num_restarts: int = 4
    score_raw_samples: int = 128
    score_maxiter: int = 100

    def __post_init__(self) -> None:
        if self.n_init is not None:
            _positive_int("n_init", self.n_init)
        for name in (
            "rank",
            "fit_maxiter",
            "warm_fit_maxiter",
            "num_restarts",
            "raw_samples",
            "acq_maxiter",
            "score_num_restarts",
            "score_raw_samples",
            "score_maxiter",
        ):
            _positive_int(name, getattr(self, name))
        _positive_int("cold_refit_every", self.cold_refit_every, minimum=0)
        _positive_int("cold_fit_below", self.cold_fit_below, minimum=0)
        _positive_int("task_grid_size", self.task_grid_size, minimum=2)
        lam = (self.lambdas,) if isinstance(self.lambdas, int | float) else self.lambdas
        if (
            not isinstance(lam, tuple)
            or not lam
            or not all(
                isinstance(x, int | float) and math.isfinite(x) and x >= 0 for x in lam
            )
        ):
            raise ValueError(
                "lambdas must be a number >= 0 or a tuple of them, got "
                f"{self.lambdas!r};"
                " e.g. lambdas=2.0 or lambdas=(1.0, 3.0)"
            )
        if self.task_model not in TASK_MODELS:
            raise ValueError(
                f"task_model must be one of {TASK_MODELS}, got {self.task_model!r}"
            )
        if self.task_search not in ("enumerate", "per_task"):
            raise ValueError(
                "task_search must be 'enumerate' or 'per_task', got "
                f"{self.task_search!r}"
            )
        if self.lambda_rule not in ("auto", "fixed", "count"):
            raise ValueError(
                "lambda_rule must be 'auto', 'fixed' or 'count', got "
                f"{self.lambda_rule!r}"
            )
        if not self.lambda_max_ratio >= 1:
            raise ValueError(
                f"lambda_max_ratio must be >= 1, got {self.lambda_max_ratio}"
            )

    def resolved_n_init(self, problem: DesignProblem) -> int:
        """Initial designs: ``n_init``, or one a task (at least 2) for a finite H
        and 3 for an interval."""
        if self.n_init is not None:
            return self.n_init
        return max(2, problem.task_space.n_tasks) if problem.task_space.is_finite else 3

    def lambda_vector(self, n_tasks: int) -> np.ndarray:
        """The ``n_tasks`` base weights (finite H)."""
        lam = np.atleast_1d(np.asarray(self.lambdas, dtype=np.float64))
        if lam.size == 1:
            return np.full(n_tasks, float(lam[0]))
        if lam.size != n_tasks:
            raise ValueError(
                f"lambdas has {lam.size} values but the task set has {n_tasks} tasks; "
                "pass one value, or one per task"
            )
        return lam

    def lambda_ends(self) -> tuple[float, float]:
        """``(λ_low, λ_high)`` (interval H)."""
        lam = np.atleast_1d(np.asarray(self.lambdas, dtype=np.float64))
        if lam.size == 1:
            return float(lam[0]), float(lam[0])
        if lam.size != 2:
            raise ValueError(
                "for a task interval, lambdas must be one value or two end values, "
                "got "
                f"{lam.size}"
            )
        return float(lam[0]), float(lam[1])

    #: Fields added after runs were saved without them, and the value those runs used.
    LEGACY_FIELDS: ClassVar[dict[str, Any]] = {"task_model": "botorch"}

    @classmethod
    def effective(
        cls, fields: Mapping[str, Any], *, finite_tasks: bool
    ) -> dict[str, Any]:
        """What a config's fields (``dataclasses.asdict`` of one, or a saved run's
        ``OptimizationResult.config``) ran as on a finite H or an interval.

        Two spellings of one run compare equal: a field missing from a run saved
        before it existed takes the value that run used (:attr:`LEGACY_FIELDS`), and
        ``lambda_rule`` is resolved to ``"count"`` (``"auto"`` or ``"count"`` on a
        finite H) or ``"fixed"`` (``"auto"`` on an interval, and ``"count"``, which
        runs saved before d8404f8 silently ignored there).
        """
        out = {**cls.LEGACY_FIELDS, **dict(fields)}
        rule = out.get("lambda_rule")
        if rule in ("auto", "count", "fixed"):
            out["lambda_rule"] = (
                "count" if finite_tasks and rule != "fixed" else "fixed"
            )
        return out


# -- data <-> model inputs -----------------------------------------------------------
def _model_inputs(problem: DesignProblem, designs: np.ndarray, tasks: list) -> Tensor:
    """``n x (dim + 1)`` float64: unit designs, then the task index or unit task."""
    unit = problem.design_space.to_unit(np.asarray(designs, dtype=np.float64))
    if problem.task_space.is_finite:
        col = np.asarray(tasks, dtype=np.float64)
    else:
        col = np.asarray(problem.task_space.to_unit(np.asarray(tasks, np.float64)))
    return torch.tensor(np.column_stack([unit, col]), dtype=torch.float64)


def _task_from_model(problem: DesignProblem, value: float) -> int | float:
    if problem.task_space.is_finite:
        return round(value)
    ts = problem.task_space
    return float(np.clip(ts.from_unit(float(value)), ts.low, ts.high))


def initial_pairs(
    problem: DesignProblem, n: int, seed: int
) -> tuple[np.ndarray, list[int | float]]:
    """The ``n`` seeded Sobol pairs of the initial design (physical units).

    Infeasible designs (design-space constraints) are skipped along the sequence.
    """
    space, tasks_space = problem.design_space, problem.task_space
    finite = tasks_space.is_finite
    width = space.dim + (0 if finite else 1)
    sobol = qmc.Sobol(width, scramble=True, seed=child_seed(seed, STREAM_INIT, 0))
    designs: list[np.ndarray] = []
    values: list[float] = []
    m = max(1, math.ceil(math.log2(max(n, 2))))
    drawn = 0
    while len(designs) < n:
        if drawn > 64 * n + 1024:
            raise RuntimeError(
                "no feasible initial design found along the Sobol sequence"
            )
        points = sobol.random_base2(m) if drawn == 0 else sobol.random(2**m)
        drawn += len(points)
        for p in points:
            d = to_physical(space, p[: space.dim])
            if space.contains(d) and len(designs) < n:
                designs.append(d)
                values.append(float(p[-1]))
    if finite:
        order = child_rng(seed, STREAM_INIT, 1).permutation(tasks_space.n_tasks)
        tasks: list[int | float] = [int(order[i % len(order)]) for i in range(n)]
    else:
        tasks = [_task_from_model(problem, v) for v in values]
    return np.stack(designs), tasks


class _MaxOverTasks(AcquisitionFunction):
    """max_h Θ(d, h) on design-only inputs, every task of a finite H enumerated."""

    def __init__(self, acqf: AcquisitionFunction, n_tasks: int) -> None:
        super().__init__(model=acqf.model)
        self.acqf = acqf
        self.n_tasks = n_tasks

    def per_task(self, X: Tensor) -> Tensor:
        """``b x 1 x dim`` designs -> ``b x T`` values of Θ at every task."""
        b, dim = X.shape[:-2], X.shape[-1]
        tasks = torch.arange(self.n_tasks, dtype=X.dtype).view(-1, 1)
        pairs = torch.cat(
            [X.expand(*b, self.n_tasks, dim), tasks.expand(*b, self.n_tasks, 1)], -1
        )
        return self.acqf(pairs.reshape(-1, 1, dim + 1)).view(*b, self.n_tasks)

    @t_batch_mode_transform(expected_q=1)  # type: ignore[arg-type]
    def forward(self, X: Tensor) -> Tensor:
        return self.per_task(X).amax(-1)


# -- one MTBO step -------------------------------------------------------------------
def _fallback_sampler(
    problem: DesignProblem, seed: int, i: int
) -> Callable[[], Tensor]:
    def draw() -> Tensor:
        rng = child_rng(seed, STREAM_ITERATION, i, 7)
        unit = problem.design_space.to_unit(problem.design_space.sample(rng, 256))
        return torch.tensor(unit, dtype=torch.float64)

    return draw


def _unit_box(width: int) -> Tensor:
    return torch.stack(
        [
            torch.zeros(width, dtype=torch.float64),
            torch.ones(width, dtype=torch.float64),
        ]
    )


def _task_lambdas(config: MTBOConfig, X: Tensor, n_tasks: int) -> np.ndarray:
    lam = config.lambda_vector(n_tasks)
    if config.lambda_rule in ("auto", "count"):
        counts = np.bincount(X[:, -1].round().long().numpy(), minlength=n_tasks)
        lam = count_based_lambdas(counts, 1.0, config.lambda_max_ratio) * lam
    return lam


def _propose_finite(
    problem: DesignProblem,
    config: MTBOConfig,
    model: Model,
    X: Tensor,
    seed: int,
    i: int,
) -> tuple[Tensor, int, dict[str, Any]]:
    """argmax of Θ over (unit design, task index), finite H; the task is never free."""
    dim, n_tasks = problem.dim, problem.task_space.n_tasks
    feasible = feasibility(problem.design_space)
    designs_fallback = _fallback_sampler(problem, seed, i)
    lam = _task_lambdas(config, X, n_tasks)
    acqf = TaskUCB(model, lambdas=torch.tensor(lam))
    settings: dict[str, Any] = {
        "num_restarts": config.num_restarts,
        "raw_samples": config.raw_samples,
        "maxiter": config.acq_maxiter,
        "feasible": feasible,
    }
    if config.task_search == "enumerate":
        wrapped = _MaxOverTasks(acqf, n_tasks)
        x, _ = optimize_feasible(
            wrapped, _unit_box(dim), fallback=designs_fallback, **settings
        )
        with torch.no_grad():
            per_task = wrapped.per_task(x.view(1, 1, dim)).view(-1).tolist()
        design_u = x
    else:

        def pairs_fallback() -> Tensor:
            d = designs_fallback()
            return torch.cat([d, torch.zeros(len(d), 1, dtype=d.dtype)], -1)

        bounds = _unit_box(dim + 1)
        bounds[1, dim] = n_tasks - 1
        candidates, per_task = [], []
        for t in range(n_tasks):
            x, v = optimize_feasible(
                acqf,
                bounds,
                fixed_features={dim: float(t)},
                fallback=pairs_fallback,
                **settings,
            )
            candidates.append(x[:dim])
            per_task.append(v)
        design_u = candidates[int(np.argmax(per_task))]
    task = int(np.argmax(per_task))
    info = {
        "acq_value": per_task[task],
        "acq_per_task": per_task,
        "lambdas": lam.tolist(),
    }
    return design_u, task, info


def _propose_interval(
    problem: DesignProblem, config: MTBOConfig, model: Model, seed: int, i: int
) -> tuple[Tensor, float, dict[str, Any]]:
    """argmax over (unit design, unit task) of Θ for an interval H."""
    dim = problem.dim
    lo, hi = config.lambda_ends()
    acqf = ContinuousTaskUCB(model, lambda_ends=(lo, hi), task_bounds=(0.0, 1.0))
    designs_fallback = _fallback_sampler(problem, seed, i)

    def fallback() -> Tensor:
        d = designs_fallback()
        rng = child_rng(seed, STREAM_ITERATION, i, 8)
        return torch.cat([d, torch.tensor(rng.random((len(d), 1)))], -1)

    x, v = optimize_feasible(
        acqf,
        _unit_box(dim + 1),
        num_restarts=config.num_restarts,
        raw_samples=config.raw_samples,
        maxiter=config.acq_maxiter,
        feasible=feasibility(problem.design_space),
        fallback=fallback,
    )
    return x[:dim], float(x[dim]), {"acq_value": v, "lambda_ends": [lo, hi]}


def _propose(
    problem: DesignProblem,
    config: MTBOConfig,
    model: Model,
    X: Tensor,
    seed: int,
    i: int,
) -> tuple[np.ndarray, int | float, dict[str, Any]]:
    """The next pair: argmax of Θ over designs and tasks -> (design, task, info)."""
    if problem.task_space.is_finite:
        design_u, task, info = _propose_finite(problem, config, model, X, seed, i)
        return to_physical(problem.design_space, design_u), task, info
    design_u, task_u, info = _propose_interval(problem, config, model, seed, i)
    design = to_physical(problem.design_space, design_u)
    return design, _task_from_model(problem, task_u), info


def _fit(
    problem: DesignProblem,
    config: MTBOConfig,
    X: Tensor,
    Y: Tensor,
    previous: dict[str, Any] | None,
    i: int,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Fit the surrogate; returns (hyperparameters, info)."""
    n_tasks = problem.task_space.n_tasks if problem.task_space.is_finite else None
    fits = []
    if previous is not None:
        fits.append(
            fit_model(
                X,
                Y,
                n_tasks,
                config.rank,
                maxiter=config.warm_fit_maxiter,
                init=previous,
                task_model=config.task_model,
            )
        )
    cold_due = (
        config.cold_refit_every > 0 and (i + 1) % config.cold_refit_every == 0
    ) or (len(X) < config.cold_fit_below)
    if previous is None or cold_due:
        fits.append(
            fit_model(
                X,
                Y,
                n_tasks,
                config.rank,
                maxiter=config.fit_maxiter,
                task_model=config.task_model,
            )
        )
    best = max(fits, key=lambda f: f.mll)
    return best.hyperparameters, {"mll": best.mll, "warm": best.warm, "fits": len(fits)}


def run_mtbo(
    problem: DesignProblem,
    config: MTBOConfig,
    *,
    budget: int,
    beta: float,
    seed: int,
    result: OptimizationResult,
    on_record: Callable[[IterationRecord], None],
) -> None:
    """Run (or continue) MTBO until ``result`` holds ``budget`` iterations.

    Args:
        problem: The design problem.
        config: MTBO settings.
        budget: Iterations in total, one evaluated pair each (the ``n_init`` Sobol
            pairs included).
        beta: ρ_β weight for d_i*.
        seed: The run's seed.
        result: The result so far (empty, or loaded to resume); records are appended
            by ``on_record``.
        on_record: Called with each finished record (appends, saves, reports).
    """
    space, task_space = problem.design_space, problem.task_space
    dim = space.dim
    n_tasks = task_space.n_tasks if task_space.is_finite else None
    # Checked before anything is evaluated (they are read first after the initial
    # pairs, whose rollouts would be spent by then).
    if n_tasks is not None:
        config.lambda_vector(n_tasks)
    else:
        config.lambda_ends()
        if config.lambda_rule == "count":
            raise ValueError(
                "lambda_rule='count' needs a finite task set (it counts each task's "
                "pairs); for a task interval use 'fixed' with lambdas=(low, high)"
            )
    n_init = config.resolved_n_init(problem)
    init_designs, init_tasks = initial_pairs(problem, min(n_init, budget), seed)
    if task_space.is_finite:
        score_tasks = torch.arange(task_space.n_tasks, dtype=torch.float64)
    else:
        grid = np.asarray(task_space.grid(config.task_grid_size), dtype=np.float64)
        score_tasks = torch.tensor(task_space.to_unit(grid), dtype=torch.float64)
    feasible_design = feasibility(space)

    designs, tasks, scores = result.all_pairs()
    designs_l, tasks_l, scores_l = list(designs), list(tasks), list(scores)
    rollouts_total = (
        int(result.iterations[-1].rollouts_total) if result.iterations else 0
    )
    params = (
        result.iterations[-1].info["hyperparameters"] if result.iterations else None
    )
    model = None
    if params is not None:
        X = _model_inputs(problem, np.stack(designs_l), tasks_l)
        Y = torch.tensor(scores_l, dtype=torch.float64).unsqueeze(-1)
        model = rebuild_model(X, Y, n_tasks, config.rank, params, config.task_model)

    for i in range(len(result.iterations), budget):
        start = time.perf_counter()
        with torch_seed(child_seed(seed, STREAM_ITERATION, i)):
            if i < len(init_designs):
                design, task = init_designs[i], init_tasks[i]
                info: dict[str, Any] = {"source": "sobol"}
                t_acq = 0.0
            else:
                assert model is not None  # fitted after every evaluation
                X = _model_inputs(problem, np.stack(designs_l), tasks_l)
                t0 = time.perf_counter()
                design, task, info = _propose(problem, config, model, X, seed, i)
                t_acq = time.perf_counter() - t0
                info["source"] = "acquisition"
            ev = problem.evaluate([design], [task])
            designs_l.append(ev.designs[0])
            tasks_l.append(ev.tasks[0])
            scores_l.append(float(ev.scores[0]))
            rollouts_total += ev.rollouts
            X = _model_inputs(problem, np.stack(designs_l), tasks_l)
            Y = torch.tensor(scores_l, dtype=torch.float64).unsqueeze(-1)
            t0 = time.perf_counter()
            params, fit_info = _fit(problem, config, X, Y, params, i)
            model = rebuild_model(X, Y, n_tasks, config.rank, params, config.task_model)
            t_fit = time.perf_counter() - t0
            t0 = time.perf_counter()
            best_u, best_v = maximize_design_score(
                model,
                score_tasks,
                beta,
                dim,
                num_restarts=config.score_num_restarts,
                raw_samples=config.score_raw_samples,
                maxiter=config.score_maxiter,
                extra_candidates=X[:, :dim],
                feasible=feasible_design,
            )
            t_score = time.perf_counter() - t0
        wall = time.perf_counter() - start
        best_design = to_physical(space, best_u)
        info.update(fit_info)
        info["hyperparameters"] = params
        on_record(
            IterationRecord(
                iteration=i,
                designs=[ev.designs[0].tolist()],
                tasks=[ev.tasks[0]],
                scores=[float(ev.scores[0])],
                stderr=None if ev.stderr is None else ev.stderr.tolist(),
                rollouts=ev.rollouts,
                rollouts_total=rollouts_total,
                best_design=best_design.tolist(),
                best_value=best_v,
                test_success=float(problem.test_success(best_design)),
                wall_time_s=wall,
                timings={"fit": t_fit, "acquisition": t_acq, "design_score": t_score},
                info=info,
            )
        )
