r"""The design score ρ_β of Eq. (6) and its maximiser d* of Eq. (7).

.. math::
    \rho_\beta(d) = \beta \cdot \frac{1}{K}\sum_{k=1}^{K} f_\mu(d, h_k)
        + (1 - \beta) \cdot \min_k f_\mu(d, h_k), \quad \beta \in [0, 1],

over the tasks :math:`h_1..h_K`: all of a finite H, or a stated grid of a continuous H
(``TaskSpace.grid(n)``, 11 equally spaced values by default, both ends included).
β = 1 is the task mean, β = 0 the worst task. :class:`DesignScore` is an
``AcquisitionFunction`` on design-only inputs (the task column is appended inside), so
:func:`maximize_design_score` finds d* by multi-start gradient optimisation in the
design box (``optimize_acqf`` with raw samples and restarts), not on a grid.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch
from botorch.acquisition.acquisition import AcquisitionFunction
from botorch.models.model import Model
from botorch.utils.transforms import t_batch_mode_transform
from gpytorch.settings import skip_posterior_variances
from torch import Tensor

from codesign.bo._optim import Feasibility, optimize_feasible

__all__ = ["DesignScore", "maximize_design_score"]


class DesignScore(AcquisitionFunction):
    r"""ρ_β(d) from the posterior mean of a (design, task) surrogate.

    Args:
        model: A single-output model over ``[design, task]`` inputs (task last), e.g.
            a ``MultiTaskGP`` with the task index or a GP over the joint input.
        task_values: The ``K`` task values (indices or scaled values) to average and
            minimise over.
        beta: The weight β ∈ [0, 1] of the task mean.
    """

    task_values: Tensor
    beta: Tensor

    def __init__(
        self, model: Model, task_values: Sequence[float] | Tensor, beta: float
    ):
        super().__init__(model=model)
        tasks = torch.as_tensor(task_values, dtype=torch.float64).detach().flatten()
        if tasks.numel() < 1:
            raise ValueError("task_values must hold at least one task")
        if not 0.0 <= float(beta) <= 1.0:
            raise ValueError(f"beta = {beta} is outside [0, 1]; pass 0 <= beta <= 1")
        self.register_buffer("task_values", tasks)
        self.register_buffer("beta", torch.tensor(float(beta), dtype=torch.float64))

    @t_batch_mode_transform(expected_q=1)  # type: ignore[arg-type]
    def forward(self, X: Tensor) -> Tensor:
        r"""Evaluate on ``(b1 x ... x bk) x 1 x D`` designs -> ``b1 x ... x bk``."""
        # The task values and β follow X (not the whole module: `self.to(X)` would
        # cast the shared model too, say to float32 for a float32 X).
        task_values, beta = self.task_values.to(X), self.beta.to(X)
        k = task_values.numel()
        batch = X.shape[:-2]
        designs = X.expand(*batch, k, X.shape[-1])  # b x K x D
        tasks = task_values.view(k, 1).expand(*batch, k, 1)
        # One marginal posterior per (design, task): b x K x 1 x (D + 1).
        pairs = torch.cat([designs, tasks], dim=-1).unsqueeze(-2)
        # Only the mean enters ρ_β: skipping the variances halves the cost.
        with skip_posterior_variances():
            posterior = self.model.posterior(pairs)
            mean = posterior.mean.squeeze(-1).squeeze(-1)  # type: ignore[attr-defined]
        return beta * mean.mean(-1) + (1.0 - beta) * mean.amin(-1)


def maximize_design_score(
    model: Model,
    task_values: Sequence[float] | Tensor,
    beta: float,
    dim: int,
    *,
    num_restarts: int = 8,
    raw_samples: int = 256,
    maxiter: int = 200,
    extra_candidates: Tensor | None = None,
    feasible: Feasibility | None = None,
    fallback: Callable[[], Tensor] | None = None,
) -> tuple[Tensor, float]:
    """d* = argmax_d ρ_β(d) over the unit design cube.

    Args:
        model: See :class:`DesignScore`.
        task_values: The tasks to average and minimise over.
        beta: The weight β ∈ [0, 1].
        dim: Number of design dimensions (the model's inputs are ``dim + 1`` wide).
        num_restarts: Gradient-optimisation restarts.
        raw_samples: Quasi-random samples that choose the restarts.
        maxiter: L-BFGS-B iterations per restart.
        extra_candidates: Optional ``n x dim`` designs (e.g. the evaluated ones) that
            are also scored; d* is the best of these and the optimiser's answer, so a
            failed optimisation never reports a design worse than one already seen.
        feasible: Optional mask over ``n x dim`` unit designs (design constraints).
        fallback: Feasible designs to score when no restart is feasible.

    Returns:
        ``(d*, ρ_β(d*))``: a ``dim`` float64 tensor in the unit cube and its score.
    """
    acqf = DesignScore(model, task_values, beta)
    bounds = torch.stack(
        [torch.zeros(dim, dtype=torch.float64), torch.ones(dim, dtype=torch.float64)]
    )
    best, best_val = optimize_feasible(
        acqf,
        bounds,
        num_restarts=num_restarts,
        raw_samples=raw_samples,
        maxiter=maxiter,
        feasible=feasible,
        fallback=fallback
        if fallback is not None
        else ((lambda: extra_candidates) if extra_candidates is not None else None),
    )
    if extra_candidates is not None and len(extra_candidates):
        cands = extra_candidates.view(-1, dim).to(torch.float64)
        with torch.no_grad():
            vals = acqf(cands.unsqueeze(-2))
        i = int(torch.argmax(vals))
        if float(vals[i]) > best_val:
            best, best_val = cands[i].clone(), float(vals[i])
    return best, best_val
