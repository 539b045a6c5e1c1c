"""MTBO proposal time: fit + acquisition optimisation + ρ_β argmax, against data size.

For 2 and 5 tasks and 50, 200 and 500 observations of the synthetic problem, times one
MTBO iteration's model work as ``run_mtbo`` does it: a fit warm-started from the
previous iteration's hyperparameters (capped at ``warm_fit_maxiter``), the maximisation
of Θ over designs and tasks, and the ρ_β argmax. A cold fit (``fit_maxiter``) is timed
for comparison; it is what every ``cold_refit_every``-th iteration adds. Goal: <= 1 s
at 200 observations and 5 tasks.

``--compare-kernels`` instead compares ``MultiTaskGP`` (PositiveIndexKernel ICM) with
the classic ICM (``SingleTaskGP`` with ``RBF(design) * IndexKernel(task)``) at 50
points: fit time, log likelihood per datum and held-out RMSE against the true function.

Run: ``python benchmarks/bo_proposal_time.py [--dim 3] [--reps 3] [--threads 1]
[--task-search enumerate|per_task] [--compare-kernels] [--smoke]``
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

import numpy as np
import torch
from scipy.stats import qmc

from codesign.bo import MTBOConfig, SyntheticMultiTaskProblem
from codesign.bo._seeding import torch_seed
from codesign.bo.design_score import maximize_design_score
from codesign.bo.mtbo import _model_inputs, _propose
from codesign.bo.surrogate import fit_model, rebuild_model


def _data(problem: SyntheticMultiTaskProblem, n: int, seed: int):
    unit = qmc.Sobol(problem.dim, scramble=True, seed=seed).random(n)
    designs = problem.design_space.from_unit(unit)
    tasks = [int(i % problem.task_space.n_tasks) for i in range(n)]
    scores = problem.evaluate(designs, tasks).scores
    X = _model_inputs(problem, designs, tasks)
    return X, torch.tensor(scores, dtype=torch.float64).unsqueeze(-1)


def proposal_times(
    dim: int,
    reps: int,
    config: MTBOConfig,
    sizes: tuple[int, ...] = (50, 200, 500),
    task_counts: tuple[int, ...] = (2, 5),
) -> None:
    print(
        f"MTBO proposal time, dim={dim}, task_search={config.task_search}, "
        f"warm_fit_maxiter={config.warm_fit_maxiter}, "
        f"fit_maxiter={config.fit_maxiter}, "
        f"restarts={config.num_restarts}, raw_samples={config.raw_samples}, "
        f"torch threads={torch.get_num_threads()}; median of {reps} (runs)"
    )
    print("tasks    n | warm fit | acquisition | rho argmax | proposal | cold fit")
    for n_tasks in task_counts:
        problem = SyntheticMultiTaskProblem.finite(n_tasks, dim, noise_std=0.02)
        for n in sizes:
            rows = []
            for rep in range(reps):
                X, Y = _data(problem, n + 1, seed=rep)
                with torch_seed(rep):
                    prev = fit_model(
                        X[:-1], Y[:-1], n_tasks, config.rank, maxiter=config.fit_maxiter
                    )
                    t0 = time.perf_counter()
                    fit = fit_model(
                        X,
                        Y,
                        n_tasks,
                        config.rank,
                        maxiter=config.warm_fit_maxiter,
                        init=prev.hyperparameters,
                    )
                    model = rebuild_model(
                        X, Y, n_tasks, config.rank, fit.hyperparameters
                    )
                    t1 = time.perf_counter()
                    _propose(problem, config, model, X, rep, 0)
                    t2 = time.perf_counter()
                    maximize_design_score(
                        model,
                        torch.arange(n_tasks, dtype=torch.float64),
                        0.5,
                        dim,
                        num_restarts=config.score_num_restarts,
                        raw_samples=config.score_raw_samples,
                        maxiter=config.score_maxiter,
                        extra_candidates=X[:, :dim],
                    )
                    t3 = time.perf_counter()
                    fit_model(X, Y, n_tasks, config.rank, maxiter=config.fit_maxiter)
                    t4 = time.perf_counter()
                rows.append((t1 - t0, t2 - t1, t3 - t2, t3 - t0, t4 - t3))
            med = [statistics.median(c) for c in zip(*rows, strict=True)]
            runs = ", ".join(f"{r[3]:.2f}" for r in rows)
            print(
                f"{n_tasks:5d} {n:4d} | {med[0]:7.2f}s | {med[1]:10.2f}s | "
                f"{med[2]:9.2f}s | {med[3]:6.2f}s ({runs}) | {med[4]:6.2f}s",
                flush=True,
            )


def compare_kernels(dim: int, reps: int) -> None:
    from botorch.fit import fit_gpytorch_mll
    from botorch.models import MultiTaskGP, SingleTaskGP
    from botorch.models.transforms.outcome import Standardize
    from botorch.models.utils.gpytorch_modules import (
        get_covar_module_with_dim_scaled_prior,
    )
    from gpytorch.kernels import IndexKernel
    from gpytorch.mlls import ExactMarginalLogLikelihood

    print(f"kernel comparison, dim={dim}, n=50, noise 0.02; mean over {reps} seeds")
    for n_tasks in (2, 5):
        problem = SyntheticMultiTaskProblem.finite(n_tasks, dim, noise_std=0.02)
        for kind in ("MultiTaskGP", "SingleTaskGP*IndexKernel"):
            for rank in (1, 2):
                for maxiter in (None, 200):
                    times, lls, rmses = [], [], []
                    for seed in range(reps):
                        X, Y = _data(problem, 50, seed)
                        rng = np.random.default_rng(seed)
                        ut = rng.random((500, dim))
                        tt = rng.integers(n_tasks, size=500)
                        Xt = torch.tensor(np.column_stack([ut, tt]))
                        yt = problem._f_unit(ut, tt)
                        torch.manual_seed(seed)
                        if kind == "MultiTaskGP":
                            m = MultiTaskGP(X, Y, task_feature=-1, rank=rank)
                        else:
                            base = get_covar_module_with_dim_scaled_prior(
                                ard_num_dims=dim, active_dims=list(range(dim))
                            )
                            task = IndexKernel(n_tasks, rank=rank, active_dims=[dim])
                            m = SingleTaskGP(
                                X,
                                Y,
                                covar_module=base * task,
                                outcome_transform=Standardize(m=1),
                            )
                        mll = ExactMarginalLogLikelihood(m.likelihood, m)
                        kw = {}
                        if maxiter is not None:
                            kw = {"optimizer_kwargs": {"options": {"maxiter": maxiter}}}
                        t0 = time.perf_counter()
                        fit_gpytorch_mll(mll, **kw)
                        times.append(time.perf_counter() - t0)
                        m.train()
                        with torch.no_grad():
                            out = m(*m.train_inputs)
                            lik = m.likelihood(out, *m.train_inputs)
                            lls.append(float(lik.log_prob(m.train_targets)) / 50)
                        m.eval()
                        with torch.no_grad():
                            mu = m.posterior(Xt).mean.squeeze(-1).numpy()
                        rmses.append(float(np.sqrt(np.mean((mu - yt) ** 2))))
                    print(
                        f"T={n_tasks} {kind:25s} rank={rank} maxiter={maxiter}: fit "
                        f"{statistics.median(times):.2f}s, loglik/n "
                        f"{np.mean(lls):.3f}, held-out RMSE {np.mean(rmses):.4f}",
                        flush=True,
                    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dim", type=int, default=3)
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument(
        "--task-search", choices=("enumerate", "per_task"), default=None
    )
    parser.add_argument("--compare-kernels", action="store_true")
    parser.add_argument(
        "--smoke", action="store_true", help="2 tasks, 20 points, 1 rep"
    )
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    warnings.filterwarnings("ignore")
    if args.compare_kernels:
        compare_kernels(args.dim, args.reps)
        return
    config = MTBOConfig()
    if args.task_search is not None:
        config = MTBOConfig(task_search=args.task_search)
    if args.smoke:
        proposal_times(args.dim, 1, config, sizes=(20,), task_counts=(2,))
        return
    proposal_times(args.dim, args.reps, config)


if __name__ == "__main__":
    main()
