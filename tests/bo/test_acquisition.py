"""TaskUCB / ContinuousTaskUCB on mocked posteriors, BoTorch-test style."""

from __future__ import annotations

import itertools

import pytest
import torch
from botorch.acquisition import UpperConfidenceBound
from botorch.acquisition.input_constructors import get_acqf_input_constructor
from botorch.acquisition.objective import ScalarizedPosteriorTransform
from botorch.models import MultiTaskGP
from botorch.posteriors import GPyTorchPosterior
from botorch.utils.testing import MockModel, MockPosterior
from gpytorch.distributions import MultivariateNormal

from codesign.bo import ContinuousTaskUCB, TaskUCB, count_based_lambdas

BATCH_SHAPES = [torch.Size([]), torch.Size([2]), torch.Size([2, 3])]
DTYPES = [torch.float, torch.double]


def _out(batch: torch.Size) -> torch.Size:
    # t_batch_mode_transform gives an unbatched ``q x d`` input a batch of one.
    return batch if len(batch) else torch.Size([1])


def _mock(batch: torch.Size, dtype: torch.dtype, seed: int = 0):
    """A mocked ``b x q=1 x m=1`` posterior, as a model returns for ``b x 1 x d``."""
    g = torch.Generator().manual_seed(seed)
    mean = torch.rand(*_out(batch), 1, 1, generator=g, dtype=dtype)
    var = torch.rand(*_out(batch), 1, 1, generator=g, dtype=dtype) + 0.1
    return MockModel(MockPosterior(mean=mean, variance=var)), mean, var


def _pairs(batch: torch.Size, tasks: torch.Tensor, dtype: torch.dtype) -> torch.Tensor:
    """``batch x 1 x 3`` inputs: two design columns, then the task index."""
    X = torch.rand(*batch, 1, 3, dtype=dtype)
    X[..., 0, 2] = tasks.to(dtype)
    return X


@pytest.mark.parametrize(
    ("batch", "dtype"), list(itertools.product(BATCH_SHAPES, DTYPES))
)
def test_task_ucb_matches_hand_computed_values(batch, dtype) -> None:
    lambdas = [0.5, 2.0, 3.0]
    model, mean, var = _mock(batch, dtype)
    tasks = torch.randint(0, 3, batch) if batch else torch.tensor(1)
    acqf = TaskUCB(model, lambdas=lambdas)
    X = _pairs(batch, tasks, dtype)
    value = acqf(X)
    lam = torch.tensor(lambdas, dtype=dtype)[tasks]
    expected = mean.view(_out(batch)) + lam * var.view(_out(batch)).sqrt()
    assert value.shape == _out(batch)
    assert value.dtype == dtype
    torch.testing.assert_close(value, expected)


def test_task_ucb_picks_lambda_of_each_row() -> None:
    # Same posterior for every row, so the rows differ only through their λ.
    batch = torch.Size([4])
    mean = torch.full((4, 1, 1), 0.3, dtype=torch.double)
    var = torch.full((4, 1, 1), 0.25, dtype=torch.double)
    model = MockModel(MockPosterior(mean=mean, variance=var))
    acqf = TaskUCB(model, lambdas=[0.0, 1.0, 4.0])
    X = _pairs(batch, torch.tensor([2, 0, 1, 2]), torch.double)
    expected = torch.tensor([0.3 + 4 * 0.5, 0.3, 0.3 + 0.5, 0.3 + 4 * 0.5]).double()
    torch.testing.assert_close(acqf(X), expected)


@pytest.mark.parametrize(
    ("batch", "dtype"), list(itertools.product(BATCH_SHAPES, DTYPES))
)
def test_equal_lambdas_reduce_to_upper_confidence_bound(batch, dtype) -> None:
    model, _, _ = _mock(batch, dtype, seed=3)
    lam = 1.7
    tasks = torch.randint(0, 2, batch) if batch else torch.tensor(0)
    X = _pairs(batch, tasks, dtype)
    ours = TaskUCB(model, lambdas=[lam, lam])(X)
    ucb = UpperConfidenceBound(model, beta=lam**2)(X)
    torch.testing.assert_close(ours, ucb)


def test_posterior_transform_and_minimisation_are_honoured() -> None:
    # ScalarizedPosteriorTransform needs a distribution: a diagonal Gaussian posterior.
    mean = torch.tensor([[0.2], [0.5], [0.9]], dtype=torch.double)  # b x q
    var = torch.tensor([0.04, 0.09, 0.16], dtype=torch.double)
    mvn = MultivariateNormal(mean, torch.diag_embed(var.view(3, 1)))
    model = MockModel(GPyTorchPosterior(mvn))
    X = _pairs(torch.Size([3]), torch.tensor([0, 1, 0]), torch.double)
    flip = ScalarizedPosteriorTransform(
        weights=torch.tensor([-1.0], dtype=torch.double)
    )
    lam = torch.tensor([1.0, 2.0, 1.0], dtype=torch.double)
    expected = -mean.view(3) + lam * var.sqrt()
    value = TaskUCB(model, lambdas=[1.0, 2.0], posterior_transform=flip)(X)
    torch.testing.assert_close(value, expected)
    torch.testing.assert_close(TaskUCB(model, [1.0, 2.0], maximize=False)(X), expected)
    maximised = TaskUCB(model, lambdas=[1.0, 2.0])(X)
    torch.testing.assert_close(maximised, mean.view(3) + lam * var.sqrt())


def test_gradient_is_finite_and_nonzero_on_a_real_gp() -> None:
    torch.manual_seed(0)
    train_X = torch.rand(12, 3, dtype=torch.double)
    train_X[:, -1] = torch.tensor([0.0, 1.0] * 6, dtype=torch.double)
    train_Y = torch.sin(6 * train_X[:, :1]) + 0.5 * train_X[:, -1:]
    model = MultiTaskGP(train_X, train_Y, task_feature=-1, rank=1)
    acqf = TaskUCB(model, lambdas=[1.0, 2.0])
    X = torch.tensor([[[0.37, 0.61, 1.0]]], dtype=torch.double, requires_grad=True)
    acqf(X).sum().backward()
    grad = X.grad[..., :2]
    assert torch.all(torch.isfinite(grad))
    assert grad.abs().max() > 1e-6


def test_bad_arguments_raise_with_a_clear_message() -> None:
    model, _, _ = _mock(torch.Size([2]), torch.double)
    acqf = TaskUCB(model, lambdas=[1.0, 2.0])
    with pytest.raises(ValueError, match="integer task indices"):
        acqf(_pairs(torch.Size([2]), torch.tensor([0.5, 1.0]), torch.double))
    with pytest.raises(ValueError, match=r"outside the task set 0\.\.1"):
        acqf(_pairs(torch.Size([2]), torch.tensor([0, 2]), torch.double))
    with pytest.raises(ValueError, match="outside the task set"):
        acqf(_pairs(torch.Size([2]), torch.tensor([-1, 0]), torch.double))
    with pytest.raises(ValueError, match=">= 0"):
        TaskUCB(model, lambdas=[1.0, -0.1])
    with pytest.raises(ValueError, match="one weight per task"):
        TaskUCB(model, lambdas=[[1.0, 2.0]])
    with pytest.raises(ValueError, match="one weight per task"):
        TaskUCB(model, lambdas=[])
    with pytest.raises(AssertionError, match="q=1"):
        acqf(torch.rand(2, 2, 3, dtype=torch.double))  # q = 2


@pytest.mark.parametrize(
    ("batch", "dtype"), list(itertools.product(BATCH_SHAPES, DTYPES))
)
def test_continuous_task_ucb_interpolates_lambda(batch, dtype) -> None:
    model, mean, var = _mock(batch, dtype, seed=5)
    t = torch.rand(batch, dtype=dtype)
    X = _pairs(batch, t, dtype)
    acqf = ContinuousTaskUCB(model, lambda_ends=(1.0, 3.0))
    expected = mean.view(_out(batch)) + (1.0 + 2.0 * t) * var.view(_out(batch)).sqrt()
    torch.testing.assert_close(acqf(X), expected)
    # A callable λ(t) is used as given.
    acqf2 = ContinuousTaskUCB(model, lambda_fn=lambda x: 2.0 * x**2)
    expected2 = mean.view(_out(batch)) + 2.0 * t**2 * var.view(_out(batch)).sqrt()
    torch.testing.assert_close(acqf2(X), expected2)


def test_continuous_task_ucb_bad_arguments() -> None:
    model, _, _ = _mock(torch.Size([2]), torch.double)
    with pytest.raises(ValueError, match=">= 0"):
        ContinuousTaskUCB(model, lambda_ends=(1.0, -1.0))
    with pytest.raises(ValueError, match="two weights"):
        ContinuousTaskUCB(model, lambda_ends=(1.0, 2.0, 3.0))
    acqf = ContinuousTaskUCB(model, lambda_ends=(1.0, 2.0), task_bounds=(0.0, 1.0))
    with pytest.raises(ValueError, match="outside task_bounds"):
        acqf(_pairs(torch.Size([2]), torch.tensor([0.5, 1.5]), torch.double))
    neg = ContinuousTaskUCB(model, lambda_fn=lambda x: x - 1.0)
    with pytest.raises(ValueError, match="negative"):
        neg(_pairs(torch.Size([2]), torch.tensor([0.2, 0.3]), torch.double))


def test_count_rule_is_bounded_for_few_observations() -> None:
    lam = count_based_lambdas([0, 1, 30], lambda0=2.0, max_ratio=3.0)
    assert lam.shape == (3,)
    assert lam[0] > lam[1] > lam[2]
    assert lam.max() <= 6.0 + 1e-12 and lam.min() >= 2.0 / 3.0 - 1e-12
    # Equal counts give the base weight exactly.
    assert count_based_lambdas([4, 4], 1.5).tolist() == [1.5, 1.5]
    with pytest.raises(ValueError, match="non-negative"):
        count_based_lambdas([-1, 2], 1.0)


def test_input_constructors_are_registered_for_ax() -> None:
    model, _, _ = _mock(torch.Size([2]), torch.double)
    flip = ScalarizedPosteriorTransform(
        weights=torch.tensor([-1.0], dtype=torch.double)
    )
    kwargs = get_acqf_input_constructor(TaskUCB)(
        model=model, lambdas=[1.0, 2.0], posterior_transform=flip
    )
    acqf = TaskUCB(**kwargs)
    assert acqf.posterior_transform is flip
    kwargs = get_acqf_input_constructor(ContinuousTaskUCB)(
        model=model, lambda_ends=(0.5, 1.0)
    )
    assert ContinuousTaskUCB(**kwargs).lambda_ends.tolist() == [0.5, 1.0]
