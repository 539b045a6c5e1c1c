"""Which numerical kernels move a GP-based optimiser run (exploratory, not
pre-registered).

Catch's Table I units at seed 0, with the committed fig5 policies, rerun on this
machine under settings of the libraries that pick kernels by CPU: torch's SIMD level
(``ATEN_CPU_CAPABILITY``), MKL's code path and its conditional numerical
reproducibility (``MKL_CBWR``, ``MKL_ENABLE_INSTRUCTIONS``), the BLAS threads, and
the OpenBLAS core type of numpy and scipy (``OPENBLAS_CORETYPE``, and the cache size
``OPENBLAS_L2_SIZE`` it blocks by), each set or unset. Each setting's
histories are compared with the committed ones, with those of the rerun on the
previous VM (``results/rerun_vm``, torch AVX2), and with one another: the length of
the identical start of two histories, and each run's Q_e5.

    .venv/bin/python scripts/probe_kernels.py [--root /tmp/codesign_kernel_probe]

runs what is missing (two settings at a time, each unit inline; about 30 s a unit on
the 2-core VM) and writes ``results/rerun_vm/kernel_probe.json``. Kill and rerun at
any time: the runner skips complete units.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from compare_rerun import identical_start  # scripts/, beside this one

from codesign._io import platform_info
from codesign.bo import OptimizationResult

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "results"
GP_ROWS = ("mtbo_wlt1_b0", "mtbo_wlt1_b1", "mtbo_w1_b1", "bo_wlt1_b1", "bo_w1_b1")
TWO_ROWS = ("mtbo_wlt1_b1", "bo_w1_b1")

#: name -> (environment variables, None to unset one; rows). "default" is the
#: machine as it comes; the project's VMs set OPENBLAS_CORETYPE=Haswell and
#: OPENBLAS_L2_SIZE=512 in their environment.
SETTINGS: dict[str, tuple[dict[str, str | None], tuple[str, ...]]] = {
    "default": ({}, GP_ROWS),
    "openblas_detected": (
        {"OPENBLAS_CORETYPE": None, "OPENBLAS_L2_SIZE": None},
        GP_ROWS,
    ),
    "openblas_l2_detected": ({"OPENBLAS_L2_SIZE": None}, TWO_ROWS),
    "torch_avx2": ({"ATEN_CPU_CAPABILITY": "avx2"}, GP_ROWS),
    "torch_avx2_mkl_cnr_avx2": (
        {"ATEN_CPU_CAPABILITY": "avx2", "MKL_CBWR": "AVX2"},
        GP_ROWS,
    ),
    "blas_one_thread": ({"MKL_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}, TWO_ROWS),
    **{
        f"mkl_cnr_{v.lower().replace(',', '_')}": ({"MKL_CBWR": v}, TWO_ROWS)
        for v in (
            "COMPATIBLE",
            "SSE4_2",
            "AVX",
            "AVX512",
            "AUTO",
            "COMPATIBLE,STRICT",
            "AVX2,STRICT",
        )
    },
    **{
        f"mkl_isa_{v.lower()}": ({"MKL_ENABLE_INSTRUCTIONS": v}, TWO_ROWS)
        for v in ("AVX512", "AVX2", "SSE4_2", "AVX512_E1")
    },
    **{
        f"openblas_{v.lower()}": ({"OPENBLAS_CORETYPE": v}, TWO_ROWS)
        for v in ("SkylakeX", "Cooperlake", "Zen", "Sandybridge", "Prescott")
    },
    "openblas_skylakex_mkl_cnr_avx512": (
        {"OPENBLAS_CORETYPE": "SkylakeX", "MKL_CBWR": "AVX512"},
        TWO_ROWS,
    ),
}


def _unit(row: str) -> str:
    return f"table1/Catch/{row}/seed0.json"


def run_setting(root: Path, name: str) -> str:
    env_vars, rows = SETTINGS[name]
    tree = root / name
    if all((tree / _unit(r)).exists() for r in rows):
        return f"{name}: complete"
    for variant in ("rob1-pert1", "rob0-pert1"):
        src = RESULTS / "fig5/Catch" / variant / "seed0"
        dst = tree / "fig5/Catch" / variant / "seed0"
        dst.mkdir(parents=True, exist_ok=True)
        for f in ("policy.pt", "unit.json", "progress.csv"):
            shutil.copy2(src / f, dst / f)
    cmd = [str(REPO / ".venv/bin/codesign"), "experiment", "table1", "--preset"]
    cmd += ["paper", "--env", "Catch", "--seeds", "0", "--rows", *rows]
    cmd += ["--root", str(tree), "--backend", "inline", "--quiet"]
    env = {**os.environ, **{k: v for k, v in env_vars.items() if v is not None}}
    for k in (k for k, v in env_vars.items() if v is None):
        env.pop(k, None)
    with open(tree / "run.log", "w") as log:
        proc = subprocess.run(cmd, env=env, stdout=log, stderr=log, check=False)
    return f"{name}: exit {proc.returncode}"


def compare(root: Path) -> dict:
    trees = {"committed": RESULTS, "previous_vm": RESULTS / "rerun_vm"}
    trees.update({name: root / name for name in SETTINGS})
    rows_out = {}
    for row in GP_ROWS:
        runs = {}
        for name, tree in trees.items():
            path = tree / _unit(row)
            if path.exists():
                runs[name] = OptimizationResult.load(path)
        hist = {n: r.comparable() for n, r in runs.items()}
        rows_out[row] = {
            name: {
                "q_e5": float(r.test_successes[-5:].mean()),
                "identical_iterations": {
                    m: identical_start(hist[name], hist[m]) for m in runs if m != name
                },
            }
            for name, r in runs.items()
        }
    # Which settings give one history: classes of identical full histories.
    classes: dict[str, list[list[str]]] = {}
    for row, runs in rows_out.items():
        groups: list[list[str]] = []
        for name, info in runs.items():
            for g in groups:
                if info["identical_iterations"].get(g[0]) == 50:
                    g.append(name)
                    break
            else:
                groups.append([name])
        classes[row] = groups
    return {
        "settings": {n: {"env": e, "rows": list(r)} for n, (e, r) in SETTINGS.items()},
        "platform": platform_info(),
        "classes": classes,
        "rows": rows_out,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", default="/tmp/codesign_kernel_probe")
    parser.add_argument("--compare-only", action="store_true")
    args = parser.parse_args()
    root = Path(args.root)
    if not args.compare_only:
        with ThreadPoolExecutor(2) as pool:
            for line in pool.map(lambda n: run_setting(root, n), SETTINGS):
                print(line, flush=True)
    out = compare(root)
    dest = RESULTS / "rerun_vm" / "kernel_probe.json"
    dest.write_text(json.dumps(out, indent=1) + "\n")
    for row, groups in out["classes"].items():
        print(row)
        for g in groups:
            q = out["rows"][row][g[0]]["q_e5"]
            print(f"  Q_e5 {q:.3f}: {', '.join(g)}")
    print(f"wrote {dest}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
