"""Shared fixtures for the design-optimiser tests: small budgets, capped fits."""

from __future__ import annotations

import pytest
import torch

from codesign.bo import MTBOConfig, SyntheticMultiTaskProblem

#: An MTBO config that keeps every test run in seconds on a 2-core machine.
_FAST_MTBO = MTBOConfig(
    num_restarts=2,
    raw_samples=64,
    acq_maxiter=50,
    score_num_restarts=2,
    score_raw_samples=64,
    score_maxiter=50,
    fit_maxiter=60,
    warm_fit_maxiter=15,
    cold_fit_below=12,
)


@pytest.fixture(autouse=True)
def _one_torch_thread():
    # Small GPs are ~100x slower with 2 threads on a busy 2-core machine.
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture
def finite2() -> SyntheticMultiTaskProblem:
    return SyntheticMultiTaskProblem.finite(n_tasks=2, dim=2, noise_std=0.01)


@pytest.fixture
def finite5() -> SyntheticMultiTaskProblem:
    return SyntheticMultiTaskProblem.finite(n_tasks=5, dim=2, noise_std=0.01)


@pytest.fixture
def continuous() -> SyntheticMultiTaskProblem:
    return SyntheticMultiTaskProblem.continuous(dim=2, noise_std=0.01)


@pytest.fixture
def fast_mtbo() -> MTBOConfig:
    return _FAST_MTBO
