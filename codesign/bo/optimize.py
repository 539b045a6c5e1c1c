"""The entry point: ``optimize(problem, method, budget=..., beta=..., seed=...)``.

**Budget** is the number of optimiser iterations. What an iteration is, and what it
charges (``r`` = ``problem.rollouts_per_pair``, ``K`` = |H| for a finite H, else the
method's ``n_task_points``):

=========  =========================================================  ============
method     one iteration                                               rollouts
=========  =========================================================  ============
``mtbo``   one (design, task) pair (the first ``n_init`` from Sobol)   ``r``
``bo``     one design (Ax), evaluated on every task                    ``K·r``
``ga``     one generation: ``population_size`` designs x every task   ``pop·K·r``
``random`` one uniform design, evaluated on every task                 ``K·r``
=========  =========================================================  ============

Test rollouts behind ``IterationRecord.test_success`` are never charged.

With ``out_path`` the result is saved (atomically) after every iteration; with
``resume=True`` a run continues from the saved iterations and reaches the same history
as an uninterrupted run with the same seed (every random draw is derived from the
seed and the iteration index, and MTBO reloads its saved GP hyperparameters). The
problem's own ``rollouts_used`` counts only what this call evaluated; the result's
``rollouts_total`` counts the whole run.
"""

from __future__ import annotations

import dataclasses
import logging
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import torch

from codesign._io import warn_if_kernels_moved
from codesign.bo._seeding import validate_seed
from codesign.bo.ax_bo import BOConfig, run_bo
from codesign.bo.ga import GAConfig, run_ga
from codesign.bo.mtbo import MTBOConfig, run_mtbo
from codesign.bo.problem import DesignProblem, check_fraction
from codesign.bo.random_search import RandomSearchConfig, run_random_search
from codesign.bo.result import IterationRecord, OptimizationResult

__all__ = ["METHODS", "Callback", "config_mismatch", "effective_config", "optimize"]

logger = logging.getLogger(__name__)

#: Called after every iteration with the new record and the result so far.
Callback = Callable[[IterationRecord, OptimizationResult], None]

#: The optimisers :func:`optimize` runs, by name: each one's config class and loop.
METHODS: dict[str, tuple[type, Callable[..., None]]] = {
    "mtbo": (MTBOConfig, run_mtbo),
    "bo": (BOConfig, run_bo),
    "ga": (GAConfig, run_ga),
    "random": (RandomSearchConfig, run_random_search),
}

ConfigT = MTBOConfig | BOConfig | GAConfig | RandomSearchConfig


def effective_config(
    method: str, fields: Mapping[str, Any], *, finite_tasks: bool
) -> dict[str, Any]:
    """What the config ``fields`` of a ``method`` run (``OptimizationResult.config``)
    ran as, on a finite H (``finite_tasks``) or an interval: two spellings of one run
    compare equal. For ``"mtbo"`` see :meth:`MTBOConfig.effective` (fields added since
    a run was saved, ``lambda_rule="auto"``); the other methods' fields are as given.

    Example:
        >>> old = {**dataclasses.asdict(MTBOConfig()), "lambda_rule": "count"}
        >>> del old["task_model"]  # saved before the field existed
        >>> fresh = dataclasses.asdict(MTBOConfig())
        >>> a = effective_config("mtbo", old, finite_tasks=True)
        >>> b = effective_config("mtbo", fresh, finite_tasks=True)
        >>> sorted(k for k in a if a[k] != b[k])  # the surrogate differs, λ does not
        ['task_model']
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; pass one of {sorted(METHODS)}")
    effective = getattr(METHODS[method][0], "effective", None)
    if effective is None:
        return dict(fields)
    return effective(fields, finite_tasks=finite_tasks)


def config_mismatch(
    method: str,
    saved: Mapping[str, Any],
    fresh: Mapping[str, Any],
    *,
    finite_tasks: bool,
) -> list[str]:
    """The config fields in which two runs of ``method`` differ, as run
    (:func:`effective_config`); ``[]`` when they ran alike."""
    a = effective_config(method, saved, finite_tasks=finite_tasks)
    b = effective_config(method, fresh, finite_tasks=finite_tasks)
    return sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))


def _resume_mismatch(
    saved: OptimizationResult, fresh: OptimizationResult, finite_tasks: bool
) -> list[str]:
    """What differs, with the differing keys of a config or a problem:
    ``["beta", "config (task_model)"]``. Configs compare as run
    (:func:`config_mismatch`): a run saved with ``lambda_rule="count"`` on a finite
    H resumes under ``"auto"``."""
    diffs = []
    for name in ("method", "seed", "beta", "config", "problem"):
        a, b = getattr(saved, name), getattr(fresh, name)
        if name == "config" and saved.method == fresh.method:
            keys = config_mismatch(fresh.method, a, b, finite_tasks=finite_tasks)
            if keys:
                diffs.append(f"config ({', '.join(keys)})")
            continue
        if a == b:
            continue
        if isinstance(a, dict) and isinstance(b, dict):
            keys = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
            diffs.append(f"{name} ({', '.join(keys)})")
        else:
            diffs.append(name)
    return diffs


def optimize(
    problem: DesignProblem,
    method: str = "mtbo",
    *,
    budget: int,
    beta: float,
    seed: int,
    out_path: str | os.PathLike[str] | None = None,
    resume: bool = False,
    config: ConfigT | None = None,
    callback: Callback | None = None,
    torch_threads: int | None = 1,
) -> OptimizationResult:
    """Optimise the design of ``problem`` with one method.

    Args:
        problem: The design problem (design space, task space, evaluate, test).
        method: ``"mtbo"``, ``"bo"``, ``"ga"`` or ``"random"``.
        budget: Iterations in total (>= 1); see the module doc for what one is.
        beta: Design-score weight β ∈ [0, 1] for d_i* (1: task mean, 0: worst task).
        seed: Non-negative integer; every random draw of the run derives from it.
        out_path: JSON file written after every iteration (``None``: not saved).
        resume: Continue the run saved at ``out_path`` (must match method, seed, β,
            config and problem, and hold no more than ``budget`` iterations); starts
            afresh if the file does not exist.
        config: The method's config (``MTBOConfig``, ``BOConfig``, ``GAConfig``,
            ``RandomSearchConfig``); ``None`` uses its defaults.
        callback: Called as ``callback(record, result)`` after every iteration (e.g.
            to draw a progress bar).
        torch_threads: torch's intra-op threads during the run (restored afterwards);
            ``None`` leaves them. The GPs here are small: with 2 threads on a busy
            2-core machine an 8 x 8 Cholesky took 700 µs against 7 µs with 1 thread.

    Returns:
        The result, with ``budget`` iterations.

    Raises:
        ValueError: an unknown method, β outside [0, 1], a budget < 1, a bad seed, or
            a saved run that does not match.
        TypeError: a config of another method.
    """
    if method not in METHODS:
        raise ValueError(
            f"unknown method {method!r}; pass one of {sorted(METHODS)} "
            "(mtbo: multi-task BO, bo: Ax BO on the task mean, ga: genetic algorithm, "
            "random: random search)"
        )
    config_cls, runner = METHODS[method]
    if config is None:
        config = config_cls()
    elif not isinstance(config, config_cls):
        raise TypeError(
            f"method {method!r} takes a {config_cls.__name__}, got "
            f"{type(config).__name__}; pass config={config_cls.__name__}(...)"
        )
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise ValueError(
            f"budget must be an integer >= 1 (the number of iterations), got {budget!r}"
        )
    beta = check_fraction("beta", beta)
    seed = validate_seed(seed)
    if not isinstance(problem, DesignProblem):
        raise TypeError(
            f"problem must be a DesignProblem, got {type(problem).__name__}"
        )

    result = OptimizationResult(
        method=method,
        config=dataclasses.asdict(config),
        seed=seed,
        beta=beta,
        budget=budget,
        problem=problem.describe(),
    )
    # Normalise through JSON types so a fresh and a loaded result compare equal.
    result = OptimizationResult.from_dict(result.to_dict())
    path = Path(out_path) if out_path is not None else None
    if resume:
        if path is None:
            raise ValueError(
                "resume=True needs out_path, the file of the run to continue"
            )
        if path.exists():
            saved = OptimizationResult.load(path)
            diffs = _resume_mismatch(saved, result, problem.task_space.is_finite)
            if diffs:
                raise ValueError(
                    f"cannot resume {path}: its {'; '.join(diffs)} differ from this "
                    "call's; pass the same arguments, or start afresh (resume=False; "
                    "--overwrite in the CLI)"
                )
            if len(saved.iterations) > budget:
                raise ValueError(
                    f"cannot resume {path} with budget {budget}: it holds "
                    f"{len(saved.iterations)} iterations; pass a budget of at least "
                    "that, or load it (OptimizationResult.load) to read a part"
                )
            saved.budget = budget
            result = saved
            logger.info("resuming %s at iteration %d", path, len(result.iterations))
            if len(result.iterations) < budget:
                warn_if_kernels_moved(result.platform, str(path), logger)
        else:
            logger.info("nothing to resume at %s; starting afresh", path)
    elif path is not None and path.exists():
        logger.warning("overwriting %s (pass resume=True to continue it)", path)

    def on_record(record: IterationRecord) -> None:
        result.iterations.append(record)
        if path is not None:
            result.save(path)
        if callback is not None:
            callback(record, result)
        logger.debug(
            "%s iteration %d: rollouts %d, d* %s, rho %.4g, test %.4g",
            method,
            record.iteration,
            record.rollouts_total,
            record.best_design,
            record.best_value,
            record.test_success,
        )

    if len(result.iterations) < budget:
        threads = torch.get_num_threads()
        if torch_threads is not None:
            torch.set_num_threads(int(torch_threads))
        try:
            runner(
                problem,
                config,
                budget=budget,
                beta=beta,
                seed=seed,
                result=result,
                on_record=on_record,
            )
        finally:
            torch.set_num_threads(threads)
    return result
