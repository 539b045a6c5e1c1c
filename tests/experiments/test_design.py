"""optimize_design: the package entry point, wired to the shipped VPush policy."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import codesign
from codesign.bo import OptimizationResult
from codesign.experiments import PolicyDesignProblem, plot_optimization
from codesign.policy import PolicyEvaluator, UniversalPolicy
from codesign.policy.universal import pretrained_path

SMALL = {"n_rollouts": 2, "test_rollouts": 2, "n_envs": 4}


def test_policy_problem_charges_and_caches() -> None:
    ev = PolicyEvaluator(
        UniversalPolicy.pretrained("codesign/VPush-v0"), n_rollouts=3, w=0.5
    )
    problem = PolicyDesignProblem(ev, test_rollouts=4)
    res = problem.evaluate(np.array([[1.0], [2.0]]), ["circle", 1])
    assert res.rollouts == 6 and problem.rollouts_used == 6 and ev.rollouts == 6
    assert res.scores.shape == (2,) and res.stderr is not None
    assert ((0 <= res.scores) & (res.scores <= 1)).all()
    t = problem.test_success([1.5])
    assert problem.test_success([1.5]) == t and ev.test_rollouts == 4  # cached
    assert problem.rollouts_used == 6  # tests are not charged
    assert problem.describe()["env_id"] == "codesign/VPush-v0"
    ev.close()


def test_optimize_design_runs_saves_and_resumes(tmp_path: Path) -> None:
    a = codesign.optimize_design(
        "VPush", "mtbo", budget=3, seed=1, out_dir=tmp_path, **SMALL
    )
    assert len(a.iterations) == 3
    assert a.iterations[-1].rollouts_total == 3 * SMALL["n_rollouts"]
    saved = OptimizationResult.load(tmp_path / "mtbo-seed1.json")
    assert saved.comparable() == a.comparable()
    assert (tmp_path / "mtbo-seed1.png").stat().st_size > 1000
    assert (tmp_path / "mtbo-seed1.pdf").is_file()
    b = codesign.optimize_design(
        "VPush", "mtbo", budget=5, seed=1, out_dir=tmp_path, resume=True, **SMALL
    )
    c = codesign.optimize_design("VPush", "mtbo", budget=5, seed=1, **SMALL)
    assert b.comparable() == c.comparable()
    lo, hi = 3.1415926 / 12, 11 * 3.1415926 / 12
    assert all(lo - 1e-6 <= d[0] <= hi + 1e-6 for r in b.iterations for d in r.designs)


def test_record_final_design_renders_the_first_success_and_failure(
    tmp_path: Path,
) -> None:
    # A strong disturbance, so that d*'s eight test rollouts are likely to hold both.
    res = codesign.optimize_design(
        "VPush", "ga", budget=1, sigma=0.9, n_rollouts=2, test_rollouts=8, n_envs=4
    )
    out = codesign.experiments.record_final_design(res, tmp_path / "sub" / "ga")
    assert out["test_success"] == res.iterations[-1].test_success
    with PolicyEvaluator(
        UniversalPolicy.pretrained("codesign/VPush-v0"), sigma=0.9
    ) as ev:
        outcomes = [r.success for r in ev.test_results(res.final_design, 8)]
    for key, wanted in (("success", True), ("failure", False)):
        if wanted not in outcomes:
            assert out[key] is None
            continue
        j = outcomes.index(wanted)  # the first of its kind
        assert out[key]["index"] == j
        assert out[key]["task"] == ("circle", "square")[j % 2]
        assert out[key]["gif"] == str(tmp_path / "sub" / f"ga-test{j}-{key}.gif")
        assert Path(out[key]["gif"]).stat().st_size > 1000
        assert Path(out[key]["filmstrip"]).is_file()
    # With policy=None the run's own policy is rendered where its file is here (it
    # used to be the shipped one whatever the run used); a missing one is said.
    import shutil

    import codesign.experiments.design as design_module

    copy = tmp_path / "mine" / "policy.pt"
    copy.parent.mkdir()
    shutil.copy(pretrained_path("codesign/VPush-v0"), copy)
    loaded: list[str] = []
    real_load = UniversalPolicy.load.__func__  # type: ignore[attr-defined]

    def spy(cls, path, **kwargs):  # type: ignore[no-untyped-def]
        loaded.append(str(path))
        return real_load(cls, path, **kwargs)

    mine = OptimizationResult.from_dict(
        {**res.to_dict(), "problem": {**res.problem, "policy_source": str(copy)}}
    )
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(design_module.UniversalPolicy, "load", classmethod(spy))
        again = codesign.experiments.record_final_design(mine, tmp_path / "mine" / "r")
    assert loaded == [str(copy)] and again["test_success"] == out["test_success"]
    gone = OptimizationResult.from_dict(
        {**res.to_dict(), "problem": {**res.problem, "policy_source": "/no/p.pt"}}
    )
    with pytest.MonkeyPatch.context() as mp:
        warned: list[str] = []
        mp.setattr(design_module.log, "warning", lambda msg, *a: warned.append(msg % a))
        codesign.experiments.record_final_design(gone, tmp_path / "gone" / "r")
    assert any("/no/p.pt is not here" in w for w in warned)
    empty = OptimizationResult.from_dict({**res.to_dict(), "iterations": []})
    with pytest.raises(ValueError, match="no iterations"):
        codesign.experiments.record_final_design(empty, tmp_path / "x")
    other = OptimizationResult.from_dict({**res.to_dict(), "problem": {}})
    with pytest.raises(ValueError, match="names no env"):
        codesign.experiments.record_final_design(other, tmp_path / "x")


def test_ga_and_bo_charge_every_task() -> None:
    for method in ("ga", "bo"):
        res = codesign.optimize_design("VPush", method, budget=2, seed=0, **SMALL)
        per_iter = [r.rollouts for r in res.iterations]
        assert all(r % (2 * SMALL["n_rollouts"]) == 0 for r in per_iter), (
            method,
            per_iter,
        )


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"env": "Pong"}, "unknown environment"),
        ({"method": "cmaes"}, "unknown method"),
        ({"w": 1.5}, "w = 1.5 is outside"),
        ({"beta": -0.1}, "beta"),
        ({"budget": 0}, "budget"),
        ({"policy": "CATCH"}, "trained on"),
        ({"n_workers": 0}, "n_workers must be an integer >= 1"),
        # 0 is refused, not taken for "the default" (it used to be: `or`)
        ({"n_rollouts": 0}, "n_rollouts must be an integer >= 1"),
        ({"test_rollouts": 0}, "test_rollouts must be an integer >= 1"),
        ({"test_rollouts": 2.5}, "test_rollouts must be an integer >= 1"),
    ],
)
def test_bad_input(kwargs: dict, match: str, tmp_path: Path) -> None:
    args = {"env": "VPush", "method": "mtbo", "budget": 1, **kwargs}
    if args.get("policy") == "CATCH":
        # a checkpoint for another env
        from codesign.policy import preset, train

        run = tmp_path / "catch"
        train(
            preset("codesign/Catch-v0", "smoke", torch_threads=1), run, progress=False
        )
        args["policy"] = run / "policy.pt"
    env, method = args.pop("env"), args.pop("method")
    with pytest.raises(ValueError, match=match):
        codesign.optimize_design(env, method, **args)


def test_cli_optimize(tmp_path: Path) -> None:
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "codesign.cli",
            "optimize",
            "VPush",
            "--budget",
            "2",
            "--n-rollouts",
            "2",
            "--test-rollouts",
            "2",
            "--out",
            str(tmp_path),
            "--quiet",
            "--workers",
            "2",
            "--record",
        ],
        capture_output=True,
        text=True,
        timeout=600,
        env=dict(os.environ, PYTHONWARNINGS="ignore"),
    )
    assert res.returncode == 0, res.stderr[-2000:]
    summary = json.loads(res.stdout[res.stdout.index("{") :])
    assert set(summary["best_design"]) == {"alpha3"}
    assert summary["iterations"] == 2 and summary["rollouts"] == 4
    assert Path(summary["plot"]).exists()
    # Two processes shared the rollouts; one process finds the same.
    here = codesign.optimize_design(
        "VPush", "mtbo", budget=2, n_rollouts=2, test_rollouts=2, seed=0
    )
    assert summary["best_design"]["alpha3"] == here.final_design[0]
    assert summary["test_success"] == here.iterations[-1].test_success
    recorded = summary["recorded"]
    assert recorded["test_success"] == summary["test_success"]
    shown = [recorded[k] for k in ("success", "failure") if recorded[k] is not None]
    assert shown and all(Path(r["gif"]).parent == tmp_path for r in shown)


def test_plotting_a_run_leaves_the_matplotlib_backend_alone(tmp_path: Path) -> None:
    # A notebook's inline backend must survive optimize_design(out_dir=...): the
    # plot is a bare Figure. In a fresh process, so no other test's import counts.
    code = f"""
import matplotlib
matplotlib.use("pdf")
import matplotlib.pyplot as plt
from codesign.bo import OptimizationResult
from codesign.experiments import plot_optimization
res = OptimizationResult.load({str(tmp_path / "run.json")!r})
out = plot_optimization([res, res], {str(tmp_path / "p.png")!r}, labels=["a", "b"])
fig = plot_optimization(res)  # no path: the Figure, for a notebook to show
print(type(fig).__name__, len(fig.axes), len(fig.axes[1].lines))
print(matplotlib.get_backend(), out.stat().st_size > 1000, plt.get_fignums())
"""
    res = codesign.optimize_design("VPush", "mtbo", budget=2, seed=0, **SMALL)
    res.save(tmp_path / "run.json")
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split()[-6:] == ["Figure", "2", "1", "pdf", "True", "[]"]
    with pytest.raises(ValueError, match="no run"):
        plot_optimization([])
