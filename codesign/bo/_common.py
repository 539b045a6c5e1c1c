"""What the single-task baselines (BO, GA, random search) share.

They evaluate each design on every task (a finite H) or on a task grid (an interval H)
and optimise an aggregate of the per-task scores: the task mean (``"mean"``, the
paper's choice for BO and GA) or the empirical design score ρ_β (``"rho"``:
β·mean + (1 − β)·min over the evaluated tasks, which is the mean at β = 1).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from codesign.bo.problem import DesignProblem, EvalResult

Aggregate = Literal["mean", "rho"]


def check_aggregate(value: str) -> None:
    if value not in ("mean", "rho"):
        raise ValueError(
            f"aggregate must be 'mean' (task average, the paper's) or 'rho' (empirical "
            f"rho_beta over the evaluated tasks), got {value!r}"
        )


def check_int(name: str, value: int, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")


def evaluation_tasks(problem: DesignProblem, n_task_points: int) -> list[int | float]:
    """All tasks of a finite H, or ``n_task_points`` grid values of an interval."""
    return problem.task_grid(n_task_points)


def evaluate_on_tasks(
    problem: DesignProblem, designs: np.ndarray, tasks: list[int | float]
) -> EvalResult:
    """Evaluate every design (``n x dim``) on every task, design-major order."""
    designs = np.atleast_2d(designs)
    rep = np.repeat(designs, len(tasks), axis=0)
    return problem.evaluate(rep, tasks * len(designs))


def aggregate(
    scores: np.ndarray, n_tasks: int, beta: float, how: Aggregate
) -> np.ndarray:
    """Per-design aggregate of design-major scores (``n * n_tasks``) -> ``n``."""
    s = np.asarray(scores, dtype=np.float64).reshape(-1, n_tasks)
    if how == "mean":
        return s.mean(-1)
    return beta * s.mean(-1) + (1.0 - beta) * s.min(-1)
