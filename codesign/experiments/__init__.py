"""Experiments: design optimisation with a frozen policy, and the paper's evaluation.

:func:`optimize_design` (also ``codesign.optimize_design``) wires an environment, its
universal policy, the evaluator and an optimiser of :mod:`codesign.bo`.

:func:`run_experiment` runs the paper's evaluation (Fig. 5, Fig. 6, Table I, Fig. 7)
from a declarative :class:`ExperimentConfig` (presets via :func:`experiment_config`)
as resumable units written into a results tree, on a local process pool or on Ray.

:mod:`~codesign.experiments.analysis` computes the figures' data, Table I, N_roll and
the paper's claims from a results tree; :mod:`~codesign.experiments.figures` draws
them (and any design as its tool); :mod:`~codesign.experiments.paper` holds the
paper's numbers they are compared with.
"""

from __future__ import annotations

from codesign.experiments import analysis, figures, paper
from codesign.experiments.analysis import (
    claim_a,
    claim_b,
    claim_c,
    coverage,
    coverage_summary,
    fig5_curves,
    fig6_curves,
    fig7_snapshots,
    n_roll_summary,
    table1,
)
from codesign.experiments.config import (
    FIG5_FRAMES,
    FIG6_SIGMAS,
    FIG7_ROWS,
    TABLE1_ROWS,
    VARIANTS,
    DesignSettings,
    ExperimentConfig,
    SweepSettings,
    TrainingSettings,
    experiment_config,
)
from codesign.experiments.design import (
    PAPER_SETTINGS,
    PaperSettings,
    PolicyDesignProblem,
    optimize_design,
)
from codesign.experiments.figures import (
    draw_design,
    plot_fig5,
    plot_fig6,
    plot_fig7,
    plot_table1,
    table1_markdown,
)
from codesign.experiments.paper import PAPER_N_ROLL, PAPER_TABLE1
from codesign.experiments.runner import (
    ExperimentError,
    ExperimentPlan,
    ExperimentReport,
    UnitResult,
    plan_experiment,
    run_experiment,
)
from codesign.experiments.units import (
    DesignUnit,
    SweepUnit,
    TrainUnit,
    Unit,
    UnitConfigError,
)

__all__ = [
    "FIG5_FRAMES",
    "FIG6_SIGMAS",
    "FIG7_ROWS",
    "PAPER_N_ROLL",
    "PAPER_SETTINGS",
    "PAPER_TABLE1",
    "TABLE1_ROWS",
    "VARIANTS",
    "DesignSettings",
    "DesignUnit",
    "ExperimentConfig",
    "ExperimentError",
    "ExperimentPlan",
    "ExperimentReport",
    "PaperSettings",
    "PolicyDesignProblem",
    "SweepSettings",
    "SweepUnit",
    "TrainUnit",
    "TrainingSettings",
    "Unit",
    "UnitConfigError",
    "UnitResult",
    "analysis",
    "claim_a",
    "claim_b",
    "claim_c",
    "coverage",
    "coverage_summary",
    "draw_design",
    "experiment_config",
    "fig5_curves",
    "fig6_curves",
    "fig7_snapshots",
    "figures",
    "n_roll_summary",
    "optimize_design",
    "paper",
    "plan_experiment",
    "plot_fig5",
    "plot_fig6",
    "plot_fig7",
    "plot_table1",
    "run_experiment",
    "table1",
    "table1_markdown",
]
