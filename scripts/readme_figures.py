"""The README's results figure, from the committed results.

    .venv/bin/python scripts/readme_figures.py

writes ``docs/table1_vs_paper.png``: Table I at the paper's five seeds, every cell's
mean against the paper's (:func:`codesign.experiments.figures.plot_table1_vs_paper`).
The MTBO cells of Catch, VPush and Panda UPush come from the runs with the surrogate
MTBO uses now (``results/task_model``; pre-registrations 2026-12-24_mtbo_task_model*);
every other cell from ``results``.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from codesign.experiments import analysis, figures

ROOT = Path(__file__).resolve().parents[1]
#: Rows and envs whose cells come from the fixed surrogate's runs.
NEW_SURROGATE = (
    ("mtbo_wlt1_b0", "mtbo_wlt1_b1", "mtbo_w1_b1"),
    ("codesign/Catch-v0", "codesign/VPush-v0", "codesign/PandaUPush-v0"),
)


def table() -> pd.DataFrame:
    """Table I at five seeds, the finite-H envs' MTBO cells from results/task_model."""
    rows, envs = NEW_SURROGATE
    old = analysis.table1(ROOT / "results")
    new = analysis.table1(
        ROOT / "results" / "task_model", envs=envs, rows=list(rows), seeds=range(5)
    )
    keep = ~(
        old["row"].isin(rows) & old["env"].isin([analysis.env_short(e) for e in envs])
    )
    out = pd.concat([old[keep], new], ignore_index=True)
    if len(out) != len(old):
        raise SystemExit(f"expected {len(old)} cells, got {len(out)}")
    return out


def main() -> None:
    out = figures.plot_table1_vs_paper(table(), ROOT / "docs" / "table1_vs_paper.png")
    out.with_suffix(".pdf").unlink()  # the README shows the PNG only
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
