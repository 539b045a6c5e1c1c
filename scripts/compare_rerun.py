"""Compare Catch's Table I recomputed on this machine with the committed one.

Reads the committed units (``results/``) and the rerun (``results/rerun_vm/``, made by
``scripts/rerun_catch_table1.sh``), matches them by row and seed, and writes
``results/rerun_vm/comparison.json``: per unit Q_s5 and Q_e5 on both machines and
the length of the identical start of the two histories; the pre-registered test
(``results/more_seeds/preregistrations/2026-12-24_catch_table1_rerun.md``); and the
cell means of both beside the paper's. Prints the same as text.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from scipy import stats

from codesign.bo import OptimizationResult
from codesign.experiments import analysis
from codesign.experiments.paper import PAPER_ROWS, PAPER_TABLE1

ROOT = Path(__file__).resolve().parents[1] / "results"
RERUN = ROOT / "rerun_vm"
ROWS = [r.name for r in PAPER_ROWS]
SEEDS = range(5)
GP_ROWS = [r for r in ROWS if not r.startswith("ga_")]
PRIMARY_SEEDS = [1, 2, 3, 4]  # seed 0's rerun was read before the pre-registration


def identical_start(a: list, b: list) -> int:
    """How many iterations at the start of two histories (``comparable()``) are
    identical."""
    n = 0
    for x, y in zip(a, b, strict=False):
        if x != y:
            break
        n += 1
    return n


def _shared_start(row: str, seed: int) -> int:
    """Iterations at the start of the two histories that are identical."""
    key = f"table1/Catch/{row}/seed{seed}.json"
    return identical_start(
        OptimizationResult.load(ROOT / key).comparable(),
        OptimizationResult.load(RERUN / key).comparable(),
    )


def main() -> int:
    per_seed = {}
    for name, root in (("committed", ROOT), ("rerun", RERUN)):
        df = analysis.table1_seeds(root, envs=["Catch"])
        df = df[df["row"].isin(ROWS) & df["seed"].isin(SEEDS) & df["complete"]]
        per_seed[name] = df.set_index(["row", "seed"])[["q_s5", "q_e5"]]
    both = per_seed["committed"].join(per_seed["rerun"], rsuffix="_rerun", how="inner")
    if len(both) < len(ROWS) * len(SEEDS):
        print(f"only {len(both)} of {len(ROWS) * len(SEEDS)} units are complete")
        return 1
    units = []
    for (row, seed), r in both.sort_index().iterrows():
        units.append(
            {
                "row": row,
                "seed": int(seed),
                "q_s5": float(r["q_s5"]),
                "q_s5_rerun": float(r["q_s5_rerun"]),
                "q_e5": float(r["q_e5"]),
                "q_e5_rerun": float(r["q_e5_rerun"]),
                "identical_iterations": _shared_start(row, int(seed)),
            }
        )

    def deltas(metric: str, rows: list[str], seeds: range | list[int]) -> np.ndarray:
        return np.array(
            [
                u[f"{metric}_rerun"] - u[metric]
                for u in units
                if u["row"] in rows and u["seed"] in seeds
            ]
        )

    primary = deltas("q_e5", GP_ROWS, PRIMARY_SEEDS)
    t = stats.ttest_1samp(primary, 0.0)
    tests = {
        "primary_q_e5_gp_rows_seeds_1_4": {
            "n": len(primary),
            "mean": float(primary.mean()),
            "mean_abs": float(np.abs(primary).mean()),
            "sd": float(primary.std(ddof=1)),
            "t": float(t.statistic),
            "p_two_sided": float(t.pvalue),
            "found": bool(t.pvalue < 0.05),
        }
    }
    for metric in ("q_s5", "q_e5"):
        for label, rows in (
            ("gp_rows", GP_ROWS),
            ("ga_rows", ["ga_wlt1_b1", "ga_w1_b1"]),
        ):
            d = deltas(metric, rows, list(SEEDS))
            tests[f"{metric}_{label}_seeds_0_4"] = {
                "n": len(d),
                "mean": float(d.mean()),
                "mean_abs": float(np.abs(d).mean()),
                "max_abs": float(np.abs(d).max()),
                "changed": int((d != 0).sum()),
            }
    cells = []
    for row in ROWS:
        paper = PAPER_TABLE1[row]["Catch"]
        cell = {"row": row, "paper_q_s5": paper.q_s5[0], "paper_q_e5": paper.q_e5[0]}
        for metric in ("q_s5", "q_e5"):
            for name, suffix in (("committed", ""), ("rerun", "_rerun")):
                values = [u[metric + suffix] for u in units if u["row"] == row]
                cell[f"{metric}_{name}"] = float(np.mean(values))
        cells.append(cell)
    out = {"units": units, "tests": tests, "cells": cells}
    (RERUN / "comparison.json").write_text(json.dumps(out, indent=2) + "\n")

    print("row            seed  Q_s5 committed -> rerun  Q_e5 committed -> rerun  same")
    for u in units:
        print(
            f"{u['row']:14s} {u['seed']:4d}  {u['q_s5']:.3f} -> {u['q_s5_rerun']:.3f}"
            f"            {u['q_e5']:.3f} -> {u['q_e5_rerun']:.3f}"
            f"            {u['identical_iterations']:2d}"
        )
    print(json.dumps(tests, indent=2))
    print("row            Q_s5 paper committed rerun   Q_e5 paper committed rerun")
    for c in cells:
        print(
            f"{c['row']:14s}  {c['paper_q_s5']:.2f}  {c['q_s5_committed']:.3f}"
            f"  {c['q_s5_rerun']:.3f}      {c['paper_q_e5']:.2f}"
            f"  {c['q_e5_committed']:.3f}  {c['q_e5_rerun']:.3f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
