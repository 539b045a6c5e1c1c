"""Experiments: design optimisation with a frozen policy, and the paper's evaluation.

:func:`optimize_design` (also ``codesign.optimize_design``) wires an environment, its
universal policy, the evaluator and an optimiser of :mod:`codesign.bo`.
"""

from __future__ import annotations

from codesign.experiments.design import (
    PAPER_SETTINGS,
    PaperSettings,
    PolicyDesignProblem,
    optimize_design,
)

__all__ = ["PAPER_SETTINGS", "PaperSettings", "PolicyDesignProblem", "optimize_design"]
