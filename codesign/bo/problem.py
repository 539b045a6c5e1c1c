"""The design problem the optimisers see, and cheap synthetic multi-task problems.

Shaped like BoTorch's ``BaseTestProblem``: a :class:`DesignProblem` has a design space
(the box D), a task space (the set H), a batch :meth:`DesignProblem.evaluate` that
validates its input and charges rollouts, and a :meth:`DesignProblem.test_success` that
scores a design without charging it. The optimisers in :mod:`codesign.bo` never see a
simulator: a policy-backed problem (the experiment runner's) and the synthetic problems
here are interchangeable.

Rollout accounting: every evaluated (design, task) pair costs ``rollouts_per_pair``
rollouts, counted exactly in :attr:`DesignProblem.rollouts_used`. Test rollouts
(:meth:`DesignProblem.test_success`) are never charged.

:class:`SyntheticMultiTaskProblem` is a family of correlated tasks built from one known
function on the unit cube: each task shifts, scales and offsets a two-peak bump
(a broad global peak and a narrower local one, a trap for greedy search), mapped to the
design bounds. ``finite(n_tasks=2 | 5)`` gives a finite H, ``continuous()`` a task
parameter in an interval. Optional Gaussian observation noise is drawn from a
generator seeded by ``(noise_seed, design, task)``, so the same pair always returns the
same noisy score, as with common random numbers in the policy evaluator, and a resumed
run sees the same noise as an uninterrupted one.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize
from scipy.stats import qmc

from codesign.spaces import DesignLike, DesignSpace, Parameter, TaskLike, TaskSpace

__all__ = [
    "DesignProblem",
    "EvalResult",
    "SyntheticMultiTaskProblem",
    "check_fraction",
]

Task = int | float

#: Number of task values used for the true mean/minimum over a continuous H.
TRUE_TASK_GRID = 101


#: What each end of a weight in [0, 1] means, for the error of :func:`check_fraction`.
_FRACTION_ENDS = {
    "beta": "beta=1 scores the mean over tasks only, beta=0 the worst task only",
    "w": "w=1 scores success only, w=0 robustness only",
}


def check_fraction(name: str, value: float) -> float:
    """Return ``value`` as a float if it lies in [0, 1], else raise ``ValueError``.

    Used for the design-score weight β and the performance-score weight w; the error
    says what the two ends mean for those names.
    """
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number in [0, 1], got {value!r}") from exc
    if not (math.isfinite(x) and 0.0 <= x <= 1.0):
        ends = _FRACTION_ENDS.get(name)
        raise ValueError(
            f"{name} = {value!r} is outside [0, 1]; pass a value between 0 and 1"
            + (f" ({ends})" if ends else "")
        )
    return x


@dataclass(frozen=True)
class EvalResult:
    """Scores of a batch of evaluated (design, task) pairs.

    Attributes:
        designs: ``n x dim`` float64 array of the validated designs (physical units).
        tasks: The ``n`` canonical tasks (``int`` index or ``float`` value).
        scores: ``n`` float64 performance scores S, one per pair (higher is better).
        stderr: ``n`` standard errors of the scores where the problem knows them (e.g.
            from the rollouts behind each score), else ``None``.
        rollouts: Rollouts charged for this call: ``n * rollouts_per_pair``.
    """

    designs: np.ndarray
    tasks: tuple[Task, ...]
    scores: np.ndarray
    stderr: np.ndarray | None
    rollouts: int


class DesignProblem(abc.ABC):
    """Base class of the design problems the optimisers see.

    Subclasses set :attr:`design_space` and :attr:`task_space` (class or instance
    attributes) and implement :meth:`_evaluate` and :meth:`test_success`.

    Args:
        rollouts_per_pair: Rollouts one evaluated (design, task) pair costs (>= 1).
        w: The weight w of the performance score S_w = w·q_suc + (1 − w)·q_rob, for
            problems that have one (recorded with results); ``None`` if not applicable.
    """

    design_space: DesignSpace
    task_space: TaskSpace

    def __init__(self, *, rollouts_per_pair: int = 1, w: float | None = None) -> None:
        if isinstance(rollouts_per_pair, bool) or int(rollouts_per_pair) != (
            rollouts_per_pair
        ):
            raise ValueError(
                f"rollouts_per_pair must be an integer >= 1, got {rollouts_per_pair!r}"
            )
        if rollouts_per_pair < 1:
            raise ValueError(
                f"rollouts_per_pair must be >= 1, got {rollouts_per_pair}; pass the "
                "number of rollouts behind one score"
            )
        self.rollouts_per_pair = int(rollouts_per_pair)
        self.w = None if w is None else check_fraction("w", w)
        self._rollouts_used = 0

    # -- description -------------------------------------------------------------
    @property
    def name(self) -> str:
        """A short name, recorded with results."""
        return type(self).__name__

    @property
    def dim(self) -> int:
        """Number of design parameters."""
        return self.design_space.dim

    @property
    def rollouts_used(self) -> int:
        """Rollouts charged so far by :meth:`evaluate` on this object (exact)."""
        return self._rollouts_used

    def task_grid(self, n: int | None = None) -> list[Task]:
        """All tasks (finite H) or ``n`` equally spaced task values (interval H)."""
        return self.task_space.grid(n)

    def describe(self) -> dict[str, Any]:
        """JSON-ready description, recorded with results."""
        return {
            "name": self.name,
            "design_space": self.design_space.to_dict(),
            "task_space": self.task_space.to_dict(),
            "rollouts_per_pair": self.rollouts_per_pair,
            "w": self.w,
        }

    # -- evaluation --------------------------------------------------------------
    def validate_pairs(
        self,
        designs: np.ndarray | Sequence[DesignLike],
        tasks: Sequence[TaskLike] | np.ndarray,
    ) -> tuple[np.ndarray, tuple[Task, ...]]:
        """Validate a batch of pairs: ``(n x dim designs, n canonical tasks)``.

        Raises:
            ValueError: an empty batch, a length mismatch, or a design or task that
                its space rejects (the message names the parameter and its bounds, or
                the valid tasks).
        """
        if isinstance(designs, np.ndarray):
            if designs.ndim != 2:
                raise ValueError(
                    f"designs must be an n x {self.dim} array, got shape "
                    f"{designs.shape}; wrap a single design as [design]"
                )
            rows: Sequence[DesignLike] = list(designs)
        elif isinstance(designs, Mapping):
            raise ValueError("designs must be a sequence of designs; wrap one as [d]")
        else:
            rows = list(designs)
        if isinstance(tasks, str) or np.ndim(np.asarray(tasks, dtype=object)) != 1:
            raise ValueError(
                f"tasks must be a sequence with one task per design, got {tasks!r}; "
                "wrap a single task as [task]"
            )
        task_list = list(tasks.tolist() if isinstance(tasks, np.ndarray) else tasks)
        if not rows:
            raise ValueError("evaluate needs at least one (design, task) pair")
        if len(rows) != len(task_list):
            raise ValueError(
                f"got {len(rows)} designs but {len(task_list)} tasks; pass one task "
                "per design"
            )
        arr = np.stack([self.design_space.validate(d) for d in rows])
        canon = tuple(self.task_space.validate(t) for t in task_list)
        return arr, canon

    def evaluate(
        self,
        designs: np.ndarray | Sequence[DesignLike],
        tasks: Sequence[TaskLike] | np.ndarray,
    ) -> EvalResult:
        """Score a batch of (design, task) pairs and charge their rollouts.

        Args:
            designs: ``n x dim`` designs in physical units (or ``n`` design dicts).
            tasks: ``n`` tasks (index, name, or value in the task interval).

        Returns:
            The scores (and standard errors where known) and the rollouts charged.
        """
        arr, canon = self.validate_pairs(designs, tasks)
        scores, stderr = self._evaluate(arr, canon)
        scores = np.asarray(scores, dtype=np.float64).reshape(-1)
        if scores.shape != (len(canon),):
            raise RuntimeError(
                f"{self.name}._evaluate returned {scores.shape[0]} scores for "
                f"{len(canon)} pairs"
            )
        if not np.all(np.isfinite(scores)):
            raise RuntimeError(f"{self.name}._evaluate returned non-finite scores")
        if stderr is not None:
            stderr = np.asarray(stderr, dtype=np.float64).reshape(scores.shape)
        charged = len(canon) * self.rollouts_per_pair
        self._rollouts_used += charged
        return EvalResult(arr, canon, scores, stderr, charged)

    @abc.abstractmethod
    def _evaluate(
        self, designs: np.ndarray, tasks: tuple[Task, ...]
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Scores (and optional standard errors) of validated pairs; no charging."""

    @abc.abstractmethod
    def test_success(self, design: DesignLike) -> float:
        """Test score of a design over tasks drawn from H; NOT charged to the method.

        For a policy problem: the test success rate from separate rollouts; for the
        synthetic problems: the true (noise-free) task mean.
        """


def _default_design_space(dim: int) -> DesignSpace:
    # Branin's box, alternated over the dimensions: bounds that are not the unit cube,
    # so that the scaling between physical units and the model's cube is exercised.
    boxes = ((-5.0, 10.0), (0.0, 15.0))
    return DesignSpace(
        Parameter(f"x{i}", *boxes[i % 2], unit="", description="synthetic design")
        for i in range(dim)
    )


class SyntheticMultiTaskProblem(DesignProblem):
    r"""Correlated multi-task bumps with a known optimum (no simulator).

    In unit-cube coordinates :math:`u = (d - d_{low}) / (d_{high} - d_{low})`, task h
    scores

    .. math::
        f_h(u) = b_h + a_h\,\phi(u - s_h), \quad
        \phi(v) = e^{-|v - c_1|^2 / (2 w_1^2)} + 0.55\, e^{-|v - c_2|^2 / (2 w_2^2)},

    with a broad global peak at :math:`c_1 = 0.65` (width :math:`w_1 = 0.2`) and a
    narrower local one at :math:`c_2 = 0.2` (:math:`w_2 = 0.1`), in every coordinate.
    Tasks differ by a shift :math:`s_h`, a scale :math:`a_h` and an offset
    :math:`b_h`, so they are strongly but not perfectly correlated and their optima
    differ: the best design for the task mean (β = 1) is not the best for the worst
    task (β = 0). Scores lie in about [0, 1], like success rates.

    Build with :meth:`finite` (a finite H of named tasks; task parameters drawn once
    from ``function_seed``) or :meth:`continuous` (a task parameter in an interval;
    shift, scale and offset linear in the scaled task value).

    Args:
        shifts: ``T x dim`` task shifts in unit-cube coordinates (finite H), or the
            ``2 x dim`` shifts at the two ends of the interval (continuous H).
        scales: ``T`` (or 2 end) scales a_h > 0.
        offsets: ``T`` (or 2 end) offsets b_h.
        task_space: The finite set or the interval.
        design_space: The box; defaults to Branin's box alternated over dimensions.
        noise_std: Standard deviation of additive Gaussian observation noise (score
            units); 0 for exact scores.
        noise_seed: Seed of the noise (mixed with each pair's bytes).
        rollouts_per_pair: Rollouts one pair is charged.
    """

    C1, W1 = 0.65, 0.2
    C2, W2, H2 = 0.2, 0.1, 0.55

    def __init__(
        self,
        *,
        shifts: np.ndarray,
        scales: np.ndarray,
        offsets: np.ndarray,
        task_space: TaskSpace,
        design_space: DesignSpace,
        noise_std: float = 0.0,
        noise_seed: int = 0,
        rollouts_per_pair: int = 10,
    ) -> None:
        super().__init__(rollouts_per_pair=rollouts_per_pair)
        self.design_space = design_space
        self.task_space = task_space
        self._shifts = np.asarray(shifts, dtype=np.float64)
        self._scales = np.asarray(scales, dtype=np.float64)
        self._offsets = np.asarray(offsets, dtype=np.float64)
        n_rows = task_space.n_tasks if task_space.is_finite else 2
        if self._shifts.shape != (n_rows, design_space.dim):
            raise ValueError(
                f"shifts must be {n_rows} x {design_space.dim}, got "
                f"{self._shifts.shape}"
            )
        if self._scales.shape != (n_rows,) or self._offsets.shape != (n_rows,):
            raise ValueError(f"scales and offsets must have {n_rows} entries")
        if not np.all(self._scales > 0):
            raise ValueError("scales must be positive")
        if not (math.isfinite(noise_std) and noise_std >= 0):
            raise ValueError(f"noise_std must be >= 0, got {noise_std}")
        self.noise_std = float(noise_std)
        self.noise_seed = int(noise_seed)
        self._optimum_cache: dict[float, tuple[np.ndarray, float]] = {}

    # -- constructors ------------------------------------------------------------
    @classmethod
    def finite(
        cls,
        n_tasks: int = 2,
        dim: int = 2,
        *,
        function_seed: int = 0,
        design_space: DesignSpace | None = None,
        noise_std: float = 0.0,
        noise_seed: int = 0,
        rollouts_per_pair: int = 10,
    ) -> SyntheticMultiTaskProblem:
        """A finite H of ``n_tasks`` named tasks ``task0..``; task 0 is unshifted.

        Shifts are N(0, 0.08²) per coordinate (clipped to ±0.15), scales U(0.45, 0.6)
        and offsets U(0, 0.1), drawn once from ``function_seed``.
        """
        if n_tasks < 1:
            raise ValueError(f"n_tasks must be >= 1, got {n_tasks}")
        space = design_space or _default_design_space(dim)
        rng = np.random.default_rng(function_seed)
        shifts = np.clip(rng.normal(0.0, 0.08, (n_tasks, space.dim)), -0.15, 0.15)
        shifts[0] = 0.0
        scales = rng.uniform(0.45, 0.6, n_tasks)
        offsets = rng.uniform(0.0, 0.1, n_tasks)
        return cls(
            shifts=shifts,
            scales=scales,
            offsets=offsets,
            task_space=TaskSpace.finite([f"task{i}" for i in range(n_tasks)]),
            design_space=space,
            noise_std=noise_std,
            noise_seed=noise_seed,
            rollouts_per_pair=rollouts_per_pair,
        )

    @classmethod
    def continuous(
        cls,
        dim: int = 2,
        *,
        low: float = 0.01,
        high: float = 0.02,
        design_space: DesignSpace | None = None,
        noise_std: float = 0.0,
        noise_seed: int = 0,
        rollouts_per_pair: int = 10,
    ) -> SyntheticMultiTaskProblem:
        """A task parameter ``size`` in ``[low, high]`` m (like Scoop's cube side).

        At the low end the task is the unshifted bump (scale 0.6, offset 0.05); at the
        high end it is shifted by −0.12 in every coordinate, scaled by 0.4 and offset
        by 0.1, linearly in between.
        """
        space = design_space or _default_design_space(dim)
        shifts = np.stack([np.zeros(space.dim), np.full(space.dim, -0.12)])
        return cls(
            shifts=shifts,
            scales=np.array([0.6, 0.4]),
            offsets=np.array([0.05, 0.1]),
            task_space=TaskSpace.interval("size", low, high, unit="m"),
            design_space=space,
            noise_std=noise_std,
            noise_seed=noise_seed,
            rollouts_per_pair=rollouts_per_pair,
        )

    @property
    def name(self) -> str:
        kind = (
            f"{self.task_space.n_tasks}tasks"
            if self.task_space.is_finite
            else "continuous"
        )
        return f"SyntheticMultiTask-{kind}-{self.dim}d"

    def describe(self) -> dict[str, Any]:
        out = super().describe()
        out.update(
            shifts=self._shifts.tolist(),
            scales=self._scales.tolist(),
            offsets=self._offsets.tolist(),
            noise_std=self.noise_std,
            noise_seed=self.noise_seed,
        )
        return out

    # -- the true function ---------------------------------------------------------
    def _task_params(self, tasks: Sequence[Task]) -> tuple[np.ndarray, ...]:
        if self.task_space.is_finite:
            idx = np.asarray(tasks, dtype=np.int64)
            return self._shifts[idx], self._scales[idx], self._offsets[idx]
        tau = np.asarray(self.task_space.to_unit(np.asarray(tasks, np.float64)))
        lerp = lambda v: v[0] + tau[..., None] * (v[1] - v[0])  # noqa: E731
        shifts = lerp(self._shifts)
        scales = self._scales[0] + tau * (self._scales[1] - self._scales[0])
        offsets = self._offsets[0] + tau * (self._offsets[1] - self._offsets[0])
        return shifts, scales, offsets

    def _f_unit(self, u: np.ndarray, tasks: Sequence[Task]) -> np.ndarray:
        """True scores of unit-cube designs ``u`` (``... x dim``) on broadcast tasks.

        ``u`` of shape ``n x dim`` with ``n`` tasks gives ``n`` scores; ``u`` of shape
        ``n x 1 x dim`` with ``K`` tasks gives ``n x K`` scores.
        """
        shifts, scales, offsets = self._task_params(tasks)
        v = u - shifts
        peak1 = np.exp(-np.sum((v - self.C1) ** 2, -1) / (2 * self.W1**2))
        peak2 = np.exp(-np.sum((v - self.C2) ** 2, -1) / (2 * self.W2**2))
        return offsets + scales * (peak1 + self.H2 * peak2)

    def true_scores(self, designs: np.ndarray, tasks: Sequence[Task]) -> np.ndarray:
        """Noise-free scores of ``n x dim`` designs (physical units) on ``n`` tasks."""
        u = self.design_space.to_unit(np.atleast_2d(designs))
        return self._f_unit(u, list(tasks))

    def _true_tasks(self) -> list[Task]:
        return self.task_space.grid(TRUE_TASK_GRID)

    def _rho_unit(self, u: np.ndarray, beta: float) -> np.ndarray:
        u = np.atleast_2d(u)
        tasks = self._true_tasks()
        vals = self._f_unit(u[:, None, :], tasks)  # n x K
        return beta * vals.mean(-1) + (1.0 - beta) * vals.min(-1)

    def true_design_score(self, designs: np.ndarray, beta: float) -> np.ndarray:
        """True ρ_β of designs (``n x dim`` or one ``dim`` vector), over all of H.

        For a continuous H the mean and minimum run over 101 equally spaced tasks.
        """
        beta = check_fraction("beta", beta)
        d = np.asarray(designs, dtype=np.float64)
        out = self._rho_unit(self.design_space.to_unit(np.atleast_2d(d)), beta)
        return out if d.ndim == 2 else out[:1]

    def optimal_design(self, beta: float) -> tuple[np.ndarray, float]:
        """The maximiser of the true ρ_β and its value (dense estimate, polished).

        4096 scrambled-Sobol points (seed 0) in the unit cube, then Nelder–Mead from the
        best 8, clipped to the box. Cached per β.
        """
        beta = check_fraction("beta", beta)
        if beta in self._optimum_cache:
            d, v = self._optimum_cache[beta]
            return d.copy(), v
        pts = qmc.Sobol(self.dim, scramble=True, seed=0).random(4096)
        vals = self._rho_unit(pts, beta)
        best_u, best_v = pts[np.argmax(vals)], float(vals.max())
        for start in pts[np.argsort(vals)[-8:]]:
            res = minimize(
                lambda x: -float(self._rho_unit(np.clip(x, 0.0, 1.0), beta)[0]),
                start,
                method="Nelder-Mead",
                bounds=[(0.0, 1.0)] * self.dim,
                options={"xatol": 1e-7, "fatol": 1e-10, "maxiter": 2000},
            )
            if -res.fun > best_v:
                best_u, best_v = np.clip(res.x, 0.0, 1.0), float(-res.fun)
        design = self.design_space.from_unit(best_u)
        self._optimum_cache[beta] = (design, best_v)
        return design.copy(), best_v

    def regret(self, design: DesignLike, beta: float) -> float:
        """Simple regret ρ_β(d*) − ρ_β(d) of one design (>= 0 up to the estimate)."""
        _, best = self.optimal_design(beta)
        d = self.design_space.validate(design)
        return best - float(self.true_design_score(d, beta)[0])

    # -- DesignProblem -----------------------------------------------------------
    def _noise(self, design: np.ndarray, task: Task) -> float:
        if self.noise_std == 0.0:
            return 0.0
        words = np.frombuffer(np.asarray(design, np.float64).tobytes(), np.uint32)
        task_words = np.frombuffer(np.float64(task).tobytes(), np.uint32)
        entropy = [self.noise_seed, *words.tolist(), *task_words.tolist()]
        return float(np.random.default_rng(entropy).normal(0.0, self.noise_std))

    def _evaluate(
        self, designs: np.ndarray, tasks: tuple[Task, ...]
    ) -> tuple[np.ndarray, np.ndarray | None]:
        scores = self.true_scores(designs, tasks)
        if self.noise_std > 0.0:
            scores = scores + np.array(
                [self._noise(d, t) for d, t in zip(designs, tasks, strict=True)]
            )
            return scores, np.full(len(tasks), self.noise_std)
        return scores, None

    def test_success(self, design: DesignLike) -> float:
        """The true task mean (ρ_1) of the design: the analogue of a test success rate
        over tasks drawn uniformly from H (noise-free, not charged)."""
        d = self.design_space.validate(design)
        return float(self.true_design_score(d, 1.0)[0])
