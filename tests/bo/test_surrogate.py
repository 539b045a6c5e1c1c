"""The GP surrogates' fit (``codesign.bo.surrogate``)."""

from __future__ import annotations

import subprocess
import sys

# In a fresh interpreter: torch warns once per process, so the test suite's own
# process (where another test may have fitted a model already) cannot show it.
_FIT_AND_PREDICT = """
import warnings
import torch
warnings.simplefilter("always")
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    from codesign.bo.surrogate import fit_model
    torch.manual_seed(0)
    X = torch.rand(12, 3, dtype=torch.float64)
    X[:, -1] = torch.arange(12) % 3
    fit = fit_model(X, torch.rand(12, 1, dtype=torch.float64), 3, 1, maxiter=20)
    test = torch.rand(4, 3, dtype=torch.float64)
    test[:, -1] = 1.0
    fit.model.posterior(test).mean
print(sum("Sparse invariant checks" in str(w.message) for w in caught))
"""


def test_multitask_fit_does_not_warn_about_sparse_invariants() -> None:
    """linear_operator's sparse interpolation makes torch warn once per process; the
    fit silences it, so an MTBO run's log shows nothing the user could act on."""
    out = subprocess.run(
        [sys.executable, "-c", _FIT_AND_PREDICT],
        capture_output=True,
        text=True,
        check=True,
    )
    assert out.stdout.strip() == "0", out.stdout + out.stderr


def _one_pair_on_task_1() -> tuple:
    """Ten pairs of task 0 and the one pair of task 1 an initial design gives it."""
    import torch

    gen = torch.Generator().manual_seed(0)
    x = torch.rand(11, 2, generator=gen, dtype=torch.float64)
    y = torch.sin(3 * x[:, :1]) + 0.5 * x[:, 1:]
    task = torch.zeros(11, 1, dtype=torch.float64)
    task[-1] = 1.0
    y[-1] -= 0.3  # task 1 scores lower
    test = torch.rand(50, 3, generator=gen, dtype=torch.float64)
    test[:, -1] = 1.0
    return torch.cat([x, task], -1), y, test


def test_a_task_seen_once_keeps_its_uncertainty() -> None:
    """The default surrogate leaves task 1, seen once, far more uncertain than task
    0 (fitted correlation about 0.7); BoTorch's MultiTaskGP default collapses it to
    σ = 0 (its mean sits at the one score and its variance is fitted to 0), which
    is why one task got 49 of the 50 pairs in 7 of 10 committed MTBO runs."""

    from codesign.bo.surrogate import fit_model

    X, Y, test = _one_pair_on_task_1()
    on_task_0 = test.clone()
    on_task_0[:, -1] = 0.0
    spread = float(Y.std())
    for task_model in ("correlation", "botorch"):
        model = fit_model(X, Y, 2, 1, maxiter=200, task_model=task_model).model
        sigma_1 = model.posterior(test).variance.sqrt().median()
        sigma_0 = model.posterior(on_task_0).variance.sqrt().median()
        if task_model == "correlation":
            assert sigma_1 > 0.3 * spread and sigma_1 > 3 * sigma_0
        else:
            assert sigma_1 < 0.01 * spread


def test_unknown_task_model_is_refused() -> None:
    import pytest

    from codesign.bo import MTBOConfig
    from codesign.bo.surrogate import build_model

    X, Y, _ = _one_pair_on_task_1()
    with pytest.raises(ValueError, match="task_model must be one of"):
        build_model(X, Y, 2, 1, task_model="icm")
    with pytest.raises(ValueError, match="task_model must be one of"):
        MTBOConfig(task_model="icm")  # type: ignore[arg-type]
