r"""Task-weighted upper confidence bound: the MTBO acquisition of Eq. (4).

.. math::
    \Theta(\delta) = f_\mu(\delta) + \lambda_h \, f_\sigma(\delta),
    \quad \delta = (d, h),

with :math:`f_\mu, f_\sigma` the posterior mean and standard deviation of the surrogate
at the design-task pair and :math:`\lambda_h \ge 0` an exploration weight that depends
on the task. The task is a column of ``X``:

* :class:`TaskUCB`, a finite H: the column holds the integer task index (it must be
  integral: a relaxed, fractional task is an error, never silently floored), and
  :math:`\lambda_h` is looked up in a registered buffer of per-task weights.
* :class:`ContinuousTaskUCB`, an interval H: the column holds the task value (in the
  model's coordinates, e.g. scaled to [0, 1]) and :math:`\lambda(t)` is a linear
  interpolation between two end values (a registered buffer) or a callable.

:func:`count_based_lambdas` is the optional data-driven rule for a finite H.

Both classes are registered with BoTorch's ``acqf_input_constructor`` so that Ax's
``BOTORCH_MODULAR`` generator can build them from ``botorch_acqf_options``; like
BoTorch's own analytic acquisitions they honour ``posterior_transform`` (Ax passes
``ScalarizedPosteriorTransform(weights=[-1])`` for a minimised metric).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch
from botorch.acquisition.analytic import AnalyticAcquisitionFunction
from botorch.acquisition.input_constructors import (
    ACQF_INPUT_CONSTRUCTOR_REGISTRY,
    acqf_input_constructor,
)
from botorch.acquisition.objective import PosteriorTransform
from botorch.models.model import Model
from botorch.utils.transforms import t_batch_mode_transform
from linear_operator.utils.warnings import NumericalWarning
from torch import Tensor

__all__ = ["ContinuousTaskUCB", "TaskUCB", "count_based_lambdas"]


class TaskUCB(AnalyticAcquisitionFunction):
    r"""Upper confidence bound with one exploration weight per task (finite H).

    ``TaskUCB(x) = mu(x) + lambdas[h(x)] * sigma(x)``, where ``h(x)`` is the integer
    task index in column ``task_column`` of ``x``. With all weights equal to
    :math:`\lambda` this is BoTorch's ``UpperConfidenceBound`` with
    ``beta = lambda**2``. Only ``q = 1``; single-output posteriors (a multi-task
    model queried *with* the task column gives one).

    Args:
        model: A fitted model whose inputs include the task column.
        lambdas: ``T`` non-negative weights, one per task index ``0..T-1``.
        task_column: Index of the task column in ``X`` (negative counts from the end).
        posterior_transform: Optional; e.g. Ax's sign flip for a minimised metric.
        maximize: If False, ``-mu + lambda * sigma`` (UCB for minimisation).

    Example:
        >>> acqf = TaskUCB(model, lambdas=[1.0, 2.0])  # task index in the last column
        >>> acqf(torch.tensor([[[0.3, 0.7, 1.0]]]))     # design (0.3, 0.7), task 1
    """

    lambdas: Tensor

    def __init__(
        self,
        model: Model,
        lambdas: Sequence[float] | Tensor,
        task_column: int = -1,
        posterior_transform: PosteriorTransform | None = None,
        maximize: bool = True,
    ) -> None:
        # A multi-task model reports num_outputs = T, but queried with the task
        # column its posterior is single-output, so the base-class check is relaxed.
        super().__init__(
            model=model,
            posterior_transform=posterior_transform,
            allow_multi_output=True,
        )
        lam = torch.as_tensor(lambdas, dtype=torch.float64).detach()
        if lam.ndim != 1 or lam.numel() < 1:
            raise ValueError(
                f"lambdas must be a 1-d sequence with one weight per task, got shape "
                f"{tuple(lam.shape)}; pass e.g. lambdas=[1.0, 2.0] for two tasks"
            )
        if not torch.all(torch.isfinite(lam)) or torch.any(lam < 0):
            raise ValueError(
                f"lambdas must be finite and >= 0 (exploration weights), got "
                f"{lam.tolist()}"
            )
        self.register_buffer("lambdas", lam)
        self.task_column = int(task_column)
        self.maximize = maximize

    def _task_weights(self, task: Tensor) -> Tensor:
        """``lambdas[task]`` for a ``b``-dim tensor of task values; validates them."""
        idx = task.round()
        if not torch.equal(idx, task):
            bad = task[idx != task].flatten()[:3].tolist()
            raise ValueError(
                f"task column {self.task_column} must hold integer task indices, got "
                f"{bad}; fix the task (fixed_features={{column: index}}) when "
                "optimising instead of relaxing it"
            )
        n_tasks = self.lambdas.numel()
        if torch.any(idx < 0) or torch.any(idx >= n_tasks):
            bad = idx[(idx < 0) | (idx >= n_tasks)].flatten()[:3].tolist()
            raise ValueError(
                f"task index {bad} is outside the task set 0..{n_tasks - 1} "
                f"({n_tasks} lambdas given)"
            )
        return self.lambdas[idx.long()]

    @t_batch_mode_transform(expected_q=1)  # type: ignore[arg-type]
    def forward(self, X: Tensor) -> Tensor:
        r"""Evaluate on ``(b1 x ... x bk) x 1 x d`` inputs -> ``b1 x ... x bk``."""
        lam = self._task_weights(X[..., 0, self.task_column])  # b
        mean, sigma = _mean_and_sigma(self, X)  # b x 1 each
        assert sigma is not None
        mean, sigma = mean.squeeze(-1), sigma.squeeze(-1)
        return (mean if self.maximize else -mean) + lam.to(sigma) * sigma


class ContinuousTaskUCB(AnalyticAcquisitionFunction):
    r"""Upper confidence bound with an exploration weight that varies with the task.

    ``ContinuousTaskUCB(x) = mu(x) + lambda(t(x)) * sigma(x)`` with ``t(x)`` the value
    in column ``task_column``. ``lambda`` is either linear between ``lambda_ends =
    (lambda_low, lambda_high)`` at ``task_bounds = (t_low, t_high)`` (a registered
    buffer), or a callable mapping a ``b``-dim tensor of task values to ``b``
    non-negative weights.

    Args:
        model: A fitted model over the joint (design, task) input.
        lambda_ends: ``(lambda_low, lambda_high)``, both >= 0; ignored if
            ``lambda_fn`` is given.
        task_bounds: The task values at which ``lambda_low`` and ``lambda_high`` hold,
            in the model's coordinates (``(0, 1)`` for a task scaled to the unit
            interval); values outside raise.
        lambda_fn: Optional callable ``t -> lambda(t)``.
        task_column: Index of the task column in ``X``.
        posterior_transform: Optional.
        maximize: If False, ``-mu + lambda * sigma``.
    """

    lambda_ends: Tensor
    task_bounds: Tensor

    def __init__(
        self,
        model: Model,
        lambda_ends: Sequence[float] | Tensor = (2.0, 2.0),
        task_bounds: tuple[float, float] = (0.0, 1.0),
        lambda_fn: Callable[[Tensor], Tensor] | None = None,
        task_column: int = -1,
        posterior_transform: PosteriorTransform | None = None,
        maximize: bool = True,
    ) -> None:
        super().__init__(
            model=model,
            posterior_transform=posterior_transform,
            allow_multi_output=True,
        )
        ends = torch.as_tensor(lambda_ends, dtype=torch.float64).detach()
        if ends.shape != (2,):
            raise ValueError(
                f"lambda_ends must be two weights (lambda_low, lambda_high), got shape "
                f"{tuple(ends.shape)}"
            )
        if not torch.all(torch.isfinite(ends)) or torch.any(ends < 0):
            raise ValueError(
                f"lambda_ends must be finite and >= 0, got {ends.tolist()}"
            )
        lo, hi = (float(b) for b in task_bounds)
        if not lo < hi:
            raise ValueError(
                f"task_bounds must be (low, high) with low < high: {task_bounds}"
            )
        self.register_buffer("lambda_ends", ends)
        self.register_buffer("task_bounds", torch.tensor([lo, hi], dtype=torch.float64))
        self.lambda_fn = lambda_fn
        self.task_column = int(task_column)
        self.maximize = maximize

    def _task_weights(self, task: Tensor) -> Tensor:
        lo, hi = self.task_bounds[0], self.task_bounds[1]
        tol = 1e-9 * (hi - lo)
        outside = (task < lo - tol) | (task > hi + tol)
        if torch.any(outside):
            raise ValueError(
                f"task value(s) {task[outside].flatten()[:3].tolist()} "
                f"are outside task_bounds [{float(lo)}, {float(hi)}]"
            )
        if self.lambda_fn is not None:
            lam = torch.as_tensor(self.lambda_fn(task)).to(task)
            if lam.shape != task.shape:
                raise ValueError(
                    f"lambda_fn must return one weight per task value: got shape "
                    f"{tuple(lam.shape)} for {tuple(task.shape)}"
                )
            if torch.any(lam < 0):
                raise ValueError("lambda_fn returned a negative exploration weight")
            return lam
        frac = (task - lo) / (hi - lo)
        return self.lambda_ends[0] + frac * (self.lambda_ends[1] - self.lambda_ends[0])

    @t_batch_mode_transform(expected_q=1)  # type: ignore[arg-type]
    def forward(self, X: Tensor) -> Tensor:
        r"""Evaluate on ``(b1 x ... x bk) x 1 x d`` inputs -> ``b1 x ... x bk``."""
        lam = self._task_weights(X[..., 0, self.task_column])  # b
        mean, sigma = _mean_and_sigma(self, X)  # b x 1 each
        assert sigma is not None
        mean, sigma = mean.squeeze(-1), sigma.squeeze(-1)
        return (mean if self.maximize else -mean) + lam.to(sigma) * sigma


def count_based_lambdas(
    counts: Sequence[int] | np.ndarray,
    lambda0: float,
    max_ratio: float = 3.0,
) -> np.ndarray:
    r"""Data-driven per-task exploration weights: explore the less-known tasks more.

    .. math::
        \lambda_h = \lambda_0 \cdot
        \mathrm{clip}\Big(\sqrt{\tfrac{\bar n + 1}{n_h + 1}},
        \ 1/r,\ r\Big),

    with :math:`n_h` the observations of task h, :math:`\bar n` their mean over tasks
    and :math:`r` = ``max_ratio``. A task seen as often as the average gets
    :math:`\lambda_0`; one seen less gets up to :math:`r\lambda_0`, one seen more down
    to :math:`\lambda_0 / r`. Unlike the reference's rescaling by the posterior range of
    each task (which divides by about 1e-6, and so multiplies the acquisition by about
    1e6, for a task with one observation), the weights are bounded for every count,
    including 0 and 1, and need no model.

    Args:
        counts: ``T`` observation counts, one per task.
        lambda0: The base weight (>= 0).
        max_ratio: The bound ``r >= 1`` on how far a weight moves from ``lambda0``.

    Returns:
        ``T`` float64 weights.
    """
    n = np.asarray(counts, dtype=np.float64)
    if n.ndim != 1 or n.size < 1 or np.any(n < 0):
        raise ValueError(f"counts must be T non-negative counts, got {counts!r}")
    if not lambda0 >= 0:
        raise ValueError(f"lambda0 must be >= 0, got {lambda0}")
    if not max_ratio >= 1:
        raise ValueError(f"max_ratio must be >= 1, got {max_ratio}")
    ratio = np.sqrt((n.mean() + 1.0) / (n + 1.0))
    return lambda0 * np.clip(ratio, 1.0 / max_ratio, max_ratio)


# -- Ax / BoTorch input constructors ---------------------------------------------------
def construct_inputs_task_ucb(
    model: Model,
    lambdas: Sequence[float] | Tensor,
    task_column: int = -1,
    posterior_transform: PosteriorTransform | None = None,
    maximize: bool = True,
) -> dict[str, Any]:
    """Keyword arguments for :class:`TaskUCB` (``botorch_acqf_options`` in Ax)."""
    return {
        "model": model,
        "lambdas": lambdas,
        "task_column": task_column,
        "posterior_transform": posterior_transform,
        "maximize": maximize,
    }


def construct_inputs_continuous_task_ucb(
    model: Model,
    lambda_ends: Sequence[float] | Tensor = (2.0, 2.0),
    task_bounds: tuple[float, float] = (0.0, 1.0),
    task_column: int = -1,
    posterior_transform: PosteriorTransform | None = None,
    maximize: bool = True,
) -> dict[str, Any]:
    """Keyword arguments for :class:`ContinuousTaskUCB`."""
    return {
        "model": model,
        "lambda_ends": lambda_ends,
        "task_bounds": task_bounds,
        "task_column": task_column,
        "posterior_transform": posterior_transform,
        "maximize": maximize,
    }


# BoTorch refuses a second registration (e.g. after importlib.reload): register once.
for _cls, _fn in (
    (TaskUCB, construct_inputs_task_ucb),
    (ContinuousTaskUCB, construct_inputs_continuous_task_ucb),
):
    if _cls not in ACQF_INPUT_CONSTRUCTOR_REGISTRY:
        acqf_input_constructor(_cls)(_fn)


def _mean_and_sigma(
    acqf: AnalyticAcquisitionFunction, X: Tensor
) -> tuple[Tensor, Tensor]:
    """BoTorch's ``_mean_and_sigma`` without gpytorch's negative-variance warning.

    At (or next to) an observed pair of a low-noise model the posterior variance
    rounds to a tiny negative number; gpytorch warns and rounds it up to 1e-10, and
    BoTorch clamps it to ``min_var`` again, so the value is right and the warning,
    raised on every such point of every acquisition optimisation, is noise.
    """
    with warnings.catch_warnings():
        warnings.filterwarnings(
            "ignore",
            message="Negative variance values detected",
            category=NumericalWarning,
        )
        mean, sigma = acqf._mean_and_sigma(X)
    assert sigma is not None  # compute_sigma defaults to True
    return mean, sigma
