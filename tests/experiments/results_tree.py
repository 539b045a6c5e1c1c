"""A hand-made results tree (``docs/results-schema.md``) for the analysis tests.

Every number in it is chosen by hand so that the tests can compute the expected
statistics on paper. Written with the real writers (``OptimizationResult.save``, the
``LOG_FIELDS`` header), so the analysis reads exactly what the runner writes.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from codesign.bo import IterationRecord, OptimizationResult
from codesign.experiments.units import box_label
from codesign.policy.trainer import LOG_FIELDS

# Test success of d_i* per iteration, per (row, seed), VPush. 12 iterations each.
# mtbo_wlt1_b1 seed 0: the worked example of the N_roll test.
HIST: dict[tuple[str, int], list[float]] = {
    ("mtbo_wlt1_b1", 0): [
        0.2,
        0.4,
        0.6,
        0.8,
        0.6,
        0.84,
        0.88,
        0.8,
        0.84,
        0.84,
        0.88,
        0.84,
    ],
    ("mtbo_wlt1_b1", 1): [0.5, 0.5, 0.7, 0.7, 0.9, 0.9, 0.9, 0.9, 0.9, 0.9, 0.9, 0.9],
    ("mtbo_wlt1_b1", 2): [0.6, 0.6, 0.6, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8],
    ("mtbo_w1_b1", 0): [0.2, 0.2, 0.3, 0.3, 0.4, 0.4, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5],
    ("mtbo_w1_b1", 1): [0.1, 0.2, 0.2, 0.3, 0.3, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4],
    ("mtbo_w1_b1", 2): [0.3, 0.3, 0.3, 0.3, 0.4, 0.4, 0.4, 0.6, 0.6, 0.6, 0.6, 0.6],
    ("ga_wlt1_b1", 0): [0.7, 0.7, 0.7, 0.8, 0.8, 0.8, 0.8, 0.9, 0.9, 0.9, 0.9, 0.9],
    ("ga_wlt1_b1", 1): [0.6, 0.6, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8],
    ("ga_wlt1_b1", 2): [0.8, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8],
}
# mtbo_w1_b1 seed 3: partial (only 4 of 12 iterations); bo rows: seed 0 only.
PARTIAL = {("mtbo_w1_b1", 3): [0.1, 0.1, 0.2, 0.2]}
ROLLOUTS_PER_ITER = {"mtbo": 15, "bo": 30, "ga": 120}
BUDGET = 12


def _design(i: int, seed: int) -> list[float]:
    # A VPush opening angle (rad) that changes at a few iterations only.
    return [0.6 + 0.3 * min(i // 3, 3) + 0.01 * seed]


def write_result(
    path: Path,
    method: str,
    seed: int,
    history: Sequence[float],
    complete: bool,
    designs: Sequence[Sequence[float]] | None = None,
    problem: dict[str, Any] | None = None,
) -> OptimizationResult:
    """One ``seed<k>.json`` and its ``seed<k>.unit.json``; d_i* from ``designs``.

    ``problem`` is the result's problem description (default: VPush's env id only).
    """
    r = ROLLOUTS_PER_ITER[method]
    if designs is None:
        designs = [_design(i, seed) for i in range(len(history))]
    recs = [
        IterationRecord(
            iteration=i,
            designs=[list(designs[i])],
            tasks=[0],
            scores=[0.5],
            stderr=None,
            rollouts=r,
            rollouts_total=r * (i + 1),
            best_design=list(designs[i]),
            best_value=0.5,
            test_success=float(y),
            wall_time_s=0.1,
        )
        for i, y in enumerate(history)
    ]
    res = OptimizationResult(
        method=method,
        config={},
        seed=seed,
        beta=1.0,
        budget=BUDGET,
        problem=problem if problem is not None else {"env_id": "codesign/VPush-v0"},
        iterations=recs,
    )
    res.save(path)
    unit = {"unit": {"seed": seed}, "complete": complete, "versions": {}, "git": "x"}
    path.with_name(f"seed{seed}.unit.json").write_text(json.dumps(unit))
    return res


def write_progress(path: Path, frames: Sequence[int], rates: Sequence[float]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=LOG_FIELDS)
        w.writeheader()
        for b, (f, s) in enumerate(zip(frames, rates, strict=True)):
            row = dict.fromkeys(LOG_FIELDS, 0.0)
            row.update(batch=b + 1, frames=f, success_rate_100=s)
            w.writerow(row)


# Fig. 6 success counts out of N6 per (variant, seed) at σ = 0.0, 0.5, 0.9 (VPush).
N6 = 10
FIG6: dict[str, list[list[int]]] = {
    "rob1-pert1": [[9, 8, 7], [10, 8, 6], [9, 9, 7]],
    "rob0-pert1": [[9, 6, 4], [8, 5, 4], [9, 6, 5]],
    "rob1-pert0": [[10, 5, 3], [9, 6, 3], [9, 5, 2]],
    "rob0-pert0": [[9, 4, 2], [9, 4, 1], [10, 3, 2]],
}
SIGMAS = (0.0, 0.5, 0.9)


def make_tree(root: Path) -> Path:
    """Write the hand-made tree under ``root`` and return ``root``."""
    # -- Fig. 5: VPush, 4 variants x seeds 0-2; rob0-pert0 lacks seed 2; rob1-pert1
    #    seed 2 is partial (stopped at 300 frames); first batches have no episodes.
    for vi, variant in enumerate(
        ("rob1-pert1", "rob0-pert1", "rob1-pert0", "rob0-pert0")
    ):
        for seed in range(3):
            if variant == "rob0-pert0" and seed == 2:
                continue
            d = root / "fig5" / "VPush" / variant / f"seed{seed}"
            n = 4 if (variant == "rob1-pert1" and seed == 2) else 6
            frames = [100 * (k + 1) for k in range(n)]
            rates = [math.nan] + [
                min(1.0, 0.1 * k + 0.05 * seed + 0.1 * (3 - vi)) for k in range(1, n)
            ]
            write_progress(d / "progress.csv", frames, rates)
            (d / "unit.json").write_text(json.dumps({"complete": n == 6}))
    # -- Fig. 6
    for variant, per_seed in FIG6.items():
        for seed, counts in enumerate(per_seed):
            d = root / "fig6" / "VPush" / variant / f"seed{seed}"
            d.mkdir(parents=True, exist_ok=True)
            for sigma, k in zip(SIGMAS, counts, strict=True):
                succ = [True] * k + [False] * (N6 - k)
                data = {
                    "unit": {},
                    "sigma": sigma,
                    "n": N6,
                    "successes": succ,
                    "success_rate": k / N6,
                    "robustness": [0.0] * N6,
                }
                (d / f"sigma{sigma:.2f}.json").write_text(json.dumps(data))
    # -- Table I
    for (row, seed), hist in {**HIST, **PARTIAL}.items():
        method = row.split("_")[0]
        d = root / "table1" / "VPush" / row
        write_result(d / f"seed{seed}.json", method, seed, hist, len(hist) == BUDGET)
    for row in ("bo_wlt1_b1", "bo_w1_b1"):
        hist = [0.5] * BUDGET if row == "bo_wlt1_b1" else [0.4] * BUDGET
        write_result(
            root / "table1" / "VPush" / row / "seed0.json", "bo", 0, hist, True
        )
    return root


#: The Scoop design box as a landscape file records it.
SCOOP_PARAMETERS = [
    {"name": "l6", "low": 0.03, "high": 0.06},
    {"name": "kappa", "low": 0.0, "high": 30.0},
]


def write_landscape(
    root: Path,
    seed: int,
    designs: Sequence[tuple[Sequence[float], Sequence[bool], Sequence[float]]],
    *,
    env: str = "Scoop",
    variant: str = "rob1-pert1",
    parameters: Sequence[dict[str, Any]] = SCOOP_PARAMETERS,
    complete: bool = True,
    sigma: float | None = None,
    stream: int = 0,
    box: Sequence[tuple[str, float, float]] = (),
) -> Path:
    """A ``landscape/<env>/<variant>[-sigma<σ>][-stream<k>]/seed<k>.json`` as
    :class:`~codesign.experiments.units.LandscapeUnit` writes it: per design its
    coordinates and per-rollout successes and q_rob (``sigma``: a unit that set its
    σ_ε; ``None``: the env's default, recorded as 0.1; ``stream``: its seed stream;
    ``box``: its sub-box, as ``(name, low, high)``)."""
    cell = variant if sigma is None else f"{variant}-sigma{sigma:.2f}"
    cell += f"-stream{stream}" if stream else ""
    cell += f"-box-{box_label(box)}" if box else ""
    path = root / "landscape" / env / cell / f"seed{seed}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    recs = [
        dict(
            design=[float(v) for v in d],
            successes=[bool(x) for x in suc],
            robustness=[float(x) for x in rob],
            q_suc=sum(suc) / len(suc),
            q_rob=sum(rob) / len(rob),
        )
        for d, suc, rob in designs
    ]
    unit: dict[str, Any] = {"kind": "landscape", "seed": seed, "variant": variant}
    if sigma is not None:
        unit["sigma"] = sigma
    if stream:
        unit["stream"] = stream
    if box:
        unit["box"] = [list(b) for b in box]
    data = dict(
        unit=unit,
        complete=complete,
        sigma=0.1 if sigma is None else sigma,
        parameters=list(parameters),
        designs=recs,
    )
    path.write_text(json.dumps(data))
    return path
