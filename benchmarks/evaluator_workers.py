"""Rollouts per second of ``PolicyEvaluator`` with worker processes, against one.

For each env's shipped policy, one batch of a GA generation's size (``--pairs`` design-
task pairs, the paper's rollouts a pair) is scored by an evaluator with
``n_workers=1`` and by one with ``n_workers=2`` (the workers started and warmed up
before the clock starts; their start-up is timed separately). Each is timed as the
median wall time of ``--reps`` batches of fresh designs, and the scores are asserted
identical. Also timed: a short GA run through ``optimize_design`` with 1 and with 2
workers, start-up included, whose results are asserted identical.

Run: ``python benchmarks/evaluator_workers.py [--envs VPush Scoop] [--pairs 8]
[--reps 3] [--ga-budget 3] [--out benchmarks/results/evaluator_workers.json]``
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np

import codesign
from codesign.experiments.design import PAPER_SETTINGS
from codesign.policy import PolicyEvaluator, UniversalPolicy

ENV_IDS = {
    "VPush": "codesign/VPush-v0",
    "Catch": "codesign/Catch-v0",
    "PandaUPush": "codesign/PandaUPush-v0",
    "Scoop": "codesign/Scoop-v0",
}


def _batch(ev: PolicyEvaluator, n_pairs: int, seed: int) -> list[tuple]:
    rng = np.random.default_rng(seed)
    tasks = ev.task_space.grid(n_pairs)
    return [
        (ev.design_space.sample(rng), tasks[k % len(tasks)]) for k in range(n_pairs)
    ]


def batch_times(env_id: str, n_pairs: int, reps: int) -> dict:
    policy = UniversalPolicy.pretrained(env_id)
    n = PAPER_SETTINGS[env_id].n_rollouts
    row: dict = {"pairs": n_pairs, "rollouts_per_pair": n}
    scores = {}
    for workers in (1, 2):
        ev = PolicyEvaluator(policy, n_rollouts=n, w=0.5, seed=0, n_workers=workers)
        t0 = time.perf_counter()
        ev.evaluate(_batch(ev, max(2, workers), seed=99))  # start and warm up
        row[f"warmup_s_{workers}"] = time.perf_counter() - t0
        times, out = [], []
        for rep in range(reps):
            pairs = _batch(ev, n_pairs, seed=rep)
            t0 = time.perf_counter()
            out += [s.score for s in ev.evaluate(pairs)]
            times.append(time.perf_counter() - t0)
        ev.close()
        scores[workers] = out
        row[f"batch_s_{workers}"] = statistics.median(times)
        row[f"rollouts_per_s_{workers}"] = n_pairs * n / statistics.median(times)
    assert scores[1] == scores[2], "the workers changed a score"
    row["speedup"] = row["batch_s_1"] / row["batch_s_2"]
    return row


def ga_times(env_id: str, budget: int) -> dict:
    row: dict = {"budget": budget}
    designs = {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        result = codesign.optimize_design(
            env_id, "ga", budget=budget, seed=0, n_workers=workers
        )
        row[f"wall_s_{workers}"] = time.perf_counter() - t0
        designs[workers] = (
            result.final_design.tolist(),
            result.test_successes.tolist(),
        )
    assert designs[1] == designs[2], "the workers changed the GA run"
    row["rollouts"] = result.iterations[-1].rollouts_total
    row["speedup"] = row["wall_s_1"] / row["wall_s_2"]
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", nargs="+", default=["VPush", "Scoop"])
    parser.add_argument("--pairs", type=int, default=8)
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--ga-budget", type=int, default=3)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    report: dict = {"batches": {}, "ga": {}}
    for name in args.envs:
        env_id = ENV_IDS[name]
        row = batch_times(env_id, args.pairs, args.reps)
        report["batches"][name] = row
        print(
            f"{name}: {args.pairs} pairs x {row['rollouts_per_pair']} rollouts: "
            f"{row['batch_s_1']:.2f} s in one process, {row['batch_s_2']:.2f} s with "
            f"2 ({row['speedup']:.2f}x; {row['rollouts_per_s_1']:.0f} -> "
            f"{row['rollouts_per_s_2']:.0f} rollouts/s); first batch with 2 workers "
            f"(their start-up) {row['warmup_s_2']:.1f} s",
            flush=True,
        )
        if args.ga_budget:
            ga = ga_times(env_id, args.ga_budget)
            report["ga"][name] = ga
            print(
                f"{name}: GA, {args.ga_budget} generations ({ga['rollouts']} rollouts)"
                f": {ga['wall_s_1']:.1f} s with 1 process, {ga['wall_s_2']:.1f} s "
                f"with 2 ({ga['speedup']:.2f}x, start-up included)",
                flush=True,
            )
    if args.out:
        args.out.write_text(json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    main()
