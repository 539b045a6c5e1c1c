"""Units of work of the paper's evaluation, each a resumable job with a stable key.

A unit is the smallest independent piece of an experiment: one training run
(:class:`TrainUnit`, Fig. 5), one σ_ε point of one policy (:class:`SweepUnit`, Fig. 6),
one optimiser run (:class:`DesignUnit`, Table I and Fig. 7), its retests
(:class:`RetestUnit`, :class:`StressUnit`) or one policy's map over the design box
(:class:`LandscapeUnit`). Its ``key`` is its
path in the results tree (``docs/results-schema.md``), its ``deps`` are the keys of
the units whose output it reads, and

* :meth:`Unit.state` says ``"complete"``, ``"partial"`` or ``"missing"`` from the
  files alone (cheap: JSON only), and raises :class:`UnitConfigError` if the files were
  made with another config;
* :meth:`Unit.run` is idempotent: a complete unit returns at once, a partial one
  resumes (training: ``train(resume=True)``; optimisation:
  ``optimize_design(resume=True)``; a Fig. 6 point is recomputed, it is cheap).

Every result is a deterministic function of the unit's config: all randomness derives
from the unit's seed, never from the order or the process it runs in. Every unit
records its config, seed, package versions and the git revision beside its results.
"""

from __future__ import annotations

import json
import math
import os
import shutil
from abc import ABC, abstractmethod
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from codesign._io import (
    atomic_write_json,
    git_dirty,
    git_revision,
    package_versions,
    platform_info,
)
from codesign.experiments.config import (
    DESIGN_ROWS,
    LANDSCAPE_MAX_DESIGNS,
    _check_window,
    short_name,
)

__all__ = [
    "LANDSCAPE_SEED_OFFSET",
    "LANDSCAPE_STREAM_STRIDE",
    "RETEST_SEED_OFFSET",
    "DesignUnit",
    "LandscapeBox",
    "LandscapeUnit",
    "RetestUnit",
    "State",
    "StressUnit",
    "SweepUnit",
    "TrainUnit",
    "Unit",
    "UnitConfigError",
    "WindowRetestUnit",
    "box_label",
    "git_revision",
    "landscape_box",
    "landscape_grid",
    "pair_rollouts",
    "train_key",
    "write_json",
]

State = Literal["complete", "partial", "missing"]
UNIT_FILE = "unit.json"
FIG6_PROTOCOL = "random pairs, one rollout each (codesign.policy.model_card)"


class UnitConfigError(ValueError):
    """A unit's files in the results tree were made with a different config."""


def _versions() -> dict[str, str]:
    return package_versions()


def write_json(path: Path, data: Any) -> None:
    """Write JSON atomically (temporary file in the same folder, then rename)."""
    atomic_write_json(path, data)


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        with path.open() as fh:
            return json.load(fh)
    except FileNotFoundError:
        return None
    except json.JSONDecodeError as exc:
        raise UnitConfigError(
            f"{path} is not valid JSON ({exc}); delete it to recompute the unit"
        ) from exc


def _finite_or_none(x: float) -> float | None:
    """JSON has no NaN: a rate over no episodes is ``null``."""
    return float(x) if math.isfinite(x) else None


def _plain(d: dict[str, Any]) -> dict[str, Any]:
    """Through JSON, so a fresh description compares equal to a loaded one."""
    return json.loads(json.dumps(d))


def _diff(stored: dict[str, Any], fresh: dict[str, Any]) -> list[str]:
    keys = sorted(set(stored) | set(fresh))
    return [k for k in keys if stored.get(k) != fresh.get(k)]


def _mismatch(
    where: Path, fields: list[str], files: str | None = None
) -> UnitConfigError:
    return UnitConfigError(
        f"{where} was made with a different config (differs in {fields}); use another "
        f"results root (--root), or delete {files or 'it'} to recompute"
    )


def _unreadable(where: Path, exc: Exception, files: str) -> UnitConfigError:
    return UnitConfigError(
        f"{where} cannot be read as this unit's record ({type(exc).__name__}: {exc}); "
        f"use another results root (--root), or delete {files} to recompute"
    )


class Unit(ABC):
    """A resumable, idempotent piece of an experiment (see the module docstring)."""

    #: Path of the unit in the results tree, relative to the root.
    key: str
    #: Keys of the units this one reads.
    deps: tuple[str, ...] = ()
    #: CPUs the unit keeps busy (the Ray backend reserves them).
    cpus: int = 1

    @abstractmethod
    def describe(self) -> dict[str, Any]:
        """The unit's config as a JSON-ready dict (stored as ``"unit"``)."""

    @abstractmethod
    def state(self, root: Path) -> State:
        """``"complete"``, ``"partial"`` or ``"missing"``, from the files under root.

        Raises:
            UnitConfigError: the files were made with another config.
        """

    @abstractmethod
    def run(self, root: Path) -> bool:
        """Compute what is missing; ``False`` if the unit was already complete."""

    def is_complete(self, root: str | Path) -> bool:
        """Whether the unit's results under ``root`` are complete for this config."""
        return self.state(Path(root)) == "complete"

    def _checked(self, path: Path) -> dict[str, Any] | None:
        """The unit's stored JSON at ``path``, if any.

        Raises:
            UnitConfigError: it was made with another config.
        """
        stored = _read_json(path)
        if stored is not None:
            fields = _diff(stored.get("unit", {}), self.describe())
            if fields:
                raise _mismatch(path, fields)
        return stored

    def _record(self, complete: bool, **extra: Any) -> dict[str, Any]:
        return {
            "unit": self.describe(),
            "complete": complete,
            "versions": _versions(),
            "platform": platform_info(),
            "git": git_revision(),
            "git_dirty": git_dirty(),
            **extra,
        }


# -- Fig. 5: training -------------------------------------------------------------
def train_key(env_id: str, variant: str, seed: int) -> str:
    """Key of the training unit of an env, variant and seed."""
    return f"fig5/{short_name(env_id)}/{variant}/seed{seed}"


@dataclass(frozen=True)
class TrainUnit(Unit):
    """One PPO training run: ``fig5/<Env>/<variant>/seed<k>/``.

    Attributes:
        env_id: The environment.
        variant: The training variant (``rob1-pert1``, ...).
        seed: The run's seed (``ppo.seed``).
        ppo: The full training config (its ``seed`` equals ``seed``).
    """

    env_id: str
    variant: str
    seed: int
    ppo: Any  # PPOConfig; typed loosely so this module imports without torch

    def __post_init__(self) -> None:
        if self.ppo.seed != self.seed or self.ppo.env_id != self.env_id:
            raise ValueError("ppo.seed and ppo.env_id must equal the unit's")

    @property
    def key(self) -> str:  # type: ignore[override]
        """The unit's name: its path in the results tree, without the suffix."""
        return train_key(self.env_id, self.variant, self.seed)

    @property
    def cpus(self) -> int:  # type: ignore[override]
        # Both the env workers and torch's intra-op threads keep a core busy. Counting
        # only the workers let two trainings with 2 torch threads each share a 2-core
        # machine: each then ran ~14x slower (VPush: 1.7k instead of 23.7k frames/s;
        # the threads' synchronisation stalls when they outnumber the cores).
        return max(1, int(self.ppo.n_workers), int(self.ppo.torch_threads))

    @property
    def policy_key(self) -> str:
        """The final policy's path relative to the root."""
        return f"{self.key}/policy.pt"

    def describe(self) -> dict[str, Any]:
        return _plain(
            {
                "kind": "fig5",
                "key": self.key,
                "env_id": self.env_id,
                "variant": self.variant,
                "seed": self.seed,
                "ppo": self.ppo.to_dict(),
            }
        )

    def state(self, root: Path) -> State:
        from codesign.policy.config import PPOConfig

        folder = Path(root) / self.key
        stored = _read_json(folder / UNIT_FILE)
        if stored is None:
            return "partial" if (folder / "checkpoint.pt").exists() else "missing"
        new = self.describe()
        # Normalise through PPOConfig so a field added later (with its default) does
        # not orphan earlier runs; the trainer checks the same way on resume.
        try:
            old = dict(stored["unit"])
            old_ppo = PPOConfig.from_dict(old.pop("ppo")).result_fields()
        except (KeyError, TypeError, ValueError) as exc:
            raise _unreadable(folder / UNIT_FILE, exc, str(folder)) from exc
        new_ppo = PPOConfig.from_dict(new.pop("ppo")).result_fields()
        old_frames, new_frames = (
            old_ppo.pop("total_frames"),
            new_ppo.pop("total_frames"),
        )
        fields = _diff(old, new) + [f"ppo.{k}" for k in _diff(old_ppo, new_ppo)]
        if fields:
            raise _mismatch(folder, fields)
        if new_frames < old_frames:
            raise UnitConfigError(
                f"{folder} was trained for {old_frames} frames, more than the "
                f"{new_frames} asked for; use another results root, or delete it"
            )
        if new_frames > old_frames:
            return "partial"  # training resumes and extends the run
        if stored.get("complete") and (folder / "policy.pt").exists():
            return "complete"
        return "partial"

    def run(self, root: Path) -> bool:
        from codesign.policy import train

        if self.state(root) == "complete":
            return False
        folder = Path(root) / self.key
        if (folder / "policy.pt").exists() and not (folder / "checkpoint.pt").exists():
            # Without the checkpoint the trainer would start afresh and overwrite the
            # finished policy (e.g. a results tree committed without checkpoints).
            raise UnitConfigError(
                f"{folder} has a policy but no checkpoint.pt to resume from; delete "
                "the folder to retrain from scratch, or keep its total_frames"
            )
        write_json(folder / UNIT_FILE, self._record(False, wall_time_s=None))
        result = train(self.ppo, folder, resume=True, progress=False)
        write_json(
            folder / UNIT_FILE,
            self._record(
                True,
                wall_time_s=round(result.wall_time, 3),
                frames=result.frames,
                success_rate_100=_finite_or_none(result.success_rate_100),
            ),
        )
        return True


# -- Fig. 6: success against σ_ε ---------------------------------------------------
def pair_rollouts(
    policy: Any, n: int, *, seed: int, sigma: float | None
) -> tuple[list[bool], list[float]]:
    """Per-rollout success and robustness over ``n`` random design-task pairs.

    :func:`codesign.policy.model_card.random_pair_rollouts` (the reference's Fig. 6
    protocol: design and task re-sampled per episode, one
    rollout each, deterministic actions): pair ``j`` and its rollout seed depend only
    on ``(seed, j)``, so the first ``m`` rollouts of a larger point equal a smaller
    one, and every variant and σ_ε meets the same pairs (common random numbers).
    """
    from codesign.policy.model_card import random_pair_rollouts

    results, _ = random_pair_rollouts(policy, n, seed=seed, sigma=sigma)
    return [bool(r.success) for r in results], [float(r.robustness) for r in results]


@dataclass(frozen=True)
class SweepUnit(Unit):
    """One Fig. 6 point: ``fig6/<Env>/<variant>/seed<k>/sigma<σ:.2f>.json``.

    Attributes:
        env_id: The environment.
        variant: The policy's training variant.
        seed: The seed of the policy and of the rollouts.
        sigma: Disturbance σ_ε during the rollouts.
        n: Rollouts (one per random design-task pair).
        train_key: Key of the :class:`TrainUnit` whose policy is rolled out.
        train_frames: That unit's frame budget (part of this unit's config: a policy
            trained further makes this point stale, which :meth:`state` reports).
    """

    env_id: str
    variant: str
    seed: int
    sigma: float
    n: int
    train_key: str
    train_frames: int

    @property
    def key(self) -> str:  # type: ignore[override]
        """The unit's name: its path in the results tree, without the suffix."""
        env = short_name(self.env_id)
        return f"fig6/{env}/{self.variant}/seed{self.seed}/sigma{self.sigma:.2f}"

    @property
    def deps(self) -> tuple[str, ...]:  # type: ignore[override]
        return (self.train_key,)

    def path(self, root: Path) -> Path:
        """The unit's result file under the results tree ``root``."""
        return Path(root) / f"{self.key}.json"

    def describe(self) -> dict[str, Any]:
        return _plain(
            {
                "kind": "fig6",
                "key": self.key,
                "env_id": self.env_id,
                "variant": self.variant,
                "seed": self.seed,
                "sigma": self.sigma,
                "n": self.n,
                "policy": f"{self.train_key}/policy.pt",
                "policy_total_frames": self.train_frames,
                "protocol": FIG6_PROTOCOL,
                "deterministic_actions": True,
            }
        )

    def state(self, root: Path) -> State:
        stored = self._checked(self.path(root))
        if stored is None:
            return "missing"
        return "complete" if len(stored.get("successes", [])) == self.n else "partial"

    def run(self, root: Path) -> bool:
        from codesign.policy import UniversalPolicy

        if self.state(root) == "complete":
            return False
        import time

        import torch

        t0 = time.perf_counter()
        policy = UniversalPolicy.load(
            Path(root) / self.train_key / "policy.pt", env_id=self.env_id
        )
        # Small float64 MLP calls: one thread is fastest, and units run side by side.
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            successes, robustness = pair_rollouts(
                policy, self.n, seed=self.seed, sigma=self.sigma
            )
        finally:
            torch.set_num_threads(threads)
        record = {
            "unit": self.describe(),
            "sigma": self.sigma,
            "n": self.n,
            "successes": successes,
            "success_rate": sum(successes) / len(successes),
            "robustness": robustness,
            "versions": _versions(),
            "platform": platform_info(),
            "git": git_revision(),
            "git_dirty": git_dirty(),
            "wall_time_s": round(time.perf_counter() - t0, 3),
        }
        write_json(self.path(root), record)
        return True


# -- Table I / Fig. 7: design optimisation ----------------------------------------
def _load_policy(root: Path, train_key: str, env_id: str) -> Any:
    """The policy of a training unit, its recorded source being its key (not an
    absolute path), so results do not depend on where the results tree lives."""
    from codesign.policy import UniversalPolicy
    from codesign.policy.checkpoint import load_checkpoint

    policy_key = f"{train_key}/policy.pt"
    return UniversalPolicy(
        load_checkpoint(Path(root) / policy_key, env_id=env_id), source=policy_key
    )


def _check_sigma(s: Any) -> float:
    """A test or optimiser σ_ε: a finite number >= 0, as a float."""
    if isinstance(s, bool) or not isinstance(s, int | float) or not s >= 0:
        raise ValueError(f"sigma must be a number >= 0, got {s!r}")
    if not math.isfinite(s):
        raise ValueError(f"sigma must be finite, got {s!r}")
    return float(s)


@dataclass(frozen=True)
class DesignUnit(Unit):
    """One optimiser run: ``table1/<Env>/<row>/seed<k>.json`` (+ ``.unit.json``).

    While it runs, its resumable result lives in ``seed<k>.partial/``; on completion
    the :class:`~codesign.bo.OptimizationResult` JSON (and its plot) move to
    ``seed<k>.json`` (``seed<k>.png``). The evaluation uses the env's default σ_ε
    unless ``sigma`` is given.

    Attributes:
        env_id: The environment.
        row: The Table I row (``mtbo_wlt1_b1``, ...).
        seed: Seed of the optimiser and of the evaluator's rollouts; the policy is
            the training unit of the same seed.
        w: Weight of success in S_w.
        budget: Optimiser iterations.
        n_rollouts: Rollouts N per evaluated pair.
        test_rollouts: Rollouts behind the test success of each d_i*.
        train_key: Key of the :class:`TrainUnit` whose policy is used.
        train_frames: That unit's frame budget (see :class:`SweepUnit`).
        method_config: Fields of the method's config; ``None`` for
            ``optimize_design``'s default.
        sigma: σ_ε of the evaluator's rollouts and of the test rollouts (``>= 0``);
            ``None``: the env's default (the training σ_ε).
    """

    env_id: str
    row: str
    seed: int
    w: float
    budget: int
    n_rollouts: int
    test_rollouts: int
    train_key: str
    train_frames: int
    method_config: dict[str, Any] | None = None
    sigma: float | None = None

    def __post_init__(self) -> None:
        if self.sigma is not None:
            object.__setattr__(self, "sigma", _check_sigma(self.sigma))

    @property
    def method(self) -> str:
        """The row's optimiser: ``"mtbo"``, ``"bo"`` or ``"ga"``."""
        return DESIGN_ROWS[self.row].method

    @property
    def beta(self) -> float:
        """The row's design-score weight β."""
        return DESIGN_ROWS[self.row].beta

    @property
    def key(self) -> str:  # type: ignore[override]
        """The unit's name: its path in the results tree, without the suffix."""
        return f"table1/{short_name(self.env_id)}/{self.row}/seed{self.seed}"

    @property
    def deps(self) -> tuple[str, ...]:  # type: ignore[override]
        return (self.train_key,)

    def paths(self, root: Path) -> dict[str, Path]:
        """The unit's files under the results tree ``root``, by role."""
        base = Path(root) / self.key
        partial = base.with_name(base.name + ".partial")
        return {
            "result": base.with_name(base.name + ".json"),
            "unit": base.with_name(base.name + ".unit.json"),
            "plot": base.with_name(base.name + ".png"),
            "partial_dir": partial,
            "partial": partial / f"{self.method}-seed{self.seed}.json",
            "partial_plot": partial / f"{self.method}-seed{self.seed}.png",
        }

    def describe(self) -> dict[str, Any]:
        return _plain(
            {
                "kind": "table1",
                "key": self.key,
                "env_id": self.env_id,
                "row": self.row,
                "method": self.method,
                "w": self.w,
                "beta": self.beta,
                "sigma": self.sigma,
                "seed": self.seed,
                "budget": self.budget,
                "n_rollouts": self.n_rollouts,
                "test_rollouts": self.test_rollouts,
                "method_config": self.method_config,
                "policy": f"{self.train_key}/policy.pt",
                "policy_total_frames": self.train_frames,
            }
        )

    def _files(self, root: Path) -> str:
        """The unit's files, for a message that says what to delete."""
        p = self.paths(root)
        return f"{p['result'].name}, {p['unit'].name} and {p['partial_dir'].name}/"

    def state(self, root: Path) -> State:
        p = self.paths(root)
        stored = _read_json(p["unit"])
        if stored is None:
            if p["result"].exists():
                # The runner writes unit.json before any result, so a result without
                # one cannot be checked against this config (or resumed as partial).
                raise UnitConfigError(
                    f"{p['result']} has no {p['unit'].name} beside it, so it cannot be "
                    "checked against this config; use another results root (--root), "
                    f"or delete {self._files(root)} to recompute"
                )
            return "partial" if p["partial"].exists() else "missing"
        fields = _diff(stored.get("unit", {}), self.describe())
        made = p["result"] if p["result"].exists() else p["partial"]
        if "method_config" in fields and (
            made.exists() or self._same_config(stored.get("unit", {}))
        ):
            # Compared as run below: ``None`` and the fields of today's default, or
            # an old default spelled out, are one config. With nothing made yet
            # (killed before its first iteration), both are resolved over today's
            # defaults instead.
            fields.remove("method_config")
        if fields:
            raise _mismatch(p["unit"], fields, self._files(root))
        if made.exists():
            self._check_method_config(made, root)
        if stored.get("complete") and p["result"].exists():
            return "complete"
        return "partial"

    def _resolved(self, fields: Mapping[str, Any]) -> dict[str, Any]:
        """``fields`` resolved over the method's config defaults of today, as JSON
        would store it (a list given back as a tuple, as it went in)."""
        import dataclasses

        from codesign.bo import METHODS

        tuples = {k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()}
        return _plain(dataclasses.asdict(METHODS[self.method][0](**tuples)))

    def _same_config(self, stored_unit: dict[str, Any]) -> bool:
        """Whether a stored plan's ``method_config`` and this unit's are one config
        once both are resolved over the method's defaults today (``None``, ``{}`` and
        today's default spelled out are the same). A stored config that today's class
        no longer takes is another config."""
        try:
            old = self._resolved(stored_unit.get("method_config") or {})
        except (AttributeError, TypeError, ValueError):
            return False
        return old == self._resolved(self.method_config or {})

    def _check_method_config(self, made: Path, root: Path) -> None:
        """Refuse a run made with a config other than this unit's: ``method_config``
        resolved over the method's defaults *today*, so a run made under an older
        default (``method_config=None`` then and now) is not taken as this one.
        Compared as run (:func:`~codesign.bo.optimize.config_mismatch`): to keep such
        runs, pass the config they ran with (``DesignSettings.method_configs``)."""
        from codesign.bo import config_mismatch, effective_config

        saved = _read_json(made) or {}
        try:
            config = saved["config"]
            finite = saved["problem"]["task_space"]["kind"] == "finite"
        except (KeyError, TypeError) as exc:
            raise _unreadable(made, exc, self._files(root)) from exc
        fresh = self._resolved(self.method_config or {})
        keys = config_mismatch(self.method, config, fresh, finite_tasks=finite)
        if keys:
            default = (
                "" if self.method_config else " than this unit's, the method's default"
            )
            as_run = effective_config(self.method, config, finite_tasks=finite)
            ran = {k: as_run.get(k, "<not saved>") for k in keys}
            gone = [k for k in keys if k not in fresh or k not in as_run]
            if gone:
                keep = (
                    f"it cannot be kept: {gone} are not fields of today's "
                    f"{self.method} config, or were not saved with the run; use"
                )
            else:
                flags = " ".join(
                    f"{self.method}.{k}="
                    + (
                        v
                        if isinstance(v, str)
                        else json.dumps(v, separators=(",", ":"))
                    )
                    for k, v in ran.items()
                )
                keep = (
                    "to keep it, plan with those fields (method_configs; "
                    f"--method-config {flags}), else use"
                )
            raise UnitConfigError(
                f"{made} was made with another {self.method} config{default}: it "
                f"differs in {keys} (it ran with {ran}); {keep} another results "
                f"root (--root), or delete {self._files(root)} to recompute"
            )

    def run(self, root: Path) -> bool:
        from codesign.experiments.design import optimize_design

        if self.state(root) == "complete":
            return False
        p = self.paths(root)
        p["partial_dir"].mkdir(parents=True, exist_ok=True)
        if p["result"].exists() and not p["partial"].exists():
            # Killed between moving the result and marking the unit complete: resume
            # from the moved file (it is finished, so no iteration is redone).
            os.replace(p["result"], p["partial"])
        write_json(p["unit"], self._record(False, wall_time_s=None))
        policy = _load_policy(root, self.train_key, self.env_id)
        config = None
        if self.method_config is not None:
            from codesign.bo import METHODS

            config = METHODS[self.method][0](**self.method_config)
        result = optimize_design(
            self.env_id,
            self.method,
            policy=policy,
            budget=self.budget,
            w=self.w,
            beta=self.beta,
            sigma=self.sigma,
            seed=self.seed,
            n_rollouts=self.n_rollouts,
            test_rollouts=self.test_rollouts,
            out_dir=p["partial_dir"],
            resume=True,
            config=config,
        )
        if p["partial_plot"].exists():
            os.replace(p["partial_plot"], p["plot"])
        os.replace(p["partial"], p["result"])
        wall = sum(r.wall_time_s for r in result.iterations)
        write_json(
            p["unit"],
            self._record(
                True,
                wall_time_s=round(wall, 3) if math.isfinite(wall) else None,
                rollouts=int(result.iterations[-1].rollouts_total),
                iterations=len(result.iterations),
            ),
        )
        shutil.rmtree(p["partial_dir"], ignore_errors=True)
        return True


# -- Table I, re-tested: the d_i* of a run with many more test rollouts -------------

#: Added to a run's seed to seed the retest's evaluator: its test rollouts are
#: independent of the run's own (``SeedSequence([seed, stream, task, j])`` streams).
RETEST_SEED_OFFSET = 1_000_000
RETEST_PROTOCOL = (
    "PolicyEvaluator.test_success(d, n): tasks stratified over H, the same seeded "
    "disturbance sequences for every design of the run, the run's σ_ε and action mode"
)


@dataclass(frozen=True)
class RetestUnit(Unit):
    """The d_i* of one Table I run over its first and last five iterations, tested
    with ``n`` rollouts each: ``retest/<Env>/<row>/seed<k>.json``.

    The protocol's 25 test rollouts leave a binomial noise of ≈ 0.07 on each test
    success, and Q_e5 mostly repeats one design, so a seed's Q_e5 carries nearly all of
    it. This unit measures the same quantities with ``n`` rollouts a design on a seed
    stream independent of the run's (``seed + RETEST_SEED_OFFSET``), under the run's
    σ_ε and action mode. Success only: q_rob is not computed (``robustness=False``:
    the same successes, the same trajectories).

    A partial file keeps the designs already tested, and a rerun tests only the rest;
    a stored retest whose designs no longer match the run's, or whose tests were made
    with a policy of other frames than the run's (``policy_frames``; the run was
    recomputed), is stale and is recomputed.

    Attributes:
        env_id: The environment.
        row: The Table I row.
        seed: The run's seed.
        n: Test rollouts per design.
        design_key: Key of the :class:`DesignUnit` whose d_i* are tested.
        train_key: Key of the training unit whose policy the run used.
        k: Iterations at each end (Q_s5 and Q_e5: 5).
    """

    env_id: str
    row: str
    seed: int
    n: int
    design_key: str
    train_key: str
    k: int = 5

    def __post_init__(self) -> None:
        for name in ("n", "k"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {v!r}")

    @property
    def key(self) -> str:  # type: ignore[override]
        """The unit's name: its path in the results tree, without the suffix."""
        return f"retest/{short_name(self.env_id)}/{self.row}/seed{self.seed}"

    @property
    def deps(self) -> tuple[str, ...]:  # type: ignore[override]
        return (self.design_key,)

    def path(self, root: Path) -> Path:
        """The unit's result file under the results tree ``root``."""
        return Path(root) / f"{self.key}.json"

    def result_path(self, root: Path) -> Path:
        """The tested run's :class:`~codesign.bo.OptimizationResult` file."""
        return Path(root) / f"{self.design_key}.json"

    def describe(self) -> dict[str, Any]:
        return _plain(
            {
                "kind": "retest",
                "key": self.key,
                "env_id": self.env_id,
                "row": self.row,
                "seed": self.seed,
                "n": self.n,
                "k": self.k,
                "evaluator_seed": self.seed + RETEST_SEED_OFFSET,
                "design_key": self.design_key,
                "policy": f"{self.train_key}/policy.pt",
                "protocol": RETEST_PROTOCOL,
            }
        )

    def _ends(self, result: Any) -> list[tuple[int, list[float]]]:
        """(iteration, d_i*) over the first and the last ``k`` iterations of a run."""
        t = len(result.iterations)
        its = sorted(set(range(min(self.k, t))) | set(range(max(0, t - self.k), t)))
        return [(i, [float(x) for x in result.iterations[i].best_design]) for i in its]

    def _wanted(self, root: Path) -> Any:
        """The run in the tree (an :class:`~codesign.bo.OptimizationResult`);
        ``None`` if it is not there."""
        from codesign.bo import OptimizationResult

        path = self.result_path(root)
        if not path.exists():
            return None
        try:
            result = OptimizationResult.load(path)
            self._ends(result)
        except (KeyError, TypeError, ValueError) as exc:
            raise _unreadable(path, exc, f"{path.name} (the run)") from exc
        return result

    def _stored(self, root: Path) -> dict[str, Any] | None:
        """The stored retest, if any (raises if it was made with another config)."""
        return self._checked(self.path(root))

    @staticmethod
    def _same_policy(stored: dict[str, Any], frames: Any) -> bool:
        """Whether the stored tests were made with a policy of ``frames`` frames
        (the run's policy). A record from before the tests kept it (no
        ``policy_frames``) was made beside its run, with the run's policy."""
        made = stored.get("policy_frames")
        return made is None or frames is None or made == frames

    def _is_complete(self, stored: dict[str, Any], result: Any) -> bool:
        """Complete: every wanted design tested, with the run's policy. A run
        recomputed since (on a longer-trained policy, say) leaves it stale even where
        its designs are the same."""
        if not stored.get("complete") or result is None:
            return False
        if not self._same_policy(stored, result.problem.get("policy_frames")):
            return False
        got = [(r["iteration"], r["design"]) for r in stored.get("iterations", [])]
        return got == self._ends(result)

    def state(self, root: Path) -> State:
        stored = self._stored(root)
        if stored is None:
            return "missing"
        complete = self._is_complete(stored, self._wanted(root))
        return "complete" if complete else "partial"

    def _sigma(self, problem: dict[str, Any]) -> float | None:
        """σ_ε of the test rollouts: the run's."""
        return problem.get("sigma")

    def _summary(self, its: list[dict[str, Any]]) -> dict[str, float]:
        """The ends of the run are its first and last k iterations (all of them when
        T < 2k), so Q_s5 and Q_e5 of the ends are the run's."""
        from codesign.experiments.analysis import q_e5, q_s5

        y = [r["test_success"] for r in its]
        return {"q_s5": q_s5(y, self.k), "q_e5": q_e5(y, self.k)}

    def run(self, root: Path) -> bool:
        import time

        import torch

        from codesign.bo import OptimizationResult
        from codesign.policy import PolicyEvaluator

        t0 = time.perf_counter()
        stored = self._stored(root)
        result = OptimizationResult.load(self.result_path(root))
        wanted = self._ends(result)
        if stored is not None and self._is_complete(stored, result):
            return False
        frames = result.problem.get("policy_frames")
        # Designs tested by an interrupted run of this unit (same config, the same
        # policy) are kept.
        done: dict[tuple[float, ...], dict[str, Any]] = {}
        if stored is not None and self._same_policy(stored, frames):
            done = {
                tuple(d["design"]): d
                for d in stored.get("designs", [])
                if d.get("n") == self.n
            }
        designs: list[list[float]] = []
        for _, d in wanted:
            if d not in designs:
                designs.append(d)
        problem = result.problem
        policy_key = f"{self.train_key}/policy.pt"
        if problem.get("policy_source", policy_key) != policy_key:
            raise UnitConfigError(
                f"{self.result_path(root)} ran with {problem['policy_source']}, not "
                f"{policy_key}"
            )
        policy = _load_policy(root, self.train_key, self.env_id)
        if frames is not None and policy.frames != frames:
            raise UnitConfigError(
                f"{self.result_path(root)} ran with a policy of {frames} frames, but "
                f"{policy_key} has {policy.frames}: the run is not this policy's; "
                "recompute the run first (delete it and its unit.json)"
            )
        evaluator = PolicyEvaluator(
            policy,
            self.env_id,
            n_rollouts=1,
            w=1.0,
            sigma=self._sigma(problem),
            seed=self.seed + RETEST_SEED_OFFSET,
            deterministic=bool(problem.get("deterministic_actions", True)),
            robustness=False,
        )
        threads = torch.get_num_threads()
        torch.set_num_threads(1)  # small MLP calls; units run side by side

        def record(complete: bool) -> dict[str, Any]:
            tested = [done[tuple(d)] for d in designs if tuple(d) in done]
            rec = self._record(
                complete,
                sigma=evaluator.sigma,
                policy_frames=policy.frames,
                designs=tested,
                wall_time_s=round(time.perf_counter() - t0, 3),
            )
            if complete:
                rate = {tuple(d["design"]): d["test_success"] for d in tested}
                its = [
                    dict(
                        iteration=i,
                        design=d,
                        test_success=rate[tuple(d)],
                        test_success_protocol=result.iterations[i].test_success,
                    )
                    for i, d in wanted
                ]
                rec.update(iterations=its, **self._summary(its))
            return rec

        try:
            for d in designs:
                if tuple(d) in done:
                    continue
                rate, se = evaluator.test_success(d, n=self.n)
                done[tuple(d)] = dict(
                    design=d, n=self.n, test_success=rate, test_success_se=se
                )
                write_json(self.path(root), record(False))
        finally:
            torch.set_num_threads(threads)
            evaluator.close()
        write_json(self.path(root), record(True))
        return True


@dataclass(frozen=True)
class WindowRetestUnit(RetestUnit):
    """The d_i* of one optimiser run over the iterations ``start`` to ``stop - 1``,
    tested like a retest (the same ``n`` rollouts a design, evaluator seed, σ_ε and
    action mode, so a design in both gets the same value):
    ``window/<Env>/<row>/seed<k>/it<start>-<stop>.json``, holding the window's mean.

    Table I reads two windows of a run, its first and last five iterations
    (:class:`RetestUnit`); this reads any other at the retest's low noise. A partial
    file resumes like a retest's.

    Attributes:
        start, stop: The window, as ``range(start, stop)`` (``0 <= start < stop``);
            a run shorter than ``stop`` is read up to its end.
        (the others: :class:`RetestUnit`'s)
    """

    start: int = field(kw_only=True)
    stop: int = field(kw_only=True)

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_window((self.start, self.stop))

    @property
    def key(self) -> str:  # type: ignore[override]
        """The unit's name: its path in the results tree, without the suffix."""
        env = short_name(self.env_id)
        return f"window/{env}/{self.row}/seed{self.seed}/it{self.start}-{self.stop}"

    def describe(self) -> dict[str, Any]:
        return {
            **super().describe(),
            "kind": "window",
            "key": self.key,
            "start": self.start,
            "stop": self.stop,
        }

    def _ends(self, result: Any) -> list[tuple[int, list[float]]]:
        """(iteration, d_i*) over the window (what the run has of it)."""
        t = len(result.iterations)
        return [
            (i, [float(x) for x in result.iterations[i].best_design])
            for i in range(self.start, min(self.stop, t))
        ]

    def _summary(self, its: list[dict[str, Any]]) -> dict[str, float]:
        def mean(key: str) -> float:
            return sum(r[key] for r in its) / len(its) if its else math.nan

        return {
            "mean": mean("test_success"),
            "mean_protocol": mean("test_success_protocol"),
        }


STRESS_PROTOCOL = (
    "PolicyEvaluator.test_success(d, n) at the unit's σ_ε: tasks stratified over H, "
    "the retest's seeded disturbance sequences (scaled by σ_ε), the run's action mode"
)


@dataclass(frozen=True)
class StressUnit(RetestUnit):
    """The d_i* of one optimiser run over its last five iterations, tested with ``n``
    rollouts each at a disturbance σ_ε of the unit's choosing instead of the run's:
    ``stress/<Env>/<row>/seed<k>/sigma<σ:.2f>.json``, holding Q_e5 at that σ_ε.

    The rollouts are the retest's (the same evaluator seed, tasks and disturbance
    draws), so a stress unit at the run's own σ_ε reproduces the retest's Q_e5, and
    the points of a run at several σ_ε differ in the disturbance's size only.
    A partial file resumes like a retest's.

    Attributes:
        sigma: σ_ε of the test rollouts (``>= 0``; 0 turns the disturbance off).
        (the others: :class:`RetestUnit`'s)
    """

    sigma: float = field(kw_only=True)

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "sigma", _check_sigma(self.sigma))

    @property
    def key(self) -> str:  # type: ignore[override]
        """The unit's name: its path in the results tree, without the suffix."""
        env = short_name(self.env_id)
        return f"stress/{env}/{self.row}/seed{self.seed}/sigma{self.sigma:.2f}"

    def describe(self) -> dict[str, Any]:
        return {
            **super().describe(),
            "kind": "stress",
            "key": self.key,
            "sigma": self.sigma,
            "protocol": STRESS_PROTOCOL,
        }

    def _ends(self, result: Any) -> list[tuple[int, list[float]]]:
        """(iteration, d_i*) over the last ``k`` iterations of a run."""
        t = len(result.iterations)
        return [
            (i, [float(x) for x in result.iterations[i].best_design])
            for i in range(max(0, t - self.k), t)
        ]

    def _sigma(self, problem: dict[str, Any]) -> float | None:
        return self.sigma

    def _summary(self, its: list[dict[str, Any]]) -> dict[str, float]:
        from codesign.experiments.analysis import q_e5

        return {"q_e5": q_e5([r["test_success"] for r in its], self.k)}


# -- design landscapes ------------------------------------------------------------
LANDSCAPE_SEED_OFFSET = 2_000_000
#: The seed-stream stride of the landscapes: stream ``k > 0`` rolls out on
#: ``seed + LANDSCAPE_SEED_OFFSET + k * LANDSCAPE_STREAM_STRIDE``, clear of the
#: training seeds, the retests' and stream 0's (all below 3,000,000 for seeds below
#: 1,000,000).
LANDSCAPE_STREAM_STRIDE = 10_000_000
LANDSCAPE_PROTOCOL = (
    "PolicyEvaluator.test_results(d, n) for every d of the grid: tasks stratified over "
    "H, the same seeded disturbance sequences for every design, the env's default σ_ε, "
    "deterministic actions, q_rob computed"
)
LANDSCAPE_SIGMA_PROTOCOL = (
    "PolicyEvaluator.test_results(d, n) for every d of the grid: tasks stratified over "
    "H, the same seeded disturbance sequences for every design (scaled by the unit's "
    "σ_ε), deterministic actions, q_rob computed"
)


#: A landscape's sub-box of the design box: ``(name, low, high)`` per restricted
#: coordinate, in the design space's order (``low == high`` holds the coordinate at
#: one value); ``()`` is the whole box.
LandscapeBox = tuple[tuple[str, float, float], ...]


def _num(v: float) -> str:
    """A float as short text that reads back as the same float."""
    s = f"{v:g}"
    return s if float(s) == v else repr(v)


def box_label(box: LandscapeBox | Iterable[Iterable[Any]]) -> str:
    """The text of a sub-box: ``"l6=0.06,kappa=15..30"`` (``""`` for the whole box);
    it ends the unit's key, so two boxes never share a file."""
    parts = []
    for name, low, high in box:
        lo, hi = float(low), float(high)
        parts.append(
            f"{name}={_num(lo)}" if lo == hi else f"{name}={_num(lo)}..{_num(hi)}"
        )
    return ",".join(parts)


def landscape_box(
    design_space: Any, box: Mapping[str, Any] | LandscapeBox | None
) -> LandscapeBox:
    """Check a sub-box against a design space and put it in canonical form.

    Args:
        design_space: The env's :class:`~codesign.spaces.DesignSpace`.
        box: Per coordinate name, a value (the coordinate held there) or a
            ``(low, high)`` range, each inside the coordinate's bounds; or a
            :data:`LandscapeBox`; ``None`` or empty: the whole box.

    Returns:
        The :data:`LandscapeBox`, in the space's coordinate order, leaving out a
        coordinate given its full range.

    Raises:
        ValueError: An unknown coordinate (the message lists the names), a value
            that is not finite, a range with ``low > high``, or one outside the
            coordinate's bounds.
    """
    if not box:
        return ()
    items = (
        list(box.items())
        if isinstance(box, Mapping)
        else [(b[0], (b[1], b[2])) for b in box]
    )
    params = {p.name: p for p in design_space.parameters}
    ranges: dict[str, tuple[float, float]] = {}
    for name, spec in items:
        if name not in params:
            raise ValueError(f"box coordinate {name!r} is not one of {list(params)}")
        if name in ranges:
            raise ValueError(f"box coordinate {name!r} is given twice")
        pair = spec if isinstance(spec, tuple | list) else (spec, spec)
        if len(pair) != 2:
            raise ValueError(
                f"box[{name!r}] must be a value or a (low, high) pair, got {spec!r}"
            )
        for v in pair:
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise ValueError(f"box[{name!r}] must hold numbers, got {spec!r}")
        lo, hi = float(pair[0]), float(pair[1])
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ValueError(f"box[{name!r}] must be finite, got {spec!r}")
        if lo > hi:
            raise ValueError(f"box[{name!r}] has low {lo} above high {hi}")
        p = params[name]
        if lo < float(p.low) or hi > float(p.high):
            raise ValueError(
                f"box[{name!r}] = {_num(lo)}..{_num(hi)} leaves the coordinate's "
                f"bounds {_num(float(p.low))}..{_num(float(p.high))}"
            )
        ranges[name] = (lo, hi)
    return tuple(
        (p.name, *ranges[p.name])
        for p in design_space.parameters
        if p.name in ranges and ranges[p.name] != (float(p.low), float(p.high))
    )


def _grid_axes(design_space: Any, points: int, box: LandscapeBox) -> list[Any]:
    import numpy as np

    if isinstance(points, bool) or not isinstance(points, int) or points < 2:
        raise ValueError(f"points must be an integer >= 2, got {points!r}")
    sub = {name: (lo, hi) for name, lo, hi in landscape_box(design_space, box)}
    axes = []
    for p in design_space.parameters:
        lo, hi = sub.get(p.name, (float(p.low), float(p.high)))
        axes.append(np.array([lo]) if lo == hi else np.linspace(lo, hi, points))
    count = math.prod(len(a) for a in axes)
    if count > LANDSCAPE_MAX_DESIGNS:
        free = sum(len(a) > 1 for a in axes)  # a held coordinate has one value
        raise ValueError(
            f"a grid of {points} points on each of {free} coordinates holds "
            f"{count} designs, more than {LANDSCAPE_MAX_DESIGNS}; use fewer points"
        )
    return axes


def landscape_grid(
    design_space: Any, points: int, box: LandscapeBox | Mapping[str, Any] = ()
) -> list[list[float]]:
    """Every combination of ``points`` equally spaced values per coordinate of a
    design box, both bounds included, the last coordinate varying fastest, less the
    combinations that violate one of the space's constraints (Panda UPush's
    ``segments_do_not_cross``: no rollout can be made of them).

    ``box`` (:func:`landscape_box`) narrows the grid to a sub-box: a coordinate
    given a range spans it with ``points`` values, one given a single value is held
    there (one value, not ``points``).

    Raises:
        ValueError: ``points`` below 2, more than
            :data:`~codesign.experiments.config.LANDSCAPE_MAX_DESIGNS` designs, or a
            bad ``box``.
    """
    import itertools

    axes = _grid_axes(design_space, points, landscape_box(design_space, box))
    grid = ([float(v) for v in combo] for combo in itertools.product(*axes))
    return [d for d in grid if design_space.contains(d)]


@dataclass(frozen=True)
class LandscapeUnit(Unit):
    """One trained policy's test success and q_rob on every design of a grid over
    the design box (:func:`landscape_grid`: the points that satisfy the space's
    constraints; the file's ``infeasible`` counts the others):
    ``landscape/<Env>/<variant>/seed<k>.json``.

    Each design gets ``n`` rollouts with tasks stratified over H
    (:meth:`~codesign.policy.PolicyEvaluator.test_results`) on the seed stream
    ``seed + LANDSCAPE_SEED_OFFSET``, so every design meets the same tasks, initial
    states and disturbance draws (common random numbers): two designs' difference is
    theirs, not the rollouts'. σ_ε is the env's default (the training σ_ε of the
    ``pert1`` variants) unless ``sigma`` is given: then the file is
    ``landscape/<Env>/<variant>-sigma<σ:.2f>/seed<k>.json`` and the rollouts are the
    default's with the disturbance scaled. ``stream`` ``k > 0`` draws other rollouts
    (the same stratified tasks, other initial states and disturbances) on the seed
    stream ``seed + LANDSCAPE_SEED_OFFSET + k * LANDSCAPE_STREAM_STRIDE``, still
    common to every design, so two streams of the same grid are independent
    measurements of it; the file gains ``-stream<k>``. A ``box``
    (:func:`landscape_box`) narrows the grid to a sub-box of the design box; the
    file gains ``-box-<label>`` (:func:`box_label`, e.g. ``-box-l6=0.06``). A design
    two landscapes of one stream share gets the same rollouts in both (they are
    seeded by the stream, not by the design's place in the grid). Actions are
    deterministic,
    q_rob is computed per rollout. The file is written after every design; a rerun
    tests only the designs missing.

    Attributes:
        env_id: The environment.
        variant: The policy's training variant.
        seed: The policy's seed (and the rollouts', offset).
        grid: Points per design coordinate (>= 2; ``grid ** dim`` designs).
        n: Test rollouts per design.
        train_key: Key of the :class:`TrainUnit` whose policy is rolled out.
        train_frames: That unit's frame budget (a policy trained further makes this
            map stale, which :meth:`state` reports).
        sigma: σ_ε of the rollouts (``>= 0``); ``None``: the env's default.
        stream: The rollouts' seed stream (``>= 0``; 0, the default, is the one
            every landscape had before streams existed).
        box: The sub-box (:data:`LandscapeBox`, as :func:`landscape_box` returns
            it for the env's design space); ``()``, the default, is the whole box.
    """

    env_id: str
    variant: str
    seed: int
    grid: int
    n: int
    train_key: str
    train_frames: int
    sigma: float | None = field(default=None, kw_only=True)
    stream: int = field(default=0, kw_only=True)
    box: LandscapeBox = field(default=(), kw_only=True)

    def __post_init__(self) -> None:
        g = self.grid
        if isinstance(g, bool) or not isinstance(g, int) or g < 2:
            raise ValueError(f"grid must be an integer >= 2, got {self.grid!r}")
        if isinstance(self.n, bool) or not isinstance(self.n, int) or self.n < 1:
            raise ValueError(f"n must be an integer >= 1, got {self.n!r}")
        s = self.sigma
        if s is not None:
            if isinstance(s, bool) or not isinstance(s, int | float):
                raise ValueError(f"sigma must be a number >= 0 or None, got {s!r}")
            if not (math.isfinite(s) and s >= 0):
                raise ValueError(f"sigma must be finite and >= 0, got {s!r}")
            object.__setattr__(self, "sigma", float(s))
        k = self.stream
        if isinstance(k, bool) or not isinstance(k, int) or k < 0:
            raise ValueError(f"stream must be an integer >= 0, got {k!r}")
        box = []
        for entry in self.box:
            name, lo, hi = entry  # (name, low, high)
            if not isinstance(name, str) or float(lo) > float(hi):
                raise ValueError(f"box entries are (name, low, high), got {entry!r}")
            box.append((name, float(lo), float(hi)))
        object.__setattr__(self, "box", tuple(box))

    @property
    def evaluator_seed(self) -> int:
        """The seed of the rollouts' stream."""
        return self.seed + LANDSCAPE_SEED_OFFSET + self.stream * LANDSCAPE_STREAM_STRIDE

    @property
    def key(self) -> str:  # type: ignore[override]
        """The unit's name: its path in the results tree, without the suffix."""
        env = short_name(self.env_id)
        cell = self.variant
        if self.sigma is not None:
            cell += f"-sigma{self.sigma:.2f}"
        if self.stream:
            cell += f"-stream{self.stream}"
        if self.box:
            cell += f"-box-{box_label(self.box)}"
        return f"landscape/{env}/{cell}/seed{self.seed}"

    @property
    def deps(self) -> tuple[str, ...]:  # type: ignore[override]
        return (self.train_key,)

    def path(self, root: Path) -> Path:
        """The unit's result file under the results tree ``root``."""
        return Path(root) / f"{self.key}.json"

    def describe(self) -> dict[str, Any]:
        return _plain(
            {
                "kind": "landscape",
                "key": self.key,
                "env_id": self.env_id,
                "variant": self.variant,
                "seed": self.seed,
                "grid": self.grid,
                "n": self.n,
                "evaluator_seed": self.evaluator_seed,
                "policy": f"{self.train_key}/policy.pt",
                "policy_total_frames": self.train_frames,
                "protocol": LANDSCAPE_PROTOCOL,
                # Only when set: the default's files (made before sigma existed) match.
                **(
                    {}
                    if self.sigma is None
                    else {"sigma": self.sigma, "protocol": LANDSCAPE_SIGMA_PROTOCOL}
                ),
                **({"stream": self.stream} if self.stream else {}),
                **({"box": [list(b) for b in self.box]} if self.box else {}),
            }
        )

    def state(self, root: Path) -> State:
        stored = self._checked(self.path(root))
        if stored is None:
            return "missing"
        return "complete" if stored.get("complete") else "partial"

    def run(self, root: Path) -> bool:
        import time

        import torch

        from codesign.envs import env_class
        from codesign.policy import PolicyEvaluator

        t0 = time.perf_counter()
        stored = self._checked(self.path(root))
        if stored is not None and stored.get("complete"):
            return False
        box = landscape_box(env_class(self.env_id).design_space, self.box)
        if box != self.box:  # the plan's boxes are canonical; its key would differ
            raise ValueError(
                f"{self.key}: box {box_label(self.box)!r} is not canonical for "
                f"{self.env_id}'s design space (landscape_box gives "
                f"{box_label(box)!r})"
            )
        policy = _load_policy(root, self.train_key, self.env_id)
        evaluator = PolicyEvaluator(
            policy,
            self.env_id,
            n_rollouts=1,
            sigma=self.sigma,
            seed=self.evaluator_seed,
            deterministic=True,
            robustness=True,
        )
        space = evaluator.design_space
        designs = landscape_grid(space, self.grid, self.box)
        cells = math.prod(len(a) for a in _grid_axes(space, self.grid, self.box))
        done: dict[tuple[float, ...], dict[str, Any]] = {
            tuple(d["design"]): d for d in (stored or {}).get("designs", [])
        }
        parameters = [
            {"name": p.name, "low": float(p.low), "high": float(p.high)}
            for p in space.parameters
        ]

        def record(complete: bool) -> dict[str, Any]:
            return self._record(
                complete,
                sigma=evaluator.sigma,
                parameters=parameters,
                # Grid points outside the space's constraints (not rolled out).
                infeasible=cells - len(designs),
                designs=[done[tuple(d)] for d in designs if tuple(d) in done],
                wall_time_s=round(
                    float((stored or {}).get("wall_time_s", 0.0))
                    + time.perf_counter()
                    - t0,
                    3,
                ),
            )

        threads = torch.get_num_threads()
        torch.set_num_threads(1)  # small MLP calls; units run side by side
        try:
            for d in designs:
                if tuple(d) in done:
                    continue
                runs = evaluator.test_results(d, n=self.n)
                suc = [bool(r.success) for r in runs]
                rob = [float(r.robustness) for r in runs]
                done[tuple(d)] = dict(
                    design=d,
                    successes=suc,
                    robustness=rob,
                    q_suc=sum(suc) / len(suc),
                    q_rob=sum(rob) / len(rob),
                )
                write_json(self.path(root), record(False))
        finally:
            torch.set_num_threads(threads)
            evaluator.close()
        write_json(self.path(root), record(True))
        return True
