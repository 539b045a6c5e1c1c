"""Family KR: family K's two tests again, on the retest's 400 rollouts a design
instead of the protocol's 25 (pre-registration
``results/more_seeds/preregistrations/2026-12-24_catch_caging_over_the_budget_400.md``).

Reads, for the six rows of families I-K (Catch, the ``rob1-pert1`` policy, optimised
and tested at σ_ε 0.9) and seeds 0-24, the mean retested test success of d_i* over
iterations 5-14 (``window/``, the ``retest`` kind's ``--windows 5:15``) and the
retested Q_e5 (``retest/``, iterations 45-49), both on the retest's rollouts, and
writes ``results/more_seeds/family_kr.json``:

- KR1: MTBO's and BO's objective effect (w < 1 minus w = 1, per seed the mean of the
  two methods' effects) in iterations 5-14; two-sided paired t over the seeds.
- KR2: KR1's per-seed value minus the same in iterations 45-49.
- Secondaries: each method alone in each window, GA's effects and the 25-rollout
  values of the same windows beside the 400-rollout ones.

    .venv/bin/python scripts/family_kr.py [--smoke ROOT]

``--smoke ROOT`` reads a smoke tree (VPush, its own rows and seeds) to check the code
before the family is taken.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

from codesign.experiments import analysis

RESULTS = Path(__file__).resolve().parents[1] / "results"
ROOTS = [RESULTS, RESULTS / "more_seeds"]
ENV = "codesign/Catch-v0"
SEEDS = list(range(25))
#: Per method, the (w < 1, w = 1) rows of families I-K.
PAIRS = {
    "mtbo": ("mtbo_wlt1_b1_strong", "mtbo_w1_b1_rob1_strong"),
    "bo": ("bo_wlt1_b1_strong", "bo_w1_b1_rob1_strong"),
    "ga": ("ga_wlt1_b1_strong", "ga_w1_b1_rob1_strong"),
}
EARLY = "5-15"


def per_run(roots: list[Path], env: str, rows: list[str]) -> dict[str, pd.DataFrame]:
    """One row per run, on the retest's rollouts (``"retest"``) and on the
    protocol's 25 (``"protocol"``): the window's mean (column ``EARLY``) and Q_e5
    (``q_e5``, iterations 45-49)."""
    win = analysis.window_seeds(roots, envs=[env], rows=rows)
    win = win[win["window"] == EARLY]
    ret = analysis.retest_seeds(roots, envs=[env])
    ret = ret[ret["row"].isin(rows)]
    return {
        "retest": analysis.window_frame(win, retest=ret),
        "protocol": analysis.window_frame(win, value="mean_protocol", retest=ret),
    }


def contrasts(
    frames: dict[str, pd.DataFrame], env: str, pairs: dict, seeds: list[int]
) -> dict:
    def eff(plus, minus, metric, test="retest"):
        return analysis.row_contrast(
            frames[test], plus, minus, env=env, metric=metric, seeds=seeds
        )

    bo_plus = [pairs[m][0] for m in ("mtbo", "bo")]
    bo_minus = [pairs[m][1] for m in ("mtbo", "bo")]
    windows = {"early": EARLY, "end": "q_e5"}
    out = {}
    bo = {w: eff(bo_plus, bo_minus, c) for w, c in windows.items()}
    out["KR1: MTBO/BO objective effect, iterations 5-14 (400 rollouts)"] = bo["early"]
    out["KR2: KR1 minus the same at iterations 45-49"] = analysis.contrast_difference(
        bo["early"], bo["end"]
    )
    out["MTBO/BO objective effect, iterations 45-49"] = bo["end"]
    for w, c in windows.items():
        out[f"MTBO/BO objective effect, {w}_protocol (25 rollouts)"] = eff(
            bo_plus, bo_minus, c, "protocol"
        )
    for m, (plus, minus) in pairs.items():
        for w, c in windows.items():
            out[f"{m.upper()} objective effect, {w}"] = eff(plus, minus, c)
    ga = {w: eff(*pairs["ga"], c) for w, c in windows.items()}
    out["GA early minus end"] = analysis.contrast_difference(ga["early"], ga["end"])
    out["GA early minus MTBO/BO early"] = analysis.contrast_difference(
        ga["early"], bo["early"]
    )
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--smoke", help="a smoke results tree (VPush) to check on")
    args = parser.parse_args()
    if args.smoke:
        roots, env = [Path(args.smoke)], "codesign/VPush-v0"
        pairs = {m: (f"{m}_wlt1_b1", f"{m}_w1_b1") for m in ("mtbo", "bo", "ga")}
        seeds = None
    else:
        roots, env, pairs, seeds = ROOTS, ENV, PAIRS, SEEDS
    rows = [r for pair in pairs.values() for r in pair]
    frames = per_run(roots, env, rows)
    done = frames["retest"][frames["retest"]["complete"]]
    want = len(rows) * (len(seeds) if seeds else frames["retest"]["seed"].nunique())
    print(f"{len(done)} of {want} runs have both windows complete")
    if len(done) < want:
        return 1
    tests = contrasts(frames, env, pairs, seeds or sorted(done["seed"].unique()))
    keep = ("n", "diff", "diff_std", "ci_low", "ci_high", "t", "p")
    out = {
        "tests": {k: {f: v.get(f) for f in keep} for k, v in tests.items()},
        "by_seed": {k: v["by_seed"] for k, v in tests.items()},
    }
    if not args.smoke:
        dest = RESULTS / "more_seeds" / "family_kr.json"
        dest.write_text(json.dumps(out, indent=1, default=float) + "\n")
        print(f"wrote {dest}")
    for name, t in out["tests"].items():
        print(
            f"{name:70s} {t['diff']:+.4f} [{t['ci_low']:+.4f}, {t['ci_high']:+.4f}]"
            f"  p {t['p']:.3g}  n {t['n']}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
