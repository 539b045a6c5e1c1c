"""The optimisers on synthetic problems: bounds, budgets, rollouts, seeds, resume."""

from __future__ import annotations

import dataclasses
import json
import os

import numpy as np
import pytest

from codesign.bo import (
    BOConfig,
    GAConfig,
    MTBOConfig,
    OptimizationResult,
    RandomSearchConfig,
    SyntheticMultiTaskProblem,
    config_mismatch,
    effective_config,
    optimize,
)
from codesign.spaces import Constraint, DesignSpace, Parameter

BUDGETS = {"mtbo": 4, "bo": 5, "ga": 3, "random": 4}


def _config(method: str, fast_mtbo: MTBOConfig, n_task_points: int = 3):
    return {
        "mtbo": fast_mtbo,
        "bo": BOConfig(n_init=3, n_task_points=n_task_points, score_raw_samples=64),
        "ga": GAConfig(n_task_points=n_task_points),
        "random": RandomSearchConfig(n_task_points=n_task_points),
    }[method]


def _pairs_per_iteration(method: str, n_tasks: int, population: int = 4) -> int:
    return {"mtbo": 1, "bo": n_tasks, "ga": population * n_tasks, "random": n_tasks}[
        method
    ]


@pytest.mark.parametrize("method", ["mtbo", "bo", "ga", "random"])
@pytest.mark.parametrize("kind", ["finite2", "continuous"])
def test_bounds_budget_and_rollouts(method, kind, fast_mtbo, request) -> None:
    problem = request.getfixturevalue(kind)
    budget = BUDGETS[method]
    result = optimize(
        problem,
        method,
        budget=budget,
        beta=0.5,
        seed=1,
        config=_config(method, fast_mtbo),
    )
    assert len(result.iterations) == budget
    n_tasks = 2 if problem.task_space.is_finite else 3
    per_iter = _pairs_per_iteration(method, n_tasks) * problem.rollouts_per_pair
    assert [r.rollouts for r in result.iterations] == [per_iter] * budget
    assert result.rollouts_total.tolist() == [per_iter * (i + 1) for i in range(budget)]
    assert problem.rollouts_used == result.rollouts_total[-1]
    for r in result.iterations:
        assert all(problem.design_space.contains(d) for d in r.designs)
        assert all(problem.task_space.validate(t) == t for t in r.tasks)
        assert problem.design_space.contains(r.best_design)
        assert r.test_success == pytest.approx(problem.test_success(r.best_design))
        assert np.isfinite(r.best_value) and r.wall_time_s >= 0.0
    if method == "mtbo" and problem.task_space.is_finite:
        # Sobol initial pairs are stratified over the tasks.
        assert sorted(r.tasks[0] for r in result.iterations[:2]) == [0, 1]


@pytest.mark.parametrize("method", ["mtbo", "bo", "ga", "random"])
def test_same_seed_same_history_other_seed_other_history(
    method, fast_mtbo, finite2
) -> None:
    config = _config(method, fast_mtbo)
    budget = BUDGETS[method]
    a = optimize(finite2, method, budget=budget, beta=1.0, seed=3, config=config)
    b = optimize(finite2, method, budget=budget, beta=1.0, seed=3, config=config)
    c = optimize(finite2, method, budget=budget, beta=1.0, seed=4, config=config)
    assert a.comparable() == b.comparable()
    assert a.iterations[0].designs != c.iterations[0].designs


class _Killed(Exception):
    pass


@pytest.mark.parametrize("method", ["mtbo", "bo", "ga", "random"])
def test_resume_after_a_kill_reaches_the_uninterrupted_history(
    method, fast_mtbo, finite2, tmp_path
) -> None:
    config = _config(method, fast_mtbo)
    budget = BUDGETS[method] + 1
    full = optimize(finite2, method, budget=budget, beta=0.0, seed=7, config=config)

    def kill_after_two(record, result) -> None:
        if record.iteration == 1:
            raise _Killed

    path = tmp_path / "run.json"
    with pytest.raises(_Killed):
        optimize(
            finite2,
            method,
            budget=budget,
            beta=0.0,
            seed=7,
            config=config,
            out_path=path,
            callback=kill_after_two,
        )
    assert len(OptimizationResult.load(path).iterations) == 2
    fresh = SyntheticMultiTaskProblem.finite(n_tasks=2, dim=2, noise_std=0.01)
    resumed = optimize(
        fresh,
        method,
        budget=budget,
        beta=0.0,
        seed=7,
        config=config,
        out_path=path,
        resume=True,
    )
    assert resumed.comparable() == full.comparable()
    assert OptimizationResult.load(path).comparable() == full.comparable()
    # The new problem object was charged only for the iterations run after the kill.
    per_iter = full.iterations[0].rollouts
    assert fresh.rollouts_used == per_iter * (budget - 2)


def test_result_file_is_json_with_metadata_and_no_temp_files(
    fast_mtbo, finite2, tmp_path
) -> None:
    path = tmp_path / "sub" / "mtbo.json"
    seen = []
    optimize(
        finite2,
        "mtbo",
        budget=3,
        beta=0.5,
        seed=0,
        config=fast_mtbo,
        out_path=path,
        callback=lambda rec, res: seen.append((rec.iteration, len(res.iterations))),
    )
    assert seen == [(0, 1), (1, 2), (2, 3)]
    data = json.loads(path.read_text())
    assert data["method"] == "mtbo" and data["seed"] == 0 and data["beta"] == 0.5
    assert data["config"]["rank"] == fast_mtbo.rank
    assert data["versions"]["botorch"] == "0.18.1"
    # The machine it ran on; a result saved before that was recorded loads as {}.
    assert data["platform"]["cpu_count"] == os.cpu_count() and data["platform"]["cpu"]
    del data["platform"]
    assert OptimizationResult.from_dict(data).platform == {}
    assert data["problem"]["task_space"]["names"] == ["task0", "task1"]
    assert "hyperparameters" in data["iterations"][-1]["info"]
    assert [p.name for p in path.parent.iterdir()] == ["mtbo.json"]


def test_resuming_on_other_kernels_warns(finite2, tmp_path, caplog) -> None:
    path = tmp_path / "run.json"
    optimize(finite2, "ga", budget=2, beta=1.0, seed=0, out_path=path)
    data = json.loads(path.read_text())
    assert data["platform"]["blas"], "numpy's BLAS is loaded here"
    lib = data["platform"]["blas"][0].split(" (")[0]
    data["platform"]["blas"] = [f"{lib} (ElsewhereCore)", "some-other-blas 1 (X)"]
    path.write_text(json.dumps(data))
    with caplog.at_level("WARNING", logger="codesign.bo.optimize"):
        optimize(finite2, "ga", budget=3, beta=1.0, seed=0, out_path=path, resume=True)
    assert "other numerical kernels" in caplog.text and "(blas differ)" in caplog.text
    # The record keeps the machine the run started on, so it warns again next time.
    assert OptimizationResult.load(path).platform == data["platform"]
    caplog.clear()
    here = tmp_path / "here.json"
    optimize(finite2, "ga", budget=2, beta=1.0, seed=0, out_path=here)
    with caplog.at_level("WARNING", logger="codesign.bo.optimize"):  # started here
        optimize(finite2, "ga", budget=3, beta=1.0, seed=0, out_path=here, resume=True)
    assert "other numerical kernels" not in caplog.text


def test_resume_refuses_a_different_run(fast_mtbo, finite2, tmp_path) -> None:
    path = tmp_path / "run.json"
    optimize(finite2, "ga", budget=2, beta=1.0, seed=0, out_path=path)
    with pytest.raises(ValueError, match="seed differ"):
        optimize(finite2, "ga", budget=3, beta=1.0, seed=1, out_path=path, resume=True)
    with pytest.raises(ValueError, match="method"):
        optimize(
            finite2, "random", budget=3, beta=1.0, seed=0, out_path=path, resume=True
        )
    # the message names the config's differing fields
    with pytest.raises(ValueError, match=r"config \(mutation_rate\) differ"):
        optimize(
            finite2,
            "ga",
            budget=3,
            beta=1.0,
            seed=0,
            out_path=path,
            resume=True,
            config=GAConfig(mutation_rate=0.5),
        )
    # a smaller budget than the saved run's iterations is refused (it used to return
    # the first iterations while the file kept them all)
    with pytest.raises(ValueError, match="with budget 1: it holds 2 iterations"):
        optimize(finite2, "ga", budget=1, beta=1.0, seed=0, out_path=path, resume=True)


def test_resume_compares_configs_as_run(fast_mtbo, finite2, tmp_path) -> None:
    """A run saved with ``lambda_rule="count"`` resumes under ``"auto"`` (the same
    rule on a finite H); one saved before ``task_model`` existed used BoTorch's
    surrogate, and resumes under that one only."""
    path = tmp_path / "run.json"
    legacy = dataclasses.replace(fast_mtbo, lambda_rule="count", task_model="botorch")
    optimize(finite2, "mtbo", budget=3, beta=1.0, seed=0, out_path=path, config=legacy)
    data = json.loads(path.read_text())
    del data["config"]["task_model"]  # as saved before the field existed
    path.write_text(json.dumps(data))
    auto = dataclasses.replace(fast_mtbo, lambda_rule="auto")

    def resume(config: MTBOConfig) -> OptimizationResult:
        return optimize(
            finite2, "mtbo", budget=4, beta=1.0, seed=0, out_path=path, resume=True,
            config=config,
        )  # fmt: skip

    with pytest.raises(ValueError, match=r"config \(task_model\) differ"):
        resume(auto)
    result = resume(dataclasses.replace(auto, task_model="botorch"))
    assert len(result.iterations) == 4 and result.config["lambda_rule"] == "count"


def test_effective_config_resolves_spellings_of_one_run() -> None:
    fresh = dataclasses.asdict(MTBOConfig())
    for finite, rule in [(True, "count"), (False, "fixed")]:
        for spelled in ("auto", "count"):
            got = effective_config(
                "mtbo", {**fresh, "lambda_rule": spelled}, finite_tasks=finite
            )
            assert got["lambda_rule"] == rule
    fixed = {**fresh, "lambda_rule": "fixed"}
    assert effective_config("mtbo", fixed, finite_tasks=True)["lambda_rule"] == "fixed"
    old = {k: v for k, v in fresh.items() if k != "task_model"}
    assert effective_config("mtbo", old, finite_tasks=True)["task_model"] == "botorch"
    assert config_mismatch("mtbo", old, fresh, finite_tasks=False) == ["task_model"]
    ga = dataclasses.asdict(GAConfig())
    assert effective_config("ga", ga, finite_tasks=True) == ga
    assert config_mismatch("ga", {**ga, "mutation_rate": 0.5}, ga, finite_tasks=True)
    with pytest.raises(ValueError, match="unknown method 'sgd'"):
        effective_config("sgd", {}, finite_tasks=True)


def _regret_at(result, problem, beta: float, evaluations: int) -> float:
    ev = result.evaluations_total
    i = int(np.searchsorted(ev, evaluations, side="right")) - 1
    return problem.regret(result.best_designs[i], beta)


def _evaluations_to(result, problem, beta: float, target: float) -> float:
    regrets = [problem.regret(d, beta) for d in result.best_designs]
    hits = [
        n for n, r in zip(result.evaluations_total, regrets, strict=True) if r <= target
    ]
    return float(hits[0]) if hits else np.inf


def test_mtbo_beats_random_search_and_reaches_regret_before_the_ga(finite2) -> None:
    # 18 evaluated pairs each: 18 MTBO iterations, 9 random designs x 2 tasks; the
    # stated regret is 0.1 (the optimum is 0.64, a random design's median regret 0.48).
    # MTBO at the library's defaults (MTBOConfig()), the claim being about the method
    # as shipped: with fast_mtbo (2 restarts from 64 raw samples, short fits) seed 0
    # stalled at regret 0.31 on an AMD EPYC VM, and with only its acquisition raised to
    # the defaults seed 1 missed the target, so fast_mtbo is an optimiser at its edge.
    # Even at the defaults one seed in a few can stall in a local optimum at 18
    # evaluations (seed 1 at regret 0.27 in a CI run of 2026-12-21, where the test had
    # passed at the same code before), and a three-seed mean is decided by that one
    # seed: the test compares medians over five seeds and lets one of them miss the
    # target.
    config = MTBOConfig()
    beta, n_eval, target = 1.0, 18, 0.1
    mtbo_regret, random_regret, mtbo_n, ga_n = [], [], [], []
    for seed in range(5):
        m = optimize(
            finite2, "mtbo", budget=n_eval, beta=beta, seed=seed, config=config
        )
        r = optimize(finite2, "random", budget=n_eval // 2, beta=beta, seed=seed)
        g = optimize(finite2, "ga", budget=25, beta=beta, seed=seed)
        mtbo_regret.append(_regret_at(m, finite2, beta, n_eval))
        random_regret.append(_regret_at(r, finite2, beta, n_eval))
        mtbo_n.append(_evaluations_to(m, finite2, beta, target))
        ga_n.append(_evaluations_to(g, finite2, beta, target))
    assert np.median(mtbo_regret) < np.median(random_regret), (
        mtbo_regret,
        random_regret,
    )
    assert np.isfinite(mtbo_n).sum() >= 4, mtbo_n
    assert np.median(mtbo_n) < np.median(ga_n), (mtbo_n, ga_n)


def test_ax_bo_maximises() -> None:
    # In 1-D the best design is interior (u = 0.65) and the worst at the box ends:
    # a sign error would drive the proposals to the ends.
    problem = SyntheticMultiTaskProblem.finite(n_tasks=2, dim=1)
    result = optimize(
        problem, "bo", budget=10, beta=1.0, seed=0, config=BOConfig(n_init=3)
    )
    values = np.array([r.info["value"] for r in result.iterations])
    _, v_opt = problem.optimal_design(1.0)
    assert values.max() >= v_opt - 0.02
    assert values[3:].mean() > values[:3].mean()
    assert problem.regret(result.final_design, 1.0) < 0.02


def test_ax_default_acquisition_runs(finite2) -> None:
    result = optimize(
        finite2,
        "bo",
        budget=4,
        beta=1.0,
        seed=0,
        config=BOConfig(acquisition="default"),
    )
    assert len(result.iterations) == 4


def test_mtbo_count_rule_and_per_task_search(fast_mtbo, finite5) -> None:
    from dataclasses import replace

    config = replace(fast_mtbo, lambda_rule="count", task_search="per_task", n_init=3)
    result = optimize(finite5, "mtbo", budget=4, beta=0.0, seed=0, config=config)
    lam = np.array(result.iterations[-1].info["lambdas"])
    assert lam.shape == (5,) and np.all(lam > 0)
    # The last step's weights come from the 3 pairs before it: the two unseen tasks
    # get the largest weight, the seen ones a smaller one.
    counts = np.bincount([r.tasks[0] for r in result.iterations[:3]], minlength=5)
    assert np.all(lam[counts == 0] == lam.max())
    assert np.all(lam[counts > 0] < lam.max())
    assert result.iterations[-1].info["source"] == "acquisition"


def test_constrained_design_space_is_respected(fast_mtbo) -> None:
    space = DesignSpace(
        [Parameter("a", 0.0, 1.0), Parameter("b", 0.0, 1.0)],
        [Constraint("a_plus_b_below_1", lambda d: 1.0 - d[0] - d[1])],
    )
    problem = SyntheticMultiTaskProblem.finite(2, 2, design_space=space)
    for method, budget in (("mtbo", 4), ("ga", 4)):
        result = optimize(
            problem,
            method,
            budget=budget,
            beta=1.0,
            seed=0,
            config=(fast_mtbo if method == "mtbo" else None),
        )
        designs, _, _ = result.all_pairs()
        assert np.all(designs.sum(-1) <= 1.0 + 1e-12)
        assert np.all(result.best_designs.sum(-1) <= 1.0 + 1e-12)


def test_ax_bo_steers_away_from_infeasible_proposals(tmp_path) -> None:
    # The synthetic optimum lies outside a small feasible corner (a + b <= 0.4 of the
    # unit box: 8 % of it), so Ax proposes infeasible designs; each is told the worst
    # score seen instead of being evaluated, and the run still completes, feasible,
    # charged for feasible designs only, and resumes to the same history.
    space = DesignSpace(
        [Parameter("a", 0.0, 1.0), Parameter("b", 0.0, 1.0)],
        [Constraint("a_plus_b_below_0.4", lambda d: 0.4 - d[0] - d[1])],
    )
    problem = SyntheticMultiTaskProblem.finite(2, 2, design_space=space)
    config = BOConfig(n_init=3, score_raw_samples=64)
    kwargs = dict(budget=8, beta=1.0, seed=0, config=config)
    full = optimize(problem, "bo", **kwargs)
    designs, _, _ = full.all_pairs()
    assert len(full.iterations) == 8
    assert np.all(designs.sum(-1) <= 0.4 + 1e-12)
    assert np.all(full.best_designs.sum(-1) <= 0.4 + 1e-12)
    assert sum(r.info["infeasible_proposals"] for r in full.iterations) > 0
    assert full.iterations[-1].rollouts_total == 8 * 2 * problem.rollouts_per_pair

    def kill_after_five(record, result) -> None:
        if record.iteration == 4:
            raise _Killed

    path = tmp_path / "bo.json"
    with pytest.raises(_Killed):
        optimize(problem, "bo", **kwargs, out_path=path, callback=kill_after_five)
    resumed = optimize(problem, "bo", **kwargs, out_path=path, resume=True)
    assert resumed.comparable() == full.comparable()
