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

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from codesign.experiments import analysis, figures, paper
    from codesign.experiments.analysis import (
        claim_a,
        claim_a_factorial,
        claim_a_stress,
        claim_b,
        claim_c,
        coverage,
        coverage_summary,
        fig5_curves,
        fig6_curves,
        fig7_snapshots,
        landscape,
        landscape_cross,
        landscape_effects,
        landscape_means,
        landscape_peaks,
        landscape_seeds,
        landscape_trend,
        n_roll_summary,
        stress_cells,
        stress_seeds,
        strong_vs_training,
        table1,
        window_frame,
        window_seeds,
    )
    from codesign.experiments.config import (
        FACTORIAL_ROWS,
        FIG5_FRAMES,
        FIG6_SIGMAS,
        FIG7_ROWS,
        LANDSCAPE_GRID,
        STRESS_SIGMAS,
        STRONG_FACTORIAL_ROWS,
        STRONG_ROWS,
        STRONG_SIGMAS,
        TABLE1_ROWS,
        VARIANTS,
        DesignSettings,
        ExperimentConfig,
        LandscapeSettings,
        SweepSettings,
        Table1Row,
        TrainingSettings,
        experiment_config,
        factorial_rows,
    )
    from codesign.experiments.design import (
        PAPER_SETTINGS,
        PaperSettings,
        PolicyDesignProblem,
        optimize_design,
        record_final_design,
    )
    from codesign.experiments.figures import (
        draw_design,
        plot_factorial,
        plot_fig5,
        plot_fig6,
        plot_fig7,
        plot_landscape,
        plot_landscape_cross,
        plot_stress,
        plot_table1,
        table1_markdown,
    )
    from codesign.experiments.paper import PAPER_N_ROLL, PAPER_TABLE1
    from codesign.experiments.plots import plot_optimization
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
        LandscapeUnit,
        RetestUnit,
        StressUnit,
        SweepUnit,
        TrainUnit,
        Unit,
        UnitConfigError,
        WindowRetestUnit,
        box_label,
        landscape_box,
    )

# Public name -> submodule. Imported on first use: the submodules pull in torch,
# TorchRL, BoTorch and pandas (6-10 s on a busy 2-core box), which every spawned
# experiment worker and CLI call would otherwise pay for names it never uses.
_LAZY: dict[str, str] = {
    "DesignSettings": "codesign.experiments.config",
    "DesignUnit": "codesign.experiments.units",
    "ExperimentConfig": "codesign.experiments.config",
    "ExperimentError": "codesign.experiments.runner",
    "ExperimentPlan": "codesign.experiments.runner",
    "ExperimentReport": "codesign.experiments.runner",
    "FIG5_FRAMES": "codesign.experiments.config",
    "FIG6_SIGMAS": "codesign.experiments.config",
    "FIG7_ROWS": "codesign.experiments.config",
    "LANDSCAPE_GRID": "codesign.experiments.config",
    "LandscapeSettings": "codesign.experiments.config",
    "LandscapeUnit": "codesign.experiments.units",
    "PAPER_N_ROLL": "codesign.experiments.paper",
    "PAPER_SETTINGS": "codesign.experiments.design",
    "PAPER_TABLE1": "codesign.experiments.paper",
    "PaperSettings": "codesign.experiments.design",
    "PolicyDesignProblem": "codesign.experiments.design",
    "RetestUnit": "codesign.experiments.units",
    "WindowRetestUnit": "codesign.experiments.units",
    "STRESS_SIGMAS": "codesign.experiments.config",
    "STRONG_FACTORIAL_ROWS": "codesign.experiments.config",
    "STRONG_ROWS": "codesign.experiments.config",
    "STRONG_SIGMAS": "codesign.experiments.config",
    "StressUnit": "codesign.experiments.units",
    "SweepSettings": "codesign.experiments.config",
    "SweepUnit": "codesign.experiments.units",
    "TABLE1_ROWS": "codesign.experiments.config",
    "FACTORIAL_ROWS": "codesign.experiments.config",
    "Table1Row": "codesign.experiments.config",
    "TrainUnit": "codesign.experiments.units",
    "TrainingSettings": "codesign.experiments.config",
    "Unit": "codesign.experiments.units",
    "UnitConfigError": "codesign.experiments.units",
    "UnitResult": "codesign.experiments.runner",
    "VARIANTS": "codesign.experiments.config",
    "analysis": "codesign.experiments.analysis",
    "claim_a": "codesign.experiments.analysis",
    "claim_a_factorial": "codesign.experiments.analysis",
    "claim_b": "codesign.experiments.analysis",
    "claim_a_stress": "codesign.experiments.analysis",
    "box_label": "codesign.experiments.units",
    "claim_c": "codesign.experiments.analysis",
    "coverage": "codesign.experiments.analysis",
    "coverage_summary": "codesign.experiments.analysis",
    "draw_design": "codesign.experiments.figures",
    "experiment_config": "codesign.experiments.config",
    "factorial_rows": "codesign.experiments.config",
    "fig5_curves": "codesign.experiments.analysis",
    "fig6_curves": "codesign.experiments.analysis",
    "fig7_snapshots": "codesign.experiments.analysis",
    "figures": "codesign.experiments.figures",
    "landscape": "codesign.experiments.analysis",
    "landscape_box": "codesign.experiments.units",
    "landscape_cross": "codesign.experiments.analysis",
    "landscape_effects": "codesign.experiments.analysis",
    "landscape_means": "codesign.experiments.analysis",
    "landscape_peaks": "codesign.experiments.analysis",
    "landscape_seeds": "codesign.experiments.analysis",
    "landscape_trend": "codesign.experiments.analysis",
    "n_roll_summary": "codesign.experiments.analysis",
    "optimize_design": "codesign.experiments.design",
    "paper": "codesign.experiments.paper",
    "plan_experiment": "codesign.experiments.runner",
    "plot_factorial": "codesign.experiments.figures",
    "plot_fig5": "codesign.experiments.figures",
    "plot_fig6": "codesign.experiments.figures",
    "plot_fig7": "codesign.experiments.figures",
    "plot_landscape": "codesign.experiments.figures",
    "plot_landscape_cross": "codesign.experiments.figures",
    "plot_optimization": "codesign.experiments.plots",
    "record_final_design": "codesign.experiments.design",
    "plot_stress": "codesign.experiments.figures",
    "plot_table1": "codesign.experiments.figures",
    "run_experiment": "codesign.experiments.runner",
    "stress_cells": "codesign.experiments.analysis",
    "stress_seeds": "codesign.experiments.analysis",
    "strong_vs_training": "codesign.experiments.analysis",
    "table1": "codesign.experiments.analysis",
    "table1_markdown": "codesign.experiments.figures",
    "window_frame": "codesign.experiments.analysis",
    "window_seeds": "codesign.experiments.analysis",
}


def __getattr__(name: str) -> Any:
    target = _LAZY.get(name)
    if target is None:
        raise AttributeError(f"module 'codesign.experiments' has no attribute {name!r}")
    module = importlib.import_module(target)
    value = module if target.endswith("." + name) else getattr(module, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


__all__ = [
    "FACTORIAL_ROWS",
    "FIG5_FRAMES",
    "FIG6_SIGMAS",
    "FIG7_ROWS",
    "LANDSCAPE_GRID",
    "PAPER_N_ROLL",
    "PAPER_SETTINGS",
    "PAPER_TABLE1",
    "STRESS_SIGMAS",
    "STRONG_FACTORIAL_ROWS",
    "STRONG_ROWS",
    "STRONG_SIGMAS",
    "TABLE1_ROWS",
    "VARIANTS",
    "DesignSettings",
    "DesignUnit",
    "ExperimentConfig",
    "ExperimentError",
    "ExperimentPlan",
    "ExperimentReport",
    "LandscapeSettings",
    "LandscapeUnit",
    "PaperSettings",
    "PolicyDesignProblem",
    "RetestUnit",
    "StressUnit",
    "SweepSettings",
    "SweepUnit",
    "Table1Row",
    "TrainUnit",
    "TrainingSettings",
    "Unit",
    "UnitConfigError",
    "UnitResult",
    "WindowRetestUnit",
    "analysis",
    "box_label",
    "claim_a",
    "claim_a_factorial",
    "claim_a_stress",
    "claim_b",
    "claim_c",
    "coverage",
    "coverage_summary",
    "draw_design",
    "experiment_config",
    "factorial_rows",
    "fig5_curves",
    "fig6_curves",
    "fig7_snapshots",
    "figures",
    "landscape",
    "landscape_box",
    "landscape_cross",
    "landscape_effects",
    "landscape_means",
    "landscape_peaks",
    "landscape_seeds",
    "landscape_trend",
    "n_roll_summary",
    "optimize_design",
    "paper",
    "plan_experiment",
    "plot_factorial",
    "plot_fig5",
    "plot_fig6",
    "plot_fig7",
    "plot_landscape",
    "plot_landscape_cross",
    "plot_optimization",
    "plot_stress",
    "plot_table1",
    "record_final_design",
    "run_experiment",
    "stress_cells",
    "stress_seeds",
    "strong_vs_training",
    "table1",
    "table1_markdown",
    "window_frame",
    "window_seeds",
]
