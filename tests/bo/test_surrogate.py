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
