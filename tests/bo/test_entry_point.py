"""Bad input to the entry point and the configs: errors that say what to pass."""

from __future__ import annotations

import subprocess
import sys

import pytest

from codesign.bo import (
    BOConfig,
    GAConfig,
    MTBOConfig,
    RandomSearchConfig,
    check_fraction,
    optimize,
)


def test_unknown_method(finite2) -> None:
    with pytest.raises(ValueError, match=r"unknown method 'cmaes'; pass one of \['bo'"):
        optimize(finite2, "cmaes", budget=3, beta=1.0, seed=0)


@pytest.mark.parametrize("beta", [-0.1, 1.5, float("nan")])
def test_beta_outside_unit_interval(finite2, beta) -> None:
    with pytest.raises(
        ValueError, match=r"beta = .* is outside \[0, 1\]; pass a value"
    ):
        optimize(finite2, "ga", budget=3, beta=beta, seed=0)


def test_a_weight_outside_unit_interval_says_what_its_ends_mean() -> None:
    # Each weight's error names its own ends: w weighs success against robustness,
    # beta the mean over tasks against the worst task.
    with pytest.raises(ValueError, match=r"w = 1\.2 .*\(w=1 scores success only, w=0"):
        check_fraction("w", 1.2)
    with pytest.raises(ValueError, match=r"\(beta=1 scores the mean over tasks only"):
        check_fraction("beta", -0.5)
    with pytest.raises(
        ValueError,
        match=r"q = 2 is outside \[0, 1\]; pass a value "
        r"between 0 and 1$",
    ):
        check_fraction("q", 2)
    assert check_fraction("w", 1) == 1.0


@pytest.mark.parametrize("budget", [0, -2, 2.5, True])
def test_budget_below_one(finite2, budget) -> None:
    with pytest.raises(ValueError, match="budget must be an integer >= 1"):
        optimize(finite2, "ga", budget=budget, beta=1.0, seed=0)


def test_bad_seed_config_type_and_resume_without_path(finite2) -> None:
    with pytest.raises(ValueError, match="non-negative integer"):
        optimize(finite2, "ga", budget=2, beta=1.0, seed=-1)
    with pytest.raises(TypeError, match=r"takes a GAConfig, got MTBOConfig"):
        optimize(finite2, "ga", budget=2, beta=1.0, seed=0, config=MTBOConfig())
    with pytest.raises(ValueError, match="resume=True needs out_path"):
        optimize(finite2, "ga", budget=2, beta=1.0, seed=0, resume=True)
    assert finite2.rollouts_used == 0


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: MTBOConfig(lambdas=-1.0), "lambdas must be a number >= 0"),
        (lambda: MTBOConfig(rank=0), "rank must be an integer >= 1"),
        (
            lambda: MTBOConfig(lambda_rule="ucb"),
            "lambda_rule must be 'auto', 'fixed' or 'count'",
        ),
        (lambda: MTBOConfig(task_search="free"), "task_search must be 'enumerate'"),
        (
            lambda: MTBOConfig(task_grid_size=1),
            "task_grid_size must be an integer >= 2",
        ),
        (lambda: GAConfig(mutation_rate=1.5), r"mutation_rate must be a probability"),
        (lambda: GAConfig(mutation_rate=".5"), "mutation_rate must be a number"),
        (lambda: GAConfig(elitism="False"), "elitism must be True or False"),
        (
            lambda: GAConfig(population_size=1),
            "population_size must be an integer >= 2",
        ),
        (lambda: GAConfig(aggregate="max"), "aggregate must be 'mean'"),
        (lambda: BOConfig(acquisition="ei"), "acquisition must be 'ucb' or 'default'"),
        (lambda: BOConfig(ucb_beta=-1.0), "ucb_beta must be >= 0"),
        (lambda: RandomSearchConfig(n_task_points=0), "n_task_points"),
    ],
)
def test_configs_validate_when_built(make, message) -> None:
    with pytest.raises(ValueError, match=message):
        make()


def test_configs_are_frozen() -> None:
    config = MTBOConfig()
    with pytest.raises(AttributeError):
        config.rank = 2  # type: ignore[misc]


def test_lambdas_of_the_wrong_length_for_the_task_set(finite2, continuous) -> None:
    # Refused before any pair is evaluated (they used to be read only after the
    # initial pairs, whose rollouts were spent by then).
    config = MTBOConfig(lambdas=(1.0, 2.0, 3.0), n_init=2)
    with pytest.raises(ValueError, match="lambdas has 3 values but the task set has 2"):
        optimize(finite2, "mtbo", budget=3, beta=1.0, seed=0, config=config)
    assert finite2.rollouts_used == 0
    with pytest.raises(ValueError, match="one value or two end values, got 3"):
        optimize(continuous, "mtbo", budget=4, beta=1.0, seed=0, config=config)
    # The count rule counts each task's pairs: an interval has none to count (it used
    # to be ignored there while the run's config said "count").
    with pytest.raises(ValueError, match="lambda_rule='count' needs a finite task"):
        optimize(
            continuous,
            "mtbo",
            budget=4,
            beta=1.0,
            seed=0,
            config=MTBOConfig(lambda_rule="count"),
        )
    assert continuous.rollouts_used == 0


def test_auto_lambda_rule_is_count_on_a_finite_h_and_fixed_on_an_interval(
    finite2, continuous, fast_mtbo
) -> None:
    """So that a config with one knob changed keeps the count rule optimize_design
    used by default (a passed MTBOConfig used to fall back to equal weights)."""
    from dataclasses import replace

    def history(problem, rule):  # type: ignore[no-untyped-def]
        config = replace(fast_mtbo, lambda_rule=rule)
        result = optimize(problem, "mtbo", budget=5, beta=1.0, seed=3, config=config)
        return result.comparable()

    assert MTBOConfig().lambda_rule == "auto"
    assert history(finite2, "auto") == history(finite2, "count")
    assert history(continuous, "auto") == history(continuous, "fixed")


def test_import_boundary_no_simulator_no_rl() -> None:
    code = (
        "import sys, codesign.bo; "
        "print(sorted(m for m in ('pymunk', 'pybullet', 'torchrl') "
        "if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "[]"
