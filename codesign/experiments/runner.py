"""The experiment runner: plan an experiment's units, run what is missing, report.

:func:`plan_experiment` turns an :class:`~codesign.experiments.config.ExperimentConfig`
into units (:mod:`codesign.experiments.units`) in topological order: the training
units first, then the Fig. 6 points and the optimiser runs that read their policies.
:func:`run_experiment` skips the complete units, fans the others out to a backend
(:mod:`codesign.experiments.backends`) as soon as their dependencies are complete,
draws a progress bar over units, logs every outcome, and returns an
:class:`ExperimentReport`. A failed unit does not stop the others: its dependants are
*blocked*, everything else runs, and :class:`ExperimentError` (carrying the report) is
raised at the end.

Example:
    >>> from codesign.experiments import run_experiment
    >>> report = run_experiment("fig6", "smoke", root="/tmp/results")  # doctest: +SKIP
    >>> report.ran, report.skipped  # doctest: +SKIP
"""

from __future__ import annotations

import collections
import logging
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from codesign.experiments.config import (
    DESIGN_KINDS,
    DESIGN_ROWS,
    RETEST_KINDS,
    STRONG_SIGMAS,
    ExperimentConfig,
    experiment_config,
    short_name,
)
from codesign.experiments.units import (
    DesignUnit,
    LandscapeBox,
    LandscapeUnit,
    RetestUnit,
    StressUnit,
    SweepUnit,
    TrainUnit,
    Unit,
    UnitConfigError,
    WindowRetestUnit,
    landscape_box,
    train_key,
)

__all__ = [
    "ExperimentError",
    "ExperimentPlan",
    "ExperimentReport",
    "UnitResult",
    "plan_experiment",
    "run_experiment",
]

log = logging.getLogger(__name__)

MAX_CRASHES = 2  # a unit whose worker died this often is failed, not retried


@dataclass(frozen=True)
class ExperimentPlan:
    """The units of an experiment, dependencies first.

    Attributes:
        config: The experiment's config.
        units: Every unit it needs, training units included, in topological order.
    """

    config: ExperimentConfig
    units: tuple[Unit, ...]

    def states(self, root: str | Path) -> dict[str, str]:
        """Key -> "complete", "partial", "missing" or "conflict: <why>"."""
        out: dict[str, str] = {}
        for unit in self.units:
            try:
                out[unit.key] = unit.state(Path(root))
            except UnitConfigError as exc:
                out[unit.key] = f"conflict: {exc}"
        return out

    def to_dict(self, root: str | Path | None = None) -> dict[str, Any]:
        """JSON-ready: the config and each unit's key, deps, config (and state)."""
        states = self.states(root) if root is not None else {}
        units = []
        for unit in self.units:
            entry: dict[str, Any] = {"key": unit.key, "deps": list(unit.deps)}
            if unit.key in states:
                entry["state"] = states[unit.key]
            entry["unit"] = unit.describe()
            units.append(entry)
        counts = collections.Counter(u.key.split("/")[0] for u in self.units)
        return {
            "config": self.config.to_dict(),
            "root": str(root) if root is not None else None,
            "n_units": len(self.units),
            "units_by_kind": dict(counts),
            "units": units,
        }


@dataclass(frozen=True)
class UnitResult:
    """What happened to one unit in a run.

    Attributes:
        key: The unit's key.
        status: ``"ran"`` (computed or resumed), ``"skipped"`` (already complete),
            ``"failed"`` or ``"blocked"`` (a dependency failed).
        wall_time_s: Seconds in its worker (``None`` if it did not run).
        error: What went wrong, for failed and blocked units.
    """

    key: str
    status: str
    wall_time_s: float | None = None
    error: str | None = None


@dataclass
class ExperimentReport:
    """The outcome of :func:`run_experiment`.

    Attributes:
        kind: The experiment kind.
        preset: Its preset.
        root: The results root.
        backend: ``"local"``, ``"inline"`` or ``"ray"``.
        max_workers: Units allowed in flight.
        units: One :class:`UnitResult` per planned unit, in plan order.
        wall_time_s: Seconds of the whole run.
    """

    kind: str
    preset: str
    root: str
    backend: str
    max_workers: int
    units: list[UnitResult] = field(default_factory=list)
    wall_time_s: float = 0.0

    def _keys(self, status: str) -> list[str]:
        return [u.key for u in self.units if u.status == status]

    @property
    def ran(self) -> list[str]:
        """The keys of the units that ran."""
        return self._keys("ran")

    @property
    def skipped(self) -> list[str]:
        """The keys of the units skipped (already complete)."""
        return self._keys("skipped")

    @property
    def failed(self) -> list[str]:
        """The keys of the units that failed."""
        return self._keys("failed")

    @property
    def blocked(self) -> list[str]:
        """The keys of the units not run because a dependency failed."""
        return self._keys("blocked")

    @property
    def ok(self) -> bool:
        """Whether no unit failed or was blocked by a failed dependency."""
        return not (self.failed or self.blocked)

    def summary(self) -> str:
        """The units ran, skipped, failed and blocked, and the wall time, then a
        line for each failed unit with its error."""
        text = (
            f"{self.kind} ({self.preset}): {len(self.ran)} ran, {len(self.skipped)} "
            f"skipped, {len(self.failed)} failed, {len(self.blocked)} blocked in "
            f"{self.wall_time_s:.1f} s"
        )
        for u in self.units:
            if u.status == "failed":
                text += f"\n  failed {u.key}: {u.error}"
        return text

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the counts, each unit's status and time, and the errors."""
        return {
            "kind": self.kind,
            "preset": self.preset,
            "root": self.root,
            "backend": self.backend,
            "max_workers": self.max_workers,
            "wall_time_s": round(self.wall_time_s, 3),
            "n_units": len(self.units),
            "ran": self.ran,
            "skipped": self.skipped,
            "failed": {u.key: u.error for u in self.units if u.status == "failed"},
            "blocked": self.blocked,
            "units": [
                {
                    "key": u.key,
                    "status": u.status,
                    "wall_time_s": u.wall_time_s,
                    **({"error": u.error} if u.error else {}),
                }
                for u in self.units
            ],
        }


class ExperimentError(RuntimeError):
    """Some units failed; the others finished. ``report`` has the details."""

    def __init__(self, report: ExperimentReport) -> None:
        super().__init__(report.summary())
        self.report = report


# -- planning ---------------------------------------------------------------------
def _training_units(
    config: ExperimentConfig, variants: set[str]
) -> dict[str, TrainUnit]:
    units = {}
    for env_id in config.envs:
        for variant in (v for v in _ordered_variants(config) if v in variants):
            for seed in config.seeds:
                ppo = config.training.ppo_config(env_id, variant, seed)
                unit = TrainUnit(env_id=env_id, variant=variant, seed=seed, ppo=ppo)
                units[unit.key] = unit
    return units


def _ordered_variants(config: ExperimentConfig) -> list[str]:
    # The selected variants first (their order), then the ones Table I rows need.
    extra = [DESIGN_ROWS[r].variant for r in config.rows]
    return list(dict.fromkeys([*config.variants, *extra]))


def plan_experiment(
    kind: str | ExperimentConfig,
    preset: str = "paper",
    *,
    envs: list[str] | tuple[str, ...] | None = None,
    seeds: list[int] | tuple[int, ...] | None = None,
    variants: list[str] | tuple[str, ...] | None = None,
    rows: list[str] | tuple[str, ...] | None = None,
    sigmas: list[float] | tuple[float, ...] | None = None,
    rollouts: int | None = None,
    stream: int | None = None,
    grid: int | None = None,
    box: Mapping[str, float | tuple[float, float]] | None = None,
    windows: list[tuple[int, int]] | tuple[tuple[int, int], ...] | None = None,
    method_configs: Mapping[str, Mapping[str, Any]] | None = None,
) -> ExperimentPlan:
    """The units of an experiment (nothing is run or written).

    Args:
        kind: ``"fig5"``, ``"fig6"``, ``"table1"``, ``"fig7"``, ``"retest"``,
            ``"factorial"``, ``"stress"``, ``"landscape"``, or a ready
            :class:`ExperimentConfig` (then the other arguments must be left out).
        preset, envs, seeds, variants, rows, sigmas, rollouts, stream, grid, box,
        windows, method_configs: See
            :func:`~codesign.experiments.config.experiment_config`.

    Returns:
        The plan: fig5 has training units; fig6 adds a point per σ_ε on each trained
        policy; table1 (and fig7, its MTBO w < 1, β = 1 row) has optimiser runs on the
        ``rob1-pert1`` (w < 1) or ``rob0-pert1`` (w = 1) policy of the same seed;
        retest adds, after all of table1's units, one
        :class:`~codesign.experiments.units.RetestUnit` per optimiser run (and one
        :class:`~codesign.experiments.units.WindowRetestUnit` per run and window of
        ``windows``); factorial
        is retest's plan for its rows (by default
        :data:`~codesign.experiments.config.FACTORIAL_PLAN_ROWS`, whose off-paper
        rows optimise with the other policy); stress is the factorial's plan plus one
        :class:`~codesign.experiments.units.StressUnit` per run and σ_ε of
        ``design.stress_sigmas``; landscape has, per env, variant and seed, the
        training unit and one :class:`~codesign.experiments.units.LandscapeUnit`.
    """
    if isinstance(kind, ExperimentConfig):
        picked = (
            envs,
            seeds,
            variants,
            rows,
            sigmas,
            rollouts,
            stream,
            grid,
            box,
            windows,
            method_configs,
        )
        if any(a is not None for a in picked):
            raise ValueError("pass either an ExperimentConfig or selections, not both")
        config = kind
    else:
        config = experiment_config(
            kind,
            preset,
            envs=envs,
            seeds=seeds,
            variants=variants,
            rows=rows,
            sigmas=sigmas,
            rollouts=rollouts,
            stream=stream,
            grid=grid,
            box=box,
            windows=windows,
            method_configs=method_configs,
        )
    if config.kind in ("fig5", "fig6", "landscape"):
        train = _training_units(config, set(config.variants))
    else:
        train = _training_units(config, {DESIGN_ROWS[r].variant for r in config.rows})
    units: list[Unit] = list(train.values())
    if config.kind == "fig6":
        for env_id in config.envs:
            for variant in config.variants:
                for seed in config.seeds:
                    tkey = train_key(env_id, variant, seed)
                    for sigma in config.sweep.sigmas[env_id]:
                        units.append(
                            SweepUnit(
                                env_id=env_id,
                                variant=variant,
                                seed=seed,
                                sigma=sigma,
                                n=config.sweep.rollouts_per_point,
                                train_key=tkey,
                                train_frames=train[tkey].ppo.total_frames,
                            )
                        )
    elif config.kind == "landscape":
        for env_id in config.envs:
            sub: LandscapeBox = ()
            if config.landscape.box.get(env_id):
                from codesign.envs import env_class

                space = env_class(env_id).design_space
                try:
                    sub = landscape_box(space, config.landscape.box[env_id])
                except ValueError as exc:
                    raise ValueError(f"{short_name(env_id)}: {exc}") from None
            for variant in config.variants:
                for seed in config.seeds:
                    tkey = train_key(env_id, variant, seed)
                    units += [
                        LandscapeUnit(
                            env_id=env_id,
                            variant=variant,
                            seed=seed,
                            grid=config.landscape.grid[env_id],
                            n=config.landscape.rollouts[env_id],
                            train_key=tkey,
                            train_frames=train[tkey].ppo.total_frames,
                            sigma=sigma,
                            stream=config.landscape.stream,
                            box=sub,
                        )
                        for sigma in config.landscape.sigmas_of(env_id)
                    ]
    elif config.kind in DESIGN_KINDS:
        from codesign.experiments.design import PAPER_SETTINGS

        d = config.design
        retests: list[Unit] = []
        stress: list[Unit] = []
        for env_id in config.envs:
            for row_name in config.rows:
                row = DESIGN_ROWS[row_name]
                for seed in config.seeds:
                    tkey = train_key(env_id, row.variant, seed)
                    run = DesignUnit(
                        env_id=env_id,
                        row=row_name,
                        seed=seed,
                        w=PAPER_SETTINGS[env_id].w if row.w_lt1 else 1.0,
                        budget=d.budget(env_id, row.method),
                        n_rollouts=d.rollouts(env_id, row.method),
                        test_rollouts=d.test_rollouts[env_id],
                        train_key=tkey,
                        train_frames=train[tkey].ppo.total_frames,
                        method_config=d.method_configs.get(row.method),
                        sigma=STRONG_SIGMAS[env_id] if row.strong else None,
                    )
                    units.append(run)
                    if config.kind not in RETEST_KINDS:
                        continue
                    # The retest's rollouts, shared by its windows and stress points.
                    tested: dict[str, Any] = dict(
                        env_id=env_id,
                        row=row_name,
                        seed=seed,
                        n=d.retest_rollouts[env_id],
                        design_key=run.key,
                        train_key=tkey,
                    )
                    retests.append(RetestUnit(**tested))
                    retests += [
                        WindowRetestUnit(**tested, start=a, stop=b)
                        for a, b in d.retest_windows
                    ]
                    if config.kind == "stress":
                        stress += [
                            StressUnit(**tested, sigma=sigma)
                            for sigma in d.stress_sigmas[env_id]
                        ]
        units += retests + stress
    keys = [u.key for u in units]
    if len(set(keys)) != len(keys):
        dup = [k for k, n in collections.Counter(keys).items() if n > 1]
        raise ValueError(f"two units share the keys {dup[:5]}; check the config")
    return ExperimentPlan(config=config, units=tuple(units))


# -- running ----------------------------------------------------------------------
class _Scheduler:
    """Dependency-driven dispatch of a plan's units to a backend."""

    def __init__(
        self, plan: ExperimentPlan, root: Path, backend: Any, bar: Any
    ) -> None:
        self.root, self.backend, self.bar = root, backend, bar
        self.units = {u.key: u for u in plan.units}
        self.results: dict[str, UnitResult] = {}
        self.waiting_on = {u.key: set(u.deps) for u in plan.units}
        self.dependants: dict[str, list[str]] = collections.defaultdict(list)
        for u in plan.units:
            for d in u.deps:
                if d not in self.units:
                    raise ValueError(f"unit {u.key} needs {d}, which is not planned")
                self.dependants[d].append(u.key)
        self.ready: collections.deque[str] = collections.deque()
        self.isolate: set[str] = set()
        self.crashes: collections.Counter[str] = collections.Counter()
        self.running: dict[Any, str] = {}

    def run(self) -> None:
        # The roots first: classifying one releases its dependants, which must not be
        # classified a second time here.
        for key in [k for k in self.units if not self.waiting_on[k]]:
            self._classify(key)
        while self.ready or self.running:
            self._dispatch()
            if not self.running:
                continue
            for handle in self.backend.wait(list(self.running)):
                key = self.running.pop(handle)
                self._finish(key, self.backend.outcome(handle, self.units[key]))

    def _done(
        self, key: str, status: str, wall: float | None = None, error: str | None = None
    ) -> None:
        self.results[key] = UnitResult(key, status, wall, error)
        self.bar.update(1)
        self.bar.set_postfix_str(f"{status} {key}", refresh=True)
        level = logging.WARNING if status in ("failed", "blocked") else logging.INFO
        extra = f" ({wall:.1f} s)" if wall is not None else ""
        log.log(level, "%s %s%s%s", status, key, extra, f": {error}" if error else "")
        ok = status in ("ran", "skipped")
        for dep in self.dependants.get(key, []):
            if dep in self.results:
                continue
            if not ok:
                self._done(dep, "blocked", error=f"dependency {key} {status}")
                continue
            self.waiting_on[dep].discard(key)
            if not self.waiting_on[dep]:
                self._classify(dep)

    def _classify(self, key: str) -> None:
        try:
            state = self.units[key].state(self.root)
        except UnitConfigError as exc:
            self._done(key, "failed", error=str(exc))
            return
        if state == "complete":
            self._done(key, "skipped")
        else:
            self.ready.append(key)

    def _dispatch(self) -> None:
        # Units start in plan order while their CPUs fit the backend's slots (a unit
        # needing more than all of them runs alone).
        slots = self.backend.slots
        while self.ready:
            if any(k in self.isolate for k in self.running.values()):
                return  # a unit that crashed a worker runs alone
            key = self.ready[0]
            if self.running:
                used = sum(self.units[k].cpus for k in self.running.values())
                if (
                    key in self.isolate
                    or used + min(self.units[key].cpus, slots) > slots
                ):
                    return
            self.ready.popleft()
            self.running[self.backend.submit(self.units[key], self.root)] = key

    def _finish(self, key: str, outcome: dict[str, Any]) -> None:
        status, wall = outcome["status"], outcome.get("wall_time_s")
        if status == "crashed":
            self.crashes[key] += 1
            if self.crashes[key] < MAX_CRASHES:
                log.warning("worker died running %s; retrying it alone", key)
                self.isolate.add(key)
                self.ready.appendleft(key)
                return
            self._done(
                key,
                "failed",
                wall,
                f"worker died {self.crashes[key]} times: {outcome['error']}",
            )
            return
        if status == "failed":
            if outcome.get("traceback"):
                log.debug("%s failed:\n%s", key, outcome["traceback"])
            self._done(key, "failed", wall, outcome["error"])
            return
        # Trust the files, not the message: on a cluster without a shared file system
        # a worker could succeed elsewhere.
        try:
            complete = self.units[key].is_complete(self.root)
        except UnitConfigError as exc:
            complete, outcome["error"] = False, str(exc)
        if not complete:
            self._done(
                key,
                "failed",
                wall,
                outcome.get("error")
                or f"the worker reported {status}, but {self.root / key} is not "
                "complete (is the results root shared with the workers?)",
            )
            return
        self._done(key, status, wall)


def run_experiment(
    kind: str | ExperimentConfig,
    preset: str = "paper",
    *,
    envs: list[str] | tuple[str, ...] | None = None,
    seeds: list[int] | tuple[int, ...] | None = None,
    variants: list[str] | tuple[str, ...] | None = None,
    rows: list[str] | tuple[str, ...] | None = None,
    sigmas: list[float] | tuple[float, ...] | None = None,
    rollouts: int | None = None,
    stream: int | None = None,
    grid: int | None = None,
    box: Mapping[str, float | tuple[float, float]] | None = None,
    windows: list[tuple[int, int]] | tuple[tuple[int, int], ...] | None = None,
    method_configs: Mapping[str, Mapping[str, Any]] | None = None,
    root: str | Path = "results",
    backend: str = "local",
    max_workers: int = 1,
    ray_address: str | None = None,
    progress: bool = True,
) -> ExperimentReport:
    """Run an experiment: every missing unit, resuming partial ones.

    Args:
        kind: An experiment kind (:data:`~codesign.experiments.config.KINDS`) or an
            :class:`ExperimentConfig`.
        preset: ``"smoke"`` or ``"paper"`` (see :mod:`codesign.experiments.config`).
        envs, seeds, variants, rows, sigmas, rollouts, stream, grid, box, windows,
        method_configs: Narrow the preset's selections
            (:func:`~codesign.experiments.config.experiment_config`).
        root: The results tree (``docs/results-schema.md``).
        backend: ``"local"`` (a process pool), ``"inline"`` (this process, one
            unit after another: no worker start-up; see
            :mod:`codesign.experiments.backends`) or ``"ray"``.
        max_workers: Units in flight at once (local processes, or local Ray CPUs).
        ray_address: An existing Ray cluster; ``None`` starts a local Ray.
        progress: Draw a progress bar over units.

    Returns:
        The report (units ran, skipped; wall time).

    Raises:
        ValueError: a bad config or backend choice (the message says what to pass).
        ExperimentError: one or more units failed or were blocked; raised after all
            other units finished, with the report.
    """
    from tqdm.auto import tqdm

    from codesign.experiments.backends import (
        check_backend,
        held_unit_locks,
        make_backend,
    )

    check_backend(backend, max_workers, ray_address)
    plan = plan_experiment(
        kind,
        preset,
        envs=envs,
        seeds=seeds,
        variants=variants,
        rows=rows,
        sigmas=sigmas,
        rollouts=rollouts,
        stream=stream,
        grid=grid,
        box=box,
        windows=windows,
        method_configs=method_configs,
    )
    config = plan.config
    root_path = Path(root).resolve()
    root_path.mkdir(parents=True, exist_ok=True)
    if held := held_unit_locks(root_path):
        # Not an error (its units are refused one by one), but almost never wanted on
        # one machine: two runners share its cores, and with torch threads each runs
        # many times slower than alone.
        log.warning(
            "another runner is working in %s (%d units, e.g. %s: %s); runners side by "
            "side on one machine share its cores",
            root_path,
            len(held),
            *next(iter(held.items())),
        )
    report = ExperimentReport(
        kind=config.kind,
        preset=config.preset,
        root=str(root_path),
        backend=backend,
        max_workers=max_workers,
    )
    t0 = time.perf_counter()
    log.info(
        "%s (%s): %d units under %s, backend %s",
        config.kind,
        config.preset,
        len(plan.units),
        root_path,
        backend,
    )
    pool = make_backend(backend, max_workers, ray_address=ray_address)
    bar = tqdm(
        total=len(plan.units), unit="unit", desc=config.kind, disable=not progress
    )
    try:
        scheduler = _Scheduler(plan, root_path, pool, bar)
        scheduler.run()
    finally:
        bar.close()
        pool.close()
    report.units = [scheduler.results[u.key] for u in plan.units]
    report.wall_time_s = time.perf_counter() - t0
    log.info("%s", report.summary())
    if not report.ok:
        raise ExperimentError(report)
    return report
