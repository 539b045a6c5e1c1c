"""Catch's rob1-pert1 policies retrained with the fixed normaliser against the
committed ones (pre-registration 2026-12-24_normaliser_retrain.md).

Reads the training logs of ``results/normaliser/fig5`` and ``results/fig5`` and writes
``results/normaliser/comparison.json``: per seed the final success_rate_100 (the last
logged batch), its mean over the last 10 batches, and the frames to a success rate of
0.8; the primary test (Δ of the final rate, paired over seeds 0-4, two-sided t) and the
secondary; and ``results/normaliser/fig5_curves.png``, both sets of curves. Prints the
same as text.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy import stats

from codesign.experiments import analysis

ROOT = Path(__file__).resolve().parents[1] / "results"
NEW = ROOT / "normaliser"
SEEDS = range(5)


def _per_seed(root: Path) -> dict[int, dict]:
    runs = analysis.fig5_runs(root, envs=["codesign/Catch-v0"])
    runs = runs[(runs["variant"] == "rob1-pert1") & runs["seed"].isin(SEEDS)]
    out = {}
    for seed, g in runs.groupby("seed"):
        if not g["complete"].all():
            raise SystemExit(f"{root} seed {seed} is not complete")
        g = g.sort_values("frames")
        rate = g["success_rate_100"].to_numpy()
        frames = g["frames"].to_numpy()
        hit = np.nonzero(rate >= 0.8)[0]
        out[int(seed)] = {
            "final": float(rate[-1]),
            "last10": float(rate[-10:].mean()),
            "frames_to_0.8": float(frames[hit[0]]) if hit.size else None,
            "frames": frames.tolist(),
            "rate": rate.tolist(),
        }
    if sorted(out) != list(SEEDS):
        raise SystemExit(f"{root}: seeds {sorted(out)}, not 0-4")
    return out


def _t(values: list[float]) -> dict[str, float]:
    res = stats.ttest_1samp(values, 0.0)
    return {
        "n": len(values),
        "mean": float(np.mean(values)),
        "std": float(np.std(values, ddof=1)),
        "t": float(res.statistic),
        "p": float(res.pvalue),
    }


def main() -> int:
    new, old = _per_seed(NEW), _per_seed(ROOT)
    report = {
        "primary_final": _t([new[s]["final"] - old[s]["final"] for s in SEEDS]),
        "secondary_last10": _t([new[s]["last10"] - old[s]["last10"] for s in SEEDS]),
        "per_seed": {
            s: {
                k: {"new": new[s][k], "old": old[s][k]}
                for k in ("final", "last10", "frames_to_0.8")
            }
            for s in SEEDS
        },
    }
    (NEW / "comparison.json").write_text(json.dumps(report, indent=1) + "\n")
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for s in SEEDS:
        ax.plot(
            old[s]["frames"],
            old[s]["rate"],
            color="0.6",
            lw=1,
            label="committed (old statistics)" if s == 0 else None,
        )
        ax.plot(
            new[s]["frames"],
            new[s]["rate"],
            color="C0",
            lw=1,
            label="retrained (fixed statistics)" if s == 0 else None,
        )
    ax.set_xlabel("frames")
    ax.set_ylabel("success rate, last 100 episodes")
    ax.set_title("Catch, rob1-pert1, seeds 0-4")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(NEW / "fig5_curves.png", dpi=110)
    p, q = report["primary_final"], report["secondary_last10"]
    print(
        f"primary: final success_rate_100 new - old {p['mean']:+.4f} "
        f"(std {p['std']:.4f}), t {p['t']:.2f}, p {p['p']:.4f}"
    )
    print(f"secondary: last 10 batches {q['mean']:+.4f}, p {q['p']:.4f}")
    for s in SEEDS:
        print(
            f"seed {s}: final {old[s]['final']:.3f} -> {new[s]['final']:.3f}; frames "
            f"to 0.8 {old[s]['frames_to_0.8']} -> {new[s]['frames_to_0.8']}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
