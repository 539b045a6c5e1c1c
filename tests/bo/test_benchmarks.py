"""Smoke runs of the two BO benchmark scripts with tiny budgets."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_proposal_time_benchmark_smoke() -> None:
    out = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks/bo_proposal_time.py"), "--smoke"],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    assert "proposal" in out.stdout and "   20 |" in out.stdout


def test_regret_benchmark_smoke_writes_a_png(tmp_path) -> None:
    out = subprocess.run(
        [
            sys.executable,
            str(ROOT / "benchmarks/bo_regret.py"),
            str(tmp_path),
            "--smoke",
        ],
        capture_output=True,
        text=True,
        check=True,
        timeout=300,
    )
    assert "mtbo" in out.stdout and "ga" in out.stdout
    png = tmp_path / "bo_regret.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "bo_regret.json").exists()
