"""Catch's rob1-pert1 policies retrained with the fixed normaliser against the
committed ones (pre-registration 2026-12-24_normaliser_retrain.md).

Reads the training logs of ``results/normaliser/fig5`` and ``results/fig5`` and writes
``results/normaliser/comparison.json``: per seed the final success_rate_100 (the last
logged batch), its mean over the last 10 batches, and the frames to a success rate of
0.8; the primary test (Δ of the final rate, paired over seeds 0-4, two-sided t) and the
secondary; and ``results/normaliser/fig5_curves.png``, both sets of curves. Prints the
same as text.

``--table1``: Catch's w < 1 rows on the retrained policies against the committed ones
(2026-12-24_normaliser_table1.md), ``comparison_table1.json``.

``--fixed-trainer ENV``: the env's seven rows on policies all trained with the fixed
normaliser (2026-12-24_fixed_trainer_table1.md): both policies' training against the
committed ones, the w = 1 rows' Q_e5 against the committed runs, claim (a) and the
cells against the paper, ``comparison_fixed_trainer_ENV.json``; with ``--ten-seeds``
the same at seeds 0-9 (2026-12-24_fixed_trainer_catch_ten_seeds.md),
``comparison_fixed_trainer_ENV_seeds0-9.json`` (VPush's:
2026-12-24_fixed_trainer_vpush_ten_seeds.md; Panda UPush's:
2026-12-24_fixed_trainer_pandaupush_ten_seeds.md). Each also lists the new cells
below the paper's with a one-sided Welch test against the paper's mean and std.

``--claim-a-task-model``: claim (a) for MTBO with the fixed surrogate
(``results/task_model``, same pre-registration), ``comparison_claim_a.json`` there.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from codesign.experiments import analysis

ROOT = Path(__file__).resolve().parents[1] / "results"
NEW = ROOT / "normaliser"
SEEDS = range(5)
# The seeds of MTBO's runs with the fixed surrogate (results/task_model), per env;
# Scoop has none (its task is an interval, whose surrogate did not change).
TASK_MODEL_SEEDS = {"Catch": range(10), "VPush": range(10), "PandaUPush": SEEDS}


def _per_seed(
    root: Path,
    env_id: str = "codesign/Catch-v0",
    variant: str = "rob1-pert1",
    seeds=SEEDS,
) -> dict[int, dict]:
    runs = analysis.fig5_runs(root, envs=[env_id])
    runs = runs[(runs["variant"] == variant) & runs["seed"].isin(list(seeds))]
    out = {}
    for seed, g in runs.groupby("seed"):
        if not g["complete"].all():
            raise SystemExit(f"{root} {env_id} {variant} seed {seed} is not complete")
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
    if sorted(out) != list(seeds):
        raise SystemExit(f"{root} {env_id} {variant}: seeds {sorted(out)}")
    return out


def main() -> int:
    new, old = _per_seed(NEW), _per_seed(ROOT)
    report = {
        "primary_final": analysis.seed_test(
            [new[s]["final"] - old[s]["final"] for s in SEEDS]
        ),
        "secondary_last10": analysis.seed_test(
            [new[s]["last10"] - old[s]["last10"] for s in SEEDS]
        ),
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
    for runs, colour, label in (
        (old, "0.6", "committed (old statistics)"),
        (new, "C0", "retrained (fixed statistics)"),
    ):
        for s in SEEDS:
            ax.plot(
                runs[s]["frames"],
                runs[s]["rate"],
                color=colour,
                lw=1,
                label=label if s == 0 else None,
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


def _cells(env: str, rows, old: dict, new: dict, seeds=SEEDS) -> list[dict]:
    """Per row and metric the paper's mean and the old and new runs' over seeds."""
    from codesign.experiments.paper import PAPER_TABLE1

    cells = []
    for row in rows:
        paper = PAPER_TABLE1[row][env]
        for m, (p_mean, _) in (("q_s5", paper.q_s5), ("q_e5", paper.q_e5)):
            cells.append(
                {
                    "row": row,
                    "metric": m,
                    "paper": p_mean,
                    "old": float(np.mean([old[row][s][m] for s in seeds])),
                    "new": float(np.mean([new[row][s][m] for s in seeds])),
                }
            )
    return cells


def _row_q(per, where: str, row: str, seeds) -> dict[int, dict[str, float]]:
    """Per seed, Q_s5 and Q_e5 of a row's complete runs in a table1_seeds frame; exits
    unless every seed asked for is there."""
    per = per[(per["row"] == row) & per["seed"].isin(list(seeds)) & per["complete"]]
    if sorted(per["seed"]) != sorted(seeds):
        raise SystemExit(f"{where} {row}: seeds {sorted(per['seed'])}")
    return {int(r.seed): {"q_s5": r.q_s5, "q_e5": r.q_e5} for r in per.itertuples()}


def _print_cells(report: dict) -> None:
    """The report's cells beside the paper's, and how many are at or above it."""
    cells = report["cells"]
    for c in cells:
        print(
            f"{c['row']:13s} {c['metric']}: paper {c['paper']:.2f} old {c['old']:.3f} "
            f"new {c['new']:.3f}"
        )
    print(f"at or above the paper: {report['at_or_above_paper']} of {len(cells)}")


def _at_or_above(cells: list[dict]) -> dict[str, int]:
    """How many cell means of each side are at or above the paper's (an exact tie
    counts: 1e-9 below is float rounding)."""
    return {
        side: sum(c[side] >= c["paper"] - 1e-9 for c in cells)
        for side in ("old", "new")
    }


W_LT1 = ("mtbo_wlt1_b0", "mtbo_wlt1_b1", "bo_wlt1_b1", "ga_wlt1_b1")
#: The runs the new ones are compared with: the package's MTBO (fixed surrogate) and
#: BO and GA on this VM's kernels, all on the committed policies.
OLD_TREE = {
    "mtbo_wlt1_b0": ROOT / "task_model",
    "mtbo_wlt1_b1": ROOT / "task_model",
    "bo_wlt1_b1": ROOT / "rerun_vm",
    "ga_wlt1_b1": ROOT / "rerun_vm",
}


def table1() -> int:
    """Catch's w < 1 rows on the retrained policies (pre-registered, 2026-12-24)."""

    def q(root: Path, row: str) -> dict[int, dict[str, float]]:
        per = analysis.table1_seeds(root, envs=["codesign/Catch-v0"])
        return _row_q(per, f"{root} Catch", row, SEEDS)

    new = {row: q(NEW, row) for row in W_LT1}
    old = {row: q(OLD_TREE[row], row) for row in W_LT1}
    delta = {
        m: [float(np.mean([new[r][s][m] - old[r][s][m] for r in W_LT1])) for s in SEEDS]
        for m in ("q_e5", "q_s5")
    }
    cells = _cells("Catch", W_LT1, old, new)
    report = {
        "primary_q_e5": analysis.seed_test(delta["q_e5"]),
        "secondary_q_s5": analysis.seed_test(delta["q_s5"]),
        "cells": cells,
        "at_or_above_paper": _at_or_above(cells),
    }
    (NEW / "comparison_table1.json").write_text(json.dumps(report, indent=1) + "\n")
    p, q5 = report["primary_q_e5"], report["secondary_q_s5"]
    print(f"primary: Q_e5 new - old, 4 w < 1 rows: {p['mean']:+.4f}, p {p['p']:.4f}")
    print(f"secondary: Q_s5 {q5['mean']:+.4f}, p {q5['p']:.4f}")
    _print_cells(report)
    return 0


ROWS = (*W_LT1, "mtbo_w1_b1", "bo_w1_b1", "ga_w1_b1")
W1 = ROWS[len(W_LT1) :]


def _baseline_tree(env: str, row: str, seed: int = 0) -> Path:
    """Where the row's run on the committed policies is, made by the package as it is
    otherwise: MTBO with the fixed surrogate, Catch's BO and GA on this VM's kernels
    (seeds 5-9: results/more_seeds, made on earlier VMs). An MTBO seed with no run of
    the fixed surrogate (Panda UPush's 5-9) is the old surrogate's
    (2026-12-24_fixed_trainer_pandaupush_ten_seeds.md)."""
    if row.startswith("mtbo") and seed in TASK_MODEL_SEEDS.get(env, ()):
        return ROOT / "task_model"
    if seed >= 5:
        return ROOT / "more_seeds"
    if env == "Catch":
        return ROOT / "rerun_vm"
    return ROOT


def fixed_trainer(env: str, seeds=SEEDS) -> int:
    """One env's Table I on policies all trained with the fixed normaliser
    (pre-registration 2026-12-24_fixed_trainer_table1.md; Catch at seeds 0-9:
    2026-12-24_fixed_trainer_catch_ten_seeds.md)."""
    from codesign.envs import own_env_id

    env_id = own_env_id(env)
    seeds = list(seeds)
    per_new = analysis.table1_seeds(NEW, envs=[env_id])
    per_new = per_new[per_new["seed"].isin(seeds)]

    def q(per, root: Path, row: str, want) -> dict[int, dict[str, float]]:
        return _row_q(per, f"{root} {env}", row, want)

    new = {row: q(per_new, NEW, row, seeds) for row in ROWS}
    old: dict[str, dict] = {row: {} for row in ROWS}
    for row in ROWS:
        trees: dict[Path, list[int]] = {}
        for s in seeds:
            trees.setdefault(_baseline_tree(env, row, s), []).append(s)
        for tree, want in trees.items():
            per = analysis.table1_seeds(tree, envs=[env_id])
            old[row].update(q(per, tree, row, want))
    trained = {}
    for variant in ("rob1-pert1", "rob0-pert1"):
        a = _per_seed(NEW, env_id, variant, seeds)
        b = _per_seed(ROOT, env_id, variant, [s for s in seeds if s < 5])
        if any(s >= 5 for s in seeds):
            late = [s for s in seeds if s >= 5]
            b.update(_per_seed(ROOT / "more_seeds", env_id, variant, late))
        trained[variant] = {
            "final": analysis.seed_test([a[s]["final"] - b[s]["final"] for s in seeds]),
            "last10": analysis.seed_test(
                [a[s]["last10"] - b[s]["last10"] for s in seeds]
            ),
            "new_final": [a[s]["final"] for s in seeds],
            "old_final": [b[s]["final"] for s in seeds],
        }
    w1_delta = [
        float(np.mean([new[r][s]["q_e5"] - old[r][s]["q_e5"] for r in W1]))
        for s in seeds
    ]
    pairs = {m: (f"{m}_wlt1_b1", f"{m}_w1_b1") for m in ("mtbo", "bo", "ga")}
    claim = analysis.claim_a(None, metrics=("q_e5",), per_seed=per_new, pairs=pairs)
    cells = _cells(env, ROWS, old, new, seeds)
    # The new cells below the paper's, each with a one-sided Welch test against the
    # paper's mean and std (the primary of 2026-12-24_fixed_trainer_vpush_ten_seeds.md).
    short = analysis.paper_shortfalls(analysis.table1(NEW, envs=[env_id], seeds=seeds))
    report = {
        "seeds": seeds,
        "training": trained,
        "w1_rows_q_e5": analysis.seed_test(w1_delta),
        "claim_a": json.loads(claim.to_json(orient="records")),
        "cells": cells,
        "at_or_above_paper": _at_or_above(cells),
        "paper_shortfalls": json.loads(short.to_json(orient="records")),
    }
    tag = "" if seeds == list(SEEDS) else f"_seeds{min(seeds)}-{max(seeds)}"
    out = NEW / f"comparison_fixed_trainer_{env}{tag}.json"
    out.write_text(json.dumps(report, indent=1) + "\n")
    for variant, t in trained.items():
        f = t["final"]
        print(f"{variant} final success new - old {f['mean']:+.4f}, p {f['p']:.4f}")
    w = report["w1_rows_q_e5"]
    print(f"w = 1 rows, Q_e5 new - old: {w['mean']:+.4f}, p {w['p']:.4f}")
    for r in report["claim_a"]:
        print(
            f"claim (a) {r['method']}: w<1 {r['mean_wlt1']:.3f} w=1 {r['mean_w1']:.3f} "
            f"Welch p {_p(r['welch_p'])}"
        )
    _print_cells(report)
    for r in report["paper_shortfalls"]:
        print(
            f"short: {r['row']} {r['quantity']} {r['ours']:.3f} against the paper's "
            f"{r['paper']:.2f} (n {r['n_seeds']}), one-sided Welch p {_p(r['welch_p'])}"
        )
    return 0


def _p(p: float | None) -> str:
    """A p-value for print; JSON holds a NaN one (all values equal) as null."""
    return "none (all equal)" if p is None or p != p else f"{p:.4f}"


def claim_a_task_model() -> int:
    """Claim (a) for MTBO with the fixed surrogate (results/task_model; pre-registration
    2026-12-24_fixed_trainer_table1.md, not blind: its cell means had been seen)."""
    from codesign.envs import own_env_id

    rows = []
    for env, seeds in TASK_MODEL_SEEDS.items():
        per = analysis.table1_seeds(ROOT / "task_model", envs=[own_env_id(env)])
        per = per[per["seed"].isin(list(seeds))]
        r = analysis.claim_a(
            None,
            metrics=("q_e5",),
            per_seed=per,
            pairs={"mtbo": ("mtbo_wlt1_b1", "mtbo_w1_b1")},
        )
        rows += json.loads(r.to_json(orient="records"))
    (ROOT / "task_model" / "comparison_claim_a.json").write_text(
        json.dumps(rows, indent=1) + "\n"
    )
    for r in rows:
        print(
            f"{r['env']:22s} n {r['n_wlt1']}+{r['n_w1']}: w<1 {r['mean_wlt1']:.3f} "
            f"w=1 {r['mean_w1']:.3f} diff {r['diff']:+.3f} Welch p {_p(r['welch_p'])}"
        )
    return 0


if __name__ == "__main__":
    args = sys.argv[1:]
    if "--table1" in args:
        sys.exit(table1())
    if "--fixed-trainer" in args:
        env = args[args.index("--fixed-trainer") + 1]
        sys.exit(fixed_trainer(env, range(10) if "--ten-seeds" in args else SEEDS))
    if "--claim-a-task-model" in args:
        sys.exit(claim_a_task_model())
    sys.exit(main())
