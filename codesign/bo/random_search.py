"""Random-search reference: a uniform design per iteration, evaluated on every task.

Iteration ``i`` draws one feasible design uniformly in the box from
``SeedSequence(seed, spawn_key=(1, i))``, evaluates it like the BO baseline (every
task, or the task grid of an interval H) and reports the best design seen so far
(highest aggregate) as d_i*. It is the floor every model-based method must beat.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from codesign.bo._common import (
    Aggregate,
    aggregate,
    check_aggregate,
    check_int,
    evaluate_on_tasks,
    evaluation_tasks,
)
from codesign.bo._seeding import STREAM_ITERATION, child_rng
from codesign.bo.problem import DesignProblem
from codesign.bo.result import IterationRecord, OptimizationResult

__all__ = ["RandomSearchConfig", "run_random_search"]


@dataclass(frozen=True)
class RandomSearchConfig:
    """Settings of :func:`run_random_search`.

    Attributes:
        n_task_points: Task grid size for an interval H (a finite H uses all tasks).
        aggregate: ``"mean"`` or ``"rho"`` (see :mod:`._common`).
    """

    n_task_points: int = 11
    aggregate: Aggregate = "mean"

    def __post_init__(self) -> None:
        check_int("n_task_points", self.n_task_points, 2)
        check_aggregate(self.aggregate)


def run_random_search(
    problem: DesignProblem,
    config: RandomSearchConfig,
    *,
    budget: int,
    beta: float,
    seed: int,
    result: OptimizationResult,
    on_record: Callable[[IterationRecord], None],
) -> None:
    """Run (or continue) random search until ``result`` holds ``budget`` iterations."""
    tasks = evaluation_tasks(problem, config.n_task_points)
    best_design, best_val = None, -np.inf
    for r in result.iterations:
        if r.best_value > best_val:
            best_design, best_val = np.array(r.best_design), r.best_value
    rollouts_total = result.iterations[-1].rollouts_total if result.iterations else 0
    for i in range(len(result.iterations), budget):
        start = time.perf_counter()
        design = problem.design_space.sample(child_rng(seed, STREAM_ITERATION, i))
        ev = evaluate_on_tasks(problem, design[None], tasks)
        value = float(aggregate(ev.scores, len(tasks), beta, config.aggregate)[0])
        rollouts_total += ev.rollouts
        if value > best_val:
            best_design, best_val = design, value
        assert best_design is not None
        on_record(
            IterationRecord(
                iteration=i,
                designs=ev.designs.tolist(),
                tasks=list(ev.tasks),
                scores=ev.scores.tolist(),
                stderr=None if ev.stderr is None else ev.stderr.tolist(),
                rollouts=ev.rollouts,
                rollouts_total=rollouts_total,
                best_design=np.asarray(best_design).tolist(),
                best_value=float(best_val),
                test_success=float(problem.test_success(best_design)),
                wall_time_s=time.perf_counter() - start,
                info={"value": value},
            )
        )
