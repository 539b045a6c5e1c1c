"""Every notebook executes in smoke mode (``SMOKE_TEST=1``), into a temporary copy.

The notebooks are run with ``nbclient`` on the venv's ``python3`` kernel, one after the
other on one shared temporary results root (``CODESIGN_SMOKE_ROOT``): the runner skips
units that are complete, so Fig. 6, Table I and Fig. 7 reuse the smoke policies the
Fig. 5 notebook trained, as a reader running them in order would. IPython and Jupyter
are pointed at temporary folders (stack-notes §7). The committed notebooks are never
written to.
"""

from __future__ import annotations

import ast
import json
import time
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

import codesign.experiments

NOTEBOOK_DIR = Path(__file__).resolve().parents[1] / "notebooks"
# In the order a reader runs them (the experiment notebooks share one smoke root).
NOTEBOOKS = (
    "tour",
    "fig5",
    "fig6",
    "table1",
    "claims",
    "fig7",
    "landscape",
    "cross_landscapes",
)
FIRST_CELL = 'SMOKE_TEST = os.environ.get("SMOKE_TEST", "0") == "1"'
PUBLIC = {"codesign", "codesign.experiments", "codesign.policy", "codesign.bo"}
CELL_TIMEOUT_S = 600
MAX_NOTEBOOK_BYTES = 2_000_000  # committed outputs stay small (PNG figures only)


def _kernel_env(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    for var in (
        "IPYTHONDIR",
        "JUPYTER_RUNTIME_DIR",
        "JUPYTER_DATA_DIR",
        "MPLCONFIGDIR",
    ):
        monkeypatch.setenv(var, str(tmp_path / var.lower()))
    # The notebooks' own temporary folders (figures, the tour's training run) go under
    # pytest's tmp_path, which pytest prunes, instead of piling up in the system's.
    tmp = tmp_path / "tmp"
    tmp.mkdir(exist_ok=True)
    monkeypatch.setenv("TMPDIR", str(tmp))
    # The kernel's inline backend shows the figures; the suite's Agg default would not.
    monkeypatch.delenv("MPLBACKEND", raising=False)
    monkeypatch.setenv("TQDM_DISABLE", "1")


def _execute(name: str, work: Path) -> tuple[nbformat.NotebookNode, float]:
    """Run a copy of the notebook in ``work``; fail on any error output."""
    work.mkdir(parents=True, exist_ok=True)
    nb = nbformat.read(NOTEBOOK_DIR / f"{name}.ipynb", as_version=4)
    client = NotebookClient(
        nb,
        timeout=CELL_TIMEOUT_S,
        kernel_name="python3",
        resources={"metadata": {"path": str(work)}},
    )
    t0 = time.perf_counter()
    client.execute()
    wall = time.perf_counter() - t0
    nbformat.write(nb, work / f"{name}.ipynb")  # the executed temporary copy
    outputs = [
        o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
    ]
    errors = [o for o in outputs if o.get("output_type") == "error"]
    assert not errors, json.dumps(errors)[:2000]
    assert all(c.get("execution_count") for c in nb.cells if c.cell_type == "code")
    assert any("image/png" in o.get("data", {}) for o in outputs), f"{name}: no figure"
    return nb, wall


def _code(nb: nbformat.NotebookNode) -> list[str]:
    return [c.source for c in nb.cells if c.cell_type == "code"]


def test_every_notebook_is_listed() -> None:
    found = {p.stem for p in NOTEBOOK_DIR.glob("*.ipynb")}
    assert found == set(NOTEBOOKS)


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_shape(name: str) -> None:
    """The SMOKE_TEST switch first, one budget cell, public API imports only."""
    path = NOTEBOOK_DIR / f"{name}.ipynb"
    nb = nbformat.read(path, as_version=4)
    code = _code(nb)
    assert FIRST_CELL in code[0] and "import os" in code[0]
    assert sum("# Every budget of this notebook" in c for c in code) == 1
    for src in code:
        for node in ast.walk(ast.parse(src)):
            mods = []
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                mods = [node.module]
            for m in mods:
                if m.split(".")[0] == "codesign":
                    assert m in PUBLIC, f"{name}: imports {m}, not public API"
    assert path.stat().st_size < MAX_NOTEBOOK_BYTES
    # nbformat 4.5 cells carry an id; one without draws nbformat's MissingIDFieldWarning
    # (a hard error in later versions), so a cell added by hand must be given one.
    cells = json.loads(path.read_text())["cells"]
    ids = [c.get("id") for c in cells]
    assert None not in ids and len(set(ids)) == len(ids), f"{name}: cell ids"


@pytest.fixture(scope="module")
def smoke_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("smoke-results")


@pytest.mark.slow
@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs_in_smoke_mode(
    name: str,
    smoke_root: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    if name != "tour" and not hasattr(codesign.experiments, "run_experiment"):
        pytest.skip("codesign.experiments.run_experiment is not there yet")
    monkeypatch.setenv("SMOKE_TEST", "1")
    monkeypatch.setenv("CODESIGN_SMOKE_ROOT", str(smoke_root))
    _kernel_env(monkeypatch, tmp_path)
    _, wall = _execute(name, tmp_path / "run")
    print(f"{name}: {wall:.1f} s")


@pytest.mark.slow
# Table I and Fig. 7 only: the Fig. 5/6 cells call the same analysis and figure
# functions, tested on this tree in tests/experiments (each kernel costs ~10 s).
@pytest.mark.parametrize("name", ["table1", "claims", "fig7"])
def test_notebook_full_mode_reads_a_tree_without_running(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Full mode shows what a (here hand-made, VPush-only) tree holds, and says what
    is missing; it computes nothing (the tree is unchanged)."""
    monkeypatch.syspath_prepend(str(Path(__file__).parent / "experiments"))
    from results_tree import make_tree

    root = make_tree(tmp_path / "results")
    before = sorted(p.relative_to(root) for p in root.rglob("*"))
    monkeypatch.setenv("SMOKE_TEST", "0")
    monkeypatch.setenv("CODESIGN_RESULTS", str(root))
    _kernel_env(monkeypatch, tmp_path)
    nb, _ = _execute(name, tmp_path / "run")
    assert sorted(p.relative_to(root) for p in root.rglob("*")) == before
    text = json.dumps([c.get("outputs", []) for c in nb.cells])
    if name == "claims":  # its sections say what the tree lacks
        assert "factorial cells retested with all 5 seeds" in text
    else:
        assert "cells complete with all 5 seeds" in text
