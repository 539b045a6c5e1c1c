"""Rollouts to convergence of MTBO, BO and GA on VPush and Catch (shipped policies).

For each env and method, runs ``codesign.optimize_design`` (w < 1 of the env, β = 1,
the paper's iterations and rollouts per pair) for a few optimiser seeds with the policy
shipped in the package, and reports per method the mean Q_s5, Q_e5 and N_roll
(``codesign.experiments.analysis.n_roll``: the charged rollouts from which the test
success of d_i* stays within 0.05 of its final value) beside the paper's N̄_roll
(MTBO 650, BO 690, GA 1140). Runs are saved (and resumed) under ``--out``; a summary
JSON and a plot of test success against rollouts are written there too.

    python benchmarks/design_convergence.py --out benchmarks/results/design_convergence
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import codesign
from codesign.experiments.analysis import n_roll, q_e5, q_s5
from codesign.experiments.paper import PAPER_N_ROLL


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="benchmarks/results/design_convergence")
    parser.add_argument("--env", nargs="*", default=["VPush", "Catch"])
    parser.add_argument("--methods", nargs="*", default=["mtbo", "bo", "ga"])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument(
        "--budget",
        type=int,
        default=None,
        help="iterations (default: the paper's per env)",
    )
    args = parser.parse_args()
    out = Path(args.out)
    summary_path = out / "summary.json"
    # Envs run in separate invocations share one summary: update, never drop, entries.
    summary: dict[str, dict[str, object]] = (
        json.loads(summary_path.read_text()) if summary_path.exists() else {}
    )
    for env in args.env:
        fig, ax = plt.subplots(figsize=(5, 3.4))
        summary[env] = {}
        for method in args.methods:
            runs = []
            for seed in range(args.seeds):
                runs.append(
                    codesign.optimize_design(
                        env,
                        method,
                        budget=args.budget,
                        beta=1.0,
                        seed=seed,
                        out_dir=out / env / method,
                        resume=True,
                    )
                )
            ys = [r.test_successes for r in runs]
            xs = [r.rollouts_total for r in runs]
            nr = [n_roll(y, x) for y, x in zip(ys, xs, strict=True)]
            summary[env][method] = {
                "seeds": args.seeds,
                "iterations": len(ys[0]),
                "q_s5": float(np.mean([q_s5(y) for y in ys])),
                "q_e5": float(np.mean([q_e5(y) for y in ys])),
                "q_e5_std": float(np.std([q_e5(y) for y in ys], ddof=1))
                if args.seeds > 1
                else 0.0,
                "n_roll_mean": float(np.mean([v for v, _ in nr])),
                "n_roll_per_seed": [v for v, _ in nr],
                "converged": [c for _, c in nr],
                "rollouts_total": int(xs[0][-1]),
                "paper_n_roll": PAPER_N_ROLL.get(method),
            }
            ax.plot(xs[0], np.mean(ys, axis=0), marker=".", label=method)
        ax.set_xlabel("rollouts charged")
        ax.set_ylabel("test success of d_i* (mean over seeds)")
        ax.set_title(f"{env}: shipped policy, {args.seeds} optimiser seeds", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend()
        fig.tight_layout()
        fig.savefig(out / f"{env}.png", dpi=120)
        plt.close(fig)
    summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps({env: summary[env] for env in args.env}, indent=2))


if __name__ == "__main__":
    main()
