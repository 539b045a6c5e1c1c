"""Declarative configs of the paper's evaluation: Fig. 5, Fig. 6, Table I and Fig. 7.

An :class:`ExperimentConfig` names everything a run of one experiment kind does: the
environments, the seeds, the policy variants (Fig. 5/6) or the Table I rows, and every
budget (:class:`TrainingSettings`, :class:`SweepSettings`, :class:`DesignSettings`).
:func:`experiment_config` builds one from a named preset:

* ``"smoke"`` finishes in seconds to a couple of minutes on a 2-core machine: VPush
  only, seeds 0 and 1, the PPO smoke preset, two σ_ε values and 3 rollouts a Fig. 6
  point, 6 optimiser iterations (so the first five and the last five both exist) with
  2 rollouts a pair and 2 test rollouts;
* ``"paper"`` is the paper's protocol: the four environments, seeds 0-4, the PPO
  paper presets trained for the x-ranges of the paper's Fig. 5 (:data:`FIG5_FRAMES`:
  Catch 5e6, VPush 2.5e6, PandaUPush 1e6, Scoop 5e5 frames (see the constant for why
  Scoop is shorter than the paper's 1.25e6), the reference's σ_ε sweeps
  (:data:`FIG6_SIGMAS`: Catch and VPush 0-0.9 step 0.1, Scoop 0-2.4 step 0.3,
  PandaUPush 0-3.6 step 0.4) with 50 rollouts a point per seed (250 over 5 seeds), and
  the reference's design optimisation settings
  (:data:`codesign.experiments.design.PAPER_SETTINGS`: iterations, rollouts per pair,
  test rollouts and w < 1 per env; β per Table I row).

The kinds share their training units: a Fig. 6 point and a Table I run use the
Fig. 5 policy of their environment, variant and seed, so the training budget lives in
one place (:class:`TrainingSettings`) whatever the kind. Fig. 7 has no units of its
own: it reads the Table I MTBO (w < 1, β = 1) runs (:data:`FIG7_ROWS`). ``"retest"``
adds to the Table I runs a low-noise test of their d_i* over the first and the last
five iterations (:attr:`DesignSettings.retest_rollouts` rollouts a design instead of
the protocol's 25; paper preset 400, smoke 4): the same Q_s5 and Q_e5 with most of
the binomial test noise taken out. ``"factorial"`` separates the two things claim (a)
changes at once, the objective (w < 1 or w = 1) and the policy (``rob1-pert1`` or
``rob0-pert1``): per method at β = 1, the two paper rows plus two off-paper rows
(:data:`FACTORIAL_ROWS`) that pair each objective with the other policy, every run
retested like ``"retest"``'s. ``"stress"`` is the factorial's plan plus, for every
run, its d_i* over the last five iterations tested again at other disturbances
(:attr:`DesignSettings.stress_sigmas`: by default σ_ε = 0 and the top of the env's
Fig. 6 sweep, :data:`STRESS_SIGMAS`), with the retest's rollouts: Q_e5 against σ_ε.
``"landscape"`` maps a trained policy's test success and q_rob over a grid of the
design box (:class:`LandscapeSettings`; no optimiser): what an objective that reads
q_rob is drawn to, and what that costs in success. The :data:`STRONG_ROWS` are Table
I's β = 1 rows optimised and tested at the top of the env's Fig. 6 sweep
(:data:`STRONG_SIGMAS`) instead of the training σ_ε, and the
:data:`STRONG_FACTORIAL_ROWS` the factorial's off-paper rows the same way; run them
with any of the design kinds (``--rows``), e.g. ``"retest"``, whose test is then at
that σ_ε too.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "DESIGN_KINDS",
    "DESIGN_ROWS",
    "FACTORIAL_METHODS",
    "FACTORIAL_PLAN_ROWS",
    "FACTORIAL_ROWS",
    "FIG5_FRAMES",
    "FIG6_SIGMAS",
    "FIG7_ROWS",
    "KINDS",
    "PRESET_NAMES",
    "RETEST_KINDS",
    "RETEST_ROLLOUTS",
    "STRESS_SIGMAS",
    "STRONG_FACTORIAL_ROWS",
    "STRONG_ROWS",
    "STRONG_SIGMAS",
    "TABLE1_ROWS",
    "VARIANTS",
    "DesignSettings",
    "ExperimentConfig",
    "LandscapeSettings",
    "SweepSettings",
    "Table1Row",
    "TrainingSettings",
    "Variant",
    "experiment_config",
    "factorial_rows",
    "short_name",
]

KINDS: tuple[str, ...] = (
    "fig5",
    "fig6",
    "table1",
    "fig7",
    "retest",
    "factorial",
    "stress",
    "landscape",
)
#: The kinds whose units are optimiser runs (:class:`Table1Row` rows).
DESIGN_KINDS: tuple[str, ...] = ("table1", "fig7", "retest", "factorial", "stress")
#: The kinds that retest their runs (``"stress"`` adds its σ_ε points to that).
RETEST_KINDS: tuple[str, ...] = ("retest", "factorial", "stress")
PRESET_NAMES: tuple[str, ...] = ("smoke", "paper")
#: Rollouts per design of the paper preset's retest: binomial standard error ≤ 0.025
#: (0.018 at a success rate of 0.85) against ≤ 0.1 for the protocol's 25.
RETEST_ROLLOUTS = 400


@dataclass(frozen=True)
class Variant:
    """A training variant of Fig. 5/6: which reward weight and disturbance to change.

    Attributes:
        w_rob: Robustness reward weight; ``None`` keeps the env's default (> 0).
        disturbance_sigma: Training disturbance σ_ε; ``None`` keeps the env's default.
    """

    w_rob: float | None
    disturbance_sigma: float | None


#: The four policy variants {w_rob > 0, = 0} x {σ_ε > 0, = 0} (results-schema names).
VARIANTS: dict[str, Variant] = {
    "rob1-pert1": Variant(None, None),
    "rob0-pert1": Variant(0.0, None),
    "rob1-pert0": Variant(None, 0.0),
    "rob0-pert0": Variant(0.0, 0.0),
}


@dataclass(frozen=True)
class Table1Row:
    """A Table I row: optimiser, success weight w and design-score weight β.

    Attributes:
        method: ``"mtbo"``, ``"bo"`` or ``"ga"``.
        w_lt1: ``True`` for w < 1 (the env's ``PAPER_SETTINGS`` w, the ``rob1-pert1``
            policy), ``False`` for w = 1 (success only, the ``rob0-pert1`` policy).
        beta: β ∈ [0, 1] (1: task mean, 0: worst task).
        policy: The training variant to optimise with instead of the one the paper
            pairs with ``w_lt1`` (the off-paper rows of :data:`FACTORIAL_ROWS`);
            ``None``: the paper's pairing.
        strong: Optimise (and test) at the top of the env's Fig. 6 sweep
            (:data:`STRONG_SIGMAS`) instead of the training σ_ε (the rows of
            :data:`STRONG_ROWS`).
    """

    method: str
    w_lt1: bool
    beta: float
    policy: str | None = None
    strong: bool = False

    def __post_init__(self) -> None:
        if self.policy is not None and self.policy not in VARIANTS:
            raise ValueError(
                f"unknown policy variant {self.policy!r}; choose from {list(VARIANTS)}"
            )

    @property
    def variant(self) -> str:
        """The training variant whose policy this row optimises with."""
        if self.policy is not None:
            return self.policy
        return "rob1-pert1" if self.w_lt1 else "rob0-pert1"


#: The seven rows of SPEC §7 / the paper's Table I (results-schema directory names).
TABLE1_ROWS: dict[str, Table1Row] = {
    "mtbo_wlt1_b0": Table1Row("mtbo", True, 0.0),
    "mtbo_wlt1_b1": Table1Row("mtbo", True, 1.0),
    "mtbo_w1_b1": Table1Row("mtbo", False, 1.0),
    "bo_wlt1_b1": Table1Row("bo", True, 1.0),
    "bo_w1_b1": Table1Row("bo", False, 1.0),
    "ga_wlt1_b1": Table1Row("ga", True, 1.0),
    "ga_w1_b1": Table1Row("ga", False, 1.0),
}

#: Claim (a) of Table I (w < 1 beats w = 1) changes two things at once: the
#: objective S_w (caging in it or not) and the policy (``rob1-pert1`` or
#: ``rob0-pert1``). The ``"factorial"`` kind separates them: for each method at β = 1,
#: the two paper rows and these two off-paper rows, which pair each objective with the
#: other policy, make a 2 x 2 design (w x policy) on the same seeds.
FACTORIAL_ROWS: dict[str, Table1Row] = {
    "mtbo_wlt1_b1_rob0": Table1Row("mtbo", True, 1.0, policy="rob0-pert1"),
    "mtbo_w1_b1_rob1": Table1Row("mtbo", False, 1.0, policy="rob1-pert1"),
    "bo_wlt1_b1_rob0": Table1Row("bo", True, 1.0, policy="rob0-pert1"),
    "bo_w1_b1_rob1": Table1Row("bo", False, 1.0, policy="rob1-pert1"),
    "ga_wlt1_b1_rob0": Table1Row("ga", True, 1.0, policy="rob0-pert1"),
    "ga_w1_b1_rob1": Table1Row("ga", False, 1.0, policy="rob1-pert1"),
}

#: Table I's β = 1 rows with the design optimised under strong disturbance: the
#: evaluator's rollouts (and the protocol's test rollouts) at the top of the env's
#: Fig. 6 sweep (:data:`STRONG_SIGMAS`) instead of the training σ_ε, the policies
#: the paper's rows use. Claim (a) for a user whose tool must work under a stronger
#: disturbance than the policy was trained at.
STRONG_ROWS: dict[str, Table1Row] = {
    f"{m}_{w}_b1_strong": Table1Row(m, w == "wlt1", 1.0, strong=True)
    for m in ("mtbo", "bo", "ga")
    for w in ("wlt1", "w1")
}

#: The factorial's off-paper rows (:data:`FACTORIAL_ROWS`) optimised and tested under
#: strong disturbance like :data:`STRONG_ROWS`: with them, claim (a) taken apart (the
#: objective against the policy) at the top of the env's Fig. 6 sweep
#: (:func:`factorial_rows` with ``strong=True``).
STRONG_FACTORIAL_ROWS: dict[str, Table1Row] = {
    f"{name}_strong": dataclasses.replace(row, strong=True)
    for name, row in FACTORIAL_ROWS.items()
}

#: Every optimiser row the runner knows: Table I's, the factorial's and the strong
#: disturbance's.
DESIGN_ROWS: dict[str, Table1Row] = {
    **TABLE1_ROWS,
    **FACTORIAL_ROWS,
    **STRONG_ROWS,
    **STRONG_FACTORIAL_ROWS,
}

#: The factorial's methods, in plan order.
FACTORIAL_METHODS: tuple[str, ...] = tuple(
    dict.fromkeys(r.method for r in FACTORIAL_ROWS.values())
)


def factorial_rows(method: str, *, strong: bool = False) -> dict[tuple[bool, str], str]:
    """A method's four factorial cells, (w < 1?, policy variant) -> row name: its
    β = 1 rows of :data:`DESIGN_ROWS` (Table I's two, then the two off-paper ones);
    with ``strong``, the same four optimised under strong disturbance
    (:data:`STRONG_ROWS`' two, then :data:`STRONG_FACTORIAL_ROWS`' two)."""
    return {
        (r.w_lt1, r.variant): name
        for name, r in DESIGN_ROWS.items()
        if r.method == method and r.beta == 1.0 and r.strong == strong
    }


#: The factorial kind's default rows: per method, the paper's β = 1 rows and the two
#: off-paper ones (the paper rows' units are Table I's: the same keys and files).
FACTORIAL_PLAN_ROWS: tuple[str, ...] = tuple(
    name for m in FACTORIAL_METHODS for name in factorial_rows(m).values()
)

#: Fig. 7 draws d_i* of the MTBO (w < 1, β = 1) runs of Table I.
FIG7_ROWS: tuple[str, ...] = ("mtbo_wlt1_b1",)

_ENV_IDS: tuple[str, ...] = (
    "codesign/Catch-v0",
    "codesign/VPush-v0",
    "codesign/PandaUPush-v0",
    "codesign/Scoop-v0",
)

#: Fig. 5 training frames per env: the x-ranges of the paper's Fig. 5 (Catch 5e6,
#: VPush 2.5e6, PandaUPush 1e6) except Scoop: 5e5 instead of the paper's 1.25e6. Our
#: Scoop policy reached 0.9 training success at 1.1e5 frames and 0.96 at 1.3e5 (the
#: shipped run's log), and Scoop steps at ~700 frames/s here, so 1.25e6 frames x 20
#: runs would cost ~10 h for a flat tail. The Table I and Fig. 6 policies are the same
#: runs.
FIG5_FRAMES: dict[str, int] = {
    "codesign/Catch-v0": 5_000_000,
    "codesign/VPush-v0": 2_500_000,
    "codesign/PandaUPush-v0": 1_000_000,
    "codesign/Scoop-v0": 500_000,
}


def _grid(stop: float, step: float) -> tuple[float, ...]:
    n = round(stop / step)
    return tuple(round(k * step, 6) for k in range(n + 1))


#: Fig. 6 σ_ε sweeps of the reference (``experiments/perturb_test.sh``).
FIG6_SIGMAS: dict[str, tuple[float, ...]] = {
    "codesign/Catch-v0": _grid(0.9, 0.1),
    "codesign/VPush-v0": _grid(0.9, 0.1),
    "codesign/PandaUPush-v0": _grid(3.6, 0.4),
    "codesign/Scoop-v0": _grid(2.4, 0.3),
}

#: σ_ε of the ``"stress"`` kind's tests: no disturbance and the top of the env's
#: Fig. 6 sweep (the training σ_ε's point is the retest's).
STRESS_SIGMAS: dict[str, tuple[float, ...]] = {
    e: (sigmas[0], sigmas[-1]) for e, sigmas in FIG6_SIGMAS.items()
}


#: σ_ε of the :data:`STRONG_ROWS`' optimisation and tests: the top of the env's
#: Fig. 6 sweep (Catch and VPush 0.9, Panda UPush 3.6, Scoop 2.4).
STRONG_SIGMAS: dict[str, float] = {e: s[-1] for e, s in FIG6_SIGMAS.items()}


def short_name(env_id: str) -> str:
    """``"codesign/VPush-v0"`` -> ``"VPush"`` (the results tree's ``<Env>``)."""
    return env_id.split("/")[-1].split("-v")[0]


def _resolve_env(name: str) -> str:
    from codesign.cli import resolve_env_id

    try:
        return resolve_env_id(name, registered=False)
    except SystemExit as exc:
        raise ValueError(str(exc)) from None


def _check_positive_int(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return value


def _check_window(window: Any) -> tuple[int, int]:
    """An iteration window ``(start, stop)``, ``0 <= start < stop``."""
    try:
        start, stop = window
    except (TypeError, ValueError):
        raise ValueError(f"a window is (start, stop), got {window!r}") from None
    for v in (start, stop):
        if isinstance(v, bool) or not isinstance(v, int):
            raise ValueError(f"a window's bounds are integers, got {window!r}")
    if not 0 <= start < stop:
        raise ValueError(f"a window needs 0 <= start < stop, got {window!r}")
    return (start, stop)


def _check_sigma_list(name: str, sigmas: Any) -> tuple[float, ...]:
    """A non-empty list of distinct (to 2 decimals: file names) finite σ_ε >= 0."""
    values = tuple(sigmas)
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ValueError(f"{name} must hold numbers, got {v!r}")
        if not (math.isfinite(v) and v >= 0):
            raise ValueError(f"{name} must hold finite values >= 0, got {v!r}")
    keys = [f"{float(v):.2f}" for v in values]
    if not values or len(set(keys)) != len(keys):
        raise ValueError(
            f"{name} must be a non-empty list of distinct values (to 2 decimals), "
            f"got {list(values)}"
        )
    return tuple(float(v) for v in values)


def _check_box(name: str, box: Any) -> dict[str, tuple[float, float]]:
    """A sub-box spec: per coordinate name a value or a ``(low, high)`` pair of finite
    numbers with ``low <= high``, as ``(low, high)`` floats."""
    if not isinstance(box, Mapping):
        raise ValueError(f"{name} must map coordinate names to values, got {box!r}")
    out = {}
    for coord, spec in box.items():
        pair = tuple(spec) if isinstance(spec, tuple | list) else (spec, spec)
        ok = len(pair) == 2 and all(
            not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)
            for v in pair
        )
        if not ok:
            raise ValueError(
                f"{name}[{coord!r}] must be a finite value or a (low, high) pair, "
                f"got {spec!r}"
            )
        if pair[0] > pair[1]:
            raise ValueError(
                f"{name}[{coord!r}] has low {pair[0]} above high {pair[1]}"
            )
        out[str(coord)] = (float(pair[0]), float(pair[1]))
    return out


def _check_per_env(name: str, mapping: dict[str, Any], envs: tuple[str, ...]) -> None:
    missing = [e for e in envs if e not in mapping]
    if missing:
        raise ValueError(
            f"{name} has no entry for {missing}; give one per environment of the "
            "experiment"
        )


#: PPOConfig fields both presets set for every training unit. Fig. 5 plots success
#: only, so the w_rob = 0 variants skip q_rob where the env can (Scoop: its
#: energy-margin estimates; the parameters trained are the same, and the field is
#: result-neutral, so units trained before it are still complete).
_TRAIN_OVERRIDES: dict[str, Any] = {"log_robustness": False}


@dataclass(frozen=True)
class TrainingSettings:
    """Budgets of the Fig. 5 training units (one PPO run per env, variant and seed).

    Attributes:
        ppo_preset: The :func:`codesign.policy.preset` name, ``"smoke"`` or
            ``"paper"``.
        total_frames: Frames per env id, overriding the preset's ``total_frames``;
            an env not listed keeps the preset's.
        overrides: Further :class:`~codesign.policy.PPOConfig` fields for every run.
    """

    ppo_preset: str = "paper"
    total_frames: dict[str, int] = field(default_factory=dict)
    overrides: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.ppo_preset not in PRESET_NAMES:
            raise ValueError(
                f"unknown PPO preset {self.ppo_preset!r}; choose one of {PRESET_NAMES}"
            )
        object.__setattr__(self, "total_frames", dict(self.total_frames))
        object.__setattr__(self, "overrides", dict(self.overrides))
        for env_id, frames in self.total_frames.items():
            _check_positive_int(f"total_frames[{env_id!r}]", frames)
        for key in ("env_id", "seed", "w_rob", "disturbance_sigma", "total_frames"):
            if key in self.overrides:
                raise ValueError(
                    f"overrides may not set {key!r}: the runner sets it per unit "
                    "(use total_frames for the frame budget)"
                )

    def ppo_config(self, env_id: str, variant: str, seed: int) -> Any:
        """The :class:`~codesign.policy.PPOConfig` of one training unit."""
        from codesign.policy.config import preset

        v = VARIANTS[variant]
        values: dict[str, Any] = dict(self.overrides)
        if env_id in self.total_frames:
            values["total_frames"] = self.total_frames[env_id]
        return preset(
            env_id,
            self.ppo_preset,
            seed=seed,
            w_rob=v.w_rob,
            disturbance_sigma=v.disturbance_sigma,
            **values,
        )


@dataclass(frozen=True)
class SweepSettings:
    """Budgets of the Fig. 6 units (one σ_ε point per env, variant and seed).

    Attributes:
        sigmas: The σ_ε values per env id (>= 0, distinct at 2 decimals: the file
            name is ``sigma<σ:.2f>.json``).
        rollouts_per_point: Rollouts per point and seed, one per random (design,
            task) pair (the paper's 50, x 5 seeds = 250).
    """

    sigmas: dict[str, tuple[float, ...]] = field(
        default_factory=lambda: dict(FIG6_SIGMAS)
    )
    rollouts_per_point: int = 50

    def __post_init__(self) -> None:
        object.__setattr__(
            self,
            "sigmas",
            {k: tuple(float(s) for s in v) for k, v in self.sigmas.items()},
        )
        _check_positive_int("rollouts_per_point", self.rollouts_per_point)
        for env_id, grid in self.sigmas.items():
            if not grid:
                raise ValueError(f"sigmas[{env_id!r}] is empty; give at least one σ_ε")
            bad = [s for s in grid if not (math.isfinite(s) and s >= 0)]
            if bad:
                raise ValueError(f"sigmas[{env_id!r}] must be >= 0, got {bad}")
            names = [f"{s:.2f}" for s in grid]
            if len(set(names)) != len(names):
                raise ValueError(
                    f"sigmas[{env_id!r}] = {grid} has values equal at 2 decimals "
                    "(they would share a result file); space them by >= 0.01"
                )


#: Points per axis of the paper preset's landscape grid: the design box's dimension
#: sets the count (VPush 1-D: 13 designs; Scoop 2-D: 49; Panda UPush 4-D: 81; Catch
#: 5-D: 243).
LANDSCAPE_GRID: dict[str, int] = {
    "codesign/Catch-v0": 3,
    "codesign/VPush-v0": 13,
    "codesign/PandaUPush-v0": 3,
    "codesign/Scoop-v0": 7,
}
#: Most designs one landscape unit may hold (a grid beyond it is refused).
LANDSCAPE_MAX_DESIGNS = 2000


@dataclass(frozen=True)
class LandscapeSettings:
    """Budgets of the ``"landscape"`` units (one grid per env, variant and seed).

    The grid has ``grid[env]`` equally spaced values per design coordinate, both
    bounds included, and holds every combination (``grid ** dim`` designs) that
    satisfies the design space's constraints (Panda UPush: 63 of 3 ** 4).

    Attributes:
        grid: Points per axis, per env id (>= 2).
        rollouts: Test rollouts per design, per env id (tasks stratified over H,
            as :meth:`~codesign.policy.PolicyEvaluator.test_success`).
        sigmas: σ_ε of the rollouts, per env id: one landscape per value; an env
            not listed has one at its default σ_ε (the training σ_ε of the ``pert1``
            variants).
        stream: The rollouts' seed stream (``>= 0``; see
            :class:`~codesign.experiments.units.LandscapeUnit`): 0 by default, another
            value for rollouts independent of stream 0's.
        box: Per env id, a sub-box of its design box: per coordinate name a
            ``(low, high)`` range (``low == high`` holds the coordinate at one
            value); an env not listed gets the whole box. The names and bounds are
            checked against the env's design space when the plan is made
            (:func:`~codesign.experiments.units.landscape_box`).
    """

    grid: dict[str, int] = field(default_factory=lambda: dict(LANDSCAPE_GRID))
    rollouts: dict[str, int] = field(
        default_factory=lambda: dict.fromkeys(LANDSCAPE_GRID, 32)
    )
    sigmas: dict[str, tuple[float, ...]] = field(default_factory=dict)
    stream: int = 0
    box: dict[str, dict[str, tuple[float, float]]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(
            self,
            "box",
            {e: _check_box(f"landscape.box[{e!r}]", b) for e, b in self.box.items()},
        )
        k = self.stream
        if isinstance(k, bool) or not isinstance(k, int) or k < 0:
            raise ValueError(f"landscape.stream must be an integer >= 0, got {k!r}")
        for name in ("grid", "rollouts"):
            mapping = dict(getattr(self, name))
            object.__setattr__(self, name, mapping)
            for env_id, value in mapping.items():
                _check_positive_int(f"landscape.{name}[{env_id!r}]", value)
        for env_id, g in self.grid.items():
            if g < 2:
                raise ValueError(
                    f"landscape.grid[{env_id!r}] must be >= 2 (both bounds), got {g}"
                )
        sigmas = {
            env_id: _check_sigma_list(f"landscape.sigmas[{env_id!r}]", values)
            for env_id, values in self.sigmas.items()
        }
        object.__setattr__(self, "sigmas", sigmas)

    def sigmas_of(self, env_id: str) -> tuple[float | None, ...]:
        """The σ_ε of an env's landscapes (``None``: the env's default)."""
        return self.sigmas.get(env_id, (None,))


@dataclass(frozen=True)
class DesignSettings:
    """Budgets of the Table I units (one optimiser run per env, row and seed).

    An *iteration* is what :func:`codesign.bo.optimize` calls one: a pair for MTBO, a
    design on every task for BO, a generation for GA; Q_s5 and Q_e5 are over the
    first and the last five of them.

    Attributes:
        iterations: Iterations per env id (the reference's: 50, Scoop 30).
        n_rollouts: Rollouts N per evaluated pair, per env id.
        test_rollouts: Rollouts behind the test success of each d_i*, per env id.
        method_iterations: Per-method exceptions to ``iterations``:
            ``{method: {env_id: n}}`` (e.g. fewer GA generations); empty by default.
        method_n_rollouts: Per-method exceptions to ``n_rollouts``:
            ``{method: {env_id: n}}`` (the reference evaluated BO and GA designs with
            fewer rollouts per task than MTBO pairs).
        method_configs: Per-method config fields, ``{method: {field: value}}``, for
            ``MTBOConfig`` / ``BOConfig`` / ``GAConfig``; a method not listed uses
            :func:`~codesign.experiments.design.optimize_design`'s default (for MTBO
            the count rule for λ_h). A run in the results tree is checked against
            these fields resolved over the method's defaults of today, as run
            (:func:`~codesign.bo.config_mismatch`): one made under an older default
            is a conflict, and is kept by naming the fields it ran with here.
        retest_rollouts: Rollouts per design of the ``"retest"`` kind's low-noise
            test of d_i* over the first and the last five iterations, per env id
            (the ``"stress"`` kind's tests use as many).
        stress_sigmas: σ_ε values (each ``>= 0``) of the ``"stress"`` kind's tests,
            per env id.
        retest_windows: Iteration windows ``(start, stop)`` (as ``range``) whose
            d_i* the ``"retest"`` kind also tests, with the retest's rollouts, one
            :class:`~codesign.experiments.units.WindowRetestUnit` per run and
            window; none by default.
    """

    iterations: dict[str, int] = field(default_factory=dict)
    n_rollouts: dict[str, int] = field(default_factory=dict)
    test_rollouts: dict[str, int] = field(default_factory=dict)
    method_iterations: dict[str, dict[str, int]] = field(default_factory=dict)
    method_n_rollouts: dict[str, dict[str, int]] = field(default_factory=dict)
    method_configs: dict[str, dict[str, Any]] = field(default_factory=dict)
    retest_rollouts: dict[str, int] = field(default_factory=dict)
    stress_sigmas: dict[str, tuple[float, ...]] = field(default_factory=dict)
    retest_windows: tuple[tuple[int, int], ...] = ()

    def __post_init__(self) -> None:
        windows = tuple(_check_window(w) for w in self.retest_windows)
        if len(set(windows)) != len(windows):
            raise ValueError(f"retest_windows repeats a window: {list(windows)}")
        object.__setattr__(self, "retest_windows", windows)
        for name in ("iterations", "n_rollouts", "test_rollouts", "retest_rollouts"):
            mapping = dict(getattr(self, name))
            object.__setattr__(self, name, mapping)
            for env_id, value in mapping.items():
                _check_positive_int(f"{name}[{env_id!r}]", value)
        stress = {
            env_id: _check_sigma_list(f"stress_sigmas[{env_id!r}]", sigmas)
            for env_id, sigmas in self.stress_sigmas.items()
        }
        object.__setattr__(self, "stress_sigmas", stress)
        methods = {r.method for r in DESIGN_ROWS.values()}
        for name in ("method_iterations", "method_n_rollouts", "method_configs"):
            mapping = {k: dict(v) for k, v in getattr(self, name).items()}
            object.__setattr__(self, name, mapping)
            unknown = set(mapping) - methods
            if unknown:
                raise ValueError(
                    f"{name} names unknown methods {sorted(unknown)}; use "
                    f"{sorted(methods)}"
                )
        for method, fields in self.method_configs.items():
            _check_method_config(method, fields)
        for name in ("method_iterations", "method_n_rollouts"):
            for method, per_env in getattr(self, name).items():
                for env_id, value in per_env.items():
                    _check_positive_int(f"{name}[{method!r}][{env_id!r}]", value)

    def budget(self, env_id: str, method: str) -> int:
        """Iterations of a ``method`` run on ``env_id``."""
        return self.method_iterations.get(method, {}).get(
            env_id, self.iterations[env_id]
        )

    def rollouts(self, env_id: str, method: str) -> int:
        """Rollouts per evaluated pair of a ``method`` run on ``env_id``."""
        return self.method_n_rollouts.get(method, {}).get(
            env_id, self.n_rollouts[env_id]
        )

    @classmethod
    def paper(cls, env_ids: tuple[str, ...]) -> DesignSettings:
        """The reference's settings (``design.PAPER_SETTINGS`` for MTBO; BO and GA
        from reference-notes §9–§10: BO 8 rollouts per task for Catch (VPush's were
        not found: the same), 4 for Panda and Scoop, 30 iterations for both; GA 4
        rollouts per task, 25 generations for Panda, 20 for Scoop (Catch and VPush
        not found: 50, MTBO's). Test rollouts are 25 for every method, so the test
        success of d_i* is measured alike."""
        from codesign.experiments.design import PAPER_SETTINGS

        def only(d: dict[str, int]) -> dict[str, int]:
            return {k: v for k, v in d.items() if k in env_ids}

        return cls(
            iterations={e: PAPER_SETTINGS[e].iterations for e in env_ids},
            n_rollouts={e: PAPER_SETTINGS[e].n_rollouts for e in env_ids},
            test_rollouts={e: PAPER_SETTINGS[e].test_rollouts for e in env_ids},
            retest_rollouts=dict.fromkeys(env_ids, RETEST_ROLLOUTS),
            stress_sigmas={e: STRESS_SIGMAS[e] for e in env_ids},
            method_iterations={
                "bo": only({"codesign/PandaUPush-v0": 30, "codesign/Scoop-v0": 30}),
                "ga": only({"codesign/PandaUPush-v0": 25, "codesign/Scoop-v0": 20}),
            },
            method_n_rollouts={
                "bo": only(
                    {
                        "codesign/Catch-v0": 8,
                        "codesign/VPush-v0": 8,
                        "codesign/PandaUPush-v0": 4,
                        "codesign/Scoop-v0": 4,
                    }
                ),
                "ga": only(
                    dict.fromkeys(
                        (
                            "codesign/Catch-v0",
                            "codesign/VPush-v0",
                            "codesign/PandaUPush-v0",
                            "codesign/Scoop-v0",
                        ),
                        4,
                    )
                ),
            },
        )


@dataclass(frozen=True)
class ExperimentConfig:
    """One experiment: its kind, what it covers and every budget.

    Build it with :func:`experiment_config` (a named preset plus selections); the
    constructor validates it either way.

    Attributes:
        kind: ``"fig5"`` (training curves), ``"fig6"`` (success against σ_ε),
            ``"table1"`` (design optimisation), ``"fig7"`` (the Table I MTBO
            w < 1, β = 1 runs) or ``"retest"`` (the Table I runs and a low-noise
            test of their first and last five d_i*) or ``"factorial"`` (claim (a)
            as a 2 x 2 design, w x policy, with retests: :data:`FACTORIAL_ROWS`)
            or ``"stress"`` (the factorial's runs and retests, and Q_e5 of every
            run at the σ_ε of :attr:`DesignSettings.stress_sigmas`) or
            ``"landscape"`` (each policy's test success and q_rob over a grid of
            the design box: :class:`LandscapeSettings`).
        preset: The preset it was built from (recorded, not interpreted).
        envs: Environment ids.
        seeds: Non-negative integer seeds; every unit's randomness derives from its
            seed.
        variants: Training variants (:data:`VARIANTS`) for ``fig5`` / ``fig6`` /
            ``landscape``.
        rows: Optimiser rows (:data:`DESIGN_ROWS`) for ``table1`` / ``fig7`` /
            ``retest`` / ``factorial`` / ``stress``; empty: Table I's seven (for
            ``fig7``, :data:`FIG7_ROWS`; for ``factorial`` and ``stress``,
            :data:`FACTORIAL_PLAN_ROWS`).
        training: The Fig. 5 training budget (shared by every kind).
        sweep: The Fig. 6 budget.
        design: The Table I budget.
        landscape: The ``landscape`` budget.
    """

    kind: str
    preset: str
    envs: tuple[str, ...]
    seeds: tuple[int, ...]
    variants: tuple[str, ...] = tuple(VARIANTS)
    rows: tuple[str, ...] = ()
    training: TrainingSettings = field(default_factory=TrainingSettings)
    sweep: SweepSettings = field(default_factory=SweepSettings)
    design: DesignSettings = field(default_factory=DesignSettings)
    landscape: LandscapeSettings = field(default_factory=LandscapeSettings)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(
                f"unknown experiment kind {self.kind!r}; choose one of {list(KINDS)}"
            )
        envs = tuple(_resolve_env(e) for e in self.envs)
        if not envs:
            raise ValueError("envs is empty; name at least one environment")
        if len(set(envs)) != len(envs):
            raise ValueError(f"envs {list(self.envs)} names an environment twice")
        object.__setattr__(self, "envs", envs)
        seeds = tuple(self.seeds)
        if not seeds:
            raise ValueError("seeds is empty; give at least one seed, e.g. seeds=(0,)")
        for s in seeds:
            if isinstance(s, bool) or not isinstance(s, int) or s < 0:
                raise ValueError(f"seeds must be integers >= 0, got {s!r}")
        if len(set(seeds)) != len(seeds):
            raise ValueError(f"seeds {list(seeds)} repeat a seed")
        object.__setattr__(self, "seeds", seeds)
        if not self.rows:
            rows = {
                "fig7": FIG7_ROWS,
                "factorial": FACTORIAL_PLAN_ROWS,
                "stress": FACTORIAL_PLAN_ROWS,
            }.get(self.kind, tuple(TABLE1_ROWS))
            object.__setattr__(self, "rows", rows)
        for name, known in (("variants", VARIANTS), ("rows", DESIGN_ROWS)):
            chosen = tuple(getattr(self, name))
            if not chosen:
                raise ValueError(f"{name} is empty; choose from {list(known)}")
            unknown = [c for c in chosen if c not in known]
            if unknown:
                raise ValueError(f"unknown {name} {unknown}; choose from {list(known)}")
            object.__setattr__(self, name, chosen)
        if self.kind == "fig7" and set(self.rows) - set(FIG7_ROWS):
            raise ValueError(
                f"fig7 reads the Table I rows {list(FIG7_ROWS)} only, got "
                f"{list(self.rows)}; run kind 'table1' for the other rows"
            )
        if self.kind == "fig6":
            _check_per_env("sweep.sigmas", self.sweep.sigmas, envs)
        if self.kind in DESIGN_KINDS:
            for name in ("iterations", "n_rollouts", "test_rollouts"):
                _check_per_env(f"design.{name}", getattr(self.design, name), envs)
        if self.kind in RETEST_KINDS:
            _check_per_env("design.retest_rollouts", self.design.retest_rollouts, envs)
        if self.kind == "stress":
            _check_per_env("design.stress_sigmas", self.design.stress_sigmas, envs)
        if self.kind == "landscape":
            _check_per_env("landscape.grid", self.landscape.grid, envs)
            _check_per_env("landscape.rollouts", self.landscape.rollouts, envs)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready description (the dry-run plan prints it); per-env budgets
        are listed for this config's envs only."""

        def mine(mapping: dict[str, Any]) -> dict[str, Any]:
            return {k: v for k, v in mapping.items() if k in self.envs}

        return {
            "kind": self.kind,
            "preset": self.preset,
            "envs": list(self.envs),
            "seeds": list(self.seeds),
            "variants": list(self.variants),
            "rows": list(self.rows),
            "training": {
                "ppo_preset": self.training.ppo_preset,
                "total_frames": mine(self.training.total_frames),
                "overrides": dict(self.training.overrides),
            },
            "sweep": {
                "sigmas": {k: list(v) for k, v in mine(self.sweep.sigmas).items()},
                "rollouts_per_point": self.sweep.rollouts_per_point,
            },
            "design": {
                "iterations": mine(self.design.iterations),
                "n_rollouts": mine(self.design.n_rollouts),
                "test_rollouts": mine(self.design.test_rollouts),
                "method_iterations": {
                    m: mine(v) for m, v in self.design.method_iterations.items()
                },
                "method_n_rollouts": {
                    m: mine(v) for m, v in self.design.method_n_rollouts.items()
                },
                "method_configs": dict(self.design.method_configs),
                "retest_rollouts": mine(self.design.retest_rollouts),
                "stress_sigmas": {
                    k: list(v) for k, v in mine(self.design.stress_sigmas).items()
                },
                **(
                    {"retest_windows": [list(w) for w in self.design.retest_windows]}
                    if self.design.retest_windows
                    else {}
                ),
            },
            "landscape": {
                "grid": mine(self.landscape.grid),
                "rollouts": mine(self.landscape.rollouts),
                "sigmas": {k: list(v) for k, v in mine(self.landscape.sigmas).items()},
                **(
                    {
                        "box": {
                            e: {c: list(r) for c, r in b.items()}
                            for e, b in mine(self.landscape.box).items()
                        }
                    }
                    if self.landscape.box
                    else {}
                ),
            },
        }


def _smoke_sigmas(env_ids: tuple[str, ...]) -> dict[str, tuple[float, ...]]:
    # The first and the middle value of the paper's sweep (0 and about the training
    # σ_ε): both ends of the comparison the figure makes.
    return {
        e: (FIG6_SIGMAS[e][0], FIG6_SIGMAS[e][len(FIG6_SIGMAS[e]) // 2])
        for e in env_ids
    }


def _fits(value: Any, hint: Any) -> bool:
    """Whether a (JSON-typed) value is of a config field's annotated type: ``bool``,
    ``int``, ``float`` (an int too), ``str``, ``None``, ``Literal``, unions and
    ``tuple[X, ...]`` (a list too). Other annotations are not checked."""
    import types
    import typing

    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is type(None):
        return value is None
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if hint is str:
        return isinstance(value, str)
    if origin is typing.Literal:
        return any(value == a and type(value) is type(a) for a in args)
    if origin in (typing.Union, types.UnionType):
        return any(_fits(value, a) for a in args)
    if origin is tuple:
        if not isinstance(value, tuple | list):
            return False
        if len(args) == 2 and args[1] is Ellipsis:
            return all(_fits(v, args[0]) for v in value)
        return len(value) == len(args) and all(map(_fits, value, args))
    return True


def _check_method_config(method: str, fields: Mapping[str, Any]) -> None:
    """Refuse config fields that ``method``'s config class does not take (naming the
    fields it has), a value its own validation refuses, or one not of its field's
    annotated type (``"2"`` for an int)."""
    import dataclasses as dc
    import typing

    from codesign.bo import METHODS

    config_cls = METHODS[method][0]
    known = [f.name for f in dc.fields(config_cls)]
    unknown = sorted(set(fields) - set(known))
    if unknown:
        raise ValueError(
            f"method_configs[{method!r}] has fields {unknown} that "
            f"{config_cls.__name__} does not; it has {known}"
        )
    hints = typing.get_type_hints(config_cls)
    for name, value in fields.items():
        # A Literal's choices are named better by the class's own check, below.
        if typing.get_origin(hints[name]) is typing.Literal:
            continue
        if not _fits(value, hints[name]):
            raise ValueError(
                f"method_configs[{method!r}][{name!r}] = {value!r} is not of "
                f"{config_cls.__name__}.{name}'s type {hints[name]}"
            )
    try:
        config_cls(**fields)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"method_configs[{method!r}]: {exc}") from exc


def experiment_config(
    kind: str,
    preset: str = "paper",
    *,
    envs: tuple[str, ...] | list[str] | None = None,
    seeds: tuple[int, ...] | list[int] | None = None,
    variants: tuple[str, ...] | list[str] | None = None,
    rows: tuple[str, ...] | list[str] | None = None,
    sigmas: tuple[float, ...] | list[float] | None = None,
    rollouts: int | None = None,
    stream: int | None = None,
    grid: int | None = None,
    box: Mapping[str, float | tuple[float, float]] | None = None,
    windows: Sequence[tuple[int, int]] | None = None,
    method_configs: Mapping[str, Mapping[str, Any]] | None = None,
) -> ExperimentConfig:
    """The config of an experiment kind from a named preset.

    Args:
        kind: ``"fig5"``, ``"fig6"``, ``"table1"``, ``"fig7"``, ``"retest"``,
            ``"factorial"``, ``"stress"`` or ``"landscape"``.
        preset: ``"smoke"`` (VPush, seeds 0-1, tiny budgets; a landscape of 3 points
            per axis and 2 rollouts a design) or ``"paper"`` (all four
            envs, seeds 0-4, the paper's budgets; see the module docstring).
        envs: Environments (short names or ids) instead of the preset's.
        seeds: Seeds instead of the preset's.
        variants: Training variants (Fig. 5/6) instead of all four.
        rows: Optimiser rows (:data:`DESIGN_ROWS`) instead of the kind's default
            (Table I's seven; ``fig7`` always uses :data:`FIG7_ROWS`, ``factorial``
            and ``stress`` default to :data:`FACTORIAL_PLAN_ROWS`).
        sigmas: σ_ε values for every env instead of the preset's: the Fig. 6 points
            (``fig6``), the stress tests (``stress``) or the landscapes
            (``landscape``; by default one at the env's σ_ε); other kinds take none.
        rollouts: ``landscape`` only: test rollouts per design for every env
            instead of the preset's.
        stream: ``landscape`` only: the rollouts' seed stream instead of 0.
        grid: ``landscape`` only: points per design coordinate for every env
            instead of the preset's (:data:`LANDSCAPE_GRID`; >= 2). A unit file
            records its grid, so a grid other than an existing file's goes to
            another stream (or ``root``).
        box: ``landscape`` only: a sub-box of the design box for every env, per
            coordinate name a value (held there) or a ``(low, high)`` range; the
            grid spans it instead of the whole box, and its files are keyed by it
            (``-box-<label>``).
        windows: ``retest`` only: iteration windows ``(start, stop)`` whose d_i* are
            retested too (:attr:`DesignSettings.retest_windows`).
        method_configs: Kinds with optimiser runs only: config fields per method,
            ``{"mtbo": {"task_model": "botorch"}}``, over the preset's
            (:attr:`DesignSettings.method_configs`); checked against the method's
            config class (an unknown field or a bad value is refused).

    Raises:
        ValueError: an unknown kind, preset, env, variant or row, or an empty list;
            the message lists the valid choices.
    """
    if preset not in PRESET_NAMES:
        raise ValueError(
            f"unknown preset {preset!r}; choose one of {list(PRESET_NAMES)}"
        )
    if rows is not None and not rows:
        raise ValueError(f"rows is empty; choose from {list(DESIGN_ROWS)}")
    if envs is not None:
        env_ids = tuple(_resolve_env(e) for e in envs)
    elif preset == "smoke":
        env_ids = ("codesign/VPush-v0",)
    else:
        env_ids = _ENV_IDS
    if seeds is None:
        seeds = (0, 1) if preset == "smoke" else (0, 1, 2, 3, 4)
    known = [e for e in env_ids if e in FIG6_SIGMAS]
    if preset == "smoke":
        training = TrainingSettings(
            ppo_preset="smoke", overrides=dict(_TRAIN_OVERRIDES)
        )
        sweep = SweepSettings(sigmas=_smoke_sigmas(tuple(known)), rollouts_per_point=3)
        design = DesignSettings(
            iterations=dict.fromkeys(env_ids, 6),
            n_rollouts=dict.fromkeys(env_ids, 2),
            test_rollouts=dict.fromkeys(env_ids, 2),
            retest_rollouts=dict.fromkeys(env_ids, 4),
            stress_sigmas={e: STRESS_SIGMAS[e] for e in known},
        )
        landscape = LandscapeSettings(
            grid=dict.fromkeys(env_ids, 3), rollouts=dict.fromkeys(env_ids, 2)
        )
    else:
        training = TrainingSettings(
            ppo_preset="paper",
            total_frames=dict(FIG5_FRAMES),
            overrides=dict(_TRAIN_OVERRIDES),
        )
        sweep = SweepSettings(sigmas=dict(FIG6_SIGMAS), rollouts_per_point=50)
        design = DesignSettings.paper(tuple(known))
        landscape = LandscapeSettings()
    if sigmas is not None:
        if kind not in ("fig6", "stress", "landscape"):
            raise ValueError(
                f"sigmas applies to kinds fig6, stress and landscape, not {kind!r}"
            )
        chosen = dict.fromkeys(known, tuple(sigmas))
        if kind == "fig6":
            sweep = SweepSettings(
                sigmas=chosen, rollouts_per_point=sweep.rollouts_per_point
            )
        elif kind == "stress":
            design = dataclasses.replace(design, stress_sigmas=chosen)
        else:
            landscape = dataclasses.replace(
                landscape, sigmas=dict.fromkeys(env_ids, tuple(sigmas))
            )
    if rollouts is not None:
        if kind != "landscape":
            raise ValueError(f"rollouts applies to kind landscape, not {kind!r}")
        landscape = dataclasses.replace(
            landscape, rollouts=dict.fromkeys(env_ids, rollouts)
        )
    if stream is not None:
        if kind != "landscape":
            raise ValueError(f"stream applies to kind landscape, not {kind!r}")
        landscape = dataclasses.replace(landscape, stream=stream)
    if grid is not None:
        if kind != "landscape":
            raise ValueError(f"grid applies to kind landscape, not {kind!r}")
        landscape = dataclasses.replace(landscape, grid=dict.fromkeys(env_ids, grid))
    if box is not None:
        if kind != "landscape":
            raise ValueError(f"box applies to kind landscape, not {kind!r}")
        if not box:
            raise ValueError("box is empty; give at least one coordinate")
        landscape = dataclasses.replace(
            landscape, box={e: _check_box("box", box) for e in env_ids}
        )
    if windows is not None:
        if kind != "retest":
            raise ValueError(f"windows applies to kind retest, not {kind!r}")
        if not windows:
            raise ValueError("windows is empty; give at least one (start, stop)")
        design = dataclasses.replace(design, retest_windows=tuple(windows))
    if method_configs is not None:
        if kind not in DESIGN_KINDS:
            raise ValueError(
                f"method_configs applies to kinds {list(DESIGN_KINDS)}, not {kind!r}"
            )
        merged = {m: dict(f) for m, f in design.method_configs.items()}
        for method, fields in method_configs.items():
            merged[method] = {**merged.get(method, {}), **fields}
        design = dataclasses.replace(design, method_configs=merged)
    return ExperimentConfig(
        kind=kind,
        preset=preset,
        envs=env_ids,
        seeds=tuple(seeds),
        variants=tuple(variants) if variants is not None else tuple(VARIANTS),
        rows=tuple(rows) if rows is not None else (),
        training=training,
        sweep=sweep,
        design=design,
        landscape=landscape,
    )
