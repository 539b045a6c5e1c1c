"""Shared helpers: unit-cube <-> physical designs, feasibility, constrained argmax.

``DesignSpace`` constraints are numpy callables, which BoTorch's optimisers cannot
differentiate; the optimisers here therefore maximise over the box and then keep the
best *feasible* restart, falling back to the best of a set of feasible samples when no
restart is feasible.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Callable

import numpy as np
import torch
from botorch.acquisition.acquisition import AcquisitionFunction
from botorch.exceptions.warnings import BadInitialCandidatesWarning, OptimizationWarning
from botorch.optim import optimize_acqf
from torch import Tensor

from codesign.spaces import DesignSpace

logger = logging.getLogger(__name__)

Feasibility = Callable[[Tensor], Tensor]


def to_physical(space: DesignSpace, unit: np.ndarray | Tensor) -> np.ndarray:
    """Unit-cube designs (``... x dim``) to physical units, clipped to the bounds.

    The clip guards against ``low + 1.0 * (high - low)`` rounding past ``high``.
    """
    u = unit.detach().cpu().numpy() if isinstance(unit, Tensor) else np.asarray(unit)
    return np.clip(space.from_unit(np.clip(u, 0.0, 1.0)), space.low, space.high)


def feasibility(space: DesignSpace) -> Feasibility | None:
    """A mask function over ``n x (>= dim)`` unit inputs (design first), or ``None``
    when the space has no constraints."""
    if not space.constraints:
        return None

    def mask(x: Tensor) -> Tensor:
        designs = to_physical(space, x[..., : space.dim].reshape(-1, space.dim))
        ok = [space.contains(d) for d in designs]
        return torch.tensor(ok, dtype=torch.bool).view(x.shape[:-1])

    return mask


def optimize_feasible(
    acqf: AcquisitionFunction,
    bounds: Tensor,
    *,
    num_restarts: int,
    raw_samples: int,
    maxiter: int,
    fixed_features: dict[int, float] | None = None,
    feasible: Feasibility | None = None,
    fallback: Callable[[], Tensor] | None = None,
) -> tuple[Tensor, float]:
    """Multi-start L-BFGS-B argmax of a ``q = 1`` acquisition, feasible if asked.

    Args:
        acqf: The acquisition (inputs ``b x 1 x d``).
        bounds: ``2 x d`` box.
        num_restarts, raw_samples, maxiter: ``optimize_acqf`` settings.
        fixed_features: Columns held fixed (e.g. the task index).
        feasible: Mask function from :func:`feasibility`, or ``None``.
        fallback: Returns ``m x d`` feasible candidates to score when no restart is
            feasible.

    Returns:
        ``(x, value)``: the ``d`` argmax (fixed columns included) and its value.
    """
    with warnings.catch_warnings():
        # BoTorch retries failed restarts itself; one line in the log is enough.
        warnings.simplefilter("ignore", OptimizationWarning)
        # Raised when every raw sample scores the same (e.g. a flat early model);
        # BoTorch then starts from random points, which is what we want.
        warnings.simplefilter("ignore", BadInitialCandidatesWarning)
        warnings.filterwarnings(
            "ignore", message="Optimization failed", category=RuntimeWarning
        )
        cands, vals = optimize_acqf(
            acqf,
            bounds=bounds,
            q=1,
            num_restarts=num_restarts,
            raw_samples=raw_samples,
            fixed_features=fixed_features,
            options={"maxiter": maxiter},
            return_best_only=False,
        )
    assert vals is not None
    cands = cands.view(-1, bounds.shape[-1])  # num_restarts x d
    vals = vals.view(-1)
    if feasible is not None:
        ok = feasible(cands)
        if not bool(ok.any()):
            if fallback is None:
                raise RuntimeError("no feasible candidate found and no fallback given")
            logger.info("no feasible restart; scoring feasible samples instead")
            cands = fallback().to(cands)
            if fixed_features:
                for col, value in fixed_features.items():
                    cands[:, col] = value
            with torch.no_grad():
                vals = acqf(cands.unsqueeze(-2))
            ok = torch.ones(len(cands), dtype=torch.bool)
        vals = torch.where(ok, vals, torch.full_like(vals, -torch.inf))
    i = int(torch.argmax(vals))
    return cands[i].detach().clone(), float(vals[i])
