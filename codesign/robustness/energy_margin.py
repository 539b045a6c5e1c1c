"""Energy-margin robustness score: the expected escape time under random disturbances.

The energy margin of a grasp or scoop (paper §IV-C.3) is the effort an object needs to
escape it. It is estimated by Monte Carlo from a state of the rollout (SPEC §2.4): from
the saved simulator state, draw a disturbance ε ~ N(0, σ_em² I), apply it to the object,
advance the simulation until the object escapes or ``t_max`` steps have passed, record
the escape time τ_ε (in steps), restore the state; repeat K times. The score is

    q_em = mean_k(τ_k) / t_max  ∈ [0, 1],

1 when no disturbance frees the object within the horizon and 0 when it is already out.

The simulator is a callback (:class:`EscapeSimulator`), so this module imports no
simulator. Two fixes over the reference (reference-notes §5, §13.4): the loop always
stops at ``t_max`` (the reference had no cap and could loop forever on a firmly caged
object), and the disturbance is Gaussian with a stated σ_em, from a given generator,
with K samples instead of one.

Disturbance model: by default one ε is drawn per sample and held constant for the
whole sample (a constant extra force, the paper's τ_ε for a disturbance ε); with
``resample=True`` a fresh ε is drawn every step (white-noise forcing, closer to the
reference's per-step random accelerations).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

__all__ = ["EnergyMargin", "EscapeSimulator", "energy_margin_score"]


@runtime_checkable
class EscapeSimulator(Protocol):
    """What the estimator needs from a simulator.

    Attributes:
        disturbance_dim: Length of one disturbance vector ε (e.g. 3 for a force in 3-D).
    """

    disturbance_dim: int

    def save_state(self) -> Any:
        """Snapshot the full simulator state; the token is for :meth:`restore_state`."""
        ...

    def restore_state(self, state: Any) -> None:
        """Return exactly to a snapshot taken by :meth:`save_state`."""
        ...

    def release_state(self, state: Any) -> None:
        """Free a snapshot that will not be restored again (may do nothing)."""
        ...

    def disturb_and_step(self, epsilon: np.ndarray) -> None:
        """Apply the disturbance ``epsilon`` (``disturbance_dim``), advance one step."""
        ...

    def escaped(self) -> bool:
        """Whether the object has escaped (is no longer held) in the current state."""
        ...


class EnergyMargin(NamedTuple):
    """Result of one Monte Carlo energy-margin estimate.

    Attributes:
        score: q_em = mean(τ) / t_max in [0, 1].
        stderr: Standard error of ``score`` (sample std with ddof=1 over √K, divided by
            t_max); ``nan`` for K = 1.
        escape_steps: ``K`` integer escape times τ_k: the number of disturbed steps
            after which the object was still held, in [0, t_max] (``t_max``: it did
            not escape within the horizon; 0: it escaped on the first step, or was
            not held to begin with).
    """

    score: float
    stderr: float
    escape_steps: np.ndarray


def energy_margin_score(
    sim: EscapeSimulator,
    rng: np.random.Generator,
    *,
    n_samples: int,
    sigma: float,
    t_max: int,
    resample: bool = False,
) -> EnergyMargin:
    """Estimate the energy-margin score q_em by Monte Carlo (see the module docstring).

    The simulator is returned to the state it had on entry, through its own
    :meth:`EscapeSimulator.restore_state`; only ``rng`` advances.

    Args:
        sim: The simulator callback.
        rng: Source of the disturbances ε (pass a generator dedicated to this purpose,
            so the caller's main random stream is not consumed).
        n_samples: K, the number of Monte Carlo samples (>= 1).
        sigma: σ_em, the standard deviation of each component of ε, in the
            simulator's disturbance units (>= 0). With 0 every sample is an
            undisturbed rollout of ``t_max`` steps.
        t_max: Horizon T_max in simulator steps (>= 1); a hard cap on every sample.
        resample: Draw a new ε every step instead of once per sample.

    Returns:
        The :class:`EnergyMargin` estimate.

    Raises:
        ValueError: If ``n_samples < 1``, ``sigma`` is negative or not finite, or
            ``t_max < 1``.
    """
    if isinstance(n_samples, bool) or int(n_samples) != n_samples or n_samples < 1:
        raise ValueError(f"n_samples (K) must be an integer >= 1, got {n_samples!r}")
    if not (math.isfinite(sigma) and sigma >= 0.0):
        raise ValueError(f"sigma (σ_em) must be a finite number >= 0, got {sigma!r}")
    if isinstance(t_max, bool) or int(t_max) != t_max or t_max < 1:
        raise ValueError(f"t_max must be an integer >= 1, got {t_max!r}")
    n_samples, t_max = int(n_samples), int(t_max)
    dim = int(sim.disturbance_dim)

    taus = np.zeros(n_samples, dtype=np.int64)
    start = sim.save_state()
    try:
        for k in range(n_samples):
            if k > 0:
                sim.restore_state(start)
            eps = sigma * rng.standard_normal(dim)
            tau = 0  # disturbed steps after which the object was still held
            if not sim.escaped():
                tau = t_max
                for t in range(t_max):
                    sim.disturb_and_step(eps)
                    if sim.escaped():
                        tau = t
                        break
                    if resample:
                        eps = sigma * rng.standard_normal(dim)
            taus[k] = tau
    finally:
        # Also on an error: the caller's simulation must never be left disturbed.
        sim.restore_state(start)
        sim.release_state(start)

    scaled = taus / t_max
    score = float(scaled.mean())
    stderr = (
        float(scaled.std(ddof=1) / math.sqrt(n_samples)) if n_samples > 1 else math.nan
    )
    return EnergyMargin(score=score, stderr=stderr, escape_steps=taus)
