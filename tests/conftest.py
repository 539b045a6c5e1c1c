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
