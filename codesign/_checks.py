"""Argument checks shared by modules that must not import each other's dependencies
(the policy evaluator and the demo do not pull in BoTorch)."""

from __future__ import annotations

import numpy as np

__all__ = ["validate_seed"]


def validate_seed(seed: int) -> int:
    """``seed`` as an ``int``; a ``ValueError`` unless it is a non-negative integer."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed)
