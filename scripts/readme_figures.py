"""The README's results figure, from the committed results.

    .venv/bin/python scripts/readme_figures.py [--committed | --curves]

writes ``docs/table1_vs_paper.png``: Table I at the paper's five seeds, every cell's
mean against the paper's (:func:`codesign.experiments.figures.plot_table1_vs_paper`).
``--curves`` writes Fig. 5 and Fig. 6 instead: ``docs/fig5_fixed_trainer.png`` and
``docs/fig6_fixed_trainer.png`` from ``results/normaliser`` (the four variants of every
env at seeds 0-4 on the fixed trainer, the figures of record once complete, as
pre-registered in 2026-12-25_fixed_trainer_claim_b_sigma0_scoop.md), and beside them
``docs/fig5_committed.png`` and ``docs/fig6_committed.png`` from ``results``; it
refuses while any fixed-trainer cell of the two kinds lacks one of the five seeds.

By default the Table I of record: every cell from ``results/normaliser``, the runs on
policies all made by the fixed trainer (pre-registration
2026-12-24_fixed_trainer_table1.md); the script refuses while any of its 56 cells
lacks one of the five seeds. ``--committed`` draws the table it replaced: the
committed runs of ``results``, with the MTBO cells of Catch, VPush and Panda UPush
from the runs with the surrogate MTBO uses now (``results/task_model``;
pre-registrations 2026-12-24_mtbo_task_model*).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from codesign.experiments import analysis, figures, paper

ROOT = Path(__file__).resolve().parents[1]
SEEDS = range(5)
#: Rows and envs whose cells come from the fixed surrogate's runs (``--committed``).
NEW_SURROGATE = (
    ("mtbo_wlt1_b0", "mtbo_wlt1_b1", "mtbo_w1_b1"),
    ("codesign/Catch-v0", "codesign/VPush-v0", "codesign/PandaUPush-v0"),
)


def record_table() -> pd.DataFrame:
    """Table I of record: the seven rows of the four envs on the fixed trainer."""
    out = analysis.table1(
        ROOT / "results" / "normaliser", envs=paper.PAPER_ENV_IDS, seeds=SEEDS
    )
    out = out[out["row"].isin([r.name for r in paper.PAPER_ROWS])]
    short = out[out["n_seeds"] < len(SEEDS)]
    if len(out) != 28 or len(short):
        cells = [f"{e} {r}" for e, r in zip(short["env"], short["row"], strict=True)]
        raise SystemExit(
            f"Table I of record is not complete: {len(out)} of 28 cells; short of "
            f"{len(SEEDS)} seeds: {', '.join(cells)}"
        )
    return out.reset_index(drop=True)


def committed_table() -> pd.DataFrame:
    """Table I at five seeds on the committed runs, the finite-H envs' MTBO cells from
    results/task_model."""
    rows, envs = NEW_SURROGATE
    old = analysis.table1(ROOT / "results")
    new = analysis.table1(
        ROOT / "results" / "task_model", envs=envs, rows=list(rows), seeds=SEEDS
    )
    keep = ~(
        old["row"].isin(rows) & old["env"].isin([analysis.env_short(e) for e in envs])
    )
    out = pd.concat([old[keep], new], ignore_index=True)
    if len(out) != len(old):
        raise SystemExit(f"expected {len(old)} cells, got {len(out)}")
    return out


def curves_of_record() -> None:
    """Fig. 5 and Fig. 6 on the fixed trainer, and the committed ones beside them."""
    nrm = ROOT / "results" / "normaliser"
    cov = analysis.coverage_summary(
        analysis.coverage(nrm, envs=paper.PAPER_ENV_IDS, seeds=SEEDS)
    )
    cov = cov[cov["kind"].isin(["fig5", "fig6"])]
    short = cov[cov["complete"] < len(SEEDS)]
    if len(cov) != 2 * 16 or len(short):
        cells = [
            f"{k} {e} {c}"
            for k, e, c in zip(short["kind"], short["env"], short["cell"], strict=True)
        ]
        raise SystemExit(
            f"the fixed-trainer Fig. 5 and Fig. 6 are not complete: {len(cov)} of 32 "
            f"cells; short of {len(SEEDS)} seeds: {', '.join(cells)}"
        )
    envs = list(paper.PAPER_ENV_IDS)
    drawn = [
        figures.plot_fig5(
            analysis.fig5_curves(nrm, envs=envs, seeds=SEEDS, complete_only=True),
            ROOT / "docs" / "fig5_fixed_trainer.png",
        ),
        figures.plot_fig6(
            analysis.fig6_curves(nrm, envs=envs, seeds=SEEDS),
            ROOT / "docs" / "fig6_fixed_trainer.png",
        ),
        figures.plot_fig5(ROOT / "results", ROOT / "docs" / "fig5_committed.png"),
        figures.plot_fig6(ROOT / "results", ROOT / "docs" / "fig6_committed.png"),
    ]
    for out in drawn:
        out.with_suffix(".pdf").unlink()  # the README shows the PNGs only
        print(f"wrote {out}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    which = parser.add_mutually_exclusive_group()
    which.add_argument(
        "--committed",
        action="store_true",
        help="the committed runs' Table I, not the one of record",
    )
    which.add_argument(
        "--curves",
        action="store_true",
        help="Fig. 5 and Fig. 6 on the fixed trainer and on the committed policies",
    )
    args = parser.parse_args()
    if args.curves:
        curves_of_record()
        return
    table = committed_table() if args.committed else record_table()
    out = figures.plot_table1_vs_paper(table, ROOT / "docs" / "table1_vs_paper.png")
    out.with_suffix(".pdf").unlink()  # the README shows the PNG only
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
