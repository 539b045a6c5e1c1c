"""Standard BO baseline over the design alone, driven by Ax's ``Client``.

One iteration asks Ax for one design, evaluates it on every task (or on the task grid
of an interval H), ``|H| * rollouts_per_pair`` rollouts, and tells Ax the aggregate
(the task mean, as in the paper; or the empirical ρ_β, see :mod:`._common`) as the
metric ``"score"``, which is **maximised** (``configure_optimization("score")``; a
leading ``-`` would minimise).

Acquisition (``BOConfig.acquisition``):

* ``"ucb"``: the paper's confidence bound, set through Ax's BoTorch generator:
  ``GenerationStrategy`` = Sobol (``n_init`` trials, seeded from the run's seed) then
  ``Generators.BOTORCH_MODULAR`` with ``botorch_acqf_class=UpperConfidenceBound``
  (``beta = ucb_beta``, on Ax's standardised scale). BoTorch's UCB honours the
  ``posterior_transform`` Ax passes, and the metric is maximised, so the bound is an
  upper one on the score (the reference's GPyOpt LCB minimised a score meant to be
  maximised).
* ``"default"``: Ax's own choice (``configure_generation_strategy``: a centre point and
  Sobol, then a GP with log noisy expected improvement), seeded the same way.

``Client(random_seed=...)`` reseeds every generation call, so a run is a deterministic
function of the seed and the data. Resume replays the saved iterations through a fresh
client (asking again and checking that Ax proposes the saved design, then telling it the
saved score without evaluating), which restores Ax's state exactly.

d_i* is the argmax over the design box of the posterior mean of a BoTorch
``SingleTaskGP`` fitted to the (design, aggregate) data, found like MTBO's d*
(multi-start gradient optimisation, never worse than the best evaluated design), and
ρ_β(d_i*) is that posterior mean. This is the same rule as MTBO's, so the methods differ
only in what they evaluate.
"""

from __future__ import annotations

import contextlib
import logging
import math
import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import torch
from botorch.acquisition.analytic import PosteriorMean
from botorch.exceptions.warnings import InputDataWarning
from botorch.fit import fit_gpytorch_mll
from botorch.models import SingleTaskGP
from botorch.models.transforms.outcome import Standardize
from gpytorch.mlls import ExactMarginalLogLikelihood

from codesign.bo._common import (
    Aggregate,
    aggregate,
    check_aggregate,
    check_int,
    evaluate_on_tasks,
    evaluation_tasks,
)
from codesign.bo._optim import feasibility, optimize_feasible, to_physical
from codesign.bo._seeding import STREAM_INIT, STREAM_ITERATION, child_seed, torch_seed
from codesign.bo.problem import DesignProblem
from codesign.bo.result import IterationRecord, OptimizationResult

__all__ = ["BOConfig", "run_bo"]

METRIC = "score"
_MAX_INFEASIBLE_RETRIES = 50


@dataclass(frozen=True)
class BOConfig:
    """Settings of :func:`run_bo` (validated when built).

    Attributes:
        acquisition: ``"ucb"`` (BoTorch ``UpperConfidenceBound`` through Ax's
            ``BOTORCH_MODULAR``) or ``"default"`` (Ax's default strategy).
        ucb_beta: UCB's ``beta`` (the square of the weight on σ).
        n_init: Sobol (and, for ``"default"``, centre) trials before the GP; counted
            in the budget. ``None``: ``max(3, 2 * dim)``.
        n_task_points: Task grid size for an interval H (a finite H uses all tasks).
        aggregate: ``"mean"`` (the paper's task average) or ``"rho"``.
        fit_maxiter: L-BFGS-B cap of the d* GP fit.
        score_num_restarts: Restarts of the d* argmax.
        score_raw_samples: Raw samples of the d* argmax.
    """

    acquisition: Literal["ucb", "default"] = "ucb"
    ucb_beta: float = 4.0
    n_init: int | None = None
    n_task_points: int = 11
    aggregate: Aggregate = "mean"
    fit_maxiter: int = 200
    score_num_restarts: int = 4
    score_raw_samples: int = 128

    def __post_init__(self) -> None:
        if self.acquisition not in ("ucb", "default"):
            raise ValueError(
                f"acquisition must be 'ucb' or 'default', got {self.acquisition!r}"
            )
        if not (math.isfinite(self.ucb_beta) and self.ucb_beta >= 0):
            raise ValueError(f"ucb_beta must be >= 0, got {self.ucb_beta}")
        if self.n_init is not None:
            check_int("n_init", self.n_init, 1)
        check_int("n_task_points", self.n_task_points, 2)
        check_aggregate(self.aggregate)
        for name in ("fit_maxiter", "score_num_restarts", "score_raw_samples"):
            check_int(name, getattr(self, name), 1)

    def resolved_n_init(self, dim: int) -> int:
        """Initial (Sobol) designs: ``n_init``, or ``max(3, 2 * dim)``."""
        return self.n_init if self.n_init is not None else max(3, 2 * dim)


@contextlib.contextmanager
def quiet_ax() -> Iterator[None]:
    """Import Ax with its INFO logging and deprecation/pandas warnings silenced, and
    keep them silenced inside the block (restored afterwards)."""
    with warnings.catch_warnings():
        for category in (DeprecationWarning, FutureWarning, PendingDeprecationWarning):
            warnings.simplefilter("ignore", category)
        warnings.filterwarnings(
            "ignore", module=r"(ax|pandas|pyro|linear_operator)(\..*)?"
        )
        warnings.filterwarnings("ignore", category=InputDataWarning)
        import ax.api  # noqa: F401  (creates Ax's loggers, each with its own level)

        loggers = [
            logging.getLogger(name)
            for name in list(logging.root.manager.loggerDict)
            if name == "ax" or name.startswith("ax.")
        ]
        levels = [lg.level for lg in loggers]
        for lg in loggers:
            lg.setLevel(logging.WARNING)
            lg.addFilter(_drop_constant_outcome)
        try:
            yield
        finally:
            for lg, level in zip(loggers, levels, strict=True):
                lg.setLevel(level)
                lg.removeFilter(_drop_constant_outcome)


def _drop_constant_outcome(record: logging.LogRecord) -> bool:
    # Expected, not alarming, early in a constrained run: infeasible proposals are told
    # the worst score seen (see _ask), which can equal every other score.
    return "is constant, within tolerance" not in record.getMessage()


def _make_client(problem: DesignProblem, config: BOConfig, seed: int) -> Any:
    from ax.api import Client, RangeParameterConfig

    client = Client(random_seed=child_seed(seed, STREAM_ITERATION, 0) % (2**31))
    client.configure_experiment(
        parameters=[
            RangeParameterConfig(
                name=p.name, parameter_type="float", bounds=(p.low, p.high)
            )
            for p in problem.design_space.parameters
        ]
    )
    client.configure_optimization(objective=METRIC)  # no leading '-': maximise
    n_init = config.resolved_n_init(problem.dim)
    sobol_seed = child_seed(seed, STREAM_INIT, 0) % (2**31)
    if config.acquisition == "default":
        client.configure_generation_strategy(
            initialization_budget=n_init, initialization_random_seed=sobol_seed
        )
        return client
    from ax.adapter.registry import Generators
    from ax.generation_strategy.generation_node import GenerationStep
    from ax.generation_strategy.generation_strategy import GenerationStrategy
    from ax.generators.torch.botorch_modular.surrogate import ModelConfig, SurrogateSpec
    from botorch.acquisition import UpperConfidenceBound

    client.set_generation_strategy(
        GenerationStrategy(
            nodes=[
                GenerationStep(
                    generator=Generators.SOBOL,
                    num_trials=n_init,
                    min_trials_observed=n_init,
                    generator_kwargs={"seed": sobol_seed},
                ),
                GenerationStep(
                    generator=Generators.BOTORCH_MODULAR,
                    num_trials=-1,
                    generator_kwargs={
                        "surrogate_spec": SurrogateSpec(
                            model_configs=[
                                ModelConfig(botorch_model_class=SingleTaskGP)
                            ]
                        ),
                        "botorch_acqf_class": UpperConfidenceBound,
                        "botorch_acqf_options": {"beta": float(config.ucb_beta)},
                    },
                ),
            ]
        )
    )
    return client


def _ask(
    client: Any, problem: DesignProblem, values: list[float]
) -> tuple[int, np.ndarray, int]:
    """One feasible design from Ax: (trial index, design, infeasible proposals seen).

    A proposal that violates a design-space constraint (e.g. Panda's crossing
    segments: not expressible as Ax's linear parameter constraints) is never
    evaluated and never charged. Once scores exist it is told to Ax as the worst
    score seen so far, so Ax's model learns to leave that region (a failed trial
    would teach it nothing, and a deterministic acquisition would propose it again);
    before any score exists it is marked failed, and Sobol moves on.
    """
    names = problem.design_space.names
    for failed in range(_MAX_INFEASIBLE_RETRIES + 1):
        ((index, params),) = client.get_next_trials(max_trials=1).items()
        design = np.clip(
            np.array([params[n] for n in names], dtype=np.float64),
            problem.design_space.low,
            problem.design_space.high,
        )
        if problem.design_space.contains(design):
            return index, design, failed
        if values:
            client.complete_trial(trial_index=index, raw_data={METRIC: min(values)})
        else:
            client.mark_trial_failed(
                index, failed_reason="violates a design constraint"
            )
    raise RuntimeError(
        f"Ax proposed {_MAX_INFEASIBLE_RETRIES + 1} designs in a row that violate the "
        f"design constraints {[c.name for c in problem.design_space.constraints]}, "
        "even after each was told the worst score seen; the feasible region may be "
        "too small for BO over the box (try method='ga' or 'mtbo')"
    )


def _design_star(
    problem: DesignProblem,
    config: BOConfig,
    designs: np.ndarray,
    values: np.ndarray,
    seed: int,
    i: int,
) -> tuple[np.ndarray, float]:
    """argmax of the posterior mean of a GP on (design, aggregate); seeded."""
    X = torch.tensor(problem.design_space.to_unit(designs), dtype=torch.float64)
    Y = torch.tensor(values, dtype=torch.float64).unsqueeze(-1)
    with (
        torch_seed(child_seed(seed, STREAM_ITERATION, i, 1)),
        warnings.catch_warnings(),
    ):
        warnings.simplefilter("ignore", InputDataWarning)
        model = SingleTaskGP(X, Y, outcome_transform=Standardize(m=1))
        mll = ExactMarginalLogLikelihood(model.likelihood, model)
        fit_gpytorch_mll(
            mll, optimizer_kwargs={"options": {"maxiter": config.fit_maxiter}}
        )
        dim = problem.dim
        bounds = torch.stack([torch.zeros(dim), torch.ones(dim)]).to(torch.float64)
        acqf = PosteriorMean(model)
        x, v = optimize_feasible(
            acqf,
            bounds,
            num_restarts=config.score_num_restarts,
            raw_samples=config.score_raw_samples,
            maxiter=200,
            feasible=feasibility(problem.design_space),
            fallback=lambda: X,
        )
        with torch.no_grad():
            observed = acqf(X.unsqueeze(-2))
        j = int(torch.argmax(observed))
        if float(observed[j]) > v:
            x, v = X[j], float(observed[j])
    return to_physical(problem.design_space, x), v


def run_bo(
    problem: DesignProblem,
    config: BOConfig,
    *,
    budget: int,
    beta: float,
    seed: int,
    result: OptimizationResult,
    on_record: Callable[[IterationRecord], None],
) -> None:
    """Run (or continue) Ax BO until ``result`` holds ``budget`` iterations."""
    tasks = evaluation_tasks(problem, config.n_task_points)
    span = problem.design_space.high - problem.design_space.low
    designs: list[np.ndarray] = []
    values: list[float] = []
    with quiet_ax():
        client = _make_client(problem, config, seed)
        # Replay: same asks, saved answers, nothing evaluated or charged.
        for r in result.iterations:
            index, design, _ = _ask(client, problem, values)
            saved = np.array(r.designs[0], dtype=np.float64)
            if not np.allclose(design, saved, rtol=0.0, atol=1e-9 * float(span.max())):
                raise RuntimeError(
                    f"cannot resume: Ax now proposes {design.tolist()} at iteration "
                    f"{r.iteration}, the saved run evaluated {saved.tolist()}; start "
                    "afresh (resume=False)"
                )
            client.complete_trial(trial_index=index, raw_data={METRIC: r.info["value"]})
            designs.append(saved)
            values.append(r.info["value"])
        rollouts_total = (
            result.iterations[-1].rollouts_total if result.iterations else 0
        )
        for i in range(len(result.iterations), budget):
            start = time.perf_counter()
            index, design, n_failed = _ask(client, problem, values)
            ev = evaluate_on_tasks(problem, design[None], tasks)
            value = float(aggregate(ev.scores, len(tasks), beta, config.aggregate)[0])
            client.complete_trial(trial_index=index, raw_data={METRIC: value})
            rollouts_total += ev.rollouts
            designs.append(ev.designs[0])
            values.append(value)
            best_design, best_value = _design_star(
                problem, config, np.stack(designs), np.array(values), seed, i
            )
            wall = time.perf_counter() - start
            on_record(
                IterationRecord(
                    iteration=i,
                    designs=ev.designs.tolist(),
                    tasks=list(ev.tasks),
                    scores=ev.scores.tolist(),
                    stderr=None if ev.stderr is None else ev.stderr.tolist(),
                    rollouts=ev.rollouts,
                    rollouts_total=rollouts_total,
                    best_design=best_design.tolist(),
                    best_value=best_value,
                    test_success=float(problem.test_success(best_design)),
                    wall_time_s=wall,
                    info={
                        "value": value,
                        "ax_trial": index,
                        "infeasible_proposals": n_failed,
                    },
                )
            )
