"""Figures of design-optimisation runs (matplotlib, headless)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from codesign.bo import OptimizationResult

__all__ = ["plot_optimization"]


def plot_optimization(
    results: OptimizationResult | Sequence[OptimizationResult],
    path: str | Path,
    *,
    labels: Sequence[str] | None = None,
) -> Path:
    """ρ_β(d_i*) and the test success of d_i* against rollouts, one line per run.

    Writes ``path`` (PNG) and the same figure as PDF beside it.
    """
    runs = [results] if isinstance(results, OptimizationResult) else list(results)
    labels = list(labels) if labels is not None else [r.method for r in runs]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4), sharex=True)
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
    final = runs[0].final_design if runs[0].iterations else np.array([])
    fig.suptitle(f"{env}: d* = {np.array2string(final, precision=3)}", fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    fig.savefig(path.with_suffix(".pdf"))
    plt.close(fig)
    return path
