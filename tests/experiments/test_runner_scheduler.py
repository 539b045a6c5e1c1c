"""The runner's scheduling: dependencies, failures that do not stop the others, and a
worker process that dies (the local process-pool backend)."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import torch

from codesign.experiments import (
    ExperimentError,
    ExperimentPlan,
    ExperimentReport,
    UnitResult,
    experiment_config,
)
from codesign.experiments.backends import InlineBackend, LocalBackend, execute_unit
from codesign.experiments.runner import _Scheduler
from codesign.experiments.units import Unit


@dataclass(frozen=True)
class FakeUnit(Unit):
    """Writes ``<key>.json``; ``mode`` "fail" raises, "crash" kills its process, "draw"
    draws from the global RNGs and prints to stdout first."""

    name: str
    needs: tuple[str, ...] = ()
    mode: str = "ok"

    @property
    def key(self) -> str:  # type: ignore[override]
        return self.name

    @property
    def deps(self) -> tuple[str, ...]:  # type: ignore[override]
        return self.needs

    def describe(self) -> dict[str, Any]:
        return {"name": self.name}

    def state(self, root: Path) -> str:  # type: ignore[override]
        return "complete" if (root / f"{self.name}.json").exists() else "missing"

    def run(self, root: Path) -> bool:
        if self.state(root) == "complete":
            return False
        if self.mode == "fail":
            raise RuntimeError(f"{self.name} is broken")
        if self.mode == "crash":
            os._exit(3)
        if self.mode == "draw":
            import random

            import numpy as np

            random.random(), np.random.rand(), torch.rand(3)  # noqa: NPY002
            print("unit chatter")
            os.write(1, b"C-level chatter\n")
        record = {"pid": os.getpid(), "threads": torch.get_num_threads()}
        (root / f"{self.name}.json").write_text(json.dumps(record))
        return True


class RecordingBackend:
    """Runs units in this process, in submission order, two slots, recording what was
    submitted (for scheduling tests)."""

    slots = 2

    def __init__(self) -> None:
        self.submitted: list[str] = []

    def submit(self, unit: Unit, root: Path) -> str:
        self.submitted.append(unit.key)
        return unit.key

    def wait(self, handles: list[Any]) -> list[Any]:
        return handles[:1]

    def outcome(self, handle: Any, unit: Unit) -> dict[str, Any]:
        threads = torch.get_num_threads()
        try:
            return execute_unit(unit, str(self.root))
        finally:
            torch.set_num_threads(threads)  # execute_unit is meant for workers

    def close(self) -> None:
        pass


class _Bar:
    def update(self, n: int) -> None:
        pass

    def set_postfix_str(self, s: str, refresh: bool = True) -> None:
        pass


def schedule(units: list[FakeUnit], root: Path, backend: Any) -> dict[str, Any]:
    plan = ExperimentPlan(config=experiment_config("fig5", "smoke"), units=tuple(units))
    backend.root = root
    sched = _Scheduler(plan, root, backend, _Bar())
    try:
        sched.run()
    finally:
        backend.close()
    return {k: r for k, r in sched.results.items()}


def test_a_failure_blocks_its_dependants_only(tmp_path: Path) -> None:
    units = [
        FakeUnit("a"),
        FakeUnit("b", mode="fail"),
        FakeUnit("c", needs=("b",)),
        FakeUnit("d", needs=("c",)),
        FakeUnit("e", needs=("a",)),
    ]
    (tmp_path / "a.json").write_text("{}")  # already complete
    backend = RecordingBackend()
    results = schedule(units, tmp_path, backend)
    status = {k: r.status for k, r in results.items()}
    assert status == {
        "a": "skipped",
        "b": "failed",
        "c": "blocked",
        "d": "blocked",
        "e": "ran",
    }
    assert "b is broken" in (results["b"].error or "")
    assert sorted(backend.submitted) == ["b", "e"]  # a was skipped without a worker


def test_experiment_error_summarises_the_report(tmp_path: Path) -> None:
    report = ExperimentReport("fig5", "smoke", str(tmp_path), "local", 1)

    report.units = [UnitResult("x", "ran", 1.0), UnitResult("y", "failed", 0.1, "boom")]
    err = ExperimentError(report)
    assert "1 ran" in str(err) and "failed y: boom" in str(err)
    assert err.report.to_dict()["failed"] == {"y": "boom"}


def test_a_dying_worker_fails_only_its_unit(tmp_path: Path) -> None:
    # One pool process: "ok1" runs, "boom" kills it, is retried alone in a new pool
    # and kills that too; "ok2", queued behind it, still runs.
    units = [FakeUnit("ok1"), FakeUnit("boom", mode="crash"), FakeUnit("ok2")]
    results = schedule(units, tmp_path, LocalBackend(max_workers=1))
    assert results["ok1"].status == "ran" and results["ok2"].status == "ran"
    assert results["boom"].status == "failed"
    assert "worker died 2 times" in (results["boom"].error or "")
    pids = {
        json.loads((tmp_path / f"{k}.json").read_text())["pid"] for k in ("ok1", "ok2")
    }
    assert os.getpid() not in pids  # the units ran in child processes


def test_the_inline_backend_runs_units_here_and_puts_the_caller_back(
    tmp_path: Path, capfd: pytest.CaptureFixture
) -> None:
    import random

    import numpy as np

    def draws() -> tuple[float, float, float]:
        return random.random(), float(np.random.rand()), torch.rand(1).item()  # noqa: NPY002

    def seed_all() -> None:
        random.seed(1)
        np.random.seed(2)  # noqa: NPY002 (the legacy global stream is the point)
        torch.manual_seed(3)

    threads = torch.get_num_threads()
    torch.set_num_threads(2)
    seed_all()
    expected = draws()
    seed_all()
    units = [FakeUnit("a", mode="draw"), FakeUnit("b", mode="fail"), FakeUnit("c")]
    results = schedule(units, tmp_path, InlineBackend())
    assert [results[k].status for k in "abc"] == ["ran", "failed", "ran"]
    assert "b is broken" in (results["b"].error or "")
    for k in "ac":  # in this process, with one torch thread as in a worker
        record = json.loads((tmp_path / f"{k}.json").read_text())
        assert record["pid"] == os.getpid() and record["threads"] == 1
    # The unit's draws left the caller's thread count and RNG streams as they were.
    assert torch.get_num_threads() == 2
    assert draws() == expected
    torch.set_num_threads(threads)
    # What the unit printed went to stderr, as from a worker: stdout is the runner's.
    out, err = capfd.readouterr()
    assert "chatter" not in out
    assert "unit chatter" in err and "C-level chatter" in err


def test_backend_choices_are_validated() -> None:
    from codesign.experiments.backends import make_backend

    with pytest.raises(ValueError, match="unknown backend 'dask'"):
        make_backend("dask")
    with pytest.raises(ValueError, match="max_workers"):
        make_backend("local", 0)
    with pytest.raises(ValueError, match="inline backend runs one unit at a time"):
        make_backend("inline", 2)
    with pytest.raises(ValueError, match="ray_address needs backend='ray'"):
        make_backend("local", 1, ray_address="auto")


def test_a_unit_another_runner_holds_is_not_run_twice(tmp_path: Path) -> None:
    # Another runner (here: this process, through a second open file) holds "a"'s
    # lock: "a" fails at once with a message that says so, "b" beside it still runs,
    # and once the lock is released (that runner gone) a rerun computes "a".
    import fcntl

    from codesign.experiments.backends import unit_lock_path

    path = unit_lock_path(tmp_path, "a")
    path.parent.mkdir(parents=True)
    with open(path, "w") as other:
        other.write("pid 12345 on elsewhere\n")
        other.flush()
        fcntl.flock(other, fcntl.LOCK_EX | fcntl.LOCK_NB)
        results = schedule([FakeUnit("a"), FakeUnit("b")], tmp_path, RecordingBackend())
        assert results["a"].status == "failed" and results["b"].status == "ran"
        assert "UnitBusyError" in (results["a"].error or "")
        assert "pid 12345 on elsewhere" in (results["a"].error or "")
        assert not (tmp_path / "a.json").exists()
    results = schedule([FakeUnit("a"), FakeUnit("b")], tmp_path, LocalBackend(1))
    assert results["a"].status == "ran" and results["b"].status == "skipped"
    assert "pid" in path.read_text()  # the runner that ran it signed the lock


def test_units_held_by_another_runner_are_listed(tmp_path: Path) -> None:
    import fcntl

    from codesign.experiments.backends import held_unit_locks, unit_lock

    assert held_unit_locks(tmp_path) == {}
    with unit_lock(tmp_path, "fig5/VPush/rob1-pert1/seed0"):
        (tmp_path / ".locks/free.lock").write_text("pid 1 on gone\n")  # released
        held = held_unit_locks(tmp_path)
    assert held == {
        "fig5/VPush/rob1-pert1/seed0": f"pid {os.getpid()} on {os.uname().nodename}"
    }
    assert held_unit_locks(tmp_path) == {}
    with open(tmp_path / ".locks/free.lock") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)  # nobody kept it
