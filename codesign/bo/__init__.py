"""Design optimisation over a black-box design problem (the upper level).

``codesign.bo`` sees only a :class:`DesignProblem`: a design space, a task space, a
batch ``evaluate(designs, tasks)`` that charges rollouts, and an uncharged
``test_success``. It imports no simulator and no RL library.

Entry point: :func:`optimize` with ``method="mtbo"`` (multi-task BO, the paper's),
``"bo"`` (Ax BO on the task mean), ``"ga"`` (genetic algorithm) or ``"random"``.
Building blocks: the acquisition :class:`TaskUCB` / :class:`ContinuousTaskUCB`, the
design score :class:`DesignScore` and its maximiser, the synthetic
:class:`SyntheticMultiTaskProblem`, and the saved :class:`OptimizationResult`.

Example:
    >>> from codesign.bo import SyntheticMultiTaskProblem, optimize
    >>> problem = SyntheticMultiTaskProblem.finite(n_tasks=2, dim=2)
    >>> result = optimize(problem, "mtbo", budget=12, beta=0.0, seed=0)
    >>> result.final_design  # d* after 12 evaluated pairs
"""

from __future__ import annotations

from codesign.bo.acquisition import ContinuousTaskUCB, TaskUCB, count_based_lambdas
from codesign.bo.ax_bo import BOConfig
from codesign.bo.design_score import DesignScore, maximize_design_score
from codesign.bo.ga import GAConfig
from codesign.bo.mtbo import MTBOConfig
from codesign.bo.optimize import (
    METHODS,
    Callback,
    config_mismatch,
    effective_config,
    optimize,
)
from codesign.bo.problem import (
    DesignProblem,
    EvalResult,
    SyntheticMultiTaskProblem,
    check_fraction,
)
from codesign.bo.random_search import RandomSearchConfig
from codesign.bo.result import IterationRecord, OptimizationResult

__all__ = [
    "METHODS",
    "BOConfig",
    "Callback",
    "ContinuousTaskUCB",
    "DesignProblem",
    "DesignScore",
    "EvalResult",
    "GAConfig",
    "IterationRecord",
    "MTBOConfig",
    "OptimizationResult",
    "RandomSearchConfig",
    "SyntheticMultiTaskProblem",
    "TaskUCB",
    "check_fraction",
    "config_mismatch",
    "count_based_lambdas",
    "effective_config",
    "maximize_design_score",
    "optimize",
]
