"""The paper's statistics from a results tree: Figs. 5–6 data, Table I, N_roll, claims.

Every function here is a pure function of a results root laid out as in
``docs/results-schema.md`` (no simulation, no training): it reads what is there,
tolerates what is not (a missing seed, a partial unit) and says so, with the number of
seeds behind every number. Seeds are the unit of replication throughout: a statistic
is computed per seed first, then summarised over seeds.

Definitions (with T the number of iterations of a run, y_i the test success of d_i*
after iteration i = 0..T-1 and r_i the rollouts charged up to the end of iteration i):

* **Q_s5** of a run = mean(y_0..y_4); **Q_e5** = mean(y_{T-5}..y_{T-1}), the real last
  five (the reference's hard-coded ``[40:45]`` is not used). With T < 5 the mean over
  all T. Table I reports mean ± std (ddof = 1) over seeds and a bootstrap CI.
* **N_roll** of a run with tolerance τ (default 0.05 absolute): final = Q_e5;
  i* = the smallest i such that |y_j − final| ≤ τ for every j ≥ i; N_roll = r_{i*}.
  If even y_{T-1} is further than τ from final, the run has not converged: N_roll is
  set to r_{T-1} (a lower bound) and the run is counted as censored. N̄_roll of a cell
  is the mean over seeds (a lower bound when any seed is censored; the count is
  reported). The paper's one N̄_roll per method is compared with the mean over envs of
  the method's w < 1 cells (:func:`n_roll_summary`).
* **Bootstrap CI**: percentile interval of the mean over seeds, seeds resampled with
  replacement, :data:`BOOTSTRAP_RESAMPLES` resamples, level :data:`BOOTSTRAP_LEVEL`,
  from ``numpy.random.default_rng(seed)``. With 5 seeds the percentile interval is
  narrow (it under-covers for n this small); it is a description, not a guarantee.

The claims (:func:`claim_a`, :func:`claim_b`, :func:`claim_c`) are one-sided tests in
the paper's direction, each with Welch's t-test (unequal variances: the groups are
different policies or methods, so neither equal variances nor pairing by seed index
holds) and an exact permutation Mann–Whitney U test (no normality, exact with ties,
which test successes in steps of 1/25 have; with more than
:data:`EXACT_PERMUTATION_MAX` splits of the seeds, e.g. 13 + 13, a seeded random
permutation test); claim (c), a time-to-event comparison
with right-censoring, uses the log-rank test and a Mann–Whitney test on censoring
times (conservative, see :func:`claim_c`).
"""

from __future__ import annotations

import csv
import itertools
import json
import logging
import math
import re
import warnings
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike
from scipy import stats

from codesign.bo import OptimizationResult
from codesign.experiments.config import (
    DESIGN_ROWS,
    FACTORIAL_METHODS,
    STRONG_SIGMAS,
    factorial_rows,
    short_name,
)
from codesign.experiments.paper import (
    PAPER_ENVS,
    PAPER_N_ROLL,
    PAPER_ROWS,
    PAPER_SEEDS,
    PAPER_TABLE1,
    PAPER_TRAIN_SIGMA,
    PAPER_VARIANTS,
    env_short,
)
from codesign.experiments.units import box_label

__all__ = [
    "BOOTSTRAP_LEVEL",
    "BOOTSTRAP_RESAMPLES",
    "BOOTSTRAP_SEED",
    "EXACT_PERMUTATION_MAX",
    "FACTORIAL_CONTRASTS",
    "FIRST_LAST_K",
    "LANDSCAPE_STATISTICS",
    "N_ROLL_TOLERANCE",
    "PERMUTATION_RESAMPLES",
    "PERMUTATION_SEED",
    "STRONG_PAIRS",
    "Roots",
    "RunMetrics",
    "Snapshot",
    "bootstrap_ci",
    "claim_a",
    "claim_a_factorial",
    "claim_b",
    "claim_c",
    "contrast_difference",
    "coverage",
    "coverage_summary",
    "factorial_cells",
    "fig5_curves",
    "fig5_runs",
    "fig6_curves",
    "fig6_points",
    "fig6_sweep_means",
    "fig7_snapshots",
    "final_designs",
    "holm",
    "iteration_seeds",
    "landscape",
    "landscape_coordinates",
    "landscape_cross",
    "landscape_effects",
    "landscape_means",
    "landscape_peaks",
    "landscape_seeds",
    "landscape_trend",
    "load_table1_runs",
    "n_roll",
    "n_roll_summary",
    "paired_differences",
    "paper_shortfalls",
    "q_e5",
    "q_s5",
    "retest_seeds",
    "row_contrast",
    "run_metrics",
    "seed_test",
    "strong_vs_training",
    "t_interval",
    "table1",
    "table1_seeds",
    "time_to_target",
    "training_sigmas",
    "window_frame",
    "window_means",
    "window_seeds",
]

log = logging.getLogger(__name__)

#: Iterations behind Q_s5 and Q_e5 (the paper's "first/last five").
FIRST_LAST_K = 5
#: Absolute tolerance of N_roll: ±1 of 25 test rollouts is 0.04.
N_ROLL_TOLERANCE = 0.05
#: Resamples of the bootstrap confidence intervals over seeds.
BOOTSTRAP_RESAMPLES = 10_000
#: Level of the bootstrap confidence intervals.
BOOTSTRAP_LEVEL = 0.95
#: Seed of the bootstrap's resampling (``numpy.random.default_rng``).
BOOTSTRAP_SEED = 0
#: numpy's ``ddof`` of the standard deviations over seeds: 1, the sample std.
STD_DDOF = 1
#: Mann–Whitney's permutation test enumerates every split of the pooled values while
#: there are at most this many (10 + 10 seeds: 184,756); beyond, it draws
#: :data:`PERMUTATION_RESAMPLES` random splits from ``default_rng(PERMUTATION_SEED)``
#: (13 + 13 seeds would be 10.4M splits: exact enumeration ran out of 24 GiB).
EXACT_PERMUTATION_MAX = 200_000
#: Random splits of the permutation test beyond :data:`EXACT_PERMUTATION_MAX`.
PERMUTATION_RESAMPLES = 100_000
#: Seed of the permutation test's random splits.
PERMUTATION_SEED = 0
_SEED_RE = re.compile(r"^seed(\d+)$")
_SIGMA_RE = re.compile(r"^sigma(\d+(?:\.\d+)?)\.json$")
_WINDOW_RE = re.compile(r"^it(\d+)-(\d+)\.json$")
_ROW_BY_NAME = {r.name: r for r in PAPER_ROWS}
_STATS = ("mean", "std", "ci_low", "ci_high")
# Every row optimised and tested at the top of the sweep (STRONG_ROWS and
# STRONG_FACTORIAL_ROWS, and any later one), from the rows' own flag.
_STRONG_ALL = {name: row for name, row in DESIGN_ROWS.items() if row.strong}
Series = Sequence[float] | np.ndarray  # a per-iteration (or per-seed) series of numbers
#: One results tree, or several read as one (e.g. the paper's seeds in ``results`` and
#: more seeds of some rows in another tree); a seed found in two of them is an error.
Roots = str | Path | Sequence[str | Path]


# =====================================================================================
# Small helpers
# =====================================================================================
def _read_json(path: Path) -> dict[str, Any] | None:
    """The JSON object at ``path``; ``None`` if absent (quietly) or unreadable."""
    if not path.exists():
        return None
    try:
        with open(path) as fh:
            data = json.load(fh)
    except (OSError, json.JSONDecodeError) as exc:
        log.warning("unreadable %s: %s", path, exc)
        return None
    return data if isinstance(data, dict) else None


def _roots(root: Roots) -> list[Path]:
    """``root`` as a list of trees (one path, or a sequence of them), none twice."""
    paths = [Path(root)] if isinstance(root, str | Path) else [Path(r) for r in root]
    if not paths:
        raise ValueError("no results tree given")
    seen = [p.resolve() for p in paths]
    if len(set(seen)) != len(seen):
        raise ValueError(f"a results tree is given twice: {[str(p) for p in paths]}")
    return paths


def _seed_files(
    root: Roots, kind: str, envs: Iterable[str] | None
) -> list[tuple[str, str, list[tuple[int, Path]]]]:
    """Per row folder ``<tree>/<kind>/<env>/<row>`` of every tree (tree by tree): env,
    row and its ``seed<k>.json`` files as ``(k, path)``, in seed order.

    Raises:
        ValueError: A seed of a row and env is in two of the trees.
    """
    roots = _roots(root)
    env_list = _envs(roots, kind, envs)
    out = []
    where: dict[tuple[str, str, int], Path] = {}
    for tree, env in itertools.product(roots, env_list):
        base = tree / kind / env
        for row in _cells(base, [r.name for r in PAPER_ROWS]):
            files = []
            for path in sorted((base / row).glob("seed*.json")):
                seed = _seed_of(path.stem)
                if seed is None:  # seed<k>.unit.json and temporaries
                    continue
                if (env, row, seed) in where:
                    raise ValueError(
                        f"{env} {row} seed {seed} of {kind} is in two results trees: "
                        f"{where[env, row, seed]} and {path}"
                    )
                where[env, row, seed] = path
                files.append((seed, path))
            out.append((env, row, sorted(files)))
    return out


def _subdirs(path: Path) -> list[Path]:
    return sorted(p for p in path.iterdir() if p.is_dir()) if path.is_dir() else []


def _seed_of(name: str) -> int | None:
    m = _SEED_RE.match(name)
    return int(m.group(1)) if m else None


def _envs(
    root: Path | Sequence[Path], kind: str, envs: Iterable[str] | None
) -> list[str]:
    """``envs`` (short names, each once: an env named twice is read once), or every
    env with a ``<root>/<kind>/<env>`` folder in the tree ``root`` or in any of the
    trees ``root``."""
    if envs is not None:
        return list(dict.fromkeys(env_short(e) for e in envs))
    roots = [root] if isinstance(root, Path) else root
    found = {p.name for r in roots for p in _subdirs(r / kind)}
    return sorted(found, key=_env_key)


def _env_key(env: str) -> tuple[bool, int, str]:
    """Sort key: the paper's envs in its column order, then any others by name."""
    known = env in PAPER_ENVS
    return (not known, PAPER_ENVS.index(env) if known else 0, env)


def _cells(base: Path, known: Sequence[str]) -> list[str]:
    """Known cell names first (paper order), then any others found under ``base``."""
    found = {p.name for p in _subdirs(base)}
    return [c for c in known if c in found] + sorted(found - set(known))


def _sigma_files(
    root: Roots, kind: str, envs: Iterable[str] | None, known: Sequence[str]
) -> Iterator[tuple[str, str, int, Path]]:
    """``(env, cell, seed, path)`` of every ``<tree>/<kind>/<env>/<cell>/seed<k>/
    sigma<σ>.json`` (the per-σ_ε files of Fig. 6 and of the stress test) of every
    tree, tree by tree; within one, cells in :func:`_cells` order, then seeds, then σ_ε.

    Raises:
        ValueError: A seed's file at one σ_ε is in two of the trees.
    """
    yield from _seed_dir_files(root, kind, envs, known, _SIGMA_RE)


def _seed_dir_files(
    root: Roots,
    kind: str,
    envs: Iterable[str] | None,
    known: Sequence[str],
    name: re.Pattern[str],
) -> Iterator[tuple[str, str, int, Path]]:
    """``(env, cell, seed, path)`` of every ``<tree>/<kind>/<env>/<cell>/seed<k>/
    <file>`` whose file name matches ``name``, tree by tree; within one, cells in
    :func:`_cells` order, then seeds, then file names.

    Raises:
        ValueError: A seed's file of one name is in two of the trees.
    """
    where: dict[tuple[str, str, int, str], Path] = {}
    for tree in _roots(root):
        for env in _envs(tree, kind, envs):
            base = tree / kind / env
            for cell in _cells(base, known):
                for seed_dir in _subdirs(base / cell):
                    seed = _seed_of(seed_dir.name)
                    if seed is None:
                        continue
                    for path in sorted(seed_dir.glob("*.json")):
                        if not name.match(path.name):
                            continue
                        key = (env, cell, seed, path.name)
                        if key in where:
                            raise ValueError(
                                f"{env} {cell} seed {seed} {path.stem} is in two "
                                f"results trees: {where[key]} and {path}"
                            )
                        where[key] = path
                        yield env, cell, seed, path


def _mean_std(x: np.ndarray) -> tuple[float, float]:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return math.nan, math.nan
    std = float(np.std(x, ddof=STD_DDOF)) if x.size > STD_DDOF else math.nan
    return float(np.mean(x)), std


def _seed_set(seeds: Iterable[int]) -> set[int]:
    out = set()
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0:
            raise ValueError(f"seeds must be non-negative integers, got {s!r}")
        out.add(int(s))
    if not out:
        raise ValueError("seeds is empty: pass None for every seed")
    return out


# =====================================================================================
# Fig. 5: success rate over training frames
# =====================================================================================
def _fig5_seed_dirs(
    root: Path, envs: Iterable[str] | None
) -> Iterator[tuple[str, str, int, Path, bool]]:
    """Every Fig. 5 training unit under ``<root>/fig5``: (env, variant, seed, its
    folder, whether its ``unit.json`` says complete), for each seed folder with a
    ``unit.json`` or a ``progress.csv``."""
    for env in _envs(root, "fig5", envs):
        base = root / "fig5" / env
        for variant in _cells(base, [v.name for v in PAPER_VARIANTS]):
            for seed_dir in _subdirs(base / variant):
                seed = _seed_of(seed_dir.name)
                unit_path = seed_dir / "unit.json"
                if seed is None or not (
                    unit_path.exists() or (seed_dir / "progress.csv").exists()
                ):
                    continue
                unit = _read_json(unit_path) or {}
                yield env, variant, seed, seed_dir, bool(unit.get("complete", False))


def _fig5_units(root: Path, envs: Iterable[str] | None) -> pd.DataFrame:
    """Every Fig. 5 training unit, whether or not it has logged a success rate yet:
    columns ``env``, ``variant``, ``seed``, ``complete``."""
    rows = [(e, v, s, done) for e, v, s, _, done in _fig5_seed_dirs(root, envs)]
    return pd.DataFrame(rows, columns=["env", "variant", "seed", "complete"])


def fig5_runs(root: str | Path, *, envs: Iterable[str] | None = None) -> pd.DataFrame:
    """Every training log under ``<root>/fig5``, long format.

    Returns:
        One row per logged PPO batch with a defined success rate: columns ``env``,
        ``variant``, ``seed``, ``complete`` (the unit's ``unit.json`` says so),
        ``frames`` and ``success_rate_100``.
    """
    rows: list[dict[str, Any]] = []
    for env, variant, seed, seed_dir, complete in _fig5_seed_dirs(Path(root), envs):
        log_path = seed_dir / "progress.csv"
        if not log_path.exists():
            continue
        for frames, rate in _read_progress(log_path):
            rows.append(
                dict(
                    env=env,
                    variant=variant,
                    seed=seed,
                    complete=complete,
                    frames=frames,
                    success_rate_100=rate,
                )
            )
    cols = ["env", "variant", "seed", "complete", "frames", "success_rate_100"]
    return pd.DataFrame(rows, columns=cols)


def _read_progress(path: Path) -> list[tuple[float, float]]:
    out = []
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh):
            try:
                frames, rate = float(row["frames"]), float(row["success_rate_100"])
            except (KeyError, TypeError, ValueError):
                continue
            if math.isfinite(frames) and math.isfinite(rate):
                out.append((frames, rate))
    return out


def fig5_curves(
    root: str | Path,
    *,
    envs: Iterable[str] | None = None,
    n_points: int = 101,
    complete_only: bool = False,
    seeds: Iterable[int] | None = None,
) -> pd.DataFrame:
    """Fig. 5's curves: success rate against frames, mean and std over seeds.

    Each seed's ``success_rate_100`` is linearly interpolated onto a grid of
    ``n_points`` frames from 0 to the largest frame count logged in that env (one grid
    per env, shared by its variants). A seed contributes to a grid point only between
    its first logged success rate and its last batch (no extrapolation), so a partial
    seed drops out where it stops; ``n_seeds`` says how many seeds each point has.

    Args:
        root: Results root.
        envs: Env ids or short names (default: every env in the tree).
        n_points: Grid size.
        complete_only: Use only seeds whose unit is complete.
        seeds: Use only these seeds of every variant (default: all). The grid spans
            the frames the kept seeds logged.

    Returns:
        Columns ``env``, ``variant``, ``frames``, ``mean``, ``std`` (ddof 1; NaN with
        one seed), ``n_seeds``.
    """
    runs = fig5_runs(root, envs=envs)
    if complete_only:
        runs = runs.loc[runs["complete"].astype(bool)]
    if seeds is not None:
        runs = runs.loc[runs["seed"].isin(_seed_set(seeds))]
    out = []
    for env, env_runs in runs.groupby("env", sort=False):
        grid = np.linspace(0.0, float(env_runs["frames"].max()), n_points)
        for variant, var_runs in env_runs.groupby("variant", sort=False):
            curves = []
            for _, seed_run in var_runs.groupby("seed"):
                f = seed_run["frames"].to_numpy()
                y = seed_run["success_rate_100"].to_numpy()
                order = np.argsort(f, kind="stable")
                f, y = f[order], y[order]
                c = np.interp(grid, f, y)
                c[(grid < f[0]) | (grid > f[-1])] = np.nan
                curves.append(c)
            m = np.array(curves)
            n = np.isfinite(m).sum(axis=0)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                mean = np.nanmean(m, axis=0)
                std = np.nanstd(m, axis=0, ddof=STD_DDOF)
            std[n <= STD_DDOF] = np.nan
            out.append(
                pd.DataFrame(
                    dict(
                        env=env,
                        variant=variant,
                        frames=grid,
                        mean=mean,
                        std=std,
                        n_seeds=n,
                    )
                )
            )
    cols = ["env", "variant", "frames", "mean", "std", "n_seeds"]
    return pd.concat(out, ignore_index=True) if out else pd.DataFrame(columns=cols)


# =====================================================================================
# Fig. 6: success rate against the test disturbance
# =====================================================================================
def fig6_points(root: Roots, *, envs: Iterable[str] | None = None) -> pd.DataFrame:
    """Every Fig. 6 evaluation under ``<root>/fig6``, one row per (seed, σ) file.

    ``root`` is one results tree or several (e.g. more seeds' sweeps kept apart).

    Returns:
        Columns ``env``, ``variant``, ``seed``, ``sigma``, ``n`` (rollouts asked),
        ``n_done`` (rollouts recorded), ``successes``, ``success_rate``
        (successes / n_done) and ``complete`` (all ``n`` rollouts recorded); sorted
        by env, variant (the paper's order), seed and σ.

    Raises:
        ValueError: A seed's point at one σ is in two of the trees.
    """
    rows = []
    known = [v.name for v in PAPER_VARIANTS]
    for env, variant, seed, path in _sigma_files(root, "fig6", envs, known):
        data = _read_json(path)
        if data is None:
            continue
        succ = [bool(s) for s in data.get("successes", [])]
        n = int(data.get("n", len(succ)))
        rows.append(
            dict(
                env=env,
                variant=variant,
                seed=seed,
                sigma=float(data.get("sigma", path.stem[5:])),
                n=n,
                n_done=len(succ),
                successes=int(sum(succ)),
                success_rate=(sum(succ) / len(succ) if succ else math.nan),
                complete=len(succ) >= n > 0,
            )
        )
    cols = ["env", "variant", "seed", "sigma", "n", "n_done", "successes"]
    cols += ["success_rate", "complete"]
    frame = pd.DataFrame(rows, columns=cols)
    if frame.empty:
        return frame
    order = {v: i for i, v in enumerate(known)}
    keys = pd.DataFrame(
        dict(
            e=frame["env"].map(_env_key),
            v=frame["variant"].map(lambda v: (order.get(v, len(order)), v)),
            s=frame["seed"],
            g=frame["sigma"],
        )
    )
    idx = keys.sort_values(["e", "v", "s", "g"], kind="stable").index
    return frame.loc[idx].reset_index(drop=True)


def fig6_curves(
    root: Roots,
    *,
    envs: Iterable[str] | None = None,
    complete_only: bool = True,
    seeds: Iterable[int] | None = None,
) -> pd.DataFrame:
    """Fig. 6's curves: per env, variant and σ, success rate over seeds.

    ``root`` is one results tree or several (:func:`fig6_points`); ``seeds`` keeps
    only those seeds of every variant (default: all).

    Returns:
        Columns ``env``, ``variant``, ``sigma``, ``mean`` and ``std`` (over the seeds'
        success rates, ddof 1), ``n_seeds``, ``pooled_rate`` (all successes over all
        rollouts of the point: the paper's "average of 250 rollouts") and
        ``n_rollouts``.
    """
    pts = fig6_points(root, envs=envs)
    if complete_only:
        pts = pts.loc[pts["complete"].astype(bool)]
    if seeds is not None:
        pts = pts.loc[pts["seed"].isin(_seed_set(seeds))]
    rows = []
    for (env, variant, sigma), g in pts.groupby(
        ["env", "variant", "sigma"], sort=False
    ):
        mean, std = _mean_std(g["success_rate"].to_numpy(dtype=float))
        rows.append(
            dict(
                env=env,
                variant=variant,
                sigma=sigma,
                mean=mean,
                std=std,
                n_seeds=len(g),
                pooled_rate=g["successes"].sum() / max(1, g["n_done"].sum()),
                n_rollouts=int(g["n_done"].sum()),
            )
        )
    cols = ["env", "variant", "sigma", "mean", "std", "n_seeds", "pooled_rate"]
    out = pd.DataFrame(rows, columns=[*cols, "n_rollouts"])
    return out.sort_values(["env", "variant", "sigma"], kind="stable").reset_index(
        drop=True
    )


# =====================================================================================
# Table I: Q_s5, Q_e5, N_roll
# =====================================================================================
def q_s5(test_success: Series, k: int = FIRST_LAST_K) -> float:
    """Mean test success of d_i* over the first ``k`` iterations (all, if fewer)."""
    y = np.asarray(test_success, dtype=float)
    return float(y[:k].mean()) if y.size else math.nan


def q_e5(test_success: Series, k: int = FIRST_LAST_K) -> float:
    """Mean test success of d_i* over the last ``k`` iterations (all, if fewer)."""
    y = np.asarray(test_success, dtype=float)
    return float(y[-k:].mean()) if y.size else math.nan


def _history(
    test_success: Series, rollouts_total: Series
) -> tuple[np.ndarray, np.ndarray]:
    """A run's test successes and cumulative rollouts as arrays, checked: the same
    length, and no NaN (every comparison with one is false, so a NaN would read as
    inside any band and never as reaching a target)."""
    y = np.asarray(test_success, dtype=float)
    r = np.asarray(rollouts_total, dtype=float)
    if y.shape != r.shape:
        raise ValueError(
            f"lengths differ: {y.shape} test successes, {r.shape} rollouts"
        )
    bad = np.flatnonzero(~np.isfinite(y))
    if bad.size:
        raise ValueError(
            f"test success is not finite at iteration(s) {bad.tolist()[:5]}: "
            f"{y[bad[:5]].tolist()}"
        )
    return y, r


def n_roll(
    test_success: Series,
    rollouts_total: Series,
    *,
    tol: float = N_ROLL_TOLERANCE,
    final: float | None = None,
    k: int = FIRST_LAST_K,
) -> tuple[float, bool]:
    """Rollouts until the test success reaches and stays within ``tol`` of its final.

    With y_i the test success after iteration i and r_i the rollouts charged up to
    its end: i* = min{i : |y_j − final| ≤ tol for all j ≥ i}, N_roll = r_{i*}.

    Args:
        test_success: ``T`` test successes of d_i*.
        rollouts_total: ``T`` cumulative charged rollouts.
        tol: Absolute tolerance.
        final: The final value (default :func:`q_e5` of the run).
        k: Iterations behind the default ``final``.

    Returns:
        ``(N_roll, converged)``; if the last iteration is itself outside the band the
        run has not converged and ``(r_{T-1}, False)`` is returned (a lower bound).
        ``(nan, False)`` for an empty run.
    """
    y, r = _history(test_success, rollouts_total)
    if y.size == 0:
        return math.nan, False
    final = q_e5(y, k) if final is None else float(final)
    if not math.isfinite(final):
        raise ValueError(f"final must be finite, got {final}")
    # Small slack so that a value exactly on the band edge counts despite rounding.
    outside = np.abs(y - final) > tol + 1e-9
    if outside[-1]:
        return float(r[-1]), False
    bad = np.flatnonzero(outside)
    start = 0 if bad.size == 0 else int(bad[-1]) + 1
    return float(r[start]), True


def time_to_target(
    test_success: Series, rollouts_total: Series, target: float
) -> tuple[float, bool]:
    """Charged rollouts when the test success first reaches ``target``.

    Returns:
        ``(rollouts, reached)``; a run that never reaches it is right-censored at its
        total rollouts: ``(r_{T-1}, False)``.
    """
    y, r = _history(test_success, rollouts_total)
    if y.size == 0:
        return math.nan, False
    hit = np.flatnonzero(y >= target - 1e-9)
    return (float(r[hit[0]]), True) if hit.size else (float(r[-1]), False)


@dataclass(frozen=True)
class RunMetrics:
    """Table I quantities of one optimisation run (one seed).

    Attributes:
        iterations: T, iterations recorded.
        budget: Iterations asked for.
        complete: The run finished its budget (its unit says so).
        q_s5: Mean test success of d_i* over the first five iterations.
        q_e5: Mean over the last five.
        n_roll: Rollouts to convergence (see :func:`n_roll`).
        converged: False if N_roll is censored (a lower bound).
        rollouts_total: Rollouts charged by the whole run.
    """

    iterations: int
    budget: int
    complete: bool
    q_s5: float
    q_e5: float
    n_roll: float
    converged: bool
    rollouts_total: float


def run_metrics(
    result: OptimizationResult,
    *,
    tol: float = N_ROLL_TOLERANCE,
    complete: bool | None = None,
) -> RunMetrics:
    """Q_s5, Q_e5 and N_roll of one run (``complete`` default: ``result.finished``)."""
    y, r = result.test_successes, result.rollouts_total
    nr, conv = n_roll(y, r, tol=tol)
    return RunMetrics(
        iterations=len(y),
        budget=result.budget,
        complete=result.finished if complete is None else bool(complete),
        q_s5=q_s5(y),
        q_e5=q_e5(y),
        n_roll=nr,
        converged=conv,
        rollouts_total=float(r[-1]) if r.size else math.nan,
    )


def load_table1_runs(
    root: Roots, *, envs: Iterable[str] | None = None
) -> dict[tuple[str, str], dict[int, tuple[OptimizationResult, bool]]]:
    """Every optimisation run under ``<root>/table1`` (``root``: one tree or several).

    Returns:
        ``{(env, row): {seed: (result, complete)}}``; ``complete`` is the unit file's
        flag, or ``result.finished`` where there is no unit file.

    Raises:
        ValueError: A seed of a row and env is in two of the trees.
    """
    out: dict[tuple[str, str], dict[int, tuple[OptimizationResult, bool]]] = {}
    for env, row, files in _seed_files(root, "table1", envs):
        runs = out.setdefault((env, row), {})
        for seed, path in files:
            try:
                res = OptimizationResult.load(path)
            except (OSError, ValueError, KeyError, TypeError) as exc:
                log.warning("unreadable result %s: %s", path, exc)
                continue
            unit = _read_json(path.with_name(f"seed{seed}.unit.json"))
            done = bool(unit["complete"]) if unit and "complete" in unit else None
            runs[seed] = (res, res.finished if done is None else done)
    return {k: dict(sorted(v.items())) for k, v in out.items()}


def _bounds_hit(
    design: Sequence[float], params: Sequence[dict[str, Any]], tol: float
) -> list[str]:
    """The coordinates of ``design`` within ``tol`` (a fraction of the range) of a
    bound of the recorded box, as ``"name=low"`` / ``"name=high"``."""
    hit = []
    for v, p in zip(design, params, strict=True):
        lo, hi = float(p["low"]), float(p["high"])
        if v <= lo + tol * (hi - lo):
            hit.append(f"{p['name']}=low")
        elif v >= hi - tol * (hi - lo):
            hit.append(f"{p['name']}=high")
    return hit


#: A landscape grid's outer values are the bounds themselves (``np.linspace``): only
#: float noise is tolerated.
_GRID_BOUND_TOL = 1e-9


def final_designs(
    root: Roots,
    *,
    envs: Iterable[str] | None = None,
    rows: Iterable[str] | None = None,
    k: int = FIRST_LAST_K,
    bound_tol: float = 0.02,
) -> pd.DataFrame:
    """Where the runs' d_i* land in the design box over their last ``k`` iterations.

    The iterations behind Q_e5: one record per (env, row, seed, iteration), with d_i*
    by coordinate (the design space's parameter names; a frame of several envs has
    the union of their names, NaN where an env lacks one), its test success, and
    whether it sits on the box's boundary. Useful to see what an objective does to
    the chosen designs (for example, whether a robustness term pushes them to a bound).

    Args:
        root: The results tree, or several read as one (:data:`Roots`).
        envs: Environments (default: every one in the trees).
        rows: Table I or factorial row names (default: every row in the trees).
        k: Trailing iterations per run (default: Q_e5's five).
        bound_tol: A coordinate within this fraction of its range from a bound
            counts as at the bound.

    Returns:
        Columns ``env``, ``row``, ``method``, ``w_lt1``, ``policy`` (the row's
        training variant; NaN for a row the config does not know), ``seed``,
        ``complete``, ``iteration``, the design's coordinates, ``test_success``,
        ``at_bound`` (bool) and ``bounds_hit`` (the coordinates at a bound, as
        ``"name=low"`` / ``"name=high"`` joined by ``", "``; ``""`` for none).

    Raises:
        ValueError: ``k`` is below 1 or ``bound_tol`` is outside [0, 0.5), or a
            run's d_i* does not match the design space its result records (one
            written without ``problem["design_space"]`` records none).
    """
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise ValueError(f"k must be an integer >= 1, got {k!r}")
    if not 0.0 <= float(bound_tol) < 0.5:
        raise ValueError(f"bound_tol must be in [0, 0.5), got {bound_tol!r}")
    keep = None if rows is None else set(rows)
    out: list[dict[str, Any]] = []
    names: list[str] = []
    for (env, row), runs in load_table1_runs(root, envs=envs).items():
        if keep is not None and row not in keep:
            continue
        spec = DESIGN_ROWS.get(row)
        for seed, (res, done) in sorted(runs.items()):
            params = res.problem.get("design_space", {}).get("parameters", [])
            pnames = [str(p["name"]) for p in params]
            names += [n for n in pnames if n not in names]
            for rec in res.iterations[-k:]:
                d = [float(v) for v in rec.best_design]
                if len(d) != len(params):
                    raise ValueError(
                        f"{env}/{row} seed {seed}: d_i* has {len(d)} coordinates, "
                        f"the design space its result records {len(params)}"
                    )
                hit = _bounds_hit(d, params, bound_tol)
                out.append(
                    dict(
                        env=env,
                        row=row,
                        method=spec.method if spec else res.method,
                        w_lt1=spec.w_lt1 if spec else math.nan,
                        policy=spec.variant if spec else math.nan,
                        seed=seed,
                        complete=bool(done),
                        iteration=int(rec.iteration),
                        **dict(zip(pnames, d, strict=True)),
                        test_success=float(rec.test_success),
                        at_bound=bool(hit),
                        bounds_hit=", ".join(hit),
                    )
                )
    cols = ["env", "row", "method", "w_lt1", "policy", "seed", "complete", "iteration"]
    cols += [*names, "test_success", "at_bound", "bounds_hit"]
    return pd.DataFrame(out, columns=cols)


def landscape(
    root: Roots,
    *,
    envs: Iterable[str] | None = None,
    variants: Iterable[str] | None = None,
) -> pd.DataFrame:
    """Per-design test success and q_rob of the ``landscape`` units.

    One record per (env, variant, σ_ε, stream, box, seed, design) of
    :class:`~codesign.experiments.units.LandscapeUnit` files
    (``landscape/<Env>/<variant>[-sigma<σ>][-stream<k>][-box-<label>]/seed<k>.json``);
    a partial unit
    contributes the designs it has, marked ``complete=False``.

    Args:
        root: The results tree, or several read as one (:data:`Roots`).
        envs: Environments (default: every one in the trees).
        variants: Training variants (default: every one in the trees).

    Returns:
        Columns ``env``, ``variant``, ``sigma`` (σ_ε of the rollouts),
        ``default_sigma`` (the env's default σ_ε: the unit set none), ``stream``
        (the rollouts' seed stream, 0 unless the unit set one), ``box`` (the
        sub-box's :func:`~codesign.experiments.units.box_label`, ``""`` for the
        whole design box), ``seed``,
        ``complete``, ``n`` (rollouts of the design), the design's coordinates
        (the design space's parameter names; the union over envs, NaN where an env
        lacks one), ``q_suc``, ``q_rob`` (means
        over the rollouts), ``n_bounds`` (how many coordinates sit on a bound of the
        box: 0 inside, 1 on an edge of a 2-D box, 2 at a corner) and ``on_boundary``
        (``n_bounds > 0``). Sorted by env, variant, seed, then grid order.

    Raises:
        ValueError: A seed of an env and variant is in two of the trees.
    """
    keep = None if variants is None else set(variants)
    out: list[dict[str, Any]] = []
    names: list[str] = []
    for env, cell, files in _seed_files(root, "landscape", envs):
        for seed, path in files:
            data = _read_json(path)
            if data is None:
                continue
            unit = data.get("unit", {})
            variant = str(unit.get("variant", cell))
            if keep is not None and variant not in keep:
                continue
            sigma = data.get("sigma")
            params = data.get("parameters", [])
            pnames = [str(p["name"]) for p in params]
            names += [n for n in pnames if n not in names]
            for rec in data.get("designs", []):
                d = [float(v) for v in rec["design"]]
                hits = len(_bounds_hit(d, params, _GRID_BOUND_TOL))
                suc = [float(x) for x in rec["successes"]]
                rob = [float(x) for x in rec["robustness"]]
                out.append(
                    dict(
                        env=env,
                        variant=variant,
                        sigma=math.nan if sigma is None else float(sigma),
                        default_sigma="sigma" not in unit,
                        stream=int(unit.get("stream", 0)),
                        box=box_label(unit.get("box", [])),
                        seed=seed,
                        complete=bool(data.get("complete")),
                        n=len(suc),
                        **dict(zip(pnames, d, strict=True)),
                        q_suc=float(np.mean(suc)) if suc else math.nan,
                        q_rob=float(np.mean(rob)) if rob else math.nan,
                        n_bounds=hits,
                        on_boundary=hits > 0,
                    )
                )
    cols = ["env", "variant", "sigma", "default_sigma", "stream", "box", "seed"]
    cols += ["complete"]
    cols += ["n", *names]
    frame = pd.DataFrame(
        out, columns=[*cols, "q_suc", "q_rob", "n_bounds", "on_boundary"]
    )
    if frame.empty:  # typed columns: a boolean mask of no rows still selects rows
        return frame.astype(
            {
                "complete": bool,
                "on_boundary": bool,
                "default_sigma": bool,
                "stream": int,
                "seed": int,
            }
        )
    frame["_env"] = frame["env"].map(_env_key)
    frame = frame.sort_values(
        ["_env", "variant", "sigma", "stream", "box", "seed"], kind="stable"
    )
    return frame.drop(columns="_env").reset_index(drop=True)


#: The columns of a :func:`landscape` frame that are not design coordinates.
_LANDSCAPE_META = (
    "env",
    "variant",
    "sigma",
    "default_sigma",
    "stream",
    "box",
    "seed",
    "complete",
    "n",
    "q_suc",
    "q_rob",
    "n_bounds",
    "on_boundary",
)
#: The per-seed statistics of :func:`landscape_seeds` that :func:`landscape_effects`
#: tests: boundary minus interior, for success and q_rob (``d_suc``, ``d_rob``), the
#: rank correlation of q_rob and success (``rho``), and the boundary split into
#: corners and edges.
LANDSCAPE_STATISTICS: tuple[str, ...] = (
    "d_suc",
    "d_rob",
    "rho",
    "d_suc_corner",
    "d_suc_edge",
    "d_rob_corner",
    "d_rob_edge",
)


#: A landscape's cell: one policy variant of one env at one σ_ε on one seed stream,
#: over one (sub-)box.
_LANDSCAPE_CELL = ["env", "variant", "sigma", "stream", "box"]
#: The per-design measures of a landscape.
_LANDSCAPE_MEASURES = ("q_rob", "q_suc")


def _cell(key: tuple[Any, ...]) -> dict[str, Any]:
    """A ``groupby(_LANDSCAPE_CELL)`` key as the record's leading columns."""
    return dict(zip(_LANDSCAPE_CELL, key, strict=True))


def landscape_coordinates(frame: pd.DataFrame) -> list[str]:
    """The design coordinates of a :func:`landscape` frame that hold a value."""
    return [
        c for c in frame.columns if c not in _LANDSCAPE_META and frame[c].notna().any()
    ]


def landscape_means(
    frame: pd.DataFrame, *, w: float | None = None, complete_only: bool = True
) -> pd.DataFrame:
    """The mean landscape over seeds: one record per (env, variant, design).

    Args:
        frame: A :func:`landscape` frame.
        w: Also the objective S_w = w · q_suc + (1 − w) · q_rob of each seed,
            averaged (column ``s_w``; in [0, 1]).
        complete_only: Leave out partial units (default).

    Returns:
        Columns ``env``, ``variant``, ``sigma``, ``stream``, ``box``, the design's
        coordinates, ``n_bounds``, ``on_boundary``, ``n_seeds``, ``q_suc``,
        ``q_rob`` (means over seeds), their standard deviations over seeds
        ``q_suc_std``, ``q_rob_std``, and ``s_w`` (with ``w``). In grid order.

    Raises:
        ValueError: ``w`` outside [0, 1].
    """
    if w is not None and not 0.0 <= float(w) <= 1.0:
        raise ValueError(f"w must lie in [0, 1], got {w!r}")
    here = frame[frame["complete"]] if complete_only and not frame.empty else frame
    out = []
    for key, g in here.groupby(_LANDSCAPE_CELL, sort=False):
        coords = landscape_coordinates(g)
        by = g.groupby(coords, sort=False)
        m = by.agg(
            n_bounds=("n_bounds", "first"),
            on_boundary=("on_boundary", "first"),
            n_seeds=("seed", "nunique"),
            q_suc=("q_suc", "mean"),
            q_rob=("q_rob", "mean"),
            q_suc_std=("q_suc", "std"),
            q_rob_std=("q_rob", "std"),
        ).reset_index()
        if w is not None:
            m["s_w"] = float(w) * m["q_suc"] + (1.0 - float(w)) * m["q_rob"]
        for i, (col, value) in enumerate(_cell(key).items()):
            m.insert(i, col, value)
        out.append(m)
    if not out:
        cols = ["env", "variant", "sigma", "stream", "box", "n_bounds", "on_boundary"]
        cols += ["n_seeds", "q_suc"]
        return pd.DataFrame(columns=[*cols, "q_rob", "q_suc_std", "q_rob_std"])
    return pd.concat(out, ignore_index=True)


def landscape_peaks(frame: pd.DataFrame, *, w: float | None = None) -> pd.DataFrame:
    """Where each quantity of the mean landscape peaks: one record per (env, variant,
    σ_ε, stream, box, quantity) for ``q_suc``, ``q_rob`` and (with ``w``) ``s_w``.

    Args:
        frame: A :func:`landscape` frame (complete units only are read).
        w: Weight of success in S_w (in [0, 1]); ``None``: no S_w peak.

    Returns:
        Columns ``env``, ``variant``, ``sigma``, ``stream``, ``box``, ``peak_of``,
        the peak
        design's coordinates, its mean ``q_suc`` and ``q_rob`` and its
        ``n_bounds``. Of tied designs the first in grid order.
    """
    means = landscape_means(frame, w=w)
    quantities = ("q_suc", "q_rob") if w is None else ("q_suc", "q_rob", "s_w")
    names = landscape_coordinates(frame)
    out = []
    for key, g in means.groupby(_LANDSCAPE_CELL, sort=False):
        coords = [c for c in names if c in g and g[c].notna().any()]
        for q in quantities:
            best = g.loc[g[q].idxmax()]
            out.append(
                dict(
                    **_cell(key),
                    peak_of=q,
                    **{c: float(best[c]) for c in coords},
                    q_suc=float(best["q_suc"]),
                    q_rob=float(best["q_rob"]),
                    n_bounds=int(best["n_bounds"]),
                )
            )
    return pd.DataFrame(out)


def landscape_seeds(frame: pd.DataFrame, *, complete_only: bool = True) -> pd.DataFrame:
    """Per seed, what a landscape says about the box's boundary and about q_rob.

    For each (env, variant, σ_ε, stream, box, seed) of a :func:`landscape` frame, over
    its designs' means q_suc(d) and q_rob(d):

    * ``d_suc`` / ``d_rob``: mean over the designs on the boundary (``on_boundary``)
      minus mean over the designs inside;
    * ``d_suc_corner`` / ``d_rob_corner``: the same with only the corners (every
      coordinate on a bound) against the inside, and ``d_suc_edge`` / ``d_rob_edge``
      with the other boundary designs (NaN for a 1-D box, which has no edges);
    * ``rho``: Spearman's rank correlation of q_rob(d) and q_suc(d) over all designs
      (average ranks for ties; NaN when either is constant over the grid).

    Args:
        frame: A :func:`landscape` frame.
        complete_only: Leave out partial units (default).

    Returns:
        Columns ``env``, ``variant``, ``sigma``, ``stream``, ``box``, ``seed``,
        ``n_designs``, ``n_boundary``,
        ``q_suc``, ``q_rob`` (means over every design), then
        :data:`LANDSCAPE_STATISTICS`.
    """
    cols = ["env", "variant", "sigma", "stream", "box", "seed", "n_designs"]
    cols += ["n_boundary"]
    cols += ["q_suc", "q_rob"]
    here = frame[frame["complete"]] if complete_only and not frame.empty else frame
    coords = landscape_coordinates(frame)
    out = []
    for (*key, seed), g in here.groupby([*_LANDSCAPE_CELL, "seed"], sort=False):
        dims = int(g[coords].notna().any().sum())  # this env's coordinates
        inside = g[~g["on_boundary"]]
        corner = g[g["n_bounds"] == dims]
        edge = g[g["on_boundary"] & (g["n_bounds"] < dims)]
        rec: dict[str, Any] = dict(
            **_cell(tuple(key)),
            seed=int(seed),
            n_designs=len(g),
            n_boundary=int(g["on_boundary"].sum()),
            q_suc=float(g["q_suc"].mean()),
            q_rob=float(g["q_rob"].mean()),
        )
        for q, tag in (("q_suc", "suc"), ("q_rob", "rob")):
            base = float(inside[q].mean()) if len(inside) else math.nan
            for part, sub in (
                ("", g[g["on_boundary"]]),
                ("_corner", corner),
                ("_edge", edge),
            ):
                rec[f"d_{tag}{part}"] = (
                    float(sub[q].mean()) - base if len(sub) else math.nan
                )
        x, y = g["q_rob"].to_numpy(float), g["q_suc"].to_numpy(float)
        if len(g) > 2 and np.ptp(x) > 0 and np.ptp(y) > 0:
            rec["rho"] = float(stats.spearmanr(x, y).statistic)
        else:
            rec["rho"] = math.nan
        out.append(rec)
    return pd.DataFrame(out, columns=[*cols, *LANDSCAPE_STATISTICS])


def landscape_effects(
    frame: pd.DataFrame,
    *,
    seeds: Iterable[int] | None = None,
    complete_only: bool = True,
) -> pd.DataFrame:
    """The landscape's statistics over seeds, each with a two-sided one-sample t-test
    against 0 (the seed, one trained policy, is the unit of replication).

    Args:
        frame: A :func:`landscape` frame.
        seeds: Only these seeds (default: all).
        complete_only: Leave out partial units (default).

    Returns:
        Per (env, variant, σ_ε, stream, box, statistic of :data:`LANDSCAPE_STATISTICS`):
        ``n`` (seeds with a finite value; a seed whose success is constant over the
        grid has no ``rho``), ``mean`` (``diff``'s mean), ``std``, ``t``, ``p``.
    """
    per_seed = landscape_seeds(frame, complete_only=complete_only)
    if seeds is not None:
        per_seed = per_seed[per_seed["seed"].isin(_seed_set(seeds))]
    out = []
    for key, g in per_seed.groupby(_LANDSCAPE_CELL, sort=False):
        for name in LANDSCAPE_STATISTICS:
            out.append(dict(**_cell(key), statistic=name, **seed_test(g[name])))
    cols = ["env", "variant", "sigma", "stream", "box", "statistic", "n", "mean"]
    cols += ["std"]
    cols += ["t", "p"]
    return pd.DataFrame(out, columns=cols)


def _one_landscape(frame: pd.DataFrame, name: str) -> None:
    """Refuse a frame holding two landscapes of one env (they would be paired)."""
    if frame.empty:
        return
    cells = frame.groupby("env", sort=False)[_LANDSCAPE_CELL[1:]].nunique()
    many = cells[(cells > 1).any(axis=1)]
    if len(many):
        raise ValueError(
            f"{name} must hold one landscape (variant, sigma, stream, box) per env; "
            f"{list(many.index)} have several: select one first"
        )


def landscape_cross(
    a: pd.DataFrame,
    b: pd.DataFrame,
    /,
    *,
    x: str = "q_rob",
    y: str = "q_suc",
    complete_only: bool = True,
) -> pd.DataFrame:
    """Per seed, Spearman's ρ of one landscape's measure ``x`` and another's ``y``.

    ``a`` and ``b`` are :func:`landscape` frames of the same grid, one landscape
    per env each: say the training σ_ε's and a stronger one (does the q_rob that
    S_w reads predict success under strong disturbance?), or two seed streams at
    one σ_ε (the measures read from disjoint rollouts). For each (env, seed) both
    hold, the rank correlation over the designs both have of ``a``'s ``x``(d) and
    ``b``'s ``y``(d) (average ranks for ties; NaN with fewer than three designs or
    either constant). By default ``a``'s q_rob against ``b``'s success; given one
    frame twice that is :func:`landscape_seeds`' ``rho``. ``x = y = "q_suc"`` on two
    streams is the success landscape's test-retest reliability: how far the
    rollouts reproduce the designs' order at all.

    Args:
        a: The landscape whose ``x`` is read.
        b: The landscape whose ``y`` is read.
        x: ``"q_rob"`` (default) or ``"q_suc"``.
        y: ``"q_suc"`` (default) or ``"q_rob"``.
        complete_only: Leave out partial units (default).

    Returns:
        Columns ``env``, ``seed``, ``n_designs`` (designs in both), ``rho``.

    Raises:
        ValueError: A frame holds more than one landscape (variant, σ_ε, stream, box) of
            an env, or ``x`` or ``y`` is not a measure.
    """
    for name, measure in (("x", x), ("y", y)):
        if measure not in _LANDSCAPE_MEASURES:
            raise ValueError(
                f"{name} must be one of {list(_LANDSCAPE_MEASURES)}, got {measure!r}"
            )
    _one_landscape(a, "a")
    _one_landscape(b, "b")
    fa = a[a["complete"]] if complete_only and not a.empty else a
    fb = b[b["complete"]] if complete_only and not b.empty else b
    by_seed = dict(list(fb.groupby(["env", "seed"], sort=False)))
    out = []
    for (env, seed), ga in fa.groupby(["env", "seed"], sort=False):
        gb = by_seed.get((env, seed))
        if gb is None:
            continue
        coords = landscape_coordinates(ga)
        pair = (
            ga[[*coords, x]]
            .rename(columns={x: "_x"})
            .merge(gb[[*coords, y]].rename(columns={y: "_y"}), on=coords, how="inner")
        )
        u, v = pair["_x"].to_numpy(float), pair["_y"].to_numpy(float)
        ok = len(pair) > 2 and np.ptp(u) > 0 and np.ptp(v) > 0
        out.append(
            dict(
                env=env,
                seed=int(seed),
                n_designs=len(pair),
                rho=float(stats.spearmanr(u, v).statistic) if ok else math.nan,
            )
        )
    return pd.DataFrame(out, columns=["env", "seed", "n_designs", "rho"])


def landscape_trend(
    frame: pd.DataFrame,
    along: str,
    *,
    y: str = "q_suc",
    complete_only: bool = True,
) -> pd.DataFrame:
    """Per seed, Spearman's ρ of a measure against one design coordinate: does the
    measure rise or fall along it (say success along κ on a line of a sub-box)?

    Args:
        frame: A :func:`landscape` frame (any number of landscapes: one record per
            landscape and seed).
        along: The design coordinate.
        y: ``"q_suc"`` (default) or ``"q_rob"``.
        complete_only: Leave out partial units (default).

    Returns:
        Columns ``env``, ``variant``, ``sigma``, ``stream``, ``box``, ``seed``,
        ``n_designs``, ``rho`` (average ranks for ties; NaN with fewer than three
        designs, or the coordinate or the measure constant).

    Raises:
        ValueError: ``along`` is not a coordinate of the frame, or ``y`` is not a
            measure.
    """
    if y not in _LANDSCAPE_MEASURES:
        raise ValueError(f"y must be one of {list(_LANDSCAPE_MEASURES)}, got {y!r}")
    coords = landscape_coordinates(frame)
    if along not in coords:
        raise ValueError(f"{along!r} is not a design coordinate: {coords}")
    here = frame[frame["complete"]] if complete_only and not frame.empty else frame
    out = []
    for (*key, seed), g in here.groupby([*_LANDSCAPE_CELL, "seed"], sort=False):
        u, v = g[along].to_numpy(float), g[y].to_numpy(float)
        ok = len(g) > 2 and np.ptp(u) > 0 and np.ptp(v) > 0
        out.append(
            dict(
                **_cell(tuple(key)),
                seed=int(seed),
                n_designs=len(g),
                rho=float(stats.spearmanr(u, v).statistic) if ok else math.nan,
            )
        )
    return pd.DataFrame(out, columns=[*_LANDSCAPE_CELL, "seed", "n_designs", "rho"])


def seed_test(values: Iterable[float]) -> dict[str, float]:
    """A two-sided one-sample t-test against 0 of one value per seed (NaN left
    out): ``n``, ``mean``, ``std`` (over seeds), ``t``, ``p`` (NaN with fewer than
    two values or all equal). The test :func:`landscape_effects` makes."""
    v = np.asarray(list(values), dtype=float)
    r = _paired(v[np.isfinite(v)])
    return dict(n=int(r["n"]), mean=r["diff"], std=r["diff_std"], t=r["t"], p=r["p"])


def retest_seeds(root: Roots, *, envs: Iterable[str] | None = None) -> pd.DataFrame:
    """Per-seed Q_s5 and Q_e5 from the low-noise retests under ``<root>/retest``.

    ``root`` is one results tree or several (a seed retested in two is an error).

    A retest (:class:`~codesign.experiments.units.RetestUnit`) tests the d_i* of a
    Table I run over its first and last five iterations with ``n`` rollouts each
    (paper preset 400) instead of the protocol's 25.

    Returns:
        Columns ``env``, ``row``, ``seed``, ``complete``, ``n`` (rollouts a design),
        ``n_designs`` (distinct designs tested), ``q_s5``, ``q_e5`` (retested; NaN
        while partial), ``q_s5_protocol``, ``q_e5_protocol`` (the same
        iterations' test successes from the run's 25 rollouts) and ``sigma`` (the
        retest's σ_ε, the run's; NaN if the file does not say).
    """
    out = []
    for env, row, files in _seed_files(root, "retest", envs):
        for seed, path in files:
            data = _read_json(path)
            if data is None:
                continue
            # The stored iterations are the run's first and last k (all of them
            # when T < 2k): Q_s5 and Q_e5 of that series are the run's.
            y = [r["test_success_protocol"] for r in data.get("iterations", [])]
            k = int(data.get("unit", {}).get("k", FIRST_LAST_K))
            done = bool(data.get("complete"))
            out.append(
                dict(
                    env=env,
                    row=row,
                    seed=seed,
                    complete=done,
                    n=data.get("unit", {}).get("n"),
                    n_designs=len(data.get("designs", [])),
                    q_s5=float(data["q_s5"]) if done else math.nan,
                    q_e5=float(data["q_e5"]) if done else math.nan,
                    q_s5_protocol=q_s5(y, k),
                    q_e5_protocol=q_e5(y, k),
                    sigma=float(data.get("sigma", math.nan)),
                )
            )
    cols = ["env", "row", "seed", "complete", "n", "n_designs", "q_s5", "q_e5"]
    cols += ["q_s5_protocol", "q_e5_protocol", "sigma"]
    return pd.DataFrame(out, columns=cols)


def table1_seeds(
    root: Roots,
    *,
    envs: Iterable[str] | None = None,
    tol: float = N_ROLL_TOLERANCE,
    test: str = "protocol",
) -> pd.DataFrame:
    """Per-seed Table I quantities of every run in the tree.

    Args:
        root: The results tree, or several read as one (:data:`Roots`).
        envs: Environments (default: every one in the trees).
        tol: N_roll's tolerance.
        test: ``"protocol"``: Q_s5 and Q_e5 from the runs' own test successes (25
            rollouts a design); ``"retest"``: from their retests
            (:func:`retest_seeds`), keeping only the runs with a complete retest
            (N_roll and the rest still come from the run).

    Returns:
        Columns ``env``, ``row``, ``method``, ``seed``, ``complete``, ``iterations``,
        ``budget``, ``q_s5``, ``q_e5``, ``n_roll``, ``converged``,
        ``rollouts_total``.
    """
    if test not in ("protocol", "retest"):
        raise ValueError(f"test must be 'protocol' or 'retest', got {test!r}")
    if test == "retest":
        base = table1_seeds(root, envs=envs, tol=tol)
        re_ = retest_seeds(root, envs=envs)
        re_ = re_.loc[
            re_["complete"].astype(bool), ["env", "row", "seed", "q_s5", "q_e5"]
        ]
        merged = base.drop(columns=["q_s5", "q_e5"]).merge(
            re_, on=["env", "row", "seed"], how="inner"
        )
        return merged[base.columns].reset_index(drop=True)
    rows = []
    for (env, row), runs in load_table1_runs(root, envs=envs).items():
        spec = _ROW_BY_NAME.get(row)
        for seed, (res, done) in sorted(runs.items()):
            m = run_metrics(res, tol=tol, complete=done)
            rows.append(
                dict(
                    env=env,
                    row=row,
                    method=spec.method if spec else res.method,
                    seed=seed,
                    **m.__dict__,
                )
            )
    cols = ["env", "row", "method", "seed", "complete", "iterations", "budget"]
    cols += ["q_s5", "q_e5", "n_roll", "converged", "rollouts_total"]
    return pd.DataFrame(rows, columns=cols)


def iteration_seeds(
    root: Roots,
    *,
    envs: Iterable[str] | None = None,
    rows: Iterable[str] | None = None,
) -> pd.DataFrame:
    """Every iteration of every optimisation run under ``<root>/table1``, long format:
    the test success of d_i* (the protocol's test rollouts) as the search went on.

    Table I reads two windows of this curve (Q_s5, Q_e5); this is all of it, to read
    any other window (:func:`window_means`) or an effect over the budget.

    Args:
        root: The results tree, or several read as one (:data:`Roots`).
        envs: Environments (default: every one in the trees).
        rows: Only these rows (default: all).

    Returns:
        Columns ``env``, ``row``, ``method``, ``seed``, ``complete`` (the run's),
        ``iteration`` (from 0), ``test_success``, ``rollouts_total`` (charged up to
        the end of the iteration).
    """
    keep = None if rows is None else set(rows)
    out = []
    for (env, row), runs in load_table1_runs(root, envs=envs).items():
        if keep is not None and row not in keep:
            continue
        spec = _ROW_BY_NAME.get(row)
        for seed, (res, done) in runs.items():
            y, r = res.test_successes, res.rollouts_total
            method = spec.method if spec else res.method
            out += [
                dict(
                    env=env,
                    row=row,
                    method=method,
                    seed=seed,
                    complete=bool(done),
                    iteration=i,
                    test_success=float(y[i]),
                    rollouts_total=int(r[i]),
                )
                for i in range(len(y))
            ]
    cols = ["env", "row", "method", "seed", "complete", "iteration", "test_success"]
    return pd.DataFrame(out, columns=[*cols, "rollouts_total"])


def window_means(
    curves: pd.DataFrame, windows: Mapping[str, tuple[int, int]]
) -> pd.DataFrame:
    """Per run, the mean test success of d_i* over iteration windows.

    Args:
        curves: An :func:`iteration_seeds` frame.
        windows: ``{name: (start, stop)}``, iterations ``start`` to ``stop - 1`` (as
            ``range``); ``(0, 5)`` is Q_s5's window, ``(T - 5, T)`` Q_e5's of a run of
            T iterations.

    Returns:
        One row per run: ``env``, ``row``, ``method``, ``seed``, ``complete``, then
        one column per window (NaN where the run has none of its iterations; a run
        that stops inside a window is averaged over the iterations it has, and such
        a partial run is not ``complete``). :func:`row_contrast` takes it, a window's
        name as ``metric``.

    Raises:
        ValueError: On an empty window or a name that is one of the frame's columns.
    """
    keys = ["env", "row", "method", "seed", "complete"]
    for name, (start, stop) in windows.items():
        if name in keys or name in curves.columns:
            raise ValueError(f"window name {name!r} is a column name; choose another")
        if not 0 <= start < stop:
            raise ValueError(
                f"window {name!r}: need 0 <= start < stop, got {start, stop}"
            )
    out = curves[keys].drop_duplicates().reset_index(drop=True)
    for name, (start, stop) in windows.items():
        inside = curves[(curves["iteration"] >= start) & (curves["iteration"] < stop)]
        means = inside.groupby(keys[:4])["test_success"].mean().rename(name)
        out = out.merge(means.reset_index(), on=keys[:4], how="left")
    return out


def bootstrap_ci(
    values: Series,
    *,
    n_resamples: int = BOOTSTRAP_RESAMPLES,
    level: float = BOOTSTRAP_LEVEL,
    seed: int = BOOTSTRAP_SEED,
) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of the mean over seeds.

    Args:
        values: One value per seed (NaNs are dropped).
        n_resamples: Bootstrap resamples (seeds drawn with replacement).
        level: Confidence level in (0, 1).
        seed: Seed of ``numpy.random.default_rng``: the same call gives the same CI.

    Returns:
        ``(low, high)``; ``(nan, nan)`` with fewer than two values (a single seed
        has no spread to resample).
    """
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level}")
    if n_resamples < 1:
        raise ValueError(f"n_resamples must be >= 1, got {n_resamples}")
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size < 2:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, x.size, size=(n_resamples, x.size))].mean(axis=1)
    alpha = 0.5 * (1.0 - level)
    lo, hi = np.quantile(means, [alpha, 1.0 - alpha])
    return float(lo), float(hi)


def table1(
    root: Roots,
    *,
    envs: Iterable[str] | None = None,
    tol: float = N_ROLL_TOLERANCE,
    include_partial: bool = False,
    n_resamples: int = BOOTSTRAP_RESAMPLES,
    level: float = BOOTSTRAP_LEVEL,
    seed: int = BOOTSTRAP_SEED,
    test: str = "protocol",
    rows: Sequence[str] | None = None,
    seeds: Iterable[int] | None = None,
) -> pd.DataFrame:
    """Table I: per row and env, Q_s5, Q_e5 and N̄_roll over seeds, beside the paper's.

    ``test="retest"`` takes Q_s5 and Q_e5 from the low-noise retests instead of the
    runs' 25-rollout tests, over the seeds that have one (:func:`table1_seeds`).
    ``rows`` picks the rows (default: the paper's seven; the factorial's off-paper
    rows, which share the tree, only when named).
    ``root`` may be several trees read as one (:data:`Roots`): e.g. the paper's
    five seeds and more seeds of some rows kept in a tree of their own.
    ``seeds`` keeps only those seeds (default: every seed there), e.g. the same ten
    seeds for every row when some rows have more.

    Only complete runs count unless ``include_partial`` (then a partial run's "last
    five" are the last five it has, a provisional number). Every row of
    :data:`~codesign.experiments.paper.PAPER_ROWS` appears for every env in the tree
    (or in ``envs``), with ``n_seeds = 0`` where nothing is there yet.

    Returns:
        One row per (row, env): ``row``, ``method``, ``w_lt1``, ``beta``, ``env``,
        ``n_seeds``, ``seeds`` (list), ``n_partial`` (runs left out as partial), and for
        ``q`` in ``q_s5``, ``q_e5``, ``n_roll``: ``{q}_mean``, ``{q}_std``,
        ``{q}_ci_low``, ``{q}_ci_high``; ``n_roll_censored``; ``paper_q_s5_mean``,
        ``paper_q_s5_std``, ``paper_q_e5_mean``, ``paper_q_e5_std``; ``iterations``
        (median T) and ``rollouts_total`` (median).
    """
    per_seed = table1_seeds(root, envs=envs, tol=tol, test=test)
    if seeds is not None:
        keep = _seed_set(seeds)
        per_seed = per_seed.loc[per_seed["seed"].isin(keep)]
    env_list = _envs(_roots(root), "table1", envs)
    rows = [r.name for r in PAPER_ROWS] if rows is None else list(rows)
    out = []
    for row in rows:
        spec = _ROW_BY_NAME.get(row)
        for env in env_list:
            cell = per_seed[(per_seed["env"] == env) & (per_seed["row"] == row)]
            used = cell if include_partial else cell.loc[cell["complete"].astype(bool)]
            rec: dict[str, Any] = dict(
                row=row,
                method=spec.method if spec else None,
                w_lt1=spec.w_lt1 if spec else None,
                beta=spec.beta if spec else None,
                env=env,
                n_seeds=len(used),
                seeds=sorted(int(s) for s in used["seed"]),
                n_partial=int((~cell["complete"].astype(bool)).sum()),
            )
            for q in ("q_s5", "q_e5", "n_roll"):
                x = used[q].to_numpy(dtype=float)
                rec[f"{q}_mean"], rec[f"{q}_std"] = _mean_std(x)
                rec[f"{q}_ci_low"], rec[f"{q}_ci_high"] = bootstrap_ci(
                    x, n_resamples=n_resamples, level=level, seed=seed
                )
            rec["n_roll_censored"] = int((~used["converged"].astype(bool)).sum())
            paper = PAPER_TABLE1.get(row, {}).get(env)
            rec["paper_q_s5_mean"], rec["paper_q_s5_std"] = (
                paper.q_s5 if paper else (math.nan, math.nan)
            )
            rec["paper_q_e5_mean"], rec["paper_q_e5_std"] = (
                paper.q_e5 if paper else (math.nan, math.nan)
            )
            rec["iterations"] = float(used["iterations"].median()) if len(used) else 0
            rec["rollouts_total"] = (
                float(used["rollouts_total"].median()) if len(used) else math.nan
            )
            out.append(rec)
    return pd.DataFrame(out, columns=_TABLE1_COLUMNS)


_TABLE1_COLUMNS = [
    "row",
    "method",
    "w_lt1",
    "beta",
    "env",
    "n_seeds",
    "seeds",
    "n_partial",
    *(f"{q}_{s}" for q in ("q_s5", "q_e5", "n_roll") for s in _STATS),
    "n_roll_censored",
    "paper_q_s5_mean",
    "paper_q_s5_std",
    "paper_q_e5_mean",
    "paper_q_e5_std",
    "iterations",
    "rollouts_total",
]


def paper_shortfalls(
    table: pd.DataFrame, *, paper_seeds: int = PAPER_SEEDS
) -> pd.DataFrame:
    """The cells of a :func:`table1` frame whose mean is below the paper's, with a test.

    Per cell with data and a paper value, per quantity (Q_s5, Q_e5), where our mean is
    below the paper's: the shortfall and a one-sided Welch t-test from the two cells'
    summary statistics (``scipy.stats.ttest_ind_from_stats``; ours over ``n_seeds``,
    the paper's over ``paper_seeds`` with the std it prints), H1 ours below the
    paper's. A small p says a shortfall is more than the two tables' spread over
    seeds would give; with one seed of ours (no std) it is NaN.

    Returns:
        One row per short cell and quantity: ``row``, ``env``, ``quantity``, ``ours``,
        ``ours_std``, ``n_seeds``, ``paper``, ``paper_std``, ``shortfall`` (paper −
        ours, > 0), ``welch_t`` and ``welch_p``; ordered as the table, Q_s5 first.
    """
    if paper_seeds < 2:
        raise ValueError(f"paper_seeds must be >= 2, got {paper_seeds}")
    out = []
    cells = table[table["n_seeds"] > 0]
    for q in ("q_s5", "q_e5"):
        for r in cells.itertuples(index=False):
            ours, paper = getattr(r, f"{q}_mean"), getattr(r, f"paper_{q}_mean")
            # A mean equal to the paper's is not short, though its floating-point sum
            # can land an ulp below (525 / 625 gives 0.8399999999999999); NaN (no
            # paper value) is not a shortfall either.
            if not ours < paper - 1e-9:
                continue
            ours_std, paper_std = getattr(r, f"{q}_std"), getattr(r, f"paper_{q}_std")
            t = p = math.nan
            if r.n_seeds > 1:
                with np.errstate(divide="ignore", invalid="ignore"):
                    res = stats.ttest_ind_from_stats(
                        ours,
                        ours_std,
                        r.n_seeds,
                        paper,
                        paper_std,
                        paper_seeds,
                        equal_var=False,
                        alternative="less",
                    )
                t, p = float(res.statistic), float(res.pvalue)
            out.append(
                dict(
                    row=r.row,
                    env=r.env,
                    quantity=q,
                    ours=ours,
                    ours_std=ours_std,
                    n_seeds=int(r.n_seeds),
                    paper=paper,
                    paper_std=paper_std,
                    shortfall=paper - ours,
                    welch_t=t,
                    welch_p=p,
                )
            )
    cols = ["row", "env", "quantity", "ours", "ours_std", "n_seeds", "paper"]
    cols += ["paper_std", "shortfall", "welch_t", "welch_p"]
    return pd.DataFrame(out, columns=cols)


def n_roll_summary(
    table: pd.DataFrame, *, rows: Iterable[str] | None = None
) -> pd.DataFrame:
    """One N̄_roll per method, as the paper reports it, from a :func:`table1` frame.

    Per method, the cells of its rows (default: its w < 1 rows; for MTBO both β) are
    averaged per env, then over the envs that have data. Seeds behind each cell and
    censored seeds are summed.

    Returns:
        One row per method: ``method``, ``n_roll`` (mean over envs), one column
        ``n_roll_<Env>`` per env, ``n_envs``, ``n_seeds``, ``n_censored`` and
        ``paper_n_roll``.
    """
    if rows is None:
        rows = [r.name for r in PAPER_ROWS if r.w_lt1]
    rows = set(rows)
    t = table[table["row"].isin(rows) & (table["n_seeds"] > 0)]
    out = []
    for method in ("mtbo", "bo", "ga"):
        m = t[t["method"] == method]
        per_env = m.groupby("env", sort=False)["n_roll_mean"].mean()
        rec: dict[str, Any] = dict(
            method=method,
            n_roll=float(per_env.mean()) if len(per_env) else math.nan,
        )
        for env, v in per_env.items():
            rec[f"n_roll_{env}"] = float(v)
        rec.update(
            n_envs=len(per_env),
            n_seeds=int(m["n_seeds"].sum()),
            n_censored=int(m["n_roll_censored"].sum()),
            paper_n_roll=PAPER_N_ROLL[method],
        )
        out.append(rec)
    return pd.DataFrame(out)


# =====================================================================================
# The paper's claims as tests
# =====================================================================================
def _permutation(n_a: int, n_b: int) -> stats.PermutationMethod:
    """Exact enumeration for small groups, else a seeded random permutation test."""
    if math.comb(n_a + n_b, n_a) <= EXACT_PERMUTATION_MAX:
        return stats.PermutationMethod(n_resamples=np.inf)
    return stats.PermutationMethod(
        n_resamples=PERMUTATION_RESAMPLES,
        rng=np.random.default_rng(PERMUTATION_SEED),
    )


def _two_sample(a: np.ndarray, b: np.ndarray, alternative: str) -> dict[str, float]:
    """Welch's t and permutation Mann–Whitney U (:func:`_permutation`), one-sided."""
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    out = dict(welch_t=math.nan, welch_p=math.nan, mwu_u=math.nan, mwu_p=math.nan)
    if a.size < 2 or b.size < 2:  # no spread in a group: no test
        return out
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        t = stats.ttest_ind(a, b, equal_var=False, alternative=alternative)
    out["welch_t"], out["welch_p"] = float(t.statistic), float(t.pvalue)
    u = stats.mannwhitneyu(
        a, b, alternative=alternative, method=_permutation(a.size, b.size)
    )
    out["mwu_u"], out["mwu_p"] = float(u.statistic), float(u.pvalue)
    return out


def _gehan(
    a: np.ndarray, a_event: np.ndarray, b: np.ndarray, b_event: np.ndarray
) -> tuple[float, float]:
    """Gehan's generalised Wilcoxon test of right-censored times, H1 ``a`` sooner.

    A pair scores 1 for the run known to come first: one that reached its target at
    ``t`` comes before any run still short of it at a later time (or censored at ``t``
    itself); a pair whose order censoring hides scores 0. The statistic is the sum over
    ``a`` of each run's (runs known to come after it) − (runs known to come before it),
    counted over both groups (Mantel's scores), so that a label permutation
    (:func:`_permutation`'s, exact for small groups) gives its null distribution.
    Returns ``(statistic, one-sided p)``; NaN without runs in either group, and p NaN
    with fewer than two runs in either (as for the other two-sample tests).
    """
    if not a.size or not b.size:
        return math.nan, math.nan
    t = np.concatenate([a, b])
    event = np.concatenate([a_event, b_event]).astype(bool)
    before = event[:, None] & (
        (t[:, None] < t[None, :]) | ((t[:, None] == t[None, :]) & ~event[None, :])
    )  # before[i, j]: run i is known to come before run j
    score = before.sum(1) - before.sum(0)
    sa, sb = score[: a.size].astype(float), score[a.size :].astype(float)
    if np.all(score == score[0]) or a.size < 2 or b.size < 2:
        return float(sa.sum()), math.nan  # nothing ordered, or no spread in a group
    method = _permutation(a.size, b.size)
    res = stats.permutation_test(
        (sa, sb),
        lambda x, y, axis: np.sum(x, axis=axis),
        permutation_type="independent",
        vectorized=True,
        n_resamples=method.n_resamples,
        rng=method.rng,
        alternative="greater",
    )
    return float(res.statistic), float(res.pvalue)


def claim_a(
    root: Roots,
    *,
    envs: Iterable[str] | None = None,
    metrics: Sequence[str] = ("q_e5", "q_s5"),
    per_seed: pd.DataFrame | None = None,
    pairs: Mapping[str, tuple[str, str]] | None = None,
) -> pd.DataFrame:
    """Claim (a): w < 1 gives higher test success than w = 1, per method and env.

    Per seed Q_e5 (and Q_s5) of complete runs; H1: w < 1 greater (one-sided). MTBO is
    compared at β = 1 (both its w rows have β = 1).

    Args:
        pairs: Per method, its (w < 1, w = 1) rows (default: Table I's β = 1 rows;
            :data:`STRONG_PAIRS`: the same comparison with the designs optimised
            under strong disturbance).

    Returns:
        One row per (method, env, metric): ``n_wlt1``, ``n_w1``, ``mean_wlt1``,
        ``mean_w1``, ``diff``, ``welch_t``, ``welch_p``, ``mwu_u``, ``mwu_p``.
    """
    if per_seed is None:
        per_seed = table1_seeds(root, envs=envs)
    done = per_seed.loc[per_seed["complete"].astype(bool)]
    if pairs is None:
        pairs = {m: (f"{m}_wlt1_b1", f"{m}_w1_b1") for m in ("mtbo", "bo", "ga")}
    env_list = sorted(set(per_seed["env"]), key=_env_key)
    out = []
    for method, (lt1, eq1) in pairs.items():
        for env in env_list:
            for metric in metrics:
                a = done[(done["env"] == env) & (done["row"] == lt1)][metric]
                b = done[(done["env"] == env) & (done["row"] == eq1)][metric]
                a, b = a.to_numpy(dtype=float), b.to_numpy(dtype=float)
                out.append(
                    dict(
                        method=method,
                        env=env,
                        metric=metric,
                        n_wlt1=a.size,
                        n_w1=b.size,
                        mean_wlt1=a.mean() if a.size else math.nan,
                        mean_w1=b.mean() if b.size else math.nan,
                        diff=(a.mean() - b.mean()) if a.size and b.size else math.nan,
                        **_two_sample(a, b, "greater"),
                    )
                )
    return pd.DataFrame(out)


def _factorial_frame(
    root: Roots,
    envs: Iterable[str] | None,
    test: str,
    per_seed: pd.DataFrame | None,
) -> pd.DataFrame:
    if per_seed is None:
        per_seed = table1_seeds(root, envs=envs, test=test)
    return per_seed.loc[per_seed["complete"].astype(bool)]


def factorial_cells(
    root: Roots,
    *,
    envs: Iterable[str] | None = None,
    test: str = "retest",
    per_seed: pd.DataFrame | None = None,
    strong: bool = False,
) -> pd.DataFrame:
    """The claim (a) factorial's 2 x 2 cells (w x policy) per method and env.

    Per method at β = 1: the paper's (w < 1, ``rob1-pert1``) and (w = 1,
    ``rob0-pert1``) rows and the off-paper (w < 1, ``rob0-pert1``) and (w = 1,
    ``rob1-pert1``) rows (:data:`~codesign.experiments.config.FACTORIAL_ROWS`).

    Args:
        root: The results tree.
        envs: Environments (default: every one in the tree).
        test: ``"retest"`` (default: Q_s5 and Q_e5 from the low-noise retests) or
            ``"protocol"`` (the runs' own 25-rollout tests).
        per_seed: A :func:`table1_seeds` frame to use instead of reading ``root``.
        strong: The four cells optimised and tested under strong disturbance instead
            (:func:`~codesign.experiments.config.factorial_rows` with ``strong``).

    Returns:
        One row per (method, env, w_lt1, policy) with data: ``row``, ``n_seeds``,
        ``seeds``, ``q_s5_mean``, ``q_s5_std``, ``q_e5_mean``, ``q_e5_std``.
    """
    done = _factorial_frame(root, envs, test, per_seed)
    out = []
    for method in FACTORIAL_METHODS:
        for env in sorted(set(done["env"]), key=_env_key):
            for (w_lt1, policy), row in factorial_rows(method, strong=strong).items():
                cell = done[(done["env"] == env) & (done["row"] == row)]
                if cell.empty:
                    continue
                rec: dict[str, Any] = dict(
                    method=method,
                    env=env,
                    w_lt1=w_lt1,
                    policy=policy,
                    row=row,
                    n_seeds=len(cell),
                    seeds=sorted(int(x) for x in cell["seed"]),
                )
                for q in ("q_s5", "q_e5"):
                    rec[f"{q}_mean"], rec[f"{q}_std"] = _mean_std(
                        cell[q].to_numpy(dtype=float)
                    )
                out.append(rec)
    cols = ["method", "env", "w_lt1", "policy", "row", "n_seeds", "seeds"]
    return pd.DataFrame(
        out, columns=[*cols, "q_s5_mean", "q_s5_std", "q_e5_mean", "q_e5_std"]
    )


#: The factorial's contrasts: name -> (+1 cells, -1 cells), cells (w < 1?, policy);
#: a side of two cells is their per-seed mean.
FACTORIAL_CONTRASTS: dict[str, tuple[tuple[tuple[bool, str], ...], ...]] = {
    "objective | rob1-pert1": (((True, "rob1-pert1"),), ((False, "rob1-pert1"),)),
    "objective | rob0-pert1": (((True, "rob0-pert1"),), ((False, "rob0-pert1"),)),
    "policy | w<1": (((True, "rob1-pert1"),), ((True, "rob0-pert1"),)),
    "policy | w=1": (((False, "rob1-pert1"),), ((False, "rob0-pert1"),)),
    "objective (main)": (
        ((True, "rob1-pert1"), (True, "rob0-pert1")),
        ((False, "rob1-pert1"), (False, "rob0-pert1")),
    ),
    "policy (main)": (
        ((True, "rob1-pert1"), (False, "rob1-pert1")),
        ((True, "rob0-pert1"), (False, "rob0-pert1")),
    ),
    "paper's contrast": (((True, "rob1-pert1"),), ((False, "rob0-pert1"),)),
}


def claim_a_factorial(
    root: Roots,
    *,
    envs: Iterable[str] | None = None,
    metrics: Sequence[str] = ("q_e5", "q_s5"),
    test: str = "retest",
    per_seed: pd.DataFrame | None = None,
    strong: bool = False,
) -> pd.DataFrame:
    """Claim (a) taken apart: the objective's and the policy's effects per method, env.

    The paper's contrast (w < 1 with the ``rob1-pert1`` policy against w = 1 with
    ``rob0-pert1``) changes both. With the factorial's four cells
    (:func:`factorial_cells`) each factor's effect is measured at each level of the
    other (``"objective | <policy>"``: w < 1 minus w = 1 with that policy;
    ``"policy | w<1"`` / ``"policy | w=1"``: ``rob1-pert1`` minus ``rob0-pert1``) and
    as a main effect (each side the per-seed mean of its two cells).

    Seeds pair the cells: the same seed index is the same training seed and the same
    test rollout seeds (for the objective effect at a fixed policy, the same policy
    too). Each contrast is the per-seed difference over the seeds that have all the
    cells it needs, tested with a two-sided paired t-test (H0: no effect). The
    contrasts and the test were fixed before any off-paper result existed. With
    ``strong``, the same on the four cells optimised and tested under strong
    disturbance (:data:`~codesign.experiments.config.STRONG_ROWS` and
    :data:`~codesign.experiments.config.STRONG_FACTORIAL_ROWS`), whose retests are at
    that disturbance.

    Returns:
        One row per (method, env, metric, contrast) where the method has a run:
        ``n`` (paired seeds), ``diff``
        (mean per-seed difference), ``diff_std``, ``t``, ``p`` (two-sided; NaN with
        fewer than two seeds or differences without spread).
    """
    done = _factorial_frame(root, envs, test, per_seed)
    out = []
    for method in FACTORIAL_METHODS:
        rows = factorial_rows(method, strong=strong)
        for env in sorted(set(done["env"]), key=_env_key):
            here = done[done["env"] == env]
            if not here["row"].isin(list(rows.values())).any():
                continue  # the method has no factorial run on this env
            for metric in metrics:
                for name in FACTORIAL_CONTRASTS:
                    d = _contrast_by_seed(here, method, metric, name, strong=strong)
                    out.append(
                        dict(
                            method=method,
                            env=env,
                            metric=metric,
                            contrast=name,
                            **_paired(np.array(list(d.values()), dtype=float)),
                        )
                    )
    cols = ["method", "env", "metric", "contrast", "n", "diff", "diff_std", "t", "p"]
    return pd.DataFrame(out, columns=cols)


def row_contrast(
    per_seed: pd.DataFrame,
    plus: str | Sequence[str],
    minus: str | Sequence[str],
    *,
    env: str | None = None,
    metric: str = "q_e5",
    seeds: Iterable[int] | None = None,
    level: float = 0.95,
) -> dict[str, Any]:
    """Any two sets of rows against each other, paired by seed.

    The factorial's contrasts (:func:`claim_a_factorial`) compare the cells of one
    method; this compares whatever rows are asked for, across methods too (say, one
    search's w = 1 row against the mean of two others'). A side of several rows is
    their per-seed mean. Seeds pair the rows as in the factorial: the same seed index
    is the same training seed, hence the same policy for rows of the same training
    variant, and the same test rollout seeds.

    Args:
        per_seed: A :func:`table1_seeds` or :func:`window_means` frame (incomplete
            runs are left out).
        plus, minus: A row name or several.
        env: The env to read, short or full id; needed when ``per_seed`` holds several.
        metric: The column to contrast: ``"q_e5"`` (default), ``"q_s5"``, or a
            window of :func:`window_means` (whose frame ``per_seed`` then is).
        seeds: Only these seeds (default: every seed that has all the rows).
        level: The confidence level of the interval on the mean difference.

    Returns:
        ``plus`` and ``minus`` (the rows joined by ``" + "``), ``n`` (the paired
        seeds), ``seeds``, ``by_seed`` (seed -> difference, to combine contrasts
        seed by seed), ``diff`` (mean per-seed difference), ``diff_std``, ``t``,
        ``p`` (two-sided paired t; NaN with fewer than two seeds or no spread),
        ``ci_low`` and ``ci_high`` (Student's t interval at ``level``; NaN with fewer
        than two seeds).

    Raises:
        ValueError: On an unknown metric, an empty side, a row that occurs on both
            sides, a missing or unknown env, or a row ``per_seed`` does not hold.
    """
    if metric not in per_seed.columns:
        raise ValueError(
            f"metric {metric!r} is not a column of per_seed (it has "
            f"{[c for c in per_seed.columns if c not in ('env', 'row', 'seed')]})"
        )
    sides = [
        [plus] if isinstance(plus, str) else list(plus),
        [minus] if isinstance(minus, str) else list(minus),
    ]
    if not sides[0] or not sides[1]:
        raise ValueError("each side needs at least one row")
    if set(sides[0]) & set(sides[1]):
        raise ValueError(f"rows on both sides: {sorted(set(sides[0]) & set(sides[1]))}")
    done = per_seed.loc[per_seed["complete"].astype(bool)]
    envs = sorted(set(done["env"]))
    if env is None:
        if len(envs) != 1:
            raise ValueError(f"per_seed holds {len(envs)} envs {envs}: pass env=")
        env = envs[0]
    env = short_name(env)
    if env not in envs:
        raise ValueError(f"no complete run of env {env!r} in per_seed (it has {envs})")
    here = done[done["env"] == env]
    by_row = {}
    for row in (*sides[0], *sides[1]):
        vals = here[here["row"] == row].set_index("seed")[metric]
        if vals.empty:
            raise ValueError(f"no complete run of row {row!r} on {env}")
        by_row[row] = vals
    common = set.intersection(*(set(int(s) for s in v.index) for v in by_row.values()))
    if seeds is not None:
        common &= _seed_set(seeds)
    keep = sorted(common)
    d = np.array(
        [
            np.mean([float(by_row[r][s]) for r in sides[0]])
            - np.mean([float(by_row[r][s]) for r in sides[1]])
            for s in keep
        ],
        dtype=float,
    )
    rec: dict[str, Any] = dict(
        plus=" + ".join(sides[0]),
        minus=" + ".join(sides[1]),
        seeds=keep,
        by_seed=dict(zip(keep, d.tolist(), strict=True)),
        **paired_differences(d, level=level),
    )
    return rec


# =====================================================================================
# Stress: Q_e5 of the factorial's runs against the test disturbance
# =====================================================================================
def _stress_point(
    env: str, row: str, seed: int, data: dict[str, Any]
) -> dict[str, Any]:
    """One stress unit's file as a :func:`stress_seeds` row."""
    done = bool(data.get("complete"))
    return dict(
        env=env,
        row=row,
        seed=seed,
        sigma=float(data["unit"]["sigma"]),
        source="stress",
        complete=done,
        n=data["unit"].get("n"),
        n_designs=len(data.get("designs", [])),
        q_e5=float(data["q_e5"]) if done else math.nan,
    )


def window_seeds(
    root: Roots,
    *,
    envs: Iterable[str] | None = None,
    rows: Iterable[str] | None = None,
) -> pd.DataFrame:
    """Per run and window, the mean retested test success of d_i* over an iteration
    window (the ``retest`` kind's ``--windows``;
    :class:`~codesign.experiments.units.WindowRetestUnit`).

    Args:
        root: The results tree, or several read as one (:data:`Roots`).
        envs: Environments (default: every one in the trees).
        rows: Only these rows (default: all).

    Returns:
        Columns ``env``, ``row``, ``method``, ``seed``, ``start``, ``stop``,
        ``window`` (``"<start>-<stop>"``), ``complete``, ``n`` (rollouts a
        design), ``n_designs``, ``mean`` (retested; NaN while partial) and
        ``mean_protocol`` (the same iterations' test successes from the run's 25
        rollouts). :func:`window_frame` turns it into one column per window for
        :func:`row_contrast`.

    Raises:
        ValueError: A run's window is in two of the trees.
    """
    keep = None if rows is None else set(rows)
    known = [r.name for r in PAPER_ROWS]
    out = []
    for env, row, seed, path in _seed_dir_files(
        root, "window", envs, known, _WINDOW_RE
    ):
        if keep is not None and row not in keep:
            continue  # before reading the file
        match = _WINDOW_RE.match(path.name)
        data = _read_json(path)
        if match is None or data is None:
            continue
        spec = DESIGN_ROWS.get(row)
        done = bool(data.get("complete"))
        out.append(
            dict(
                env=env,
                row=row,
                method=spec.method if spec else "",
                seed=seed,
                start=int(match.group(1)),
                stop=int(match.group(2)),
                window=f"{match.group(1)}-{match.group(2)}",
                complete=done,
                n=data.get("unit", {}).get("n"),
                n_designs=len(data.get("designs", [])),
                mean=data.get("mean", math.nan) if done else math.nan,
                mean_protocol=data.get("mean_protocol", math.nan),
            )
        )
    cols = ["env", "row", "method", "seed", "start", "stop", "window", "complete"]
    return pd.DataFrame(out, columns=[*cols, "n", "n_designs", "mean", "mean_protocol"])


def window_frame(
    windows: pd.DataFrame,
    *,
    value: str = "mean",
    retest: pd.DataFrame | None = None,
) -> pd.DataFrame:
    """:func:`window_seeds` as one row per run and one column per window (named
    ``"<start>-<stop>"``), as :func:`row_contrast` takes it (``metric`` = a window's
    name); a run is ``complete`` when all its windows are.

    Args:
        windows: A :func:`window_seeds` frame.
        value: ``"mean"`` (the retest's rollouts, default) or ``"mean_protocol"``
            (the run's own 25).
        retest: A :func:`retest_seeds` frame to join, for the runs' ``q_s5`` and
            ``q_e5`` beside their windows: retested with ``value="mean"``, the
            protocol's (``q_s5_protocol``, ``q_e5_protocol``) with
            ``"mean_protocol"``. A run is then ``complete`` when its retest is too;
            a run without one is left out.

    Raises:
        ValueError: On another ``value``.
    """
    if value not in ("mean", "mean_protocol"):
        raise ValueError(f"value is 'mean' or 'mean_protocol', not {value!r}")
    keys = ["env", "row", "method", "seed"]
    if windows.empty:
        wide = pd.DataFrame(columns=[*keys, "complete"])
    else:
        # unstack, not pivot_table: pivot_table(dropna=False) would make every
        # combination of the keys' values, a row's run under every method.
        wide = windows.set_index([*keys, "window"])[value].unstack("window")
        wide.columns = [str(c) for c in wide.columns]
        done = windows.groupby(keys)["complete"].all().rename("complete")
        wide = wide.join(done).reset_index()
    if retest is None:
        return wide
    suffix = "" if value == "mean" else "_protocol"
    ends = retest[["env", "row", "seed", "complete", f"q_s5{suffix}", f"q_e5{suffix}"]]
    ends = ends.rename(
        columns={
            "complete": "retest_complete",
            f"q_s5{suffix}": "q_s5",
            f"q_e5{suffix}": "q_e5",
        }
    )
    out = wide.merge(ends, on=["env", "row", "seed"], how="inner")
    out["complete"] = out["complete"].astype(bool) & out["retest_complete"].astype(bool)
    return out.drop(columns="retest_complete")


def stress_seeds(
    root: Roots,
    *,
    envs: Iterable[str] | None = None,
    with_retest: bool = True,
) -> pd.DataFrame:
    """Per-seed Q_e5 of every run at each tested σ_ε.

    The points are the ``stress`` kind's
    (:class:`~codesign.experiments.units.StressUnit`: the d_i* of the last five
    iterations tested at a σ_ε of its own) and, with ``with_retest``, the retests'
    Q_e5 at the run's own σ_ε (the same rollouts, so the same protocol).

    ``root`` is one results tree or several.

    Returns:
        Columns ``env``, ``row``, ``seed``, ``sigma``, ``source`` (``"stress"`` or
        ``"retest"``), ``complete``, ``n`` (rollouts a design), ``n_designs``,
        ``q_e5`` (NaN while partial). Sorted by env, row, seed and σ_ε.

    Raises:
        ValueError: A seed's point at one σ_ε (or its retest) is in two of the trees.
    """
    roots = _roots(root)
    out: list[dict[str, Any]] = []
    known = [r.name for r in PAPER_ROWS]
    for env, row, seed, path in _sigma_files(roots, "stress", envs, known):
        data = _read_json(path)
        if data is not None:
            out.append(_stress_point(env, row, seed, data))
    if with_retest:
        re_ = retest_seeds(roots, envs=envs)
        for r in re_[re_["sigma"].notna()].itertuples(index=False):
            out.append(
                dict(
                    env=r.env,
                    row=r.row,
                    seed=int(r.seed),
                    sigma=float(r.sigma),
                    source="retest",
                    complete=bool(r.complete),
                    n=r.n,
                    n_designs=r.n_designs,
                    q_e5=float(r.q_e5),
                )
            )
    cols = ["env", "row", "seed", "sigma", "source", "complete", "n", "n_designs"]
    frame = pd.DataFrame(out, columns=[*cols, "q_e5"])
    if frame.empty:
        return frame
    frame["_env"] = frame["env"].map(_env_key)
    frame = frame.sort_values(["_env", "row", "seed", "sigma"], kind="stable")
    return frame.drop(columns="_env").reset_index(drop=True)


def training_sigmas(per_seed: pd.DataFrame) -> dict[str, float]:
    """Per env, the σ_ε the Table I runs optimised at: their retests' in a
    :func:`stress_seeds` frame (the retests of the strong rows, those with
    :attr:`~codesign.experiments.config.Table1Row.strong`, at the top of the sweep, do
    not count)."""
    own = per_seed[
        (per_seed["source"] == "retest") & ~per_seed["row"].isin(_STRONG_ALL)
    ]
    return {
        str(env): float(group["sigma"].iloc[0])
        for env, group in own.groupby("env", sort=False)
    }


def _at_sigma(per_seed: pd.DataFrame, sigma: float) -> pd.DataFrame:
    """The complete points of one σ_ε (to 2 decimals, as the files name them)."""
    at = per_seed[(per_seed["sigma"] - sigma).abs() < 5e-3]
    return at.loc[at["complete"].astype(bool)]


def stress_cells(
    root: Roots,
    *,
    envs: Iterable[str] | None = None,
    per_seed: pd.DataFrame | None = None,
) -> pd.DataFrame:
    """The factorial's cells (:func:`factorial_cells`) at each tested σ_ε: Q_e5.

    Returns:
        One row per (method, env, sigma, w_lt1, policy) with data: ``row``,
        ``n_seeds``, ``seeds``, ``q_e5_mean``, ``q_e5_std``, ``q_e5_se``.
    """
    if per_seed is None:
        per_seed = stress_seeds(root, envs=envs)
    out = []
    sigmas = sorted(set(per_seed["sigma"]))
    for method in FACTORIAL_METHODS:
        for env in sorted(set(per_seed["env"]), key=_env_key):
            for sigma in sigmas:
                at = _at_sigma(per_seed[per_seed["env"] == env], sigma)
                for (w_lt1, policy), row in factorial_rows(method).items():
                    cell = at[at["row"] == row]
                    if cell.empty:
                        continue
                    mean, std = _mean_std(cell["q_e5"].to_numpy(dtype=float))
                    out.append(
                        dict(
                            method=method,
                            env=env,
                            sigma=float(sigma),
                            w_lt1=w_lt1,
                            policy=policy,
                            row=row,
                            n_seeds=len(cell),
                            seeds=sorted(int(s) for s in cell["seed"]),
                            q_e5_mean=mean,
                            q_e5_std=std,
                            q_e5_se=std / math.sqrt(len(cell)),
                        )
                    )
    cols = ["method", "env", "sigma", "w_lt1", "policy", "row", "n_seeds", "seeds"]
    return pd.DataFrame(out, columns=[*cols, "q_e5_mean", "q_e5_std", "q_e5_se"])


def contrast_difference(
    a: Mapping[str, Any], b: Mapping[str, Any], level: float = 0.95
) -> dict[str, Any]:
    """One contrast minus another, seed by seed: whether two effects differ.

    Say, a row pair's effect early in the search minus the same pair's at the end, or
    one method's effect minus another's. The seeds are those both contrasts hold, and
    pair as in :func:`row_contrast`.

    Args:
        a, b: :func:`row_contrast` records (their ``by_seed``).
        level: The confidence level of the interval.

    Returns:
        :func:`paired_differences` of ``a`` minus ``b`` over the common seeds, with
        ``seeds`` and ``by_seed`` as in :func:`row_contrast`.

    Raises:
        ValueError: When the two share no seed, or on a level outside (0, 1).
    """
    common = sorted(set(a["by_seed"]) & set(b["by_seed"]))
    if not common:
        raise ValueError(
            f"the contrasts share no seed ({sorted(a['by_seed'])} and "
            f"{sorted(b['by_seed'])})"
        )
    d = [float(a["by_seed"][s]) - float(b["by_seed"][s]) for s in common]
    return dict(
        seeds=common,
        by_seed=dict(zip(common, d, strict=True)),
        **paired_differences(d, level=level),
    )


def t_interval(
    mean: ArrayLike, std: ArrayLike, n: ArrayLike, level: float = 0.95
) -> tuple[Any, Any]:
    """Student's t interval on a mean from its sample std and size.

    Works on scalars and, elementwise, on arrays or columns (say, a contrast frame's
    ``diff``, ``diff_std`` and ``n``).

    Args:
        mean, std, n: The mean, the sample standard deviation (``ddof=1``) and the
            number of values behind them.
        level: The confidence level, in (0, 1).

    Returns:
        ``(low, high)``, NaN where ``n < 2``.

    Raises:
        ValueError: On a level outside (0, 1).
    """
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), not {level!r}")
    n = np.asarray(n, dtype=float)
    ok = n > 1
    df = np.where(ok, n - 1, 1.0)
    half = stats.t.ppf(0.5 + level / 2, df) * np.asarray(std, dtype=float)
    half = np.where(ok, half / np.sqrt(np.where(ok, n, 1.0)), np.nan)
    mean = np.asarray(mean, dtype=float)
    low, high = mean - half, mean + half
    if low.ndim == 0:
        return float(low), float(high)
    return low, high


def paired_differences(d: ArrayLike, level: float = 0.95) -> dict[str, Any]:
    """The paired test of per-seed differences, with a t interval on their mean.

    Args:
        d: Per-seed differences (NaN is not dropped: pass finite values).
        level: The confidence level of the interval.

    Returns:
        ``n``, ``diff`` (the mean), ``diff_std`` (``ddof=1``), ``t`` and ``p`` (the
        two-sided one-sample t-test against 0; NaN with fewer than two values or no
        spread), ``ci_low`` and ``ci_high`` (:func:`t_interval`; NaN with fewer than
        two values).

    Raises:
        ValueError: On differences that are not one-dimensional, or a level outside
            (0, 1).
    """
    d = np.asarray(d, dtype=float)
    if d.ndim != 1:
        raise ValueError(f"differences must be one-dimensional, not of shape {d.shape}")
    rec: dict[str, Any] = _paired(d)
    low, high = t_interval(rec["diff"], rec["diff_std"], d.size, level)
    rec["ci_low"], rec["ci_high"] = low, high
    return rec


def _paired(d: np.ndarray) -> dict[str, float]:
    """Mean, std and the two-sided paired t-test of per-seed differences."""
    rec = dict(
        n=d.size,
        diff=float(d.mean()) if d.size else math.nan,
        diff_std=float(np.std(d, ddof=1)) if d.size > 1 else math.nan,
        t=math.nan,
        p=math.nan,
    )
    if d.size > 1 and np.ptp(d) > 1e-12:  # not float noise
        res = stats.ttest_1samp(d, 0.0)
        rec["t"], rec["p"] = float(res.statistic), float(res.pvalue)
    return rec


def _contrast_by_seed(
    here: pd.DataFrame, method: str, metric: str, contrast: str, *, strong: bool = False
) -> dict[int, float]:
    """Per seed, one factorial contrast of ``metric`` over the seeds with all the
    cells it needs (``here``: one env's complete runs)."""
    rows = factorial_rows(method, strong=strong)
    plus, minus = FACTORIAL_CONTRASTS[contrast]
    by_cell = {
        cell: here[here["row"] == rows[cell]].set_index("seed")[metric]
        for cell in (*plus, *minus)
    }
    seeds = sorted(set.intersection(*(set(x.index) for x in by_cell.values())))
    return {
        int(s): float(
            np.mean([float(by_cell[c][s]) for c in plus])
            - np.mean([float(by_cell[c][s]) for c in minus])
        )
        for s in seeds
    }


def claim_a_stress(
    root: Roots,
    *,
    envs: Iterable[str] | None = None,
    per_seed: pd.DataFrame | None = None,
    reference_sigma: float | None = None,
) -> pd.DataFrame:
    """The factorial's contrasts on Q_e5 at each tested σ_ε, and how the objective's
    main effect changes from the training σ_ε.

    At each σ_ε, every :data:`FACTORIAL_CONTRASTS` contrast as in
    :func:`claim_a_factorial` (per-seed differences, two-sided paired t-test). At each
    other σ_ε also ``"objective (main): change"``: per seed, the objective's main
    effect there minus at ``reference_sigma``, with the same test (H0: the caging
    term's effect does not depend on the disturbance). These were fixed before any
    stress result existed.

    Args:
        root: The results tree, or several read as one (:data:`Roots`).
        envs: Environments (default: every one with stress results).
        per_seed: A :func:`stress_seeds` frame to use instead of reading ``root``.
        reference_sigma: The σ_ε the change is measured from (default: the runs'
            own, i.e. the retests' σ_ε per env).

    Returns:
        One row per (method, env, sigma, contrast) where the method has a run:
        ``n``, ``diff``, ``diff_std``, ``t``, ``p``.
    """
    if per_seed is None:
        per_seed = stress_seeds(root, envs=envs)
    out = []
    for env in sorted(set(per_seed["env"]), key=_env_key):
        env_pts = per_seed[per_seed["env"] == env]
        ref = reference_sigma
        if ref is None:
            ref = training_sigmas(env_pts).get(env)
        for method in FACTORIAL_METHODS:
            rows = set(factorial_rows(method).values())
            if not env_pts["row"].isin(rows).any():
                continue
            main_ref = (
                _contrast_by_seed(
                    _at_sigma(env_pts, ref), method, "q_e5", "objective (main)"
                )
                if ref is not None
                else {}
            )
            for sigma in sorted(set(env_pts["sigma"])):
                here = _at_sigma(env_pts, sigma)
                for name in FACTORIAL_CONTRASTS:
                    d = _contrast_by_seed(here, method, "q_e5", name)
                    out.append(
                        dict(
                            method=method,
                            env=env,
                            sigma=float(sigma),
                            contrast=name,
                            **_paired(np.array(list(d.values()), dtype=float)),
                        )
                    )
                if ref is None or abs(sigma - ref) < 5e-3:
                    continue
                main = _contrast_by_seed(here, method, "q_e5", "objective (main)")
                seeds = sorted(set(main) & set(main_ref))
                change = np.array([main[s] - main_ref[s] for s in seeds], dtype=float)
                out.append(
                    dict(
                        method=method,
                        env=env,
                        sigma=float(sigma),
                        contrast="objective (main): change",
                        **_paired(change),
                    )
                )
    cols = ["method", "env", "sigma", "contrast", "n", "diff", "diff_std", "t", "p"]
    return pd.DataFrame(out, columns=cols)


#: Claim (a) with the designs optimised under strong disturbance: per method, its
#: (w < 1, w = 1) rows of :data:`~codesign.experiments.config.STRONG_ROWS` (for
#: :func:`claim_a`'s ``pairs``).
STRONG_PAIRS: dict[str, tuple[str, str]] = {
    m: (f"{m}_wlt1_b1_strong", f"{m}_w1_b1_strong") for m in ("mtbo", "bo", "ga")
}


def strong_vs_training(
    root: Roots,
    *,
    envs: Iterable[str] | None = None,
    per_seed: pd.DataFrame | None = None,
) -> pd.DataFrame:
    """Does optimising under the strong disturbance pay under it?

    Per method, w, policy and env, per seed: Q_e5 at the env's
    :data:`~codesign.experiments.config.STRONG_SIGMAS` σ_ε of the strong run (a row
    of :data:`~codesign.experiments.config.STRONG_ROWS` or
    :data:`~codesign.experiments.config.STRONG_FACTORIAL_ROWS`; from its retest, which
    is at the run's own σ_ε) minus the Q_e5 there of the same row's run optimised at
    the training σ_ε (the Table I or factorial row's ``stress`` point). Both are
    tested on the retest's rollouts with the same policy and seed, so the difference
    is the optimiser's σ_ε alone; two-sided paired t over the seeds that have both.

    Args:
        root: The results tree, or several read as one (:data:`Roots`).
        envs: Environments (default: every one with stress results).
        per_seed: A :func:`stress_seeds` frame to use instead of reading ``root``.

    Returns:
        One row per (method, w_lt1, policy, env) with a strong run: ``sigma``,
        ``row`` (the strong row), ``n``, ``mean_strong``, ``mean_training``, ``diff``,
        ``diff_std``, ``t``, ``p``.
    """
    if per_seed is None:
        per_seed = stress_seeds(root, envs=envs)
    top = {short_name(e): s for e, s in STRONG_SIGMAS.items()}
    out = []
    for env in sorted(set(per_seed["env"]), key=_env_key):
        if env not in top:
            continue
        here = _at_sigma(per_seed[per_seed["env"] == env], top[env])
        for name, row in _STRONG_ALL.items():
            base = name.removesuffix("_strong")
            strong = here[(here["row"] == name) & (here["source"] == "retest")]
            train = here[(here["row"] == base) & (here["source"] == "stress")]
            if strong.empty:
                continue
            a = strong.set_index("seed")["q_e5"]
            b = train.set_index("seed")["q_e5"]
            seeds = sorted(set(a.index) & set(b.index))
            d = np.array([float(a[s]) - float(b[s]) for s in seeds], dtype=float)
            out.append(
                dict(
                    method=row.method,
                    w_lt1=row.w_lt1,
                    policy=row.variant,
                    env=env,
                    sigma=float(top[env]),
                    row=name,
                    mean_strong=float(a[seeds].mean()) if seeds else math.nan,
                    mean_training=float(b[seeds].mean()) if seeds else math.nan,
                    **_paired(d),
                )
            )
    cols = ["method", "w_lt1", "policy", "env", "sigma", "row", "n", "mean_strong"]
    cols += ["mean_training", "diff", "diff_std", "t", "p"]
    return pd.DataFrame(out, columns=cols)


def _seed_rates(points: pd.DataFrame, sigmas: Sequence[float]) -> np.ndarray:
    """Per seed, the mean success rate over the σ points in ``sigmas``."""
    sel = points[points["sigma"].isin(list(sigmas))]
    return sel.groupby("seed")["success_rate"].mean().to_numpy(dtype=float)


def fig6_sweep_means(
    root: Roots,
    *,
    envs: Iterable[str] | None = None,
    seeds: Iterable[int] | None = None,
) -> pd.DataFrame:
    """Per (env, variant, seed), the mean success rate over its complete σ > 0 Fig. 6
    points: the number claim (b)'s ``"sweep"`` aggregate compares, one per policy.

    ``root`` is one results tree or several (:func:`fig6_points`); ``seeds`` keeps
    only those seeds (default: all).

    Returns:
        Columns ``env``, ``variant``, ``seed``, ``n_sigmas`` (the σ > 0 points
        averaged; compare two policies' means only where it is equal) and
        ``sweep_mean``, in :func:`fig6_points`' order.
    """
    cols = ["env", "variant", "seed", "n_sigmas", "sweep_mean"]
    pts = fig6_points(root, envs=envs)
    if pts.empty:
        return pd.DataFrame(columns=cols)
    keep = pts["complete"].astype(bool) & (pts["sigma"] > 0)
    if seeds is not None:
        keep &= pts["seed"].isin(_seed_set(seeds))
    g = pts.loc[keep].groupby(["env", "variant", "seed"], sort=False)["success_rate"]
    out = g.agg(n_sigmas="size", sweep_mean="mean").reset_index()
    out["n_sigmas"] = out["n_sigmas"].astype(int)
    return out[cols]


def holm(p_values: ArrayLike) -> np.ndarray:
    """Holm's step-down adjustment of a family of p-values, in their order.

    The k-th smallest of m p-values is multiplied by m - k + 1 (k from 1), the
    products are made non-decreasing in that order and capped at 1; a test is rejected
    at level α where its adjusted p is below α. NaN stays NaN and is not counted in m.
    """
    p = np.asarray(p_values, dtype=float)
    if p.ndim != 1:
        raise ValueError(f"p_values must be one-dimensional, got shape {p.shape}")
    if np.any((p < 0) | (p > 1)):
        raise ValueError(f"p-values must lie in [0, 1], got {p.tolist()}")
    out = np.full(p.shape, math.nan)
    ok = np.flatnonzero(np.isfinite(p))
    order = ok[np.argsort(p[ok], kind="stable")]
    m = order.size
    out[order] = np.minimum(np.maximum.accumulate(p[order] * (m - np.arange(m))), 1.0)
    return out


def claim_b(
    root: Roots,
    *,
    envs: Iterable[str] | None = None,
    reference: str = "rob1-pert1",
    seeds: Iterable[int] | None = None,
    other_seeds: Iterable[int] | None = None,
) -> pd.DataFrame:
    """Claim (b): the (w_rob > 0, σ_ε > 0) policies succeed more under disturbance.

    Per seed, one number per aggregate: ``"sweep"`` = the mean success rate over the
    σ > 0 points of the sweep that every compared seed of both variants has;
    ``"train"`` = the success rate at the sweep point nearest the env's training σ_ε
    (:data:`~codesign.experiments.paper.PAPER_TRAIN_SIGMA`; column ``sigma``). H1: the
    reference variant is greater (one-sided), against each other variant. ``root``
    is one results tree or several (:func:`fig6_points`); ``seeds`` keeps only those
    seeds of every variant (default: all), and ``other_seeds``, where given, those of
    the other variants instead, so that a reference at ten seeds can be compared with
    the others at five even where the others have more.

    Returns:
        One row per (env, other variant, aggregate): ``sigma`` (``nan`` for the sweep),
        ``n_sigmas``, ``n_ref``, ``n_other``, ``mean_ref``, ``mean_other``, ``diff``,
        ``welch_t``, ``welch_p``, ``mwu_u``, ``mwu_p``.
    """
    pts = fig6_points(root, envs=envs)
    pts = pts.loc[pts["complete"].astype(bool)]
    ref_seeds = None if seeds is None else _seed_set(seeds)
    oth_seeds = ref_seeds if other_seeds is None else _seed_set(other_seeds)
    is_ref = pts["variant"] == reference
    keep = pd.Series(True, index=pts.index)
    if ref_seeds is not None:
        keep &= ~is_ref | pts["seed"].isin(ref_seeds)
    if oth_seeds is not None:
        keep &= is_ref | pts["seed"].isin(oth_seeds)
    pts = pts.loc[keep]
    out = []
    for env, g in pts.groupby("env", sort=False):
        ref = g[g["variant"] == reference]
        for other in [v.name for v in PAPER_VARIANTS if v.name != reference]:
            oth = g[g["variant"] == other]
            both = pd.concat([ref, oth])
            if both.empty:
                continue
            # σ values every seed of both variants has: per-seed means stay comparable.
            n_units = both.groupby(["variant", "seed"]).ngroups
            counts = both.groupby("sigma").size()
            common = sorted(s for s, c in counts.items() if c == n_units and s > 0)
            train = PAPER_TRAIN_SIGMA.get(env, math.nan)
            sig_all = sorted(set(both["sigma"]))
            near = (
                min(sig_all, key=lambda s: abs(s - train))
                if sig_all and math.isfinite(train)
                else math.nan
            )
            for agg, sigmas, sigma in (
                ("sweep", common, math.nan),
                ("train", [near], near),
            ):
                a, b = _seed_rates(ref, sigmas), _seed_rates(oth, sigmas)
                out.append(
                    dict(
                        env=env,
                        reference=reference,
                        other=other,
                        aggregate=agg,
                        sigma=sigma,
                        n_sigmas=len(sigmas),
                        n_ref=a.size,
                        n_other=b.size,
                        mean_ref=a.mean() if a.size else math.nan,
                        mean_other=b.mean() if b.size else math.nan,
                        diff=(a.mean() - b.mean()) if a.size and b.size else math.nan,
                        **_two_sample(a, b, "greater"),
                    )
                )
    return pd.DataFrame(out)


def claim_c(
    root: Roots,
    *,
    envs: Iterable[str] | None = None,
    mtbo_row: str = "mtbo_wlt1_b1",
    ga_row: str = "ga_wlt1_b1",
    grid: float | Literal["ga"] | None = None,
) -> pd.DataFrame:
    """Claim (c): MTBO reaches the GA's final success with fewer rollouts than GA.

    ``root``: one results tree or several read as one (:data:`Roots`).

    ``grid``: count every time on a common grid of this many rollouts, so that neither
    row is credited for evaluating in smaller steps than the other: a time at which the
    target is reached is rounded up to the next multiple of ``grid``, a censoring time
    down to the last one (the last point known to be short of the target). ``"ga"``:
    per env, the rollouts of the GA row's first evaluation (its population), which asks
    whether MTBO is sooner at GA's resolution. ``None`` (default): the charged rollouts
    as they are.

    Target per env: the GA row's mean Q_e5 over its complete seeds. Per seed of each
    row (complete runs), the charged rollouts at the first iteration whose test
    success reaches the target (:func:`time_to_target`); a run that never reaches it
    is right-censored at its total rollouts. Tests, H1 "MTBO sooner":

    * log-rank test (``scipy.stats.logrank``, censoring handled; ``alternative=
      "greater"``: MTBO's rate of reaching the target is higher). Asymptotic: with
      5 + 5 seeds read its p-value as approximate.
    * Gehan's generalised Wilcoxon test (:func:`_gehan`; permutation, exact for small
      groups): a pair of runs counts only where censoring leaves their order known. It
      replaces a Mann–Whitney U on the times with censored runs at their censoring
      time, which counted a censored MTBO run as having reached the target then and so
      favoured the claim (MTBO's smaller budget censors its runs earliest).

    Returns:
        One row per env: ``target``, ``n_mtbo``, ``n_ga``, ``reached_mtbo``,
        ``reached_ga``, ``median_mtbo``, ``median_ga`` (over seeds, censored at their
        censoring time), ``times_mtbo``, ``times_ga`` (lists), ``first_mtbo``,
        ``first_ga`` (the rollouts charged by a run's first evaluation, the least time a
        run can have: the smallest over the row's runs), ``at_first_mtbo``,
        ``at_first_ga`` (runs that reach the target with their first evaluation; where
        most runs of both rows do, the test compares the sizes of the first evaluations
        more than the searches), ``grid`` (the grid used, NaN for none), ``logrank_z``,
        ``logrank_p``, ``gehan_w``, ``gehan_p``.
    """
    if grid is not None and grid != "ga":
        if isinstance(grid, str) or not (math.isfinite(grid) and grid > 0):
            raise ValueError(f"grid must be 'ga' or a positive number, got {grid!r}")
    runs = load_table1_runs(root, envs=envs)
    env_list = sorted({e for e, _ in runs}, key=_env_key)
    out = []
    for env in env_list:
        ga = [res for res, done in runs.get((env, ga_row), {}).values() if done]
        mt = [res for res, done in runs.get((env, mtbo_row), {}).values() if done]
        target = (
            float(np.mean([q_e5(r.test_successes) for r in ga])) if ga else math.nan
        )
        rec: dict[str, Any] = dict(env=env, target=target, n_mtbo=len(mt), n_ga=len(ga))
        raw, firsts = {}, {}
        for name, group in (("mtbo", mt), ("ga", ga)):
            tt = [
                time_to_target(r.test_successes, r.rollouts_total, target)
                for r in group
            ]
            t = np.array([x for x, _ in tt], dtype=float)
            ev = np.array([e for _, e in tt], dtype=bool)
            first = np.full(len(group), np.nan)  # rollouts of a run's first evaluation
            for k, res in enumerate(group):
                if len(res.rollouts_total):
                    first[k] = res.rollouts_total[0]
            raw[name] = (t, ev)
            firsts[f"first_{name}"] = float(first.min()) if first.size else math.nan
            firsts[f"at_first_{name}"] = int((ev & (t == first)).sum())
        step = firsts["first_ga"] if grid == "ga" else grid
        times = {}
        for name, (t, ev) in raw.items():
            if step is not None and math.isfinite(step):
                t = step * np.where(
                    ev, np.ceil(t / step - 1e-9), np.floor(t / step + 1e-9)
                )
            times[name] = (t, ev)
            rec[f"reached_{name}"] = int(ev.sum())
            rec[f"median_{name}"] = float(np.median(t)) if t.size else math.nan
            rec[f"times_{name}"] = t.tolist()
        rec.update(firsts, grid=math.nan if step is None else float(step))
        rec.update(logrank_z=math.nan, logrank_p=math.nan)
        (tm, em), (tg, eg) = times["mtbo"], times["ga"]
        if tm.size and tg.size and math.isfinite(target) and (em.any() or eg.any()):
            lr = stats.logrank(
                stats.CensoredData(uncensored=tm[em], right=tm[~em]),
                stats.CensoredData(uncensored=tg[eg], right=tg[~eg]),
                alternative="greater",
            )
            rec["logrank_z"], rec["logrank_p"] = float(lr.statistic), float(lr.pvalue)
        rec["gehan_w"], rec["gehan_p"] = _gehan(tm, em, tg, eg)
        out.append(rec)
    return pd.DataFrame(out)


# =====================================================================================
# Fig. 7: d_i* over iterations
# =====================================================================================
@dataclass(frozen=True)
class Snapshot:
    """d_i* of one run at one iteration (a Fig. 7 panel).

    Attributes:
        env: Short env name.
        row: Table I row of the run.
        seed: Seed of the run.
        iteration: i (0-based).
        design: d_i* in physical units.
        test_success: Test success of d_i*.
        rollouts_total: Rollouts charged up to the end of iteration i.
    """

    env: str
    row: str
    seed: int
    iteration: int
    design: tuple[float, ...]
    test_success: float
    rollouts_total: int


def fig7_snapshots(
    root: str | Path,
    env: str,
    *,
    row: str = "mtbo_wlt1_b1",
    seed: int | None = None,
    max_panels: int = 4,
) -> list[Snapshot]:
    """The designs d_i* of one run at the iterations where d_i* changed.

    The paper's Fig. 7 uses MTBO with w < 1 and β = 1. The run is ``seed`` (default:
    the lowest complete seed, else the lowest seed: a rule fixed in advance, not a
    pick of the nicest run). The panels are the first iteration and the iterations at
    which d_i* changed, thinned evenly to ``max_panels`` (first and last kept).

    Returns:
        Snapshots in iteration order; ``[]`` if the run is not in the tree.
    """
    env = env_short(env)
    runs = load_table1_runs(root, envs=[env]).get((env, row), {})
    if not runs:
        return []
    if seed is None:
        done = [s for s, (_, c) in runs.items() if c]
        seed = min(done) if done else min(runs)
    if seed not in runs:
        raise ValueError(f"no run of seed {seed} in {env}/{row}; have {sorted(runs)}")
    res = runs[seed][0]
    designs = res.best_designs
    if designs.size == 0:
        return []
    changes = [0] + [
        i for i in range(1, len(designs)) if not np.allclose(designs[i], designs[i - 1])
    ]
    if len(changes) > max_panels:
        pick = np.unique(np.round(np.linspace(0, len(changes) - 1, max_panels)))
        changes = [changes[int(i)] for i in pick]
    recs = res.iterations
    return [
        Snapshot(
            env=env,
            row=row,
            seed=seed,
            iteration=i,
            design=tuple(float(v) for v in recs[i].best_design),
            test_success=float(recs[i].test_success),
            rollouts_total=int(recs[i].rollouts_total),
        )
        for i in changes
    ]


# =====================================================================================
# Coverage: what is complete, partial or missing
# =====================================================================================
def _status(complete: bool | None) -> str:
    return "missing" if complete is None else ("complete" if complete else "partial")


def coverage(
    root: str | Path,
    *,
    envs: Iterable[str] | None = None,
    seeds: Iterable[int] | None = None,
) -> pd.DataFrame:
    """Status of every expected unit of the tree: complete, partial or missing.

    Expected units: per kind and env, every variant (Fig. 5/6) or Table I row, and
    every seed in ``seeds`` (default: the seeds found anywhere in that kind); for Fig.
    6 every σ found in that env (one row with σ = NaN if none is). An env is expected
    if given in ``envs`` or present in any kind.

    Returns:
        Columns ``kind``, ``env``, ``cell`` (variant or row), ``seed``, ``sigma``
        (Fig. 6 only, else NaN) and ``status``.
    """
    root = Path(root)
    if envs is not None:
        env_list = [env_short(e) for e in envs]
    else:
        found = {e for k in ("fig5", "fig6", "table1") for e in _envs(root, k, None)}
        env_list = sorted(found, key=_env_key)
    f5 = _fig5_units(root, env_list)
    f6 = fig6_points(root, envs=env_list)
    t1 = table1_seeds(root, envs=env_list)
    variants = [v.name for v in PAPER_VARIANTS]
    # kind -> ({(env, cell, seed, σ or None): complete}, expected cells)
    units = {
        "fig5": (
            {(r.env, r.variant, r.seed, None): r.complete for r in f5.itertuples()},
            variants,
        ),
        "fig6": (
            {(r.env, r.variant, r.seed, r.sigma): r.complete for r in f6.itertuples()},
            variants,
        ),
        "table1": (
            {(r.env, r.row, r.seed, None): r.complete for r in t1.itertuples()},
            [r.name for r in PAPER_ROWS],
        ),
    }
    rows = []
    for kind, (have, cells) in units.items():
        seed_list = sorted(set(seeds) if seeds is not None else {k[2] for k in have})
        for env in env_list:
            sigmas = sorted({k[3] for k in have if k[0] == env and k[3] is not None})
            for cell, seed, sigma in itertools.product(
                cells, seed_list, sigmas or [None]
            ):
                rows.append(
                    dict(
                        kind=kind,
                        env=env,
                        cell=cell,
                        seed=seed,
                        sigma=math.nan if sigma is None else sigma,
                        status=_status(have.get((env, cell, seed, sigma))),
                    )
                )
    return pd.DataFrame(
        rows, columns=["kind", "env", "cell", "seed", "sigma", "status"]
    )


def coverage_summary(cov: pd.DataFrame) -> pd.DataFrame:
    """Counts of complete / partial / missing units per kind, env and cell.

    For Fig. 6 a seed counts as complete only if all its σ points are.

    Returns:
        Columns ``kind``, ``env``, ``cell``, ``complete``, ``partial``, ``missing``
        (seeds), ``seeds_complete`` (list).
    """
    out = []
    for (kind, env, cell), g in cov.groupby(["kind", "env", "cell"], sort=False):
        per_seed = g.groupby("seed")["status"].agg(
            lambda s: (
                "complete"
                if (s == "complete").all()
                else ("missing" if (s == "missing").all() else "partial")
            )
        )
        out.append(
            dict(
                kind=kind,
                env=env,
                cell=cell,
                complete=int((per_seed == "complete").sum()),
                partial=int((per_seed == "partial").sum()),
                missing=int((per_seed == "missing").sum()),
                seeds_complete=sorted(
                    int(s) for s in per_seed[per_seed == "complete"].index
                ),
            )
        )
    cols = ["kind", "env", "cell", "complete", "partial", "missing", "seeds_complete"]
    return pd.DataFrame(out, columns=cols)
