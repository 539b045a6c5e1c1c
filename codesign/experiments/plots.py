"""Figures of design-optimisation runs (matplotlib, headless).

The figures are bare ``Figure`` objects, never pyplot's: drawing one switches no
backend, so a notebook's inline backend stays as it is, and leaves no figure open.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import overload

import numpy as np
from matplotlib.figure import Figure

from codesign.bo import OptimizationResult
from codesign.experiments.figures import _save, _subplots

__all__ = ["plot_optimization"]


@overload
def plot_optimization(
    results: OptimizationResult | Sequence[OptimizationResult],
    path: None = None,
    *,
    labels: Sequence[str] | None = None,
) -> Figure: ...


@overload
def plot_optimization(
    results: OptimizationResult | Sequence[OptimizationResult],
    path: str | Path,
    *,
    labels: Sequence[str] | None = None,
) -> Path: ...


def plot_optimization(
    results: OptimizationResult | Sequence[OptimizationResult],
    path: str | Path | None = None,
    *,
    labels: Sequence[str] | None = None,
) -> Path | Figure:
    """ρ_β(d_i*) and the test success of d_i* against rollouts, one line per run.

    With ``path``, writes it (PNG) and the same figure as PDF beside it, and returns
    the PNG's path; without, returns the ``Figure`` (a notebook shows it).

    Raises:
        ValueError: With no run, or ``labels`` of another length.
    """
    runs = [results] if isinstance(results, OptimizationResult) else list(results)
    if not runs:
        raise ValueError("no run to plot")
    labels = list(labels) if labels is not None else [r.method for r in runs]
    fig, grid = _subplots(1, 2, (9, 3.4))
    axes = grid[0]
    axes[1].sharex(axes[0])
    for res, label in zip(runs, labels, strict=True):
        x = res.rollouts_total
        axes[0].plot(x, res.best_values, marker=".", label=label)
        axes[1].plot(x, res.test_successes, marker=".", label=label)
    env = runs[0].problem.get("env_id", runs[0].problem.get("name", ""))
    axes[0].set_ylabel(f"ρ_β(d_i*)  (β = {runs[0].beta:g})")
    axes[1].set_ylabel("test success of d_i*")
    axes[1].set_ylim(-0.02, 1.02)
    for ax in axes:
        ax.set_xlabel("rollouts charged")
        ax.grid(alpha=0.3)
    axes[1].legend(loc="lower right", fontsize=8)
    fig.suptitle(f"{env}: d* = {_design_text(runs[0])}", fontsize=9)
    fig.tight_layout()
    return fig if path is None else _save(fig, path)


def _design_text(result: OptimizationResult) -> str:
    """d* with the design space's names and units where the result records them:
    ``"alpha3 1.57 rad"``; a bare vector otherwise."""
    if not result.iterations:
        return "(no iteration yet)"
    final = result.final_design
    params = result.problem.get("design_space", {}).get("parameters", [])
    if len(params) != len(final):
        return np.array2string(final, precision=3)
    return ", ".join(
        f"{p['name']} {v:.3g}{' ' + p['unit'] if p.get('unit') else ''}"
        for p, v in zip(params, final, strict=True)
    )
