"""GP surrogates over (design, task) pairs, with capped and warm-started fits.

Inputs are ``n x (dim + 1)`` float64 tensors: the design scaled to the unit cube by
``DesignSpace.to_unit``, then the task, in the last column: the integer task index for
a finite H, the task value scaled to [0, 1] by ``TaskSpace.to_unit`` for an interval.
Scaling here (rather than a ``Normalize`` input transform with the same declared
bounds, which computes the same thing) keeps the acquisition optimiser in a
well-conditioned unit box too.

* Finite H: BoTorch's ``MultiTaskGP`` (ICM: ARD RBF on the design times a
  ``PositiveIndexKernel`` task covariance of the given rank, one noise per task,
  ``Standardize``), told about every task (``all_tasks``) so that a task without data
  is still predicted. Chosen over the classic ``IndexKernel`` ICM (a ``SingleTaskGP``
  with ``RBF(design) * IndexKernel(task)``) after measuring both
  (``benchmarks/bo_proposal_time.py --compare-kernels``: 3-D designs, 50 points, rank
  1, fits capped at 200 iterations, mean of 3 seeds): similar fit time (1.0 s against
  1.05 s at 5 tasks) and training log likelihood (-0.84 against -0.81 per point), lower
  held-out error (RMSE 0.036 against 0.046 at 2 tasks, 0.057 against 0.065 at 5), one
  noise level per task, and positive task correlations, which is what tasks scored by
  one policy give.
* Finite H, ``task_model="correlation"`` (the default): the same ``MultiTaskGP``, but
  every task has the same prior mean (one ``ConstantMean``) and unit prior variance,
  the task kernel being a correlation matrix (:class:`CorrelationIndexKernel`).
  BoTorch's own (``task_model="botorch"``) gives each task its constant mean and a
  free variance relative to task 0. There, a task seen once is fitted with its mean
  at that one score and its variance driven to 0: its posterior is flat with σ = 0,
  so a UCB never picks that task again, and ρ_β for β < 1 reads a constant for it.
  With the default initial design, one pair a task, one task got 49 of the 50 pairs
  in 7 of the 10 committed Catch and VPush runs of MTBO (w < 1, β = 1). Runs
  recorded without a ``task_model`` in their config used ``"botorch"``. Measured on
  synthetic problems (``benchmarks/bo_regret.py --compare-task-models``).
* Interval H: ``SingleTaskGP`` over the joint input (ARD RBF, so the task lengthscale
  plays the part of the task correlation) with ``Standardize``.

``MultiTaskGP``'s normalised task kernel has a flat direction (the factor and the
diagonal can grow together), so an uncapped L-BFGS-B fit can run thousands of
iterations (9 to 35 s at 5 tasks). Fits are therefore capped (``maxiter``) and, after
the first, warm-started from the previous iteration's hyperparameters, which the
optimisers save with each iteration so that a resumed run starts from the same values.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import torch
from botorch.exceptions.warnings import InputDataWarning
from botorch.fit import fit_gpytorch_mll
from botorch.models import MultiTaskGP, SingleTaskGP
from botorch.models.kernels.positive_index import PositiveIndexKernel
from botorch.models.model import Model
from botorch.models.transforms.outcome import Standardize
from botorch.models.utils.priors import BetaPrior
from gpytorch.means import ConstantMean
from gpytorch.mlls import ExactMarginalLogLikelihood
from torch import Tensor

__all__ = [
    "TASK_MODELS",
    "CorrelationIndexKernel",
    "FitResult",
    "build_model",
    "fit_model",
    "get_hyperparameters",
]

Hyperparameters = dict[str, Any]

#: The surrogates of a finite H (see the module doc); the first is the default.
TASK_MODELS: tuple[str, ...] = ("correlation", "botorch")


class CorrelationIndexKernel(PositiveIndexKernel):
    r"""Positive task correlations with unit task variances.

    .. math::
        k(i, j) = \frac{B_{ij}}{\sqrt{B_{ii} B_{jj}}}, \quad
        B = C C^\top + \mathrm{diag}(v),

    with ``PositiveIndexKernel``'s positive factor ``C`` and diagonal ``v``; its prior
    on the correlations applies as it is. Every task has the same prior variance, so
    no task's posterior can collapse to σ = 0 for want of data.
    """

    def _eval_covar_matrix(self) -> Tensor:
        cf = self.covar_factor
        covar = cf @ cf.transpose(-1, -2) + torch.diag_embed(self.var)
        d = covar.diagonal(dim1=-1, dim2=-2).sqrt()
        return covar / (d.unsqueeze(-1) * d.unsqueeze(-2))


@dataclass
class FitResult:
    """A fitted surrogate.

    Attributes:
        model: The model, in eval mode.
        hyperparameters: Its raw parameters as nested lists (JSON-ready).
        mll: The fitted marginal log likelihood (with priors) per observation.
        warm: Whether the fit started from given hyperparameters.
    """

    model: Model
    hyperparameters: Hyperparameters
    mll: float
    warm: bool


def build_model(
    train_X: Tensor,
    train_Y: Tensor,
    n_tasks: int | None,
    rank: int,
    task_model: str = "correlation",
) -> Model:
    """An unfitted surrogate.

    Args:
        train_X: ``n x (dim + 1)`` float64 inputs, task last (see the module doc).
        train_Y: ``n x 1`` float64 scores.
        n_tasks: The number of tasks of a finite H, or ``None`` for an interval.
        rank: The rank of the task covariance (finite H only).
        task_model: One of :data:`TASK_MODELS` (finite H only).
    """
    if task_model not in TASK_MODELS:
        raise ValueError(f"task_model must be one of {TASK_MODELS}, got {task_model!r}")
    if n_tasks is None:
        return SingleTaskGP(train_X, train_Y, outcome_transform=Standardize(m=1))
    rank = min(rank, n_tasks)
    if task_model == "botorch":
        return MultiTaskGP(
            train_X,
            train_Y,
            task_feature=-1,
            rank=rank,
            all_tasks=list(range(n_tasks)),
        )
    model = MultiTaskGP(
        train_X,
        train_Y,
        task_feature=-1,
        rank=rank,
        all_tasks=list(range(n_tasks)),
        mean_module=ConstantMean(),
    )
    data_kernel, task_kernel = model.covar_module.kernels
    model.covar_module = data_kernel * CorrelationIndexKernel(
        num_tasks=n_tasks,
        rank=rank,
        task_prior=BetaPrior(concentration1=2.5, concentration0=1.5),
        active_dims=task_kernel.active_dims,
    )
    return model.to(train_X)


def get_hyperparameters(model: Model) -> Hyperparameters:
    """The model's raw parameters, ``{name: nested list}``."""
    return {k: v.detach().cpu().tolist() for k, v in model.named_parameters()}


def _set_hyperparameters(model: Model, params: Hyperparameters) -> None:
    own = dict(model.named_parameters())
    if set(params) != set(own):
        raise ValueError(
            "saved hyperparameters do not match the model: "
            f"{sorted(set(params) ^ set(own))}"
        )
    state = {k: torch.tensor(v, dtype=own[k].dtype) for k, v in params.items()}
    model.load_state_dict(state, strict=False)


def _mll_per_datum(model: Model, mll: ExactMarginalLogLikelihood) -> float:
    model.train()
    with torch.no_grad():
        inputs = tuple(model.train_inputs)  # type: ignore[arg-type]
        value = mll(model(*inputs), model.train_targets, *inputs)
    model.eval()
    return float(value)


def fit_model(
    train_X: Tensor,
    train_Y: Tensor,
    n_tasks: int | None,
    rank: int,
    *,
    maxiter: int,
    init: Hyperparameters | None = None,
    task_model: str = "correlation",
) -> FitResult:
    """Fit a surrogate by maximising the marginal likelihood, capped at ``maxiter``.

    Args:
        train_X, train_Y, n_tasks, rank, task_model: See :func:`build_model`.
        maxiter: L-BFGS-B iteration cap.
        init: Hyperparameters to start from (a warm start); ``None`` starts from the
            model's own initialisation (seeded by the caller's torch generator).
    """
    with warnings.catch_warnings():
        # The task column (0..T-1) is not in the unit cube by design.
        warnings.simplefilter("ignore", InputDataWarning)
        # linear_operator builds a sparse tensor for the task kernel's interpolation;
        # torch 2.13 then warns, once per process, that it does not check sparse
        # invariants. Nothing to act on.
        warnings.filterwarnings(
            "ignore", message="Sparse invariant checks", category=UserWarning
        )
        model = build_model(train_X, train_Y, n_tasks, rank, task_model)
        if init is not None:
            _set_hyperparameters(model, init)
        mll = ExactMarginalLogLikelihood(model.likelihood, model)
        fit_gpytorch_mll(mll, optimizer_kwargs={"options": {"maxiter": int(maxiter)}})
    return FitResult(
        model=model,
        hyperparameters=get_hyperparameters(model),
        mll=_mll_per_datum(model, mll),
        warm=init is not None,
    )


def rebuild_model(
    train_X: Tensor,
    train_Y: Tensor,
    n_tasks: int | None,
    rank: int,
    params: Hyperparameters,
    task_model: str = "correlation",
) -> Model:
    """The model a fit produced, from its data and saved hyperparameters (no fit).

    The optimisers always use the rebuilt model (never the fitted object itself), so
    an uninterrupted run and a resumed one compute with identical models.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InputDataWarning)
        model = build_model(train_X, train_Y, n_tasks, rank, task_model)
    _set_hyperparameters(model, params)
    model.eval()
    return model
