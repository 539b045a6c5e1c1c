"""The problem interface: validation, exact rollout charging, the synthetic family."""

from __future__ import annotations

import numpy as np
import pytest

from codesign.bo import DesignProblem, SyntheticMultiTaskProblem
from codesign.spaces import DesignSpace, Parameter, TaskSpace


def test_evaluate_scores_a_batch_and_charges_exact_rollouts(finite2) -> None:
    designs = finite2.design_space.sample(np.random.default_rng(0), 3)
    res = finite2.evaluate(designs, [0, 1, "task1"])
    assert res.scores.shape == (3,) and res.scores.dtype == np.float64
    assert res.tasks == (0, 1, 1)
    assert res.rollouts == 3 * finite2.rollouts_per_pair
    assert finite2.rollouts_used == 30
    assert res.stderr is not None and np.all(res.stderr == 0.01)
    finite2.evaluate(designs[:1], [0])
    assert finite2.rollouts_used == 40


def test_test_success_is_not_charged(finite2) -> None:
    d = finite2.design_space.sample(np.random.default_rng(1))
    finite2.test_success(d)
    assert finite2.rollouts_used == 0
    assert finite2.test_success(d) == pytest.approx(
        float(np.mean([finite2.true_scores(d[None], [t])[0] for t in (0, 1)]))
    )


def test_bad_input_raises_and_charges_nothing(finite2) -> None:
    good = finite2.design_space.sample(np.random.default_rng(2))
    bad = good.copy()
    bad[0] = 11.0  # x0 is in [-5, 10]
    with pytest.raises(ValueError, match=r"'x0' = 11 is outside its bounds \[-5, 10\]"):
        finite2.evaluate([good, bad], [0, 1])
    with pytest.raises(ValueError, match=r"unknown task 'ball'; expected one of"):
        finite2.evaluate([good], ["ball"])
    with pytest.raises(ValueError, match=r"task index 2 is outside \[0, 1\]"):
        finite2.evaluate([good], [2])
    with pytest.raises(ValueError, match="one task per design"):
        finite2.evaluate([good, good], [0])
    with pytest.raises(ValueError, match="wrap a single design"):
        finite2.evaluate(good, [0])
    with pytest.raises(ValueError, match="wrap a single task"):
        finite2.evaluate([good], "task0")
    with pytest.raises(ValueError, match="at least one"):
        finite2.evaluate([], [])
    assert finite2.rollouts_used == 0


def test_noise_is_seeded_per_pair(finite2) -> None:
    d = finite2.design_space.sample(np.random.default_rng(3), 2)
    a = finite2.evaluate(d, [0, 1]).scores
    b = finite2.evaluate(d, [0, 1]).scores
    np.testing.assert_array_equal(a, b)  # same pair, same noise (common random numbers)
    truth = finite2.true_scores(d, [0, 1])
    assert np.all(a != truth) and np.all(np.abs(a - truth) < 0.05)
    other = SyntheticMultiTaskProblem.finite(2, 2, noise_std=0.01, noise_seed=1)
    assert np.all(other.evaluate(d, [0, 1]).scores != a)


def test_tasks_are_correlated_but_differ(finite5) -> None:
    u = np.random.default_rng(4).random((500, 2))
    designs = finite5.design_space.from_unit(u)
    cols = np.stack([finite5.true_scores(designs, [t] * 500) for t in range(5)])
    corr = np.corrcoef(cols)
    assert corr[np.triu_indices(5, 1)].min() > 0.3
    assert np.abs(cols - cols[0]).max() > 0.1


@pytest.mark.parametrize("beta", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("kind", ["finite2", "finite5", "continuous"])
def test_optimal_design_beats_dense_random_designs(kind, beta, request) -> None:
    problem = request.getfixturevalue(kind)
    d_opt, v_opt = problem.optimal_design(beta)
    assert problem.design_space.contains(d_opt)
    designs = problem.design_space.sample(np.random.default_rng(5), 2000)
    assert v_opt >= problem.true_design_score(designs, beta).max() - 1e-9
    assert problem.regret(d_opt, beta) == pytest.approx(0.0, abs=1e-12)


def test_beta_changes_the_optimum(finite5) -> None:
    d0, _ = finite5.optimal_design(0.0)
    d1, _ = finite5.optimal_design(1.0)
    u0, u1 = finite5.design_space.to_unit(d0), finite5.design_space.to_unit(d1)
    assert np.abs(u0 - u1).max() > 0.02
    assert finite5.regret(d1, 0.0) > 1e-3 and finite5.regret(d0, 1.0) > 1e-3


def test_continuous_problem_validates_the_task_interval(continuous) -> None:
    d = continuous.design_space.sample(np.random.default_rng(6))
    res = continuous.evaluate([d, d], [0.01, 0.015])
    assert res.tasks == (0.01, 0.015)
    with pytest.raises(ValueError, match=r"'size' = 0.03 m is outside its bounds"):
        continuous.evaluate([d], [0.03])


def test_design_problem_base_validates_its_arguments() -> None:
    class Tiny(DesignProblem):
        design_space = DesignSpace([Parameter("a", 0.0, 1.0, unit="m")])
        task_space = TaskSpace.finite(["x"])

        def _evaluate(self, designs, tasks):
            return designs[:, 0], None

        def test_success(self, design):
            return float(self.design_space.validate(design)[0])

    assert Tiny(rollouts_per_pair=3, w=0.5).describe()["w"] == 0.5
    with pytest.raises(ValueError, match=r"w = 1.5 is outside \[0, 1\]"):
        Tiny(w=1.5)
    with pytest.raises(ValueError, match="rollouts_per_pair must be >= 1"):
        Tiny(rollouts_per_pair=0)
    with pytest.raises(ValueError, match="integer"):
        Tiny(rollouts_per_pair=2.5)
    problem = Tiny(rollouts_per_pair=3)
    assert problem.evaluate([[0.25]], ["x"]).scores.tolist() == [0.25]
    assert problem.rollouts_used == 3
