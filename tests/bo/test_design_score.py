"""ρ_β: the task mean at β = 1, the worst task at β = 0, linear between; its argmax."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from botorch.fit import fit_gpytorch_mll
from botorch.models import MultiTaskGP, SingleTaskGP
from botorch.models.transforms.outcome import Standardize
from gpytorch.mlls import ExactMarginalLogLikelihood

from codesign.bo import DesignScore, SyntheticMultiTaskProblem, maximize_design_score


def _fitted_mtgp(dim: int, n_tasks: int, n: int, seed: int = 0) -> MultiTaskGP:
    problem = SyntheticMultiTaskProblem.finite(n_tasks, dim)
    rng = np.random.default_rng(seed)
    u = rng.random((n, dim))
    t = np.arange(n) % n_tasks
    y = problem._f_unit(u, t)
    X = torch.tensor(np.column_stack([u, t]), dtype=torch.double)
    Y = torch.tensor(y, dtype=torch.double).unsqueeze(-1)
    torch.manual_seed(seed)
    model = MultiTaskGP(X, Y, task_feature=-1, rank=1)
    fit_gpytorch_mll(
        ExactMarginalLogLikelihood(model.likelihood, model),
        optimizer_kwargs={"options": {"maxiter": 100}},
    )
    return model


def _per_task_means(model, designs: torch.Tensor, tasks: torch.Tensor) -> torch.Tensor:
    cols = []
    for t in tasks:
        X = torch.cat([designs, torch.full((len(designs), 1), float(t)).double()], -1)
        cols.append(model.posterior(X).mean.squeeze(-1))
    return torch.stack(cols, -1)  # n x K


@pytest.fixture(scope="module")
def mtgp() -> MultiTaskGP:
    return _fitted_mtgp(dim=2, n_tasks=3, n=18)


def test_beta_one_is_the_task_mean_and_beta_zero_the_minimum(mtgp) -> None:
    tasks = torch.arange(3).double()
    designs = torch.rand(7, 2, dtype=torch.double)
    means = _per_task_means(mtgp, designs, tasks)
    with torch.no_grad():
        rho1 = DesignScore(mtgp, tasks, beta=1.0)(designs.unsqueeze(-2))
        rho0 = DesignScore(mtgp, tasks, beta=0.0)(designs.unsqueeze(-2))
        rho_half = DesignScore(mtgp, tasks, beta=0.3)(designs.unsqueeze(-2))
    torch.testing.assert_close(rho1, means.mean(-1))
    torch.testing.assert_close(rho0, means.min(-1).values)
    torch.testing.assert_close(rho_half, 0.3 * rho1 + 0.7 * rho0)
    assert torch.all(rho0 <= rho1 + 1e-12)


@pytest.mark.parametrize("batch", [torch.Size([]), torch.Size([2]), torch.Size([2, 3])])
def test_design_score_batch_shapes(mtgp, batch) -> None:
    X = torch.rand(*batch, 1, 2, dtype=torch.double)
    with torch.no_grad():
        value = DesignScore(mtgp, torch.arange(3).double(), beta=0.5)(X)
    assert value.shape == (batch if len(batch) else torch.Size([1]))


def test_design_score_rejects_bad_beta(mtgp) -> None:
    with pytest.raises(ValueError, match=r"outside \[0, 1\]"):
        DesignScore(mtgp, [0.0, 1.0], beta=1.5)


@pytest.mark.parametrize("beta", [0.0, 0.5, 1.0])
def test_argmax_agrees_with_a_dense_grid_in_1d(beta: float) -> None:
    model = _fitted_mtgp(dim=1, n_tasks=2, n=12, seed=1)
    tasks = torch.arange(2).double()
    grid = torch.linspace(0, 1, 1001, dtype=torch.double).view(-1, 1, 1)
    with torch.no_grad():
        values = DesignScore(model, tasks, beta)(grid)
    i = int(torch.argmax(values))
    d_star, v_star = maximize_design_score(
        model, tasks, beta, dim=1, num_restarts=4, raw_samples=64
    )
    step = 1.0 / 1000
    assert abs(float(d_star[0]) - float(grid[i, 0, 0])) <= step
    assert v_star >= float(values[i]) - 1e-9


def test_continuous_task_grid_on_a_joint_gp() -> None:
    problem = SyntheticMultiTaskProblem.continuous(dim=1)
    rng = np.random.default_rng(0)
    X = torch.tensor(rng.random((15, 2)), dtype=torch.double)
    tasks_phys = problem.task_space.from_unit(X[:, 1].numpy())
    y = problem.true_scores(
        problem.design_space.from_unit(X[:, :1].numpy()), tasks_phys
    )
    model = SingleTaskGP(
        X, torch.tensor(y).unsqueeze(-1), outcome_transform=Standardize(m=1)
    )
    grid = torch.linspace(0, 1, 11, dtype=torch.double)
    designs = torch.rand(5, 1, dtype=torch.double)
    means = _per_task_means(model, designs, grid)
    with torch.no_grad():
        rho = DesignScore(model, grid, beta=0.25)(designs.unsqueeze(-2))
    expected = 0.25 * means.mean(-1) + 0.75 * means.min(-1).values
    torch.testing.assert_close(rho, expected)


def test_a_float32_input_leaves_the_shared_model_float64() -> None:
    """The score is evaluated on whatever dtype the optimiser passes; it used to call
    ``self.to(X)``, which cast the model it shares with the acquisition to float32."""
    model = _fitted_mtgp(dim=2, n_tasks=2, n=8)
    score = DesignScore(model, torch.arange(2).double(), beta=0.5)
    with torch.no_grad():
        score(torch.rand(3, 1, 2, dtype=torch.float32))
    assert {p.dtype for p in model.parameters()} == {torch.float64}
