"""Process-wide settings made by ``import codesign``, and the API reference page."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest


def _policy_after_import(env: dict[str, str]) -> str:
    code = "import os, codesign, torch; print(os.environ.get('OMP_WAIT_POLICY'))"
    out = subprocess.run(
        [sys.executable, "-c", code],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return out.stdout.strip()


def test_import_makes_idle_openmp_threads_sleep_unless_told_otherwise() -> None:
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    assert _policy_after_import(env) == "PASSIVE"
    assert _policy_after_import({**env, "OMP_WAIT_POLICY": "ACTIVE"}) == "ACTIVE"


def test_the_api_reference_is_current() -> None:
    # docs/api.md is generated from the public names and their docstrings; a change
    # to either without regenerating it fails here.
    root = Path(__file__).resolve().parents[1]
    out = subprocess.run(
        [sys.executable, str(root / "scripts" / "api_reference.py"), "--check"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]


def test_platform_info_names_the_machine_and_torch_kernels() -> None:
    import torch

    from codesign._io import KERNEL_ENV, platform_info

    info = platform_info()
    assert info["cpu_count"] == os.cpu_count() and info["system"]
    assert info["torch_cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    if Path("/proc/cpuinfo").is_file():  # Linux: the numbers a vague name lacks
        assert info["cpu_id"].startswith("family ") and " stepping " in info["cpu_id"]
    # numpy's BLAS, with the kernels it chose for this CPU.
    assert any(b.startswith(("openblas ", "mkl ")) for b in info["blas"])
    # A setting that steers the kernels is recorded with it, and only one that is set.
    with pytest.MonkeyPatch.context() as mp:
        for name in KERNEL_ENV:
            mp.delenv(name, raising=False)
        assert "kernel_env" not in platform_info()
        mp.setenv("OPENBLAS_CORETYPE", "Haswell")
        assert platform_info()["kernel_env"] == {"OPENBLAS_CORETYPE": "Haswell"}


def test_kernel_mismatch_names_the_fields_that_decide_the_kernels() -> None:
    import numpy  # noqa: F401  (its BLAS is loaded)

    from codesign._io import kernel_mismatch, platform_info

    here = platform_info()
    assert kernel_mismatch(here) == [] and kernel_mismatch({}) == []
    lib = here["blas"][0].split(" (")[0]
    other = {**here, "blas": [f"{lib} (OtherCore)"], "torch_cpu_capability": "X"}
    assert kernel_mismatch(other) == ["torch_cpu_capability", "blas"]
    # A library on one side only is not a difference: it may not be loaded yet.
    assert kernel_mismatch({**here, "blas": ["another 1.0 (Core)"]}) == []
    assert kernel_mismatch({**here, "kernel_env": {"MKL_CBWR": "AVX2"}}) == [
        "kernel_env"
    ]
    # OpenBLAS's core type shows in "blas": the variable alone is no difference.
    assert kernel_mismatch({**here, "kernel_env": {"OPENBLAS_CORETYPE": "Zen"}}) == []
    # A record made before "blas" and "kernel_env" were recorded: unknown, not other.
    old = {k: v for k, v in here.items() if k not in ("blas", "kernel_env")}
    assert kernel_mismatch(old) == []


def test_dir_lists_the_lazy_entry_point() -> None:
    import codesign

    assert "optimize_design" in dir(codesign)  # it is imported on first use
    assert set(codesign.__all__) <= set(dir(codesign))
