"""Shared test configuration: keep Jupyter/Ray/IPython out of the home folder."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

_TMP = tempfile.mkdtemp(prefix="codesign-tests-")
# Removed when the test process exits: repeated runs leave nothing in the temp folder.
atexit.register(shutil.rmtree, _TMP, ignore_errors=True)
for _var in ("IPYTHONDIR", "JUPYTER_RUNTIME_DIR", "JUPYTER_DATA_DIR", "MPLCONFIGDIR"):
    os.environ.setdefault(_var, os.path.join(_TMP, _var.lower()))
os.environ.setdefault("RAY_AUTH_MODE", "disabled")
os.environ.setdefault("MPLBACKEND", "Agg")
# As `import codesign` sets it (see there), but before any test module imports torch:
# the two pytest workers share two cores, where spinning OpenMP threads cost 2x.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

# The order in which `make test`'s two xdist workers (-n 2 --dist loadfile
# --no-loadscope-reorder) take the test files: these first, then the rest as collected.
# A worker runs one file and holds the next one queued, so the third file waits behind
# the first. The notebooks (~320 s of a 540 s run on 2026-12-23) therefore go first,
# MTBO's regret test file (~220 s) second, a file of milliseconds third (queued behind
# the notebooks), and the runner's (~230 s) fourth, after the optimisers on the other
# worker. The order within a file is kept (the notebooks share a smoke root in order).
FIRST_FILES = (
    "tests/test_notebooks.py",
    "tests/bo/test_optimizers.py",
    "tests/test_spaces.py",
    "tests/experiments/test_runner.py",
)


def pytest_collection_modifyitems(items: list) -> None:
    rank = {path: i for i, path in enumerate(FIRST_FILES)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("::")[0], len(rank)))
