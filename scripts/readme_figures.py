"""The README's results figure, from the committed results.

    .venv/bin/python scripts/readme_figures.py

writes ``docs/table1_vs_paper.png``: Table I at the paper's five seeds, every cell's
mean against the paper's (:func:`codesign.experiments.figures.plot_table1_vs_paper`).
"""

from __future__ import annotations

from pathlib import Path

from codesign.experiments import figures

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    out = figures.plot_table1_vs_paper(
        ROOT / "results", ROOT / "docs" / "table1_vs_paper.png"
    )
    out.with_suffix(".pdf").unlink()  # the README shows the PNG only
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
