"""Regret of d_i* against evaluations and rollouts: MTBO, BO (Ax), GA, random search.

On the synthetic problems (2 tasks, 5 tasks, a task interval; 2-D designs, noise 0.01)
every method gets the same number of evaluated (design, task) pairs; the simple regret
ρ_β(d*) − ρ_β(d_i*) of the method's reported design is computed from the known
function. The mean over seeds (band: min to max) is plotted against evaluated pairs
(top row) and rollouts charged (bottom row; every pair costs ``rollouts_per_pair``
rollouts, 10 here, so the two rows differ by that factor) and saved as
``bo_regret.png`` with the curves in ``bo_regret.json``.

Run: ``python benchmarks/bo_regret.py OUT_DIR [--seeds 3] [--evaluations 40]
[--beta 1.0] [--smoke]`` (``--smoke``: 1 seed, 8 evaluations, 2 tasks only).

``--compare-task-models`` instead runs MTBO (with the count rule for λ_h, as
``optimize_design`` does) with each surrogate of ``codesign.bo.surrogate.TASK_MODELS``
on the finite-H problems and on one whose two tasks have optima 0.3 apart (1-D
designs), and writes ``task_models_beta<β>.json``: per surrogate the final regret, the
share of pairs the least-sampled task got, and the error of the reported ρ_β(d*);
it prints the ratio of BoTorch's default's regret to the default's.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import torch

from codesign.bo import (
    BOConfig,
    GAConfig,
    RandomSearchConfig,
    SyntheticMultiTaskProblem,
    optimize,
)

METHODS = ("mtbo", "bo", "ga", "random")
COLOURS = {"mtbo": "C0", "bo": "C1", "ga": "C2", "random": "C7"}
N_TASK_POINTS = 5  # task grid of the single-task methods on the interval problem


def _problems(smoke: bool) -> dict[str, SyntheticMultiTaskProblem]:
    out = {"2 tasks": SyntheticMultiTaskProblem.finite(2, 2, noise_std=0.01)}
    if not smoke:
        out["5 tasks"] = SyntheticMultiTaskProblem.finite(5, 2, noise_std=0.01)
        out["interval"] = SyntheticMultiTaskProblem.continuous(2, noise_std=0.01)
    return out


def _budget(method: str, problem: SyntheticMultiTaskProblem, evaluations: int) -> int:
    k = problem.task_space.n_tasks if problem.task_space.is_finite else N_TASK_POINTS
    per_iteration = {"mtbo": 1, "bo": k, "ga": 4 * k, "random": k}[method]
    return max(1, evaluations // per_iteration)


def _config(method: str):
    return {
        "mtbo": None,
        "bo": BOConfig(n_task_points=N_TASK_POINTS),
        "ga": GAConfig(n_task_points=N_TASK_POINTS),
        "random": RandomSearchConfig(n_task_points=N_TASK_POINTS),
    }[method]


def run(out_dir: Path, seeds: int, evaluations: int, beta: float, smoke: bool) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    problems = _problems(smoke)
    curves: dict[str, dict[str, dict[str, list]]] = {}
    grid = np.arange(1, evaluations + 1)
    for pname, problem in problems.items():
        curves[pname] = {}
        for method in METHODS:
            regrets, seconds = [], []
            for seed in range(seeds):
                start = time.perf_counter()
                result = optimize(
                    problem,
                    method,
                    budget=_budget(method, problem, evaluations),
                    beta=beta,
                    seed=seed,
                    config=_config(method),
                )
                seconds.append(time.perf_counter() - start)
                ev = result.evaluations_total
                reg = np.array([problem.regret(d, beta) for d in result.best_designs])
                # Regret after n evaluations: that of the last d* reported by then
                # (NaN before the first iteration ends).
                idx = np.searchsorted(ev, grid, side="right") - 1
                regrets.append(np.where(idx >= 0, reg[np.clip(idx, 0, None)], np.nan))
            arr = np.array(regrets)
            curves[pname][method] = {
                "evaluations": grid.tolist(),
                "rollouts": (grid * problem.rollouts_per_pair).tolist(),
                "mean": np.nanmean(arr, 0).tolist(),
                "min": np.nanmin(arr, 0).tolist(),
                "max": np.nanmax(arr, 0).tolist(),
                "seconds_per_run": float(np.mean(seconds)),
            }
            final = arr[:, -1]
            print(
                f"{pname:9s} {method:6s}: regret after {evaluations} evaluations "
                f"{final.mean():.4f} (seeds {', '.join(f'{x:.4f}' for x in final)}), "
                f"{np.mean(seconds):.1f} s per run",
                flush=True,
            )
    fig, axes = plt.subplots(
        2, len(problems), figsize=(4.2 * len(problems), 6.4), squeeze=False
    )
    for col, (pname, by_method) in enumerate(curves.items()):
        for row, xkey in enumerate(("evaluations", "rollouts")):
            ax = axes[row, col]
            for method, c in by_method.items():
                x = np.array(c[xkey])
                ax.plot(x, c["mean"], color=COLOURS[method], label=method)
                ax.fill_between(
                    x, c["min"], c["max"], color=COLOURS[method], alpha=0.15
                )
            ax.set_yscale("log")
            ax.set_xlabel(
                "evaluated (design, task) pairs"
                if xkey == "evaluations"
                else "rollouts"
            )
            ax.set_ylabel(f"regret of d* (ρ_β, β={beta:g})")
            if row == 0:
                ax.set_title(f"synthetic, {pname}")
            ax.grid(alpha=0.3, which="both")
    axes[0, 0].legend()
    fig.suptitle(f"mean over {seeds} seeds, band min..max")
    fig.tight_layout()
    fig.savefig(out_dir / "bo_regret.png", dpi=120)
    (out_dir / "bo_regret.json").write_text(
        json.dumps(
            {"beta": beta, "seeds": seeds, "curves": curves}, indent=1, allow_nan=True
        )
    )
    print(f"wrote {out_dir / 'bo_regret.png'}")


def _task_model_problems() -> dict[str, SyntheticMultiTaskProblem]:
    from codesign.spaces import DesignSpace, Parameter, TaskSpace

    shifted = SyntheticMultiTaskProblem(
        shifts=np.array([[0.0], [-0.3]]),
        scales=np.array([0.5, 0.5]),
        offsets=np.array([0.05, 0.05]),
        task_space=TaskSpace.finite(["a", "b"]),
        design_space=DesignSpace([Parameter("x", 0.0, 1.0)]),
        noise_std=0.01,
    )
    return {
        "2 tasks": SyntheticMultiTaskProblem.finite(2, 2, noise_std=0.01),
        "5 tasks": SyntheticMultiTaskProblem.finite(5, 2, noise_std=0.01),
        "shifted optima": shifted,
    }


def compare_task_models(
    out_dir: Path, seeds: int, evaluations: int, beta: float
) -> None:
    from codesign.bo import MTBOConfig
    from codesign.bo.surrogate import TASK_MODELS

    out_dir.mkdir(parents=True, exist_ok=True)
    table: dict[str, dict[str, dict[str, object]]] = {}
    for pname, problem in _task_model_problems().items():
        table[pname] = {}
        n_tasks = problem.task_space.n_tasks
        for task_model in TASK_MODELS:
            config = MTBOConfig(lambda_rule="count", task_model=task_model)
            rows = []
            for seed in range(seeds):
                start = time.perf_counter()
                result = optimize(
                    problem,
                    "mtbo",
                    budget=evaluations,
                    beta=beta,
                    seed=seed,
                    config=config,
                )
                tasks = [int(t) for t in result.all_pairs()[1]]
                d_star = result.final_design
                rows.append(
                    {
                        "regret": float(problem.regret(d_star, beta)),
                        "least_task_share": min(tasks.count(h) for h in range(n_tasks))
                        / len(tasks),
                        "rho_error": abs(
                            float(result.best_values[-1])
                            - float(problem.true_design_score(d_star, beta)[0])
                        ),
                        "seconds": time.perf_counter() - start,
                    }
                )
            table[pname][task_model] = {
                key: float(np.mean([r[key] for r in rows])) for key in rows[0]
            } | {"regret_per_seed": [r["regret"] for r in rows]}
            t = table[pname][task_model]
            print(
                f"{pname:14s} {task_model:11s}: regret {t['regret']:.4f}, "
                f"least-sampled "
                f"task {t['least_task_share']:.2f} of pairs, |ρ_β error| "
                f"{t['rho_error']:.3f}, {t['seconds']:.1f} s per run",
                flush=True,
            )
        base, new = (table[pname][m]["regret"] for m in ("botorch", "correlation"))
        print(f"{pname:14s} regret ratio botorch / correlation: {base / new:.1f}")
    (out_dir / f"task_models_beta{beta:g}.json").write_text(
        json.dumps(
            {
                "beta": beta,
                "seeds": seeds,
                "evaluations": evaluations,
                "table": table,
                "date": time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
            },
            indent=1,
        )
        + "\n"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir", type=Path)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--evaluations", type=int, default=40)
    parser.add_argument("--beta", type=float, default=1.0)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--smoke", action="store_true")
    parser.add_argument("--compare-task-models", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    warnings.filterwarnings("ignore")
    logging.basicConfig(level=logging.WARNING)
    if args.smoke:
        args.seeds, args.evaluations = 1, 8
    if args.compare_task_models:
        compare_task_models(args.out_dir, args.seeds, args.evaluations, args.beta)
        return
    run(args.out_dir, args.seeds, args.evaluations, args.beta, args.smoke)


if __name__ == "__main__":
    main()
