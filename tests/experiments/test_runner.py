"""The experiment runner end to end: CLI, results tree, skip, recompute, kill, Ray.

One smoke results tree (VPush, seed 0, the smoke budgets) is built once per module by
the CLI in subprocesses (``table1`` through the default process pool, the others with
``--backend inline``): ``table1`` (which trains the two policies it needs first),
``fig7`` (all reused), ``fig5`` (the two other variants), ``fig6``, ``retest``,
GA's ``factorial`` and ``stress``, and a ``landscape`` of one policy. The other tests
rerun, delete, kill and compare against it.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import torch

from codesign.bo import OptimizationResult
from codesign.cli import main
from codesign.envs import env_class
from codesign.experiments import analysis, plan_experiment, run_experiment
from codesign.experiments.config import experiment_config
from codesign.experiments.units import (
    LANDSCAPE_SEED_OFFSET,
    LANDSCAPE_STREAM_STRIDE,
    RETEST_SEED_OFFSET,
    LandscapeUnit,
    RetestUnit,
    StressUnit,
    UnitConfigError,
    box_label,
    landscape_grid,
)
from codesign.policy import PolicyEvaluator
from codesign.policy.model_card import random_pair_success
from codesign.policy.trainer import LOG_FIELDS
from codesign.policy.universal import UniversalPolicy

SMOKE = ["--preset", "smoke", "--env", "VPush", "--seeds", "0"]
SEL: dict[str, Any] = {"envs": ["VPush"], "seeds": [0]}
VARIANTS = ("rob1-pert1", "rob0-pert1", "rob1-pert0", "rob0-pert0")
ROWS = (
    "mtbo_wlt1_b0",
    "mtbo_wlt1_b1",
    "mtbo_w1_b1",
    "bo_wlt1_b1",
    "bo_w1_b1",
    "ga_wlt1_b1",
    "ga_w1_b1",
)
#: The factorial's GA cells (the cheapest method): two Table I rows, two off-paper.
GA_FACTORIAL = ("ga_wlt1_b1", "ga_w1_b1", "ga_wlt1_b1_rob0", "ga_w1_b1_rob1")
WALL = {"wall_time", "fps", "wall_time_s"}


def cli(*args: str, env: dict[str, str] | None = None) -> dict[str, Any]:
    proc = subprocess.run(
        [sys.executable, "-m", "codesign.cli", "experiment", *args, "--quiet"],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-4000:]
    return json.loads(proc.stdout)  # stdout holds the report and nothing else


def copy_keys(src: Path, dst: Path, *keys: str) -> None:
    """Copy the results files ``keys`` of the tree ``src`` into the tree ``dst``."""
    for key in keys:
        (dst / key).parent.mkdir(parents=True, exist_ok=True)
        (dst / key).write_bytes((src / key).read_bytes())


def snapshot(root: Path) -> dict[str, int]:
    # The results files (the runner's unit locks under .locks/ are bookkeeping).
    return {
        str(p.relative_to(root)): p.stat().st_mtime_ns
        for p in root.rglob("*")
        if p.is_file() and p.relative_to(root).parts[0] != ".locks"
    }


def progress_rows(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return [
            {k: v for k, v in r.items() if k not in WALL} for r in csv.DictReader(fh)
        ]


def no_wall(d: dict[str, Any]) -> dict[str, Any]:
    # Without the wall times and the platform, which names the process's kernel
    # settings too (Ray sets OMP_NUM_THREADS in its workers).
    assert "platform" in d or "unit" not in d
    return {k: v for k, v in d.items() if k not in WALL | {"platform"}}


def same_training(a: Path, b: Path) -> None:
    assert progress_rows(a / "progress.csv") == progress_rows(b / "progress.csv")
    pa = torch.load(a / "policy.pt", weights_only=True)
    pb = torch.load(b / "policy.pt", weights_only=True)
    for k, v in pa["actor"].items():
        assert torch.equal(v, pb["actor"][k]), k


@pytest.fixture(scope="module")
def tree(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("results")
    t0 = time.perf_counter()
    # table1 through the default process pool; the others in the CLI's own process
    # (--backend inline: no worker to start; the inline test below checks it computes
    # what the pool does).
    reports = {"table1": cli("table1", *SMOKE, "--root", str(root))}
    here = (*SMOKE, "--root", str(root), "--backend", "inline")
    reports["fig7"] = cli("fig7", *here)
    reports["fig5"] = cli("fig5", *here)
    reports["fig6"] = cli("fig6", *here)
    reports["retest"] = cli("retest", *here)
    reports["factorial"] = cli("factorial", *here, "--rows", *GA_FACTORIAL)
    reports["stress"] = cli("stress", *here, "--rows", *GA_FACTORIAL)
    reports["landscape"] = cli("landscape", *here, "--variants", "rob1-pert1")
    return {"root": root, "reports": reports, "seconds": time.perf_counter() - t0}


def test_each_kind_runs_from_the_cli_and_writes_the_schema(tree: dict) -> None:
    root, reports = tree["root"], tree["reports"]
    # table1 trained the two policies its rows need, then ran the seven rows.
    t1 = reports["table1"]
    assert t1["backend"] == "local" and reports["fig5"]["backend"] == "inline"
    assert not t1["failed"] and not t1["blocked"] and not t1["skipped"]
    assert t1["ran"][:2] == [
        "fig5/VPush/rob1-pert1/seed0",
        "fig5/VPush/rob0-pert1/seed0",
    ]
    assert sorted(t1["ran"][2:]) == sorted(f"table1/VPush/{r}/seed0" for r in ROWS)
    # fig7 is exactly the MTBO (w < 1, beta = 1) unit and its policy, both reused.
    assert reports["fig7"]["ran"] == []
    assert reports["fig7"]["skipped"] == [
        "fig5/VPush/rob1-pert1/seed0",
        "table1/VPush/mtbo_wlt1_b1/seed0",
    ]
    # fig5 reused two policies and trained the other two variants.
    assert reports["fig5"]["ran"] == [
        "fig5/VPush/rob1-pert0/seed0",
        "fig5/VPush/rob0-pert0/seed0",
    ]
    assert len(reports["fig5"]["skipped"]) == 2
    assert len(reports["fig6"]["ran"]) == 8 and len(reports["fig6"]["skipped"]) == 4

    for variant in VARIANTS:
        d = root / "fig5/VPush" / variant / "seed0"
        with (d / "progress.csv").open() as fh:
            reader = csv.DictReader(fh)
            rows = list(reader)
        assert tuple(reader.fieldnames or ()) == LOG_FIELDS
        assert int(rows[-1]["frames"]) == 2048
        assert (d / "policy.pt").is_file() and (d / "checkpoint.pt").is_file()
        unit = json.loads((d / "unit.json").read_text())
        assert unit["complete"] is True and unit["unit"]["seed"] == 0
        assert unit["unit"]["ppo"]["w_rob"] == (0.0 if "rob0" in variant else None)
        sigma = unit["unit"]["ppo"]["disturbance_sigma"]
        assert sigma == (0.0 if "pert0" in variant else None)
        assert {"versions", "platform", "git", "wall_time_s"} <= set(unit)
        assert unit["versions"]["torch"].startswith("2.")
        assert unit["platform"]["cpu_count"] >= 1 and unit["platform"]["torch_blas"]
        for s in ("0.00", "0.50"):
            point = json.loads(
                (root / f"fig6/VPush/{variant}/seed0/sigma{s}.json").read_text()
            )
            assert point["sigma"] == float(s) and point["n"] == 3
            assert len(point["successes"]) == 3 and len(point["robustness"]) == 3
            assert point["success_rate"] == sum(point["successes"]) / 3
            assert point["unit"]["policy"] == f"fig5/VPush/{variant}/seed0/policy.pt"
            assert {"versions", "platform", "git"} <= set(point)
    for row in ROWS:
        base = root / "table1/VPush" / row
        result = OptimizationResult.load(base / "seed0.json")
        unit = json.loads((base / "seed0.unit.json").read_text())
        assert unit["complete"] is True and result.finished
        assert len(result.iterations) == 6
        assert result.method == row.split("_")[0]
        assert result.beta == (0.0 if row.endswith("b0") else 1.0)
        w = result.problem["w"]
        assert (w == 1.0) == ("_w1_" in row) and w > 0
        policy = "rob0-pert1" if "_w1_" in row else "rob1-pert1"
        assert result.problem["policy_source"] == f"fig5/VPush/{policy}/seed0/policy.pt"
        assert unit["unit"]["policy"] == result.problem["policy_source"]
        assert (base / "seed0.png").is_file()
        assert not (base / "seed0.partial").exists()
    assert unit["git"] == "unknown" or len(unit["git"]) == 40


def test_rerun_does_no_work(tree: dict) -> None:
    root = tree["root"]
    before = snapshot(root)
    kinds = ("fig5", "fig6", "table1", "fig7", "retest", "factorial", "stress")
    for kind in (*kinds, "landscape"):
        rows: dict[str, Any] = (
            {"rows": GA_FACTORIAL} if kind in ("factorial", "stress") else {}
        )
        if kind == "landscape":
            rows = {"variants": ["rob1-pert1"]}
        report = run_experiment(kind, "smoke", **SEL, **rows, root=root, progress=False)
        assert report.ran == [] and report.ok
        assert len(report.skipped) == len(report.units) > 0
    assert snapshot(root) == before


def test_deleting_a_unit_recomputes_only_that_unit(tree: dict) -> None:
    root = tree["root"]
    point = root / "fig6/VPush/rob0-pert1/seed0/sigma0.50.json"
    old = json.loads(point.read_text())
    point.unlink()
    before = snapshot(root)
    report = run_experiment("fig6", "smoke", **SEL, root=root, progress=False)
    assert report.ran == ["fig6/VPush/rob0-pert1/seed0/sigma0.50"]
    after = snapshot(root)
    changed = {k for k in after if before.get(k) != after[k]}
    assert changed == {str(point.relative_to(root))}
    assert no_wall(json.loads(point.read_text())) == no_wall(old)


def test_a_fig6_point_is_the_model_card_protocol(tree: dict) -> None:
    root = tree["root"]
    policy = UniversalPolicy.load(root / "fig5/VPush/rob1-pert1/seed0/policy.pt")
    point = json.loads(
        (root / "fig6/VPush/rob1-pert1/seed0/sigma0.50.json").read_text()
    )
    card = random_pair_success(policy, 3, seed=0, sigma=0.5)
    assert card.rate == point["success_rate"]
    assert card.robustness == pytest.approx(sum(point["robustness"]) / 3, abs=1e-12)


def test_factorial_runs_the_off_paper_cells_and_reuses_table1(tree: dict) -> None:
    root, report = tree["root"], tree["reports"]["factorial"]
    assert not report["failed"] and not report["blocked"]
    off = ("ga_wlt1_b1_rob0", "ga_w1_b1_rob1")
    assert sorted(report["ran"]) == sorted(
        f"{k}/VPush/{r}/seed0" for k in ("table1", "retest") for r in off
    )
    # The paper's two GA rows are Table I's units (and retests): reused, not rerun.
    assert {f"table1/VPush/{r}/seed0" for r in GA_FACTORIAL[:2]} <= set(
        report["skipped"]
    )
    for row, w_lt1, policy in (
        ("ga_wlt1_b1_rob0", True, "rob0-pert1"),
        ("ga_w1_b1_rob1", False, "rob1-pert1"),
    ):
        result = OptimizationResult.load(root / f"table1/VPush/{row}/seed0.json")
        assert result.method == "ga" and result.finished
        assert (result.problem["w"] < 1) == w_lt1
        assert result.problem["policy_source"] == f"fig5/VPush/{policy}/seed0/policy.pt"
        data = json.loads((root / f"retest/VPush/{row}/seed0.json").read_text())
        assert data["complete"] and data["unit"]["n"] == 4
    # Seeds pair the cells: the off-paper (w = 1, rob1-pert1) run shares the paper's
    # (w < 1, rob1-pert1) policy and seed, so GA's seeded first population is the
    # same; only the objective differs.
    a = OptimizationResult.load(root / "table1/VPush/ga_wlt1_b1/seed0.json")
    b = OptimizationResult.load(root / "table1/VPush/ga_w1_b1_rob1/seed0.json")
    assert a.iterations[0].designs == b.iterations[0].designs
    assert b.problem["w"] == 1.0 and a.problem["w"] < 1


def test_stress_tests_the_last_five_designs_at_each_sigma(
    tree: dict, tmp_path: Path
) -> None:
    root, report = tree["root"], tree["reports"]["stress"]
    assert not report["failed"] and not report["blocked"]
    sigmas = ("0.00", "0.90")  # the smoke preset's: 0 and the top of Fig. 6's sweep
    assert sorted(report["ran"]) == sorted(
        f"stress/VPush/{r}/seed0/sigma{s}" for r in GA_FACTORIAL for s in sigmas
    )
    assert not any(k.startswith("stress/") for k in report["skipped"])
    for row in GA_FACTORIAL:
        result = OptimizationResult.load(root / f"table1/VPush/{row}/seed0.json")
        for s in sigmas:
            data = json.loads(
                (root / f"stress/VPush/{row}/seed0/sigma{s}.json").read_text()
            )
            assert (
                data["complete"] and data["sigma"] == float(s) == data["unit"]["sigma"]
            )
            its = data["iterations"]  # the last five of the run's six
            assert [r["iteration"] for r in its] == [1, 2, 3, 4, 5]
            assert [r["design"] for r in its] == [
                list(r.best_design) for r in result.iterations[1:]
            ]
            assert data["q_e5"] == pytest.approx(
                sum(r["test_success"] for r in its) / 5
            )
            assert "q_s5" not in data
    # At the run's own sigma a stress unit is the retest's test of the last five.
    retest = json.loads((root / "retest/VPush/ga_w1_b1/seed0.json").read_text())
    copy = tmp_path / "copy"
    copy_keys(
        root,
        copy,
        "fig5/VPush/rob0-pert1/seed0/policy.pt",
        "table1/VPush/ga_w1_b1/seed0.json",
    )
    unit = StressUnit(
        env_id="codesign/VPush-v0",
        row="ga_w1_b1",
        seed=0,
        n=4,
        design_key="table1/VPush/ga_w1_b1/seed0",
        train_key="fig5/VPush/rob0-pert1/seed0",
        sigma=retest["sigma"],
    )
    assert unit.run(copy) is True and unit.state(copy) == "complete"
    own = json.loads(unit.path(copy).read_text())
    assert own["iterations"] == [
        {k: r[k] for k in own["iterations"][0]} for r in retest["iterations"][1:]
    ]
    assert own["q_e5"] == retest["q_e5"]
    # The analysis puts the retest's point beside the stress points.
    pts = analysis.stress_seeds(root, envs=["VPush"])
    ga = pts[pts["row"] == "ga_w1_b1"]
    assert list(ga["sigma"]) == [0.0, 0.5, 0.9]
    assert list(ga["source"]) == ["stress", "retest", "stress"]


def test_a_strong_row_optimises_and_tests_under_strong_disturbance(
    tree: dict, tmp_path: Path
) -> None:
    # GA's w = 1 row at the top of the sweep, beside the stress test of the paper row.
    root, copy = tree["root"], tmp_path / "copy"
    shutil.copytree(
        root / "fig5/VPush/rob0-pert1/seed0", copy / "fig5/VPush/rob0-pert1/seed0"
    )
    report = run_experiment(
        "retest", "smoke", root=copy, rows=["ga_w1_b1_strong"], **SEL
    )
    assert sorted(report.ran) == [
        f"{k}/VPush/ga_w1_b1_strong/seed0" for k in ("retest", "table1")
    ]
    result = OptimizationResult.load(copy / "table1/VPush/ga_w1_b1_strong/seed0.json")
    paper = OptimizationResult.load(root / "table1/VPush/ga_w1_b1/seed0.json")
    assert result.finished and result.problem["sigma"] == 0.9
    assert paper.problem["sigma"] == 0.5
    assert result.problem["policy_source"] == paper.problem["policy_source"]
    # The same seeded first population, scored under the other disturbance.
    assert result.iterations[0].designs == paper.iterations[0].designs
    # The protocol's test rollouts are at 0.9 too.
    policy = UniversalPolicy.load(copy / "fig5/VPush/rob0-pert1/seed0/policy.pt")
    ev = PolicyEvaluator(
        policy, "codesign/VPush-v0", n_rollouts=1, w=1.0, sigma=0.9, robustness=False
    )
    d = result.iterations[-1].best_design
    assert ev.test_success(d, n=result.problem["test_rollouts"])[0] == (
        result.iterations[-1].test_success
    )
    # Its retest is at the run's 0.9 on the retest's rollouts: the stress test's
    # protocol, so the two rows' Q_e5 at 0.9 compare directly.
    retest = json.loads((copy / "retest/VPush/ga_w1_b1_strong/seed0.json").read_text())
    assert retest["complete"] and retest["sigma"] == 0.9
    unit = StressUnit(
        env_id="codesign/VPush-v0",
        row="ga_w1_b1_strong",
        seed=0,
        n=4,
        design_key="table1/VPush/ga_w1_b1_strong/seed0",
        train_key="fig5/VPush/rob0-pert1/seed0",
        sigma=0.9,
    )
    assert unit.run(copy) is True
    assert json.loads(unit.path(copy).read_text())["q_e5"] == retest["q_e5"]
    # Table I's analysis leaves it out unless named.
    assert "ga_w1_b1_strong" not in set(analysis.table1(copy)["row"])
    named = analysis.table1(copy, rows=["ga_w1_b1_strong"])
    assert list(named["n_seeds"]) == [1]


def test_landscape_maps_the_policy_over_the_grid(tree: dict, tmp_path: Path) -> None:
    root, report = tree["root"], tree["reports"]["landscape"]
    assert report["ran"] == ["landscape/VPush/rob1-pert1/seed0"]
    assert report["skipped"] == ["fig5/VPush/rob1-pert1/seed0"]  # its policy
    path = root / "landscape/VPush/rob1-pert1/seed0.json"
    data = json.loads(path.read_text())
    space = env_class("codesign/VPush-v0").design_space
    (p,) = space.parameters
    assert data["complete"] is True and data["unit"]["grid"] == 3
    assert data["parameters"] == [
        {"name": p.name, "low": float(p.low), "high": float(p.high)}
    ]
    mid = (float(p.low) + float(p.high)) / 2
    got = [d["design"] for d in data["designs"]]
    assert [len(d) for d in got] == [1, 1, 1]
    assert [d[0] for d in got] == pytest.approx([float(p.low), mid, float(p.high)])
    assert landscape_grid(space, 3) == [d["design"] for d in data["designs"]]
    # Each design's rollouts are the evaluator's test rollouts on the landscape's
    # seed stream: the same seeds for every design, q_rob computed.
    policy = UniversalPolicy.load(root / "fig5/VPush/rob1-pert1/seed0/policy.pt")
    ev = PolicyEvaluator(policy, seed=LANDSCAPE_SEED_OFFSET)
    for d in data["designs"]:
        runs = ev.test_results(d["design"], n=2)
        assert d["successes"] == [r.success for r in runs]
        assert d["robustness"] == [r.robustness for r in runs]
        assert d["q_suc"] == sum(d["successes"]) / 2
    ev.close()
    frame = analysis.landscape(root)
    assert len(frame) == 3 and frame["on_boundary"].tolist() == [True, False, True]
    # Interrupted after one design (marked): a rerun keeps it and tests the rest.
    copy = tmp_path / "copy"
    copy_keys(root, copy, "fig5/VPush/rob1-pert1/seed0/policy.pt")
    unit = LandscapeUnit(
        env_id="codesign/VPush-v0",
        variant="rob1-pert1",
        seed=0,
        grid=3,
        n=2,
        train_key="fig5/VPush/rob1-pert1/seed0",
        train_frames=data["unit"]["policy_total_frames"],
    )
    assert unit.describe() == data["unit"]
    kept = dict(data["designs"][0], q_suc=0.125)
    partial = copy / "landscape/VPush/rob1-pert1/seed0.json"
    partial.parent.mkdir(parents=True)
    partial.write_text(json.dumps({**data, "complete": False, "designs": [kept]}))
    assert unit.state(copy) == "partial"
    assert unit.run(copy) is True and unit.state(copy) == "complete"
    resumed = json.loads(partial.read_text())
    assert resumed["designs"] == [kept, *data["designs"][1:]]
    assert unit.run(copy) is False  # complete: nothing to do
    # Another config's file is refused, not overwritten.
    other = LandscapeUnit(**{**unit.__dict__, "n": 3})
    with pytest.raises(ValueError, match="n"):
        other.state(copy)
    # At another sigma: its own file, the same seeded rollouts with the disturbance
    # scaled (the evaluator's at that sigma).
    strong = LandscapeUnit(**{**unit.__dict__, "sigma": 0.9})
    assert strong.run(copy) is True
    at = json.loads(strong.path(copy).read_text())
    assert strong.path(copy).parent.name == "rob1-pert1-sigma0.90"
    assert at["sigma"] == 0.9 and at["unit"]["sigma"] == 0.9
    ev9 = PolicyEvaluator(policy, seed=LANDSCAPE_SEED_OFFSET, sigma=0.9)
    for d in at["designs"]:
        runs = ev9.test_results(d["design"], n=2)
        assert d["successes"] == [r.success for r in runs]
    ev9.close()
    assert unit.state(copy) == "complete"  # the default's file is untouched
    # Another seed stream: its own file, independent rollouts (the evaluator's on
    # the stream's seed), still common to every design.
    other_stream = LandscapeUnit(**{**unit.__dict__, "stream": 1})
    assert other_stream.run(copy) is True
    assert other_stream.path(copy).parent.name == "rob1-pert1-stream1"
    st = json.loads(other_stream.path(copy).read_text())
    seed1 = LANDSCAPE_SEED_OFFSET + LANDSCAPE_STREAM_STRIDE
    assert st["unit"]["stream"] == 1 and st["unit"]["evaluator_seed"] == seed1
    assert "stream" not in data["unit"]
    ev1 = PolicyEvaluator(policy, seed=seed1)
    for d in st["designs"]:
        runs = ev1.test_results(d["design"], n=2)
        assert d["robustness"] == [r.robustness for r in runs]
    ev1.close()
    assert [d["robustness"] for d in st["designs"]] != [
        d["robustness"] for d in data["designs"]
    ]
    # A sub-box on stream 0: its own file; a design it shares with the whole box's
    # grid gets the same rollouts (seeded by the stream, not the grid).
    lo = float(p.low)
    half = LandscapeUnit(**{**unit.__dict__, "box": ((p.name, lo, mid),)})
    assert half.run(copy) is True
    assert half.path(copy).parent.name == f"rob1-pert1-box-{box_label(half.box)}"
    hb = json.loads(half.path(copy).read_text())
    assert hb["unit"]["box"] == [[p.name, lo, mid]] and hb["infeasible"] == 0
    got = [d["design"][0] for d in hb["designs"]]
    assert got == pytest.approx([lo, (lo + mid) / 2, mid])
    for i, j in ((0, 0), (2, 1)):
        assert hb["designs"][i]["successes"] == data["designs"][j]["successes"]
        assert hb["designs"][i]["robustness"] == data["designs"][j]["robustness"]
    assert unit.state(copy) == "complete"  # the whole box's file is untouched
    for bad in ({"grid": 1}, {"n": 0}, {"grid": True}, {"stream": -1}):
        with pytest.raises(ValueError):
            LandscapeUnit(**{**unit.__dict__, **bad})
    with pytest.raises(ValueError, match="points must be"):
        landscape_grid(space, 1)
    # A constrained box: the grid points that violate a constraint are left out (no
    # rollout can be made of them), e.g. Panda UPush's first corner, whose distal
    # segments cross.
    panda = env_class("codesign/PandaUPush-v0").design_space
    kept = landscape_grid(panda, 3)
    assert len(kept) == 63 and all(panda.contains(d) for d in kept)
    corner = [float(p.low) for p in panda.parameters]
    assert not panda.contains(corner) and corner not in kept
    assert data["infeasible"] == 0
    catch = env_class("codesign/Catch-v0").design_space  # 5 coordinates: 5**5 designs
    with pytest.raises(ValueError, match="3125 designs"):
        landscape_grid(catch, 5)


def test_retest_tests_the_first_and_last_five_designs(tree: dict) -> None:
    root, report = tree["root"], tree["reports"]["retest"]
    assert not report["failed"] and not report["blocked"]
    assert sorted(report["ran"]) == sorted(f"retest/VPush/{r}/seed0" for r in ROWS)
    assert len(report["skipped"]) == 2 + len(ROWS)  # two policies, seven runs
    data = json.loads((root / "retest/VPush/mtbo_wlt1_b1/seed0.json").read_text())
    result = OptimizationResult.load(root / "table1/VPush/mtbo_wlt1_b1/seed0.json")
    assert data["complete"] is True and data["unit"]["n"] == 4
    # 6 iterations: the first five (0-4) and the last five (1-5) cover all of them.
    its = data["iterations"]
    assert [r["iteration"] for r in its] == list(range(6))
    assert [r["design"] for r in its] == [
        list(r.best_design) for r in result.iterations
    ]
    assert [r["test_success_protocol"] for r in its] == list(result.test_successes)
    designs = {tuple(d["design"]): d for d in data["designs"]}
    assert set(designs) == {tuple(r["design"]) for r in its}  # each design once
    assert data["q_s5"] == pytest.approx(sum(r["test_success"] for r in its[:5]) / 5)
    assert data["q_e5"] == pytest.approx(sum(r["test_success"] for r in its[1:]) / 5)
    # A design's retest is the evaluator's test success on the retest seed stream.
    policy = UniversalPolicy.load(root / "fig5/VPush/rob1-pert1/seed0/policy.pt")
    ev = PolicyEvaluator(
        policy,
        sigma=result.problem["sigma"],
        seed=RETEST_SEED_OFFSET,
        robustness=False,
    )
    d0 = its[-1]["design"]
    assert ev.test_success(d0, n=4)[0] == designs[tuple(d0)]["test_success"]
    ev.close()


def _retest_copy(tree: dict, tmp_path: Path) -> tuple[RetestUnit, Path]:
    """The retest of VPush MTBO (w < 1) seed 0 in a copy of what it reads."""
    root = tmp_path / "copy"
    copy_keys(
        tree["root"],
        root,
        "fig5/VPush/rob1-pert1/seed0/policy.pt",
        "table1/VPush/mtbo_wlt1_b1/seed0.json",
        "retest/VPush/mtbo_wlt1_b1/seed0.json",
    )
    unit = RetestUnit(
        env_id="codesign/VPush-v0",
        row="mtbo_wlt1_b1",
        seed=0,
        n=4,
        design_key="table1/VPush/mtbo_wlt1_b1/seed0",
        train_key="fig5/VPush/rob1-pert1/seed0",
    )
    return unit, root


def test_retest_resumes_and_detects_a_recomputed_run(
    tree: dict, tmp_path: Path
) -> None:
    unit, root = _retest_copy(tree, tmp_path)
    path = root / "retest/VPush/mtbo_wlt1_b1/seed0.json"
    full = json.loads(path.read_text())
    assert unit.describe() == full["unit"] and unit.state(root) == "complete"
    # Interrupted after the first design (marked so it shows it is kept, not redone).
    kept = dict(full["designs"][0], test_success=0.125)
    partial = {**full, "complete": False, "designs": [kept]}
    del partial["iterations"], partial["q_s5"], partial["q_e5"]
    path.write_text(json.dumps(partial))
    assert unit.state(root) == "partial"
    assert unit.run(root) is True and unit.state(root) == "complete"
    resumed = json.loads(path.read_text())
    assert resumed["designs"][0]["test_success"] == 0.125
    assert resumed["designs"][1:] == full["designs"][1:]
    # The run recomputed with another last design: the retest is stale.
    run_path = root / "table1/VPush/mtbo_wlt1_b1/seed0.json"
    run = json.loads(run_path.read_text())
    run["iterations"][-1]["best_design"] = [1.0]
    run_path.write_text(json.dumps(run))
    assert unit.state(root) == "partial"


def test_a_retest_made_with_another_policy_than_its_runs_is_stale(
    tree: dict, tmp_path: Path
) -> None:
    """The tests record the policy's frames: a run recomputed on a longer-trained
    policy leaves its retest stale even where its designs are the same, and a
    retest refuses a run that is not the tree's policy's."""
    unit, root = _retest_copy(tree, tmp_path)
    path = root / "retest/VPush/mtbo_wlt1_b1/seed0.json"
    stored = json.loads(path.read_text())
    run_path = root / "table1/VPush/mtbo_wlt1_b1/seed0.json"
    run = json.loads(run_path.read_text())
    frames = run["problem"]["policy_frames"]
    assert stored["policy_frames"] == frames > 0 and unit.state(root) == "complete"
    del stored["policy_frames"]  # a record from before they were kept
    path.write_text(json.dumps(stored))
    assert unit.state(root) == "complete"
    stored["policy_frames"] = frames // 2  # tested with a shorter-trained policy
    path.write_text(json.dumps(stored))
    assert unit.state(root) == "partial"
    assert unit.run(root) is True and unit.state(root) == "complete"
    redone = json.loads(path.read_text())
    assert redone["policy_frames"] == frames
    assert [d["design"] for d in redone["designs"]] == [
        d["design"] for d in stored["designs"]
    ]
    run["problem"]["policy_frames"] = 2 * frames  # not the tree's policy
    run_path.write_text(json.dumps(run))
    assert unit.state(root) == "partial"
    with pytest.raises(UnitConfigError, match=f"policy of {2 * frames} frames"):
        unit.run(root)


def test_a_window_retest_tests_its_iterations_with_the_retests_rollouts(
    tree: dict, tmp_path: Path
) -> None:
    root = tmp_path / "copy"
    shutil.copytree(tree["root"], root, ignore=shutil.ignore_patterns(".locks"))
    rows = ("mtbo_wlt1_b1", "mtbo_w1_b1")
    report = cli(
        "retest", *SMOKE, "--rows", *rows, "--windows", "1:3", "4:9",
        "--root", str(root), "--backend", "inline",
    )  # fmt: skip
    keys = [f"window/VPush/{r}/seed0/it{w}" for r in rows for w in ("1-3", "4-9")]
    assert sorted(report["ran"]) == sorted(keys)  # the runs and retests were complete
    data = json.loads((root / f"{keys[0]}.json").read_text())
    result = OptimizationResult.load(root / "table1/VPush/mtbo_wlt1_b1/seed0.json")
    assert data["unit"]["kind"] == "window" and data["unit"]["start"] == 1
    its = data["iterations"]
    assert [r["iteration"] for r in its] == [1, 2]
    assert [r["design"] for r in its] == [
        list(result.iterations[i].best_design) for i in (1, 2)
    ]
    assert data["mean"] == pytest.approx(sum(r["test_success"] for r in its) / 2)
    # The same rollouts as the retest: a design in both has the same success.
    retest = json.loads((root / "retest/VPush/mtbo_wlt1_b1/seed0.json").read_text())
    tested = {tuple(d["design"]): d["test_success"] for d in retest["designs"]}
    assert all(r["test_success"] == tested[tuple(r["design"])] for r in its)
    # 4:9 of a 6-iteration run is read up to its end.
    late = json.loads((root / f"{keys[1]}.json").read_text())
    assert [r["iteration"] for r in late["iterations"]] == [4, 5]
    assert cli(
        "retest", *SMOKE, "--rows", *rows, "--windows", "1:3", "4:9",
        "--root", str(root), "--backend", "inline",
    )["ran"] == []  # fmt: skip
    frame = analysis.window_seeds(root, envs=["VPush"])
    assert len(frame) == 4 and frame["complete"].all() and set(frame["n"]) == {4}
    wide = analysis.window_frame(frame)
    assert {"1-3", "4-9", "complete"} <= set(wide.columns) and len(wide) == 2
    c = analysis.row_contrast(wide, "mtbo_wlt1_b1", "mtbo_w1_b1", metric="1-3")
    by_row = frame.set_index(["row", "window"])["mean"]
    want = by_row["mtbo_wlt1_b1", "1-3"] - by_row["mtbo_w1_b1", "1-3"]
    assert c["diff"] == pytest.approx(want) and c["n"] == 1
    with pytest.raises(ValueError, match="windows applies to kind retest"):
        experiment_config("table1", "smoke", windows=[(1, 3)])
    with pytest.raises(ValueError, match="0 <= start < stop"):
        experiment_config("retest", "smoke", windows=[(3, 1)])
    bad = subprocess.run(
        [sys.executable, "-m", "codesign.cli", "experiment", "retest", *SMOKE,
         "--windows", "5", "--dry-run"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert bad.returncode != 0 and "write START:STOP" in bad.stderr


def test_killed_run_resumes_to_the_same_results(tree: dict, tmp_path: Path) -> None:
    root = tmp_path / "killed"
    partial = root / "table1/VPush/mtbo_wlt1_b1/seed0.partial/mtbo-seed0.json"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "codesign.cli",
            "experiment",
            "fig7",
            *SMOKE,
            "--root",
            str(root),
            "--quiet",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # its own process group: kill the workers too
    )
    done_iterations = 0
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and proc.poll() is None:
            if partial.exists():
                try:
                    done_iterations = len(json.loads(partial.read_text())["iterations"])
                except (json.JSONDecodeError, KeyError):
                    done_iterations = 0
                if done_iterations >= 1:
                    break
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert 1 <= done_iterations < 6, "the run was not caught mid-way"
    assert (root / "fig5/VPush/rob1-pert1/seed0/unit.json").exists()
    assert not (root / "table1/VPush/mtbo_wlt1_b1/seed0.json").exists()

    report = run_experiment("fig7", "smoke", **SEL, root=root, progress=False)
    assert report.skipped == ["fig5/VPush/rob1-pert1/seed0"]
    assert report.ran == ["table1/VPush/mtbo_wlt1_b1/seed0"]
    ref = tree["root"]
    key = "table1/VPush/mtbo_wlt1_b1/seed0.json"
    resumed, uninterrupted = (OptimizationResult.load(r / key) for r in (root, ref))
    assert resumed.comparable() == uninterrupted.comparable()
    assert resumed.problem == uninterrupted.problem
    same_training(
        root / "fig5/VPush/rob1-pert1/seed0", ref / "fig5/VPush/rob1-pert1/seed0"
    )


def test_inline_backend_matches_local(tree: dict, tmp_path: Path) -> None:
    # A policy trained and a GA row optimised in this process (backend="inline") are
    # the ones the tree's table1 computed in a pool worker; this process's torch
    # threads and RNG states are as they were.
    threads, rng = torch.get_num_threads(), torch.get_rng_state()
    report = run_experiment(
        "table1",
        "smoke",
        **SEL,
        rows=["ga_wlt1_b1"],
        root=tmp_path,
        backend="inline",
        progress=False,
    )
    assert report.backend == "inline"
    assert report.ran == [
        "fig5/VPush/rob1-pert1/seed0",
        "table1/VPush/ga_wlt1_b1/seed0",
    ]
    assert torch.get_num_threads() == threads
    assert torch.equal(torch.get_rng_state(), rng)
    ref = tree["root"]
    same_training(
        tmp_path / "fig5/VPush/rob1-pert1/seed0", ref / "fig5/VPush/rob1-pert1/seed0"
    )
    key = "table1/VPush/ga_wlt1_b1/seed0.json"
    here, pooled = (OptimizationResult.load(r / key) for r in (tmp_path, ref))
    assert here.comparable() == pooled.comparable()
    assert here.problem == pooled.problem


@pytest.mark.ray
@pytest.mark.skipif(
    importlib.util.find_spec("ray") is None,
    reason="Ray is not installed (pip install -c constraints.txt 'ray[default]')",
)
def test_ray_backend_matches_local(tree: dict, tmp_path: Path) -> None:
    root, home = tmp_path / "ray", tmp_path / "home"
    home.mkdir()
    env = {**os.environ, "HOME": str(home), "RAY_AUTH_MODE": "disabled"}
    report = cli(
        "fig6",
        *SMOKE,
        "--variants",
        "rob1-pert1",
        "--root",
        str(root),
        "--backend",
        "ray",
        "--workers",
        "2",
        env=env,
    )
    assert report["backend"] == "ray" and not report["failed"]
    assert len(report["ran"]) == 3  # one policy, two sigma points
    ref = tree["root"]
    same_training(
        root / "fig5/VPush/rob1-pert1/seed0", ref / "fig5/VPush/rob1-pert1/seed0"
    )
    for s in ("0.00", "0.50"):
        key = f"fig6/VPush/rob1-pert1/seed0/sigma{s}.json"
        a, b = (json.loads((r / key).read_text()) for r in (root, ref))
        assert no_wall(a) == no_wall(b)
    assert not (home / ".ray").exists()  # no auth token written into HOME


def test_dry_run_plans_the_paper_fig5(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    root = tmp_path / "results"
    args = ["experiment", "fig5", "--preset", "paper", "--env", "VPush", "--dry-run"]
    assert main([*args, "--root", str(root)]) == 0
    plan = json.loads(capsys.readouterr().out)
    assert plan["n_units"] == 20 and plan["units_by_kind"] == {"fig5": 20}
    keys = {u["key"] for u in plan["units"]}
    assert keys == {f"fig5/VPush/{v}/seed{k}" for v in VARIANTS for k in range(5)}
    for u in plan["units"]:
        assert u["state"] == "missing" and u["deps"] == []
        ppo = u["unit"]["ppo"]
        assert ppo["total_frames"] == 2_500_000 and ppo["n_envs"] == 256
        assert ppo["seed"] == u["unit"]["seed"]
    assert not root.exists()  # a dry run writes nothing


def test_dry_run_plans_a_landscape_grid(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    args = ["experiment", "landscape", "--env", "Scoop", "--variants", "rob1-pert1"]
    args += ["--seeds", "0", "--sigmas", "0.6", "--grid", "3", "--stream", "2"]
    assert main([*args, "--dry-run", "--root", str(tmp_path)]) == 0
    plan = json.loads(capsys.readouterr().out)
    (unit,) = [u for u in plan["units"] if u["key"].startswith("landscape/")]
    assert unit["key"] == "landscape/Scoop/rob1-pert1-sigma0.60-stream2/seed0"
    assert unit["unit"]["grid"] == 3 and unit["unit"]["stream"] == 2
    assert main(["experiment", "fig6", "--grid", "3", "--dry-run"]) == 2
    assert "grid applies to kind landscape" in capsys.readouterr().err
    inline2 = ["experiment", "fig5", "--backend", "inline", "--workers", "2"]
    assert main([*inline2, "--dry-run", "--root", str(tmp_path)]) == 2
    assert "inline backend runs one unit at a time" in capsys.readouterr().err
    # --box: a sub-box, keyed by it; a bad spec is a one-line error.
    box = ["--box", "l6=0.06", "kappa=15:30", "--root", str(tmp_path)]
    assert main([*args, *box, "--dry-run"]) == 0
    plan = json.loads(capsys.readouterr().out)
    (unit,) = [u for u in plan["units"] if u["key"].startswith("landscape/")]
    assert unit["key"].endswith("-stream2-box-l6=0.06,kappa=15..30/seed0")
    assert unit["unit"]["box"] == [["l6", 0.06, 0.06], ["kappa", 15.0, 30.0]]
    for bad, says in [
        (["l6"], "write NAME=VALUE or NAME=LOW:HIGH"),
        (["l6=a"], "write NAME=VALUE or NAME=LOW:HIGH"),
        (["l6=0.05", "l6=0.06"], "gives 'l6' twice"),
        (["l6=0.9"], "Scoop: box['l6'] = 0.9..0.9 leaves"),
    ]:
        assert main([*args, "--box", *bad, "--dry-run"]) == 2
        assert says in capsys.readouterr().err


def test_method_configs_reach_the_runs_from_the_cli(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """``--method-config METHOD.FIELD=VALUE``: values read as JSON, else text, over
    the preset's config of that method, for its runs only; a bad spec or field is a
    one-line error."""
    args = ["experiment", "table1", "--preset", "smoke", "--seeds", "0"]
    args += ["--rows", "mtbo_wlt1_b1", "ga_wlt1_b1", "--root", str(tmp_path)]
    flags = ["--method-config", "mtbo.task_model=botorch", "mtbo.lambdas=[1,3]"]
    assert main([*args, *flags, "--dry-run"]) == 0
    plan = json.loads(capsys.readouterr().out)
    got = {u["key"]: u["unit"].get("method_config") for u in plan["units"]}
    assert got["table1/VPush/mtbo_wlt1_b1/seed0"] == {
        "task_model": "botorch",
        "lambdas": [1, 3],
    }
    assert got["table1/VPush/ga_wlt1_b1/seed0"] is None
    assert plan["config"]["design"]["method_configs"]["mtbo"]["task_model"] == "botorch"
    for bad, says in [
        (["mtbo=1"], "write METHOD.FIELD=VALUE"),
        (["mtbo.rank=1", "mtbo.rank=2"], "gives 'mtbo.rank' twice"),
        (["mtbo.rnak=2"], "fields ['rnak'] that MTBOConfig does not"),
        (["mtbo.task_model=gp"], "task_model must be one of"),
        (["ga.elitism=False"], "'False' is not of GAConfig.elitism's type"),
        (["bo.ucb_beta=4x"], "'4x' is not of BOConfig.ucb_beta's type <class 'float'>"),
    ]:
        assert main([*args, "--method-config", *bad, "--dry-run"]) == 2
        assert says in capsys.readouterr().err


def test_results_of_another_config_are_refused(tree: dict, tmp_path: Path) -> None:
    import shutil

    from codesign.experiments import SweepUnit, TrainUnit, UnitConfigError
    from codesign.policy import preset

    key = "fig5/VPush/rob1-pert1/seed0"
    shutil.copytree(tree["root"] / key, tmp_path / key)

    def unit(**changes: Any) -> TrainUnit:
        ppo = preset("codesign/VPush-v0", "smoke", seed=0, **changes)
        return TrainUnit("codesign/VPush-v0", "rob1-pert1", 0, ppo)

    assert unit().state(tmp_path) == "complete"
    assert unit(total_frames=4096).state(tmp_path) == "partial"  # resumes, extends
    with pytest.raises(UnitConfigError, match="trained for 2048 frames"):
        unit(total_frames=1024).state(tmp_path)
    with pytest.raises(UnitConfigError, match=r"differs in \['ppo.lr'\]"):
        unit(lr=1e-3).state(tmp_path)
    point = SweepUnit("codesign/VPush-v0", "rob1-pert1", 0, 0.5, 3, key, 4096)
    with pytest.raises(UnitConfigError, match="policy_total_frames"):
        point.state(tree["root"])  # made from the 2048-frame policy
    (tmp_path / key / "checkpoint.pt").unlink()
    with pytest.raises(UnitConfigError, match=r"no checkpoint\.pt to resume from"):
        unit(total_frames=4096).run(tmp_path)


def test_a_record_that_cannot_be_checked_is_a_conflict_not_a_crash(
    tree: dict, tmp_path: Path
) -> None:
    """A training record the current PPOConfig cannot read, and a Table I result
    without its unit.json, are conflicts naming what to delete: neither stops the
    other units' planning, and neither is taken for a unit to compute afresh."""
    import shutil

    key = "fig5/VPush/rob1-pert1/seed0"
    shutil.copytree(tree["root"] / key, tmp_path / key)
    record = json.loads((tmp_path / key / "unit.json").read_text())
    record["unit"]["ppo"]["no_such_field"] = 1
    (tmp_path / key / "unit.json").write_text(json.dumps(record))
    plan = plan_experiment("fig5", "smoke", variants=["rob1-pert1"], seeds=[0, 1])
    states = plan.states(tmp_path)
    assert states[key].startswith("conflict: ") and "cannot be read" in states[key]
    assert "no_such_field" in states[key] and str(tmp_path / key) in states[key]
    assert states["fig5/VPush/rob1-pert1/seed1"] == "missing"

    unit_json = next((tree["root"] / "table1" / "VPush").glob("*/seed0.unit.json"))
    row = unit_json.parent.name
    dst = tmp_path / "table1" / "VPush" / row
    dst.mkdir(parents=True)
    shutil.copy(unit_json.with_name("seed0.json"), dst / "seed0.json")
    plan = plan_experiment("table1", "smoke", rows=[row], seeds=[0])
    state = plan.states(tmp_path)[f"table1/VPush/{row}/seed0"]
    assert state.startswith("conflict: ") and "has no seed0.unit.json" in state
    assert "delete seed0.json, seed0.unit.json and seed0.partial/" in state


def test_a_run_made_under_an_older_default_config_is_a_conflict(
    tree: dict, tmp_path: Path
) -> None:
    """A Table I unit left at the method's default (``method_config=None``) is
    checked against today's default, as run: a run saved before ``task_model``
    existed (BoTorch's surrogate) is a conflict, and is kept by spelling out the
    config it ran with; ``lambda_rule="count"`` on a finite H is today's "auto"."""
    row, key = "mtbo_wlt1_b1", "table1/VPush/mtbo_wlt1_b1/seed0"
    src = tree["root"] / key
    dst = tmp_path / key
    dst.parent.mkdir(parents=True)
    for suffix in (".json", ".unit.json"):
        shutil.copy(f"{src}{suffix}", f"{dst}{suffix}")
    result = json.loads(Path(f"{dst}.json").read_text())
    assert result["config"]["lambda_rule"] == "auto"

    def state(**method_configs: dict[str, Any]) -> str:
        plan = plan_experiment(
            "table1", "smoke", rows=[row], seeds=[0], method_configs=method_configs
        )
        return plan.states(tmp_path)[key]

    assert state() == "complete"
    result["config"]["lambda_rule"] = "count"  # the default's old spelling
    Path(f"{dst}.json").write_text(json.dumps(result))
    assert state() == "complete"
    del result["config"]["task_model"]  # saved before the field existed
    Path(f"{dst}.json").write_text(json.dumps(result))
    said = state()
    assert (
        said.startswith("conflict: ")
        and "than this unit's, the method's default" in said
    )
    assert "differs in ['task_model'] (it ran with {'task_model': 'botorch'})" in said
    assert "--method-config mtbo.task_model=botorch" in said
    result["config"]["lambdas"] = [2.0, 3.0]
    Path(f"{dst}.json").write_text(json.dumps(result))
    said = state(mtbo={"task_model": "botorch"})  # the flag pastes as one argument
    assert "--method-config mtbo.lambdas=[2.0,3.0])" in said
    result["config"]["lambdas"] = 2.0
    Path(f"{dst}.json").write_text(json.dumps(result))
    assert "delete seed0.json, seed0.unit.json and seed0.partial/" in said
    assert state(mtbo={"task_model": "botorch"}) == "complete"
    said = state(mtbo={"task_model": "botorch", "lambdas": 1.0})
    assert said.startswith("conflict: ") and "differs in ['lambdas']" in said
    result["config"]["lambdas"] = [2.0, 3.0]  # a tuple, through JSON
    Path(f"{dst}.json").write_text(json.dumps(result))
    assert state(mtbo={"task_model": "botorch", "lambdas": (2.0, 3.0)}) == "complete"
    # An unfinished run is checked too: the runner would otherwise resume it under
    # another surrogate (optimize refuses that only once the run has started).
    partial = dst.with_name("seed0.partial") / "mtbo-seed0.json"
    partial.parent.mkdir()
    os.replace(f"{dst}.json", partial)
    said = state()
    assert said.startswith("conflict: ") and str(partial) in said
    # Killed before its first iteration, nothing is made: the plans' configs are
    # compared resolved over today's defaults, so the default spelled out is the
    # same unit, and another config still a conflict.
    shutil.rmtree(partial.parent)
    assert state() == "partial"
    assert state(mtbo={"task_model": "correlation"}) == "partial"
    said = state(mtbo={"task_model": "botorch"})
    assert said.startswith("conflict: ") and "method_config" in said


def test_records_say_whether_the_code_was_edited(tree: dict) -> None:
    """Beside the revision, every record says whether the package's files differed
    from it (None where git cannot tell)."""
    from codesign._io import git_dirty

    record = json.loads(
        (tree["root"] / "fig5/VPush/rob1-pert1/seed0/unit.json").read_text()
    )
    assert record["git_dirty"] is git_dirty()
    assert record["git_dirty"] in (True, False, None)
