"""The common result of every design optimiser, saved as JSON after each iteration.

An :class:`OptimizationResult` holds the run's metadata (method, config, seed, β,
budget, the problem's description, package versions) and one :class:`IterationRecord`
per iteration: the pairs evaluated and their scores, the rollouts charged so far,
d_i* with the method's own estimate of ρ_β(d_i*), the test success of d_i* (from
``problem.test_success``, not charged) and the wall time.
:meth:`OptimizationResult.save` writes atomically (temporary file + ``os.replace``),
so a run killed mid-write leaves the previous complete file.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from codesign._io import atomic_write_json, package_versions, platform_info

__all__ = [
    "FORMAT_VERSION",
    "IterationRecord",
    "OptimizationResult",
    "package_versions",
]

FORMAT_VERSION = 1


def _plain(x: Any) -> Any:
    """numpy scalars/arrays and tuples to JSON-ready Python objects."""
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.floating):
        return float(x)
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    return x


@dataclass(frozen=True)
class IterationRecord:
    """One optimiser iteration.

    Attributes:
        iteration: 0-based index.
        designs: The designs evaluated in this iteration (physical units), one per
            pair: 1 for MTBO, |H| (or the task grid) for BO, population x |H| for GA.
        tasks: The task of each pair (index, or value for an interval H).
        scores: The score S of each pair.
        stderr: The standard error of each score where the problem reports one.
        rollouts: Rollouts charged in this iteration.
        rollouts_total: Rollouts charged from the start of the run to the end of this
            iteration (the currency methods are compared in).
        best_design: d_i*, the method's best design after this iteration.
        best_value: The method's own estimate of ρ_β(d_i*): the surrogate's design
            score (MTBO, BO) or the fitness (GA, random search).
        test_success: ``problem.test_success(d_i*)``; not charged.
        wall_time_s: Seconds the iteration took (evaluation included, test excluded).
        timings: Seconds of the iteration's parts (e.g. fit, acquisition, ρ_β argmax).
        info: Method-specific diagnostics and resume state (acquisition value, λ_h,
            GP hyperparameters, GA population, ...).
    """

    iteration: int
    designs: list[list[float]]
    tasks: list[int | float]
    scores: list[float]
    stderr: list[float] | None
    rollouts: int
    rollouts_total: int
    best_design: list[float]
    best_value: float
    test_success: float
    wall_time_s: float
    timings: dict[str, float] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (numpy values as plain lists and floats)."""
        return _plain(asdict(self))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> IterationRecord:
        """The record :meth:`to_dict` wrote."""
        return cls(**data)

    def comparable(self) -> dict[str, Any]:
        """The record without its wall times (for comparing runs)."""
        out = self.to_dict()
        out.pop("wall_time_s")
        out.pop("timings")
        return out


@dataclass
class OptimizationResult:
    """A design-optimisation run: metadata and the per-iteration history.

    Attributes:
        method: ``"mtbo"``, ``"bo"``, ``"ga"`` or ``"random"``.
        config: The method's config as a dict.
        seed: The run's integer seed.
        beta: The design-score weight β.
        budget: The number of iterations asked for.
        problem: ``problem.describe()``.
        versions: :func:`package_versions` when the run started.
        platform: :func:`~codesign._io.platform_info` when the run started (the
            CPU's arithmetic can move a GP-based run in its later digits); ``{}``
            for a result saved before it was recorded.
        iterations: The history, one record per finished iteration.
    """

    method: str
    config: dict[str, Any]
    seed: int
    beta: float
    budget: int
    problem: dict[str, Any]
    versions: dict[str, str] = field(default_factory=package_versions)
    platform: dict[str, Any] = field(default_factory=platform_info)
    iterations: list[IterationRecord] = field(default_factory=list)

    # -- views -------------------------------------------------------------------
    @property
    def finished(self) -> bool:
        """Whether the budget's iterations have all run."""
        return len(self.iterations) >= self.budget

    @property
    def best_designs(self) -> np.ndarray:
        """``n_iter x dim`` array of d_i*."""
        return np.array([r.best_design for r in self.iterations], dtype=np.float64)

    @property
    def best_values(self) -> np.ndarray:
        """The method's own estimate of ρ_β(d_i*) at each iteration (see
        :attr:`IterationRecord.best_value`)."""
        return np.array([r.best_value for r in self.iterations], dtype=np.float64)

    @property
    def test_successes(self) -> np.ndarray:
        """The test success of d_i* at each iteration."""
        return np.array([r.test_success for r in self.iterations], dtype=np.float64)

    @property
    def rollouts_total(self) -> np.ndarray:
        """Cumulative rollouts after each iteration."""
        return np.array([r.rollouts_total for r in self.iterations], dtype=np.int64)

    @property
    def evaluations_total(self) -> np.ndarray:
        """Cumulative evaluated pairs after each iteration."""
        return np.cumsum([len(r.scores) for r in self.iterations]).astype(np.int64)

    @property
    def final_design(self) -> np.ndarray:
        """d* after the last iteration."""
        if not self.iterations:
            raise ValueError("the run has no iterations yet")
        return np.array(self.iterations[-1].best_design, dtype=np.float64)

    def all_pairs(self) -> tuple[np.ndarray, list[int | float], np.ndarray]:
        """Every evaluated pair so far: ``(n x dim designs, n tasks, n scores)``."""
        designs = [d for r in self.iterations for d in r.designs]
        tasks = [t for r in self.iterations for t in r.tasks]
        scores = [s for r in self.iterations for s in r.scores]
        return np.array(designs, dtype=np.float64), tasks, np.array(scores, np.float64)

    def comparable(self) -> list[dict[str, Any]]:
        """The history without wall times: equal for equal seeds, resumed or not."""
        return [r.comparable() for r in self.iterations]

    # -- persistence -------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready, with the format version :meth:`from_dict` checks."""
        return {
            "format_version": FORMAT_VERSION,
            "method": self.method,
            "config": _plain(self.config),
            "seed": self.seed,
            "beta": self.beta,
            "budget": self.budget,
            "problem": _plain(self.problem),
            "versions": self.versions,
            "platform": self.platform,
            "iterations": [r.to_dict() for r in self.iterations],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> OptimizationResult:
        """The result :meth:`to_dict` wrote (``ValueError`` for another format)."""
        version = data.get("format_version")
        if version != FORMAT_VERSION:
            raise ValueError(
                f"result format {version!r} is not supported (expected "
                f"{FORMAT_VERSION}); rerun without resume"
            )
        return cls(
            method=data["method"],
            config=data["config"],
            seed=int(data["seed"]),
            beta=float(data["beta"]),
            budget=int(data["budget"]),
            problem=data["problem"],
            versions=data["versions"],
            platform=data.get("platform", {}),
            iterations=[IterationRecord.from_dict(r) for r in data["iterations"]],
        )

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write JSON atomically: a temporary file in the same folder, then replace."""
        atomic_write_json(path, self.to_dict(), indent=1, allow_nan=False)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> OptimizationResult:
        with open(path) as fh:
            return cls.from_dict(json.load(fh))
