"""Table I's MTBO rows with the fixed surrogate against the old one (Catch, VPush).

Reads the runs of ``scripts/rerun_task_model.sh`` (``results/task_model/``, MTBO with
``task_model="correlation"``) and their baselines with BoTorch's ``MultiTaskGP``
default: Catch's rerun on the same kernels (``results/rerun_vm/``) and VPush's
committed runs (``results/``). Writes ``results/task_model/comparison.json`` with
every number of the pre-registration
(``results/more_seeds/preregistrations/2026-12-24_mtbo_task_model.md``): per run Q_s5,
Q_e5, the least-sampled task's share of the pairs, the model's ρ_β estimate of the
last d* and that d*'s test success, and the wall time; the primary test, the
secondaries and the cell means beside the paper's. Prints the same as text.

``--panda``: Panda UPush's MTBO rows against the committed runs (pre-registration
``2026-12-24_mtbo_task_model_panda.md``); writes ``comparison_panda.json``.

``--claim-c``: claim (c) at 15 + 15 seeds with the fixed surrogate's MTBO runs
(pre-registration ``2026-12-24_mtbo_task_model_claim_c.md``); writes
``comparison_claim_c.json``.

``--ten-seeds``: the extension to seeds 5-9 (pre-registration
``2026-12-24_mtbo_task_model_ten_seeds.md``), against ``results/more_seeds``; writes
``results/task_model/comparison_ten_seeds.json``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from codesign.bo import OptimizationResult
from codesign.envs import env_class
from codesign.experiments import analysis
from codesign.experiments.paper import PAPER_TABLE1

ROOT = Path(__file__).resolve().parents[1] / "results"
NEW = ROOT / "task_model"
BASELINE = {"Catch": ROOT / "rerun_vm", "VPush": ROOT, "PandaUPush": ROOT}
ENVS = ("Catch", "VPush")
ROWS = ("mtbo_wlt1_b0", "mtbo_wlt1_b1", "mtbo_w1_b1")
SEEDS = range(5)


def _run(root: Path, env: str, row: str, seed: int) -> dict[str, float]:
    """One run's numbers (it must be complete)."""
    key = f"table1/{env}/{row}/seed{seed}"
    result = OptimizationResult.load(root / f"{key}.json")
    if len(result.iterations) < result.budget:
        raise SystemExit(f"{root / key} is not complete")
    metrics = analysis.run_metrics(result)
    tasks = [int(t) for t in result.all_pairs()[1]]
    n_tasks = env_class(f"codesign/{env}-v0").task_space.n_tasks
    last = result.iterations[-1]
    unit = json.loads((root / f"{key}.unit.json").read_text())
    return {
        "q_s5": float(metrics.q_s5),
        "q_e5": float(metrics.q_e5),
        "least_task_share": min(tasks.count(h) for h in range(n_tasks)) / len(tasks),
        "rho_estimate": float(last.best_value),
        "test_success": float(last.test_success),
        "wall_time_s": float(unit.get("wall_time_s", float("nan"))),
        "task_model": str(result.config.get("task_model", "botorch")),
    }


def main(envs: tuple[str, ...] = ENVS, out: str = "comparison.json") -> int:
    runs = []
    for env in envs:
        for row in ROWS:
            for seed in SEEDS:
                new = _run(NEW, env, row, seed)
                old = _run(BASELINE[env], env, row, seed)
                if new["task_model"] != "correlation" or old["task_model"] != "botorch":
                    raise SystemExit(f"{env} {row} {seed}: unexpected task models")
                runs.append(
                    {"env": env, "row": row, "seed": seed, "new": new, "old": old}
                )

    def delta(metric: str, env: str | None = None) -> list[float]:
        """Per (env, seed): the mean over the three rows of new minus old."""
        out = []
        for e in envs if env is None else (env,):
            for seed in SEEDS:
                d = [
                    r["new"][metric] - r["old"][metric]
                    for r in runs
                    if r["env"] == e and r["seed"] == seed
                ]
                out.append(float(np.mean(d)))
        return out

    shares = [r["new"]["least_task_share"] - r["old"]["least_task_share"] for r in runs]
    report = {
        "primary_q_e5": analysis.seed_test(delta("q_e5")),
        "secondary_least_task_share": {
            "new_mean": float(np.mean([r["new"]["least_task_share"] for r in runs])),
            "old_mean": float(np.mean([r["old"]["least_task_share"] for r in runs])),
            **analysis.seed_test(shares),
        },
        "secondary_q_s5": analysis.seed_test(delta("q_s5")),
        "secondary_q_e5_per_env": {
            env: analysis.seed_test(delta("q_e5", env)) for env in envs
        },
    }
    cells = []
    for env in envs:
        for row in ROWS:
            paper = PAPER_TABLE1[row][env]
            for metric, (p_mean, p_std) in (("q_s5", paper.q_s5), ("q_e5", paper.q_e5)):
                vals = {
                    side: [
                        r[side][metric]
                        for r in runs
                        if r["env"] == env and r["row"] == row
                    ]
                    for side in ("new", "old")
                }
                cells.append(
                    {
                        "env": env,
                        "row": row,
                        "metric": metric,
                        "paper": p_mean,
                        "paper_std": p_std,
                        **{f"{s}_mean": float(np.mean(v)) for s, v in vals.items()},
                        **{
                            f"{s}_std": float(np.std(v, ddof=1))
                            for s, v in vals.items()
                        },
                    }
                )
    for side in ("new", "old"):
        report[f"cells_at_or_above_paper_{side}"] = sum(
            round(c[f"{side}_mean"], 10) >= c["paper"] for c in cells
        )
    report["cells"] = cells
    report["runs"] = runs
    (NEW / out).write_text(json.dumps(report, indent=1) + "\n")

    p = report["primary_q_e5"]
    print(
        f"primary: Q_e5 new - old, per (env, seed) over the three rows: "
        f"{p['mean']:+.4f} (std {p['std']:.4f}, n {p['n']}), t {p['t']:.2f}, "
        f"p {p['p']:.4f}"
    )
    s = report["secondary_least_task_share"]
    print(
        f"least-sampled task's share of the pairs: new {s['new_mean']:.3f}, old "
        f"{s['old_mean']:.3f}; paired over {s['n']} runs {s['mean']:+.3f}, "
        f"p {s['p']:.2g}"
    )
    q = report["secondary_q_s5"]
    print(f"Q_s5 new - old: {q['mean']:+.4f}, p {q['p']:.4f}")
    for env, e in report["secondary_q_e5_per_env"].items():
        print(f"Q_e5 new - old on {env}: {e['mean']:+.4f}, p {e['p']:.4f}")
    print(f"{'env':6s} {'row':13s} {'':5s} {'paper':>6s} {'old':>6s} {'new':>6s}")
    for c in cells:
        print(
            f"{c['env']:6s} {c['row']:13s} {c['metric']:5s} {c['paper']:6.2f} "
            f"{c['old_mean']:6.3f} {c['new_mean']:6.3f}"
        )
    print(
        f"cells at or above the paper: new {report['cells_at_or_above_paper_new']}, "
        f"old {report['cells_at_or_above_paper_old']} of {len(cells)}"
    )
    for r in runs:
        n, o = r["new"], r["old"]
        print(
            f"{r['env']:6s} {r['row']:13s} seed {r['seed']}: least task "
            f"{o['least_task_share']:.2f} -> {n['least_task_share']:.2f}; rho estimate "
            f"{n['rho_estimate']:.3f} vs test {n['test_success']:.2f} (old "
            f"{o['rho_estimate']:.3f} vs {o['test_success']:.2f}); wall "
            f"{n['wall_time_s']:.0f} s (old {o['wall_time_s']:.0f} s)"
        )
    return 0


TEN_OLD = (ROOT, ROOT / "more_seeds")  # seeds 0-4 and 5-9 with the old surrogate


def _cells(per_side: dict[str, list[dict]], env: str, row: str) -> list[dict]:
    paper = PAPER_TABLE1[row][env]
    out = []
    for metric, (p_mean, _) in (("q_s5", paper.q_s5), ("q_e5", paper.q_e5)):
        cell = {"env": env, "row": row, "metric": metric, "paper": p_mean}
        for side, runs in per_side.items():
            vals = [r[metric] for r in runs]
            cell[f"{side}_mean"] = float(np.mean(vals))
            cell[f"{side}_n"] = len(vals)
        out.append(cell)
    return out


def ten_seeds() -> int:
    """The ten-seed extension (2026-12-24_mtbo_task_model_ten_seeds.md)."""
    fresh = range(5, 10)
    runs = []
    for env in ENVS:
        for row in ROWS:
            for seed in fresh:
                new = _run(NEW, env, row, seed)
                old = _run(ROOT / "more_seeds", env, row, seed)
                if new["task_model"] != "correlation" or old["task_model"] != "botorch":
                    raise SystemExit(f"{env} {row} {seed}: unexpected task models")
                runs.append(
                    {"env": env, "row": row, "seed": seed, "new": new, "old": old}
                )
    delta = [
        float(
            np.mean(
                [
                    r["new"]["q_e5"] - r["old"]["q_e5"]
                    for r in runs
                    if r["env"] == env and r["seed"] == seed
                ]
            )
        )
        for env in ENVS
        for seed in fresh
    ]
    cells, shares = [], {"new": [], "old": []}
    for env in ENVS:
        for row in ROWS:
            sides: dict[str, list[dict]] = {"new": [], "old": []}
            for seed in range(10):
                sides["new"].append(_run(NEW, env, row, seed))
                sides["old"].append(_run(TEN_OLD[seed // 5], env, row, seed))
            for side, rs in sides.items():
                shares[side] += [r["least_task_share"] for r in rs]
            cells += _cells(sides, env, row)
    report = {
        "primary_q_e5_seeds_5_9": analysis.seed_test(delta),
        "least_task_share_seeds_0_9": {k: float(np.mean(v)) for k, v in shares.items()},
        "cells_at_or_above_paper_new": sum(
            round(c["new_mean"], 10) >= c["paper"] for c in cells
        ),
        "cells_at_or_above_paper_old": sum(
            round(c["old_mean"], 10) >= c["paper"] for c in cells
        ),
        "cells": cells,
        "runs_seeds_5_9": runs,
    }
    (NEW / "comparison_ten_seeds.json").write_text(json.dumps(report, indent=1) + "\n")
    p = report["primary_q_e5_seeds_5_9"]
    print(
        f"primary (seeds 5-9): Q_e5 new - old per (env, seed) over the three rows: "
        f"{p['mean']:+.4f} (std {p['std']:.4f}, n {p['n']}), t {p['t']:.2f}, "
        f"p {p['p']:.4f}"
    )
    sh = report["least_task_share_seeds_0_9"]
    print(
        f"least-sampled task's share, seeds 0-9: new {sh['new']:.3f}, "
        f"old {sh['old']:.3f}"
    )
    print(
        f"{'env':6s} {'row':13s} {'':5s} {'paper':>6s} {'old':>6s} {'new':>6s}"
        "  (10 seeds)"
    )
    for c in cells:
        print(
            f"{c['env']:6s} {c['row']:13s} {c['metric']:5s} {c['paper']:6.2f} "
            f"{c['old_mean']:6.3f} {c['new_mean']:6.3f}"
        )
    print(
        f"cells at or above the paper at ten seeds: new "
        f"{report['cells_at_or_above_paper_new']}, old "
        f"{report['cells_at_or_above_paper_old']} of {len(cells)}"
    )
    return 0


def claim_c() -> int:
    """Claim (c) at 15 + 15 seeds with the fixed surrogate's MTBO runs
    (2026-12-24_mtbo_task_model_claim_c.md): MTBO (w < 1, β = 1) seeds 0-14 from
    results/task_model against GA (w < 1) seeds 0-14 from results and
    results/more_seeds, beside the same test with the old surrogate's MTBO runs."""
    import tempfile

    row_m, row_g = "mtbo_wlt1_b1", "ga_wlt1_b1"
    with tempfile.TemporaryDirectory() as tmp:
        # Two trees of links: the analysis reads several trees as one, but a seed of a
        # row may be in only one of them.
        first, second = Path(tmp) / "a", Path(tmp) / "b"
        for env in ENVS:
            for tree, row, src in (
                (first, row_m, NEW),
                (first, row_g, ROOT),
                (second, row_g, ROOT / "more_seeds"),
            ):
                (tree / "table1" / env).mkdir(parents=True, exist_ok=True)
                (tree / "table1" / env / row).symlink_to(src / "table1" / env / row)
        new = analysis.claim_c([first, second], envs=[f"codesign/{e}-v0" for e in ENVS])
    old = analysis.claim_c(
        [ROOT, ROOT / "more_seeds"], envs=[f"codesign/{e}-v0" for e in ENVS]
    )
    keys = ["env", "target", "n_mtbo", "n_ga", "reached_mtbo", "reached_ga"]
    keys += ["median_mtbo", "median_ga", "logrank_z", "logrank_p", "gehan_p"]
    report = {
        side: [{k: _plain(r[k]) for k in keys} for _, r in frame.iterrows()]
        for side, frame in (("new", new), ("old", old))
    }
    (NEW / "comparison_claim_c.json").write_text(json.dumps(report, indent=1) + "\n")
    for side in ("new", "old"):
        for r in report[side]:
            print(
                f"{side} {r['env']:6s}: target {r['target']:.3f}, n {r['n_mtbo']} + "
                f"{r['n_ga']}, reached {r['reached_mtbo']} / {r['reached_ga']}, median "
                f"{r['median_mtbo']:.0f} / {r['median_ga']:.0f} rollouts, log-rank p "
                f"{r['logrank_p']:.4f} (Gehan p {r['gehan_p']:.4f})"
            )
    return 0


def _plain(x: object) -> object:
    if isinstance(x, np.generic):
        return x.item()
    return x


if __name__ == "__main__":
    if "--claim-c" in sys.argv[1:]:
        sys.exit(claim_c())
    if "--ten-seeds" in sys.argv[1:]:
        sys.exit(ten_seeds())
    if "--panda" in sys.argv[1:]:  # 2026-12-24_mtbo_task_model_panda.md
        sys.exit(main(("PandaUPush",), "comparison_panda.json"))
    sys.exit(main())
