"""The README's results figure, from the committed results.

    .venv/bin/python scripts/readme_figures.py [--committed]

writes ``docs/table1_vs_paper.png``: Table I at the paper's five seeds, every cell's
mean against the paper's (:func:`codesign.experiments.figures.plot_table1_vs_paper`).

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--committed",
        action="store_true",
        help="the committed runs' Table I, not the one of record",
    )
    args = parser.parse_args()
    table = committed_table() if args.committed else record_table()
    out = figures.plot_table1_vs_paper(table, ROOT / "docs" / "table1_vs_paper.png")
    out.with_suffix(".pdf").unlink()  # the README shows the PNG only
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
