"""Table I, N_roll, the bootstrap and the claims' tests against hand-computed values."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from results_tree import (
    BUDGET,
    HIST,
    make_tree,
    write_landscape,
    write_progress,
    write_result,
)
from scipy import stats

from codesign.experiments import analysis, paper


@pytest.fixture(scope="module")
def tree(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_tree(tmp_path_factory.mktemp("results"))


def _cell(table: pd.DataFrame, row: str, env: str = "VPush") -> pd.Series:
    sel = table[(table["row"] == row) & (table["env"] == env)]
    assert len(sel) == 1
    return sel.iloc[0]


# -- Q_s5, Q_e5, N_roll on hand-made histories ----------------------------------------
def test_q_s5_q_e5_n_roll_by_hand() -> None:
    y = HIST[("mtbo_wlt1_b1", 0)]
    r = [15 * (i + 1) for i in range(len(y))]
    # (0.2 + 0.4 + 0.6 + 0.8 + 0.6) / 5 and (0.8 + 0.84 + 0.84 + 0.88 + 0.84) / 5
    assert analysis.q_s5(y) == pytest.approx(0.52)
    assert analysis.q_e5(y) == pytest.approx(0.84)
    # |y - 0.84| <= 0.05 from iteration 5 on (iteration 4 is 0.6): 6 x 15 rollouts.
    assert analysis.n_roll(y, r) == (90.0, True)
    # τ = 0.25 lets 0.6 in; 0.4 at iteration 1 is the last outside: 3 x 15.
    assert analysis.n_roll(y, r, tol=0.25) == (45.0, True)
    # τ = 0.02: 0.88 at iteration 10 is outside, then 0.84: 12 x 15.
    assert analysis.n_roll(y, r, tol=0.02) == (180.0, True)
    # An explicit final value.
    assert analysis.n_roll(y, r, final=0.6, tol=0.01) == (180.0, False)


def test_q_e5_is_the_real_last_five_not_40_45() -> None:
    y = np.zeros(50)
    y[45:] = 1.0
    assert analysis.q_e5(y) == 1.0  # the reference's [40:45] would give 0
    assert analysis.q_s5(y) == 0.0
    assert analysis.q_e5([0.5, 0.7]) == pytest.approx(0.6)  # fewer than five: all


def test_n_roll_censored_and_edge_cases() -> None:
    y = [0.5] * 9 + [
        0.9
    ]  # final (4 x 0.5 + 0.9) / 5 = 0.58; the last point is 0.32 off
    r = list(range(10, 110, 10))
    assert analysis.n_roll(y, r) == (100.0, False)
    assert analysis.n_roll([0.7] * 6, r[:6]) == (
        10.0,
        True,
    )  # flat: the first iteration
    assert analysis.n_roll([], []) == (pytest.approx(math.nan, nan_ok=True), False)
    with pytest.raises(ValueError, match="lengths differ"):
        analysis.n_roll([0.1, 0.2], [1])
    # a NaN is inside no band and reaches no target: refused, not read as converged
    for f in (analysis.n_roll, lambda y, r: analysis.time_to_target(y, r, 0.8)):
        with pytest.raises(ValueError, match=r"not finite at iteration\(s\) \[1\]"):
            f([0.7, math.nan, 0.7, 0.7, 0.7, 0.7], r[:6])
        with pytest.raises(ValueError, match="lengths differ"):
            f([0.1, 0.2], [1])
    with pytest.raises(ValueError, match="final must be finite"):
        analysis.n_roll([0.7] * 6, r[:6], final=math.nan)


def test_time_to_target() -> None:
    assert analysis.time_to_target([0.2, 0.5, 0.9, 0.6], [10, 20, 30, 40], 0.8) == (
        30.0,
        True,
    )
    assert analysis.time_to_target([0.2, 0.5], [10, 20], 0.8) == (20.0, False)


# -- bootstrap -----------------------------------------------------------------------
def test_bootstrap_ci_contains_mean_and_is_seeded() -> None:
    x = [0.84, 0.9, 0.8, 0.62, 0.88]
    lo, hi = analysis.bootstrap_ci(x)
    assert lo <= np.mean(x) <= hi and lo < hi
    assert min(x) <= lo and hi <= max(x)
    assert analysis.bootstrap_ci(x) == (lo, hi)  # same seed, same CI
    assert analysis.bootstrap_ci(x, seed=1) != (lo, hi)
    lo80, hi80 = analysis.bootstrap_ci(x, level=0.8)
    assert lo <= lo80 and hi80 <= hi
    assert all(math.isnan(v) for v in analysis.bootstrap_ci([0.5]))
    assert analysis.bootstrap_ci([0.5, 0.5]) == (0.5, 0.5)
    with pytest.raises(ValueError, match="level"):
        analysis.bootstrap_ci(x, level=95)


# -- Table I from the tree -----------------------------------------------------------
def test_table1_cells_equal_hand_values(tree: Path) -> None:
    t = analysis.table1(tree)
    assert list(dict.fromkeys(t["row"])) == [r.name for r in paper.PAPER_ROWS]
    c = _cell(t, "mtbo_wlt1_b1")
    assert c["n_seeds"] == 3 and c["seeds"] == [0, 1, 2]
    q_s5 = [0.52, 0.66, 0.68]  # seeds 0, 1, 2
    assert c["q_s5_mean"] == pytest.approx(np.mean(q_s5))
    assert c["q_s5_std"] == pytest.approx(np.std(q_s5, ddof=1))
    assert c["q_e5_mean"] == pytest.approx(np.mean([0.84, 0.9, 0.8]))
    # N_roll per seed: 90 (see above), 75 (0.9 from iteration 4), 60 (0.8 from 3).
    assert c["n_roll_mean"] == pytest.approx(75.0)
    assert c["n_roll_censored"] == 0
    assert c["q_e5_ci_low"] <= c["q_e5_mean"] <= c["q_e5_ci_high"]
    assert (c["paper_q_s5_mean"], c["paper_q_e5_std"]) == (0.82, 0.03)
    assert c["iterations"] == 12 and c["rollouts_total"] == 180


def test_table1_reports_missing_and_partial(tree: Path) -> None:
    t = analysis.table1(tree)
    empty = _cell(t, "mtbo_wlt1_b0")
    assert empty["n_seeds"] == 0 and math.isnan(empty["q_e5_mean"])
    assert empty["paper_q_e5_mean"] == 0.84  # the paper's value is still beside it
    part = _cell(t, "mtbo_w1_b1")
    assert part["n_seeds"] == 3 and part["n_partial"] == 1
    assert 3 not in part["seeds"]
    with_partial = _cell(analysis.table1(tree, include_partial=True), "mtbo_w1_b1")
    assert with_partial["n_seeds"] == 4
    one = _cell(t, "bo_wlt1_b1")
    assert one["n_seeds"] == 1 and math.isnan(one["q_e5_std"])
    assert math.isnan(one["q_e5_ci_low"])


def test_table1_keeps_the_seeds_asked(tree: Path) -> None:
    t = analysis.table1(tree, seeds=[0, 2])
    c = _cell(t, "mtbo_wlt1_b1")
    assert c["n_seeds"] == 2 and c["seeds"] == [0, 2]
    assert c["q_s5_mean"] == pytest.approx((0.52 + 0.68) / 2)
    assert c["q_e5_mean"] == pytest.approx((0.84 + 0.8) / 2)
    part = _cell(t, "mtbo_w1_b1")  # seed 3, the partial one, is not asked for
    assert part["n_seeds"] == 2 and part["n_partial"] == 0
    assert _cell(t, "bo_wlt1_b1")["seeds"] == [0]
    assert _cell(analysis.table1(tree, seeds=[7]), "mtbo_wlt1_b1")["n_seeds"] == 0
    everything = analysis.table1(tree)
    pd.testing.assert_frame_equal(analysis.table1(tree, seeds=range(10)), everything)
    for bad in ([], [-1], [1.5], [True]):
        with pytest.raises(ValueError, match="seeds"):
            analysis.table1(tree, seeds=bad)


def test_paper_shortfalls_by_hand(tree: Path) -> None:
    s = analysis.paper_shortfalls(analysis.table1(tree))
    # Below the paper (VPush): Q_s5 of all five rows with data (GA's 0.7533 against
    # 0.78), Q_e5 of all but GA's (0.8667 against 0.79); the empty rows not at all.
    rows = ["mtbo_wlt1_b1", "mtbo_w1_b1", "bo_wlt1_b1", "bo_w1_b1", "ga_wlt1_b1"]
    expected = [(r, "q_s5") for r in rows] + [(r, "q_e5") for r in rows[:4]]
    assert list(zip(s["row"], s["quantity"], strict=True)) == expected
    assert (s["shortfall"] > 0).all()
    c = s[(s["row"] == "mtbo_wlt1_b1") & (s["quantity"] == "q_e5")].iloc[0]
    ours = np.array([0.84, 0.9, 0.8])
    m, v = ours.mean(), ours.var(ddof=1) / 3
    pv = 0.03**2 / 5  # the paper's std over its five seeds
    t = (m - 0.85) / math.sqrt(v + pv)
    df = (v + pv) ** 2 / (v**2 / 2 + pv**2 / 4)  # Welch–Satterthwaite
    assert (c["ours"], c["paper"], c["n_seeds"]) == (pytest.approx(m), 0.85, 3)
    assert c["shortfall"] == pytest.approx(0.85 - m)
    assert c["welch_t"] == pytest.approx(t)
    assert c["welch_p"] == pytest.approx(stats.t.cdf(t, df))
    one = s[(s["row"] == "bo_wlt1_b1") & (s["quantity"] == "q_e5")].iloc[0]
    assert one["n_seeds"] == 1 and math.isnan(one["welch_p"])  # no std of ours
    # With the paper's std taken as over two seeds the test is wider: p grows.
    wide = analysis.paper_shortfalls(analysis.table1(tree), paper_seeds=2)
    assert wide.loc[c.name, "welch_p"] > c["welch_p"]
    with pytest.raises(ValueError, match="paper_seeds"):
        analysis.paper_shortfalls(analysis.table1(tree), paper_seeds=1)
    # A mean equal to the paper's is not short, even an ulp below it in floating
    # point (525 / 625 as summed is 0.8399999999999999 against a paper's 0.84).
    tie = analysis.table1(tree)
    at = (tie["row"] == "mtbo_wlt1_b1") & (tie["env"] == "VPush")
    tie.loc[at, "q_e5_mean"] = np.nextafter(0.85, 0.0)  # the paper's 0.85, an ulp below
    short = analysis.paper_shortfalls(tie)
    assert not ((short["row"] == "mtbo_wlt1_b1") & (short["quantity"] == "q_e5")).any()


def test_coverage_reports_missing_partial_complete(tree: Path) -> None:
    s = analysis.coverage_summary(analysis.coverage(tree))
    row = s.set_index(["kind", "cell"])
    assert row.loc[
        ("fig5", "rob1-pert1"), ["complete", "partial", "missing"]
    ].tolist() == [
        2,
        1,
        0,
    ]
    assert row.loc[("fig5", "rob0-pert0"), "missing"] == 1
    # Table I seeds found anywhere: 0-3 (seed 3 only in mtbo_w1_b1, partial).
    assert row.loc[("table1", "mtbo_wlt1_b0"), "missing"] == 4
    assert row.loc[("table1", "mtbo_w1_b1"), "partial"] == 1
    assert row.loc[("table1", "bo_w1_b1"), "seeds_complete"] == [0]
    assert row.loc[("fig6", "rob1-pert1"), "complete"] == 3
    # Explicit expected seeds: seed 4 is missing everywhere.
    s5 = analysis.coverage_summary(analysis.coverage(tree, seeds=range(5)))
    assert (s5["missing"] >= 1).all()


def test_coverage_counts_a_training_that_logged_no_success_rate(tmp_path: Path) -> None:
    # A short training (a smoke preset's) finishes before any episode does: its log
    # has no success rate, but the unit is complete, and another is only started.
    for seed, complete in ((0, True), (1, False)):
        d = tmp_path / "fig5" / "VPush" / "rob1-pert1" / f"seed{seed}"
        write_progress(d / "progress.csv", [100, 200], [math.nan, math.nan])
        (d / "unit.json").write_text(json.dumps({"complete": complete}))
    assert analysis.fig5_runs(tmp_path).empty
    s = analysis.coverage_summary(analysis.coverage(tmp_path, seeds=[0, 1, 2]))
    row = s.set_index(["kind", "cell"]).loc[("fig5", "rob1-pert1")]
    assert row[["complete", "partial", "missing"]].tolist() == [1, 1, 1]


def test_n_roll_summary(tree: Path) -> None:
    s = analysis.n_roll_summary(analysis.table1(tree)).set_index("method")
    # MTBO's w < 1 cells: mtbo_wlt1_b0 (no data) and mtbo_wlt1_b1 (75).
    assert s.loc["mtbo", "n_roll"] == pytest.approx(75.0)
    # GA seeds: final 0.9 from iteration 7 (8 x 120), 0.8 from 2 (3 x 120), 0 (120).
    assert s.loc["ga", "n_roll"] == pytest.approx((960 + 360 + 120) / 3)
    assert s.loc["bo", "paper_n_roll"] == 690 and s.loc["ga", "n_envs"] == 1


def test_unreadable_files_are_skipped(tmp_path: Path) -> None:
    d = tmp_path / "table1" / "VPush" / "ga_wlt1_b1"
    d.mkdir(parents=True)
    (d / "seed0.json").write_text("{not json")
    (d / "seed1.json").write_text(json.dumps({"format_version": 999}))
    assert analysis.table1_seeds(tmp_path).empty
    assert analysis.table1(tmp_path)["n_seeds"].sum() == 0


def test_empty_root(tmp_path: Path) -> None:
    assert analysis.fig5_curves(tmp_path).empty
    assert analysis.fig6_curves(tmp_path).empty
    assert analysis.table1(tmp_path).empty
    assert analysis.coverage(tmp_path).empty
    assert analysis.claim_b(tmp_path).empty
    assert analysis.fig7_snapshots(tmp_path, "VPush") == []


# -- Figs. 5-7 data ------------------------------------------------------------------
def test_fig5_curves(tree: Path) -> None:
    c = analysis.fig5_curves(tree, n_points=7)  # grid 0, 100, ..., 600 frames
    v = c[c["variant"] == "rob1-pert1"].set_index("frames")
    # Rates at 300 frames: 0.2 + 0.05 seed + 0.3 for seeds 0, 1, 2.
    assert v.loc[300.0, "mean"] == pytest.approx(0.55)
    assert v.loc[300.0, "std"] == pytest.approx(0.05)
    assert v.loc[300.0, "n_seeds"] == 3
    assert v.loc[600.0, "n_seeds"] == 2  # seed 2 stopped at 400 frames
    assert v.loc[100.0, "n_seeds"] == 0  # no finished episode in the first batch
    done = analysis.fig5_curves(tree, n_points=7, complete_only=True)
    assert done[done["variant"] == "rob1-pert1"]["n_seeds"].max() == 2
    # Seeds 1 and 2 only: at 300 frames 0.2 + 0.05 seed + 0.3 -> 0.55 and 0.6.
    two = analysis.fig5_curves(tree, n_points=7, seeds=[1, 2])
    w = two[two["variant"] == "rob1-pert1"].set_index("frames")
    assert w.loc[300.0, "mean"] == pytest.approx(0.575)
    assert w.loc[300.0, "n_seeds"] == 2
    assert w.loc[600.0, "n_seeds"] == 1
    with pytest.raises(ValueError, match="seeds is empty"):
        analysis.fig5_curves(tree, seeds=[])


def test_fig6_curves(tree: Path) -> None:
    c = analysis.fig6_curves(tree).set_index(["variant", "sigma"])
    assert c.loc[("rob1-pert1", 0.5), "pooled_rate"] == pytest.approx(25 / 30)
    assert c.loc[("rob1-pert1", 0.5), "n_rollouts"] == 30
    assert c.loc[("rob0-pert0", 0.9), "mean"] == pytest.approx(5 / 30)
    assert c.loc[("rob0-pert0", 0.9), "std"] == pytest.approx(
        np.std([0.2, 0.1, 0.2], ddof=1)
    )


def test_fig6_curves_seeds(tree: Path) -> None:
    every = analysis.fig6_curves(tree).set_index(["variant", "sigma"])
    first = analysis.fig6_curves(tree, seeds=[0]).set_index(["variant", "sigma"])
    assert (first["n_seeds"] == 1).all()
    assert first.loc[("rob0-pert0", 0.9), "mean"] == pytest.approx(0.2)  # seed 0's
    assert every.loc[("rob0-pert0", 0.9), "n_seeds"] == 3


def test_holm() -> None:
    # m = 4, sorted 0.01, 0.02, 0.03, 0.5 -> 0.04, 0.06, 0.06 (kept monotone), 0.5.
    adj = analysis.holm([0.03, 0.01, 0.5, 0.02])
    assert adj == pytest.approx([0.06, 0.04, 0.5, 0.06])
    assert analysis.holm([0.4, 0.9]) == pytest.approx([0.8, 0.9])
    assert analysis.holm([0.6, 0.9]) == pytest.approx([1.0, 1.0])  # capped at 1
    nan = analysis.holm([0.01, math.nan, 0.04])  # NaN is not counted in m
    assert nan[0] == pytest.approx(0.02) and math.isnan(nan[1])
    assert nan[2] == pytest.approx(0.04)
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        analysis.holm([0.5, 1.5])


def test_fig7_snapshots(tree: Path) -> None:
    s = analysis.fig7_snapshots(tree, "codesign/VPush-v0")
    assert [x.iteration for x in s] == [0, 3, 6, 9]  # d_i* changes every 3 iterations
    assert s[0].seed == 0 and s[1].design == pytest.approx((0.9,))
    assert [x.test_success for x in s] == [0.2, 0.8, 0.88, 0.84]
    assert s[-1].rollouts_total == 150
    two = analysis.fig7_snapshots(tree, "VPush", max_panels=2)
    assert [x.iteration for x in two] == [0, 9]
    with pytest.raises(ValueError, match="no run of seed 7"):
        analysis.fig7_snapshots(tree, "VPush", seed=7)


# -- the claims ----------------------------------------------------------------------
def test_claim_a_direction(tree: Path) -> None:
    a = analysis.claim_a(tree).set_index(["method", "metric"])
    m = a.loc[("mtbo", "q_e5")]
    assert m["n_wlt1"] == 3 and m["n_w1"] == 3 and m["diff"] > 0
    assert m["welch_p"] < 0.05
    assert m["mwu_p"] == pytest.approx(1 / 20)  # exact: the most extreme of C(6, 3)
    assert math.isnan(a.loc[("bo", "q_e5"), "welch_p"])  # one seed a side: no test
    assert a.loc[("ga", "q_e5"), "n_w1"] == 0
    # The same data with the rows swapped points the other way.
    per_seed = analysis.table1_seeds(tree)
    swap = {"mtbo_wlt1_b1": "mtbo_w1_b1", "mtbo_w1_b1": "mtbo_wlt1_b1"}
    per_seed["row"] = per_seed["row"].replace(swap)
    b = analysis.claim_a(tree, per_seed=per_seed).set_index(["method", "metric"])
    assert b.loc[("mtbo", "q_e5"), "welch_p"] > 0.9
    assert b.loc[("mtbo", "q_e5"), "mwu_p"] == pytest.approx(1.0)


def test_claim_b_direction(tree: Path) -> None:
    b = analysis.claim_b(tree)
    assert set(b["other"]) == {"rob0-pert1", "rob1-pert0", "rob0-pert0"}
    assert (b["diff"] > 0).all() and (b["welch_p"] < 0.01).all()
    assert b["mwu_p"].tolist() == pytest.approx([1 / 20] * len(b))
    sweep = b[(b["aggregate"] == "sweep") & (b["other"] == "rob0-pert1")].iloc[0]
    # Per seed, the mean over σ = 0.5 and 0.9: (8 + 7) / 20, (8 + 6) / 20, (9 + 7) / 20.
    assert sweep["mean_ref"] == pytest.approx(np.mean([0.75, 0.7, 0.8]))
    assert sweep["n_sigmas"] == 2
    train = b[(b["aggregate"] == "train") & (b["other"] == "rob0-pert1")].iloc[0]
    assert train["sigma"] == 0.5  # VPush trains at σ_ε = 0.5
    flipped = analysis.claim_b(tree, reference="rob0-pert0")
    assert (flipped["diff"] < 0).all() and (flipped["welch_p"] > 0.9).all()


def test_claim_b_seeds_and_sweep_means(tree: Path) -> None:
    m = analysis.fig6_sweep_means(tree).set_index(["variant", "seed"])
    # The per-seed numbers claim (b)'s sweep aggregate compares (σ = 0.5 and 0.9).
    assert m.loc["rob1-pert1", "sweep_mean"].tolist() == pytest.approx([0.75, 0.7, 0.8])
    assert (m["n_sigmas"] == 2).all()
    variants = {"rob1-pert1", "rob0-pert1", "rob1-pert0", "rob0-pert0"}
    assert set(m.index.levels[0]) == variants
    two = analysis.fig6_sweep_means(tree, seeds=[0, 2])
    assert sorted(set(two["seed"])) == [0, 2] and len(two) == 8
    assert analysis.fig6_sweep_means(tree, envs=["Catch"]).empty
    b = analysis.claim_b(tree, seeds=[0, 2])
    assert (b["n_ref"] == 2).all() and (b["n_other"] == 2).all()
    sweep = b[(b["aggregate"] == "sweep") & (b["other"] == "rob0-pert1")].iloc[0]
    assert sweep["mean_ref"] == pytest.approx(np.mean([0.75, 0.8]))
    with pytest.raises(ValueError, match="seeds"):
        analysis.claim_b(tree, seeds=[])
    # The reference at all three seeds, the others at seed 1 only.
    uneven = analysis.claim_b(tree, other_seeds=[1])
    assert (uneven["n_ref"] == 3).all() and (uneven["n_other"] == 1).all()
    sweep = uneven[(uneven["aggregate"] == "sweep") & (uneven["other"] == "rob0-pert1")]
    assert sweep["mean_ref"].iloc[0] == pytest.approx(np.mean([0.75, 0.7, 0.8]))
    at_one = analysis.claim_b(tree, seeds=[1])
    assert uneven["mean_other"].tolist() == pytest.approx(at_one["mean_other"].tolist())
    # seeds= narrows the reference only once other_seeds= is given.
    two_one = analysis.claim_b(tree, seeds=[0, 2], other_seeds=[1])
    assert (two_one["n_ref"] == 2).all() and (two_one["n_other"] == 1).all()
    assert two_one["mean_ref"].tolist() == pytest.approx(b["mean_ref"].tolist())
    with pytest.raises(ValueError, match="seeds"):
        analysis.claim_b(tree, other_seeds=[])


def test_claim_c_direction_and_censoring(tree: Path) -> None:
    c = analysis.claim_c(tree).iloc[0]
    assert c["target"] == pytest.approx(np.mean([0.9, 0.8, 0.8]))
    # MTBO reaches 0.833 at 90 and 75 rollouts; seed 2 (0.8) is censored at 180.
    assert c["times_mtbo"] == [90.0, 75.0, 180.0] and c["reached_mtbo"] == 2
    # GA: seed 0 reaches 0.9 at iteration 7 (960); seeds 1, 2 never (censored, 1440).
    assert c["times_ga"] == [960.0, 1440.0, 1440.0] and c["reached_ga"] == 1
    # Gehan by hand: Mantel scores 75: +5, 90: +3, 180 (censored): -2 | 960: 0,
    # 1440 (censored): -3, -3; MTBO's sum 6 is reached by 2 of the C(6, 3) = 20 splits.
    assert c["gehan_w"] == 6.0 and c["gehan_p"] == pytest.approx(2 / 20)
    assert c["logrank_z"] > 0 and c["logrank_p"] < 0.1
    swapped = analysis.claim_c(tree, mtbo_row="ga_wlt1_b1", ga_row="mtbo_wlt1_b1")
    assert swapped.iloc[0]["logrank_z"] < 0


def test_gehan_does_not_count_a_censored_run_as_sooner() -> None:
    """MTBO runs that never reach the target, censored before GA's runs reach it: no
    evidence that MTBO is sooner (the Mann–Whitney U on censoring times it replaced
    gave p = 0.004 here). Uncensored, it is a rank-sum test: MTBO all sooner is the
    most extreme of C(6, 3) = 20."""
    from codesign.experiments.analysis import _gehan

    censored = np.array([300.0, 310, 320, 330, 340])
    reached = np.array([400.0, 500, 600, 700, 800])
    w, p = _gehan(censored, np.zeros(5, bool), reached, np.ones(5, bool))
    assert w == 0.0 and p > 0.5
    w, p = _gehan(np.array([1.0, 2, 3]), np.ones(3), np.array([4.0, 5, 6]), np.ones(3))
    assert w == 9.0 and p == pytest.approx(1 / 20)
    w, p = _gehan(np.array([1.0]), np.ones(1), np.array([4.0]), np.ones(1))
    assert w == 1.0 and math.isnan(p)  # one run a side: no test


def test_claim_c_first_evaluations_and_a_grid(tree: Path, tmp_path: Path) -> None:
    c = analysis.claim_c(tree).iloc[0]
    # MTBO charges 15 rollouts an iteration, GA 120; no run reaches 0.833 at once.
    assert (c["first_mtbo"], c["first_ga"]) == (15.0, 120.0)
    assert (c["at_first_mtbo"], c["at_first_ga"]) == (0, 0)
    g = analysis.claim_c(tree, grid=120).iloc[0]
    # Reached times round up (90, 75 -> 120), a censoring time down (180 -> 120).
    assert g["times_mtbo"] == [120.0, 120.0, 120.0] and g["reached_mtbo"] == 2
    assert g["times_ga"] == [960.0, 1440.0, 1440.0] and g["reached_ga"] == 1
    assert g["target"] == c["target"] and g["first_mtbo"] == 15.0 and g["grid"] == 120
    assert math.isnan(c["grid"])
    # "ga": each env's GA first evaluation, here the same 120.
    pd.testing.assert_frame_equal(
        analysis.claim_c(tree, grid="ga"), analysis.claim_c(tree, grid=120)
    )
    # Each row reaches the target (0.9) with its first evaluation in one run and later
    # in the other; MTBO's evaluations are smaller: sooner in rollouts, but level on
    # GA's grid of 120.
    for row, seed, hist in (
        ("mtbo_wlt1_b1", 0, [0.9] * BUDGET),
        ("mtbo_wlt1_b1", 1, [0.5] * 9 + [0.9] * (BUDGET - 9)),
        ("ga_wlt1_b1", 0, [0.9] * BUDGET),
        ("ga_wlt1_b1", 1, [0.5] + [0.9] * (BUDGET - 1)),
    ):
        d = tmp_path / "table1" / "VPush" / row
        write_result(d / f"seed{seed}.json", row.split("_")[0], seed, hist, True)
    raw = analysis.claim_c(tmp_path).iloc[0]
    assert raw["times_mtbo"] == [15.0, 150.0] and raw["times_ga"] == [120.0, 240.0]
    assert (raw["at_first_mtbo"], raw["at_first_ga"]) == (1, 1)
    assert raw["logrank_z"] > 0
    level = analysis.claim_c(tmp_path, grid=120).iloc[0]
    assert level["times_mtbo"] == [120.0, 240.0]
    assert level["logrank_z"] == pytest.approx(0.0) and level["logrank_p"] == 0.5
    for bad in (0, -80, math.nan, "GA"):
        with pytest.raises(ValueError, match="grid"):
            analysis.claim_c(tmp_path, grid=bad)


# -- the paper's data and the runner's config agree ----------------------------------
def test_paper_data_matches_runner_config_and_envs() -> None:
    from codesign.envs import env_class

    config = pytest.importorskip("codesign.experiments.config")

    assert [r.name for r in paper.PAPER_ROWS] == list(config.TABLE1_ROWS)
    for r in paper.PAPER_ROWS:
        c = config.TABLE1_ROWS[r.name]
        assert (r.method, r.w_lt1, r.beta) == (c.method, c.w_lt1, c.beta)
        assert r.policy_variant == c.variant
        assert set(paper.PAPER_TABLE1[r.name]) == set(paper.PAPER_ENVS)
    assert [v.name for v in paper.PAPER_VARIANTS] == list(config.VARIANTS)
    for v in paper.PAPER_VARIANTS:
        c = config.VARIANTS[v.name]
        assert v.rob == (c.w_rob is None) and v.pert == (c.disturbance_sigma is None)
    for env_id in paper.PAPER_ENV_IDS:
        short = paper.env_short(env_id)
        assert short == config.short_name(env_id)
        assert (
            paper.PAPER_TRAIN_SIGMA[short]
            == env_class(env_id).default_disturbance_sigma
        )


# -- Table I from the low-noise retests ----------------------------------------------
def _write_retest(root: Path, row: str, seed: int, rates: dict[int, float]) -> None:
    """A retest file of a hand-made run: retested success per iteration in ``rates``
    (the first and last five of 12), or a partial file when ``rates`` is empty."""
    hist = HIST[(row, seed)]
    its = [
        dict(
            iteration=i,
            design=[0.6],
            test_success=y,
            test_success_protocol=hist[i],
        )
        for i, y in rates.items()
    ]
    data: dict = {"unit": {"n": 400, "k": 5}, "complete": bool(rates), "designs": []}
    if rates:
        data.update(
            iterations=its,
            q_s5=float(np.mean([rates[i] for i in range(5)])),
            q_e5=float(np.mean([rates[i] for i in range(7, 12)])),
        )
    path = root / "retest" / "VPush" / row / f"seed{seed}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))


def test_table1_from_retests(tmp_path: Path) -> None:
    root = make_tree(tmp_path / "results")
    ends = [*range(5), *range(7, 12)]
    _write_retest(root, "mtbo_wlt1_b1", 0, {i: 0.7 for i in ends})
    _write_retest(root, "mtbo_wlt1_b1", 1, {i: (0.5 if i < 5 else 0.9) for i in ends})
    _write_retest(root, "mtbo_wlt1_b1", 2, {})  # partial: left out
    re_ = analysis.retest_seeds(root)
    assert list(re_["seed"]) == [0, 1, 2]
    assert list(re_["complete"]) == [True, True, False]
    # The protocol columns are the run's own Q_s5 and Q_e5 (25 rollouts a design).
    s0 = re_[re_["seed"] == 0].iloc[0]
    hist = HIST[("mtbo_wlt1_b1", 0)]
    assert s0["q_s5_protocol"] == pytest.approx(analysis.q_s5(hist))
    assert s0["q_e5_protocol"] == pytest.approx(analysis.q_e5(hist))
    assert math.isnan(re_[re_["seed"] == 2].iloc[0]["q_e5"])

    t = analysis.table1(root, test="retest")
    c = _cell(t, "mtbo_wlt1_b1")
    assert c["n_seeds"] == 2 and c["seeds"] == [0, 1]
    assert c["q_s5_mean"] == pytest.approx(0.6) and c["q_e5_mean"] == pytest.approx(0.8)
    assert c["n_roll_mean"] == pytest.approx((90 + 75) / 2)  # N_roll: from the runs
    assert _cell(t, "ga_wlt1_b1")["n_seeds"] == 0  # no retest there
    # The protocol table is unchanged by the retests beside it.
    assert _cell(analysis.table1(root), "mtbo_wlt1_b1")["n_seeds"] == 3
    with pytest.raises(ValueError, match="test must be"):
        analysis.table1_seeds(root, test="best")


# -- Claim (a) as a 2 x 2 factorial (w x policy) ---------------------------------------
def _factorial_seeds() -> pd.DataFrame:
    """Hand-made per-seed Q_e5 / Q_s5 of GA's four factorial cells on VPush: seeds
    0-2, the off-paper (w < 1, rob0-pert1) cell missing seed 2 and a partial seed 3."""
    q_e5 = {
        "ga_wlt1_b1": [0.80, 0.90, 0.70],  # w < 1, rob1-pert1
        "ga_w1_b1": [0.90, 0.90, 0.80],  # w = 1, rob0-pert1
        "ga_wlt1_b1_rob0": [0.70, 0.80],  # w < 1, rob0-pert1
        "ga_w1_b1_rob1": [0.95, 0.85, 0.85],  # w = 1, rob1-pert1
    }
    rows = [
        dict(env="VPush", row=row, seed=s, complete=True, q_e5=v, q_s5=v / 2)
        for row, vals in q_e5.items()
        for s, v in enumerate(vals)
    ]
    rows.append(
        dict(env="VPush", row="ga_w1_b1", seed=3, complete=False, q_e5=0.0, q_s5=0.0)
    )
    return pd.DataFrame(rows)


def test_factorial_cells_and_contrasts_equal_hand_computed() -> None:
    per_seed = _factorial_seeds()
    cells = analysis.factorial_cells("unused", per_seed=per_seed)
    assert list(cells["method"]) == ["ga"] * 4  # MTBO and BO: no data, no rows
    c = cells.set_index(["w_lt1", "policy"])
    assert c.loc[(True, "rob0-pert1"), "n_seeds"] == 2
    assert c.loc[(False, "rob0-pert1"), "seeds"] == [0, 1, 2]  # partial seed 3 out
    assert c.loc[(False, "rob1-pert1"), "q_e5_mean"] == pytest.approx(2.65 / 3)
    assert c.loc[(True, "rob1-pert1"), "q_s5_mean"] == pytest.approx(0.4)

    eff = analysis.claim_a_factorial("unused", per_seed=per_seed, metrics=("q_e5",))
    e = eff.set_index("contrast")
    assert set(e.index) == set(analysis.FACTORIAL_CONTRASTS)
    # objective | rob1-pert1 = (w<1, rob1) - (w=1, rob1) per seed: -0.15, 0.05, -0.15.
    d = np.array([-0.15, 0.05, -0.15])
    row = e.loc["objective | rob1-pert1"]
    assert row["n"] == 3 and row["diff"] == pytest.approx(d.mean())
    assert row["diff_std"] == pytest.approx(d.std(ddof=1))
    t = d.mean() / (d.std(ddof=1) / math.sqrt(3))
    assert row["t"] == pytest.approx(t)
    assert row["p"] == pytest.approx(2 * stats_t_sf(abs(t), 2))
    # objective | rob0-pert1 over the two seeds with both cells: -0.2, -0.1.
    assert e.loc["objective | rob0-pert1", "n"] == 2
    assert e.loc["objective | rob0-pert1", "diff"] == pytest.approx(-0.15)
    # policy | w=1: 0.05, -0.05, 0.05; the paper's contrast: -0.1, 0, -0.1.
    assert e.loc["policy | w=1", "diff"] == pytest.approx(0.05 / 3)
    assert e.loc["paper's contrast", "diff"] == pytest.approx(-0.2 / 3)
    # Main effects: each side the per-seed mean of its two cells, seeds 0-1 only.
    # objective: seed 0 (0.8+0.7)/2 - (0.95+0.9)/2 = -0.175; seed 1 -0.025.
    assert e.loc["objective (main)", "n"] == 2
    assert e.loc["objective (main)", "diff"] == pytest.approx(-0.1)
    # policy: seed 0 (0.8+0.95)/2 - (0.7+0.9)/2 = 0.075; seed 1 0.025.
    assert e.loc["policy (main)", "diff"] == pytest.approx(0.05)
    # A contrast without spread has no test.
    flat = per_seed.copy()
    flat.loc[flat["row"] == "ga_w1_b1_rob1", "q_e5"] = (
        flat.loc[flat["row"] == "ga_wlt1_b1", "q_e5"].to_numpy() + 0.1
    )
    e2 = analysis.claim_a_factorial("unused", per_seed=flat, metrics=("q_e5",))
    r2 = e2.set_index("contrast").loc["objective | rob1-pert1"]
    assert r2["diff"] == pytest.approx(-0.1) and math.isnan(r2["p"])


def test_row_contrast_pairs_any_rows_by_seed_by_hand() -> None:
    per_seed = pd.concat(
        [
            _factorial_seeds(),
            pd.DataFrame(
                [
                    dict(
                        env="VPush",
                        row="mtbo_w1_b1",
                        seed=s,
                        complete=True,
                        q_e5=v,
                        q_s5=0.1,
                    )
                    for s, v in enumerate([0.70, 0.95, 0.60])
                ]
            ),
        ],
        ignore_index=True,
    )
    # One row against another: the objective | rob1-pert1 contrast of the factorial.
    one = analysis.row_contrast(per_seed, "ga_wlt1_b1", "ga_w1_b1_rob1")
    ref = analysis.claim_a_factorial("unused", per_seed=per_seed, metrics=("q_e5",))
    ref = ref[ref["method"] == "ga"].set_index("contrast").loc["objective | rob1-pert1"]
    assert one["n"] == 3 and one["diff"] == pytest.approx(ref["diff"])
    assert one["p"] == pytest.approx(ref["p"])
    # Across methods, a side of two rows their per-seed mean, seed 3 (partial) out:
    # (ga_w1_b1 + mtbo_w1_b1) / 2 - ga_wlt1_b1 = 0.0, 0.025, -0.0.
    d = np.array([(0.90 + 0.70) / 2 - 0.80, (0.90 + 0.95) / 2 - 0.90, 0.70 - 0.70])
    two = analysis.row_contrast(
        per_seed, ["ga_w1_b1", "mtbo_w1_b1"], "ga_wlt1_b1", env="codesign/VPush-v0"
    )
    assert two["plus"] == "ga_w1_b1 + mtbo_w1_b1" and two["seeds"] == [0, 1, 2]
    assert list(two["by_seed"]) == [0, 1, 2]
    assert list(two["by_seed"].values()) == pytest.approx(list(d))
    assert two["diff"] == pytest.approx(d.mean())
    assert two["diff_std"] == pytest.approx(d.std(ddof=1))
    half = 4.302652729911275 * d.std(ddof=1) / math.sqrt(3)  # t(0.975, 2 dof)
    assert two["ci_low"] == pytest.approx(d.mean() - half)
    assert two["ci_high"] == pytest.approx(d.mean() + half)
    # The off-paper w < 1 cell lacks seed 2; seeds= restricts further.
    assert analysis.row_contrast(per_seed, "ga_wlt1_b1_rob0", "ga_w1_b1")["n"] == 2
    sub = analysis.row_contrast(per_seed, "ga_wlt1_b1", "ga_w1_b1", seeds=[1, 2])
    assert sub["seeds"] == [1, 2] and sub["diff"] == pytest.approx(-0.05)
    one_seed = analysis.row_contrast(per_seed, "ga_wlt1_b1", "ga_w1_b1", seeds=[0])
    assert one_seed["n"] == 1 and math.isnan(one_seed["ci_low"])
    assert math.isnan(one_seed["p"])
    with pytest.raises(ValueError, match="no complete run of row"):
        analysis.row_contrast(per_seed, "bo_w1_b1", "ga_w1_b1")
    with pytest.raises(ValueError, match="both sides"):
        analysis.row_contrast(per_seed, ["ga_w1_b1", "ga_wlt1_b1"], "ga_w1_b1")
    with pytest.raises(ValueError, match="metric"):
        analysis.row_contrast(per_seed, "ga_wlt1_b1", "ga_w1_b1", metric="n_roll")
    with pytest.raises(ValueError, match="at least one row"):
        analysis.row_contrast(per_seed, [], "ga_w1_b1")
    two_envs = pd.concat([per_seed, per_seed.assign(env="Catch")], ignore_index=True)
    with pytest.raises(ValueError, match="pass env="):
        analysis.row_contrast(two_envs, "ga_wlt1_b1", "ga_w1_b1")
    assert analysis.row_contrast(two_envs, "ga_wlt1_b1", "ga_w1_b1", env="Catch")[
        "diff"
    ] == pytest.approx(ref_diff := np.mean([-0.1, 0.0, -0.1]))
    assert ref_diff < 0
    with pytest.raises(ValueError, match="no complete run of env"):
        analysis.row_contrast(per_seed, "ga_wlt1_b1", "ga_w1_b1", env="Scoop")


def test_paired_differences_and_t_interval_by_hand() -> None:
    d = [0.05, -0.01, 0.08, 0.02]
    rec = analysis.paired_differences(d)
    mean, sd = 0.035, float(np.std(d, ddof=1))
    assert rec["n"] == 4 and rec["diff"] == pytest.approx(mean)
    assert rec["diff_std"] == pytest.approx(sd)
    # t = mean / (sd / sqrt(n)); two-sided p from t(3 dof); t(0.975, 3) = 3.18245.
    t = mean / (sd / 2.0)
    assert rec["t"] == pytest.approx(t)
    assert rec["p"] == pytest.approx(2 * stats.t.sf(abs(t), 3))
    half = 3.1824463052837078 * sd / 2.0
    assert rec["ci_low"] == pytest.approx(mean - half)
    assert rec["ci_high"] == pytest.approx(mean + half)
    # A narrower level gives a narrower interval around the same mean.
    lo90, hi90 = analysis.t_interval(mean, sd, 4, level=0.9)
    assert rec["ci_low"] < lo90 < mean < hi90 < rec["ci_high"]
    assert (lo90 + hi90) / 2 == pytest.approx(mean)
    # Elementwise on columns, NaN where fewer than two values.
    lo, hi = analysis.t_interval(
        pd.Series([mean, 0.1]), pd.Series([sd, 0.2]), pd.Series([4, 1])
    )
    assert lo[0] == pytest.approx(rec["ci_low"]) and hi[0] == pytest.approx(
        rec["ci_high"]
    )
    assert math.isnan(lo[1]) and math.isnan(hi[1])
    # No spread: no test; one value: no interval either.
    flat = analysis.paired_differences([0.02, 0.02, 0.02])
    assert flat["diff"] == pytest.approx(0.02) and math.isnan(flat["p"])
    one = analysis.paired_differences([0.3])
    assert one["n"] == 1 and math.isnan(one["ci_low"]) and math.isnan(one["diff_std"])
    with pytest.raises(ValueError, match="one-dimensional"):
        analysis.paired_differences([[0.1, 0.2], [0.3, 0.4]])
    with pytest.raises(ValueError, match="level"):
        analysis.paired_differences(d, level=95)


def test_contrast_difference_by_hand() -> None:
    # Two contrasts' per-seed differences; seed 3 is in one only and is left out.
    a = {"by_seed": {0: 0.10, 1: 0.04, 2: 0.07, 3: 0.5}}
    b = {"by_seed": {0: 0.02, 1: 0.05, 2: 0.01}}
    rec = analysis.contrast_difference(a, b)
    d = [0.08, -0.01, 0.06]
    assert rec["seeds"] == [0, 1, 2]
    assert rec["by_seed"] == pytest.approx(dict(enumerate(d)))
    assert rec["n"] == 3 and rec["diff"] == pytest.approx(np.mean(d))
    t = np.mean(d) / (np.std(d, ddof=1) / np.sqrt(3))
    assert rec["p"] == pytest.approx(2 * stats.t.sf(abs(t), 2))
    lo, hi = analysis.t_interval(np.mean(d), np.std(d, ddof=1), 3)
    assert (rec["ci_low"], rec["ci_high"]) == (pytest.approx(lo), pytest.approx(hi))
    # The same contrast against itself differs by nothing, and has no test.
    same = analysis.contrast_difference(a, a)
    assert same["diff"] == 0.0 and math.isnan(same["p"])
    with pytest.raises(ValueError, match="share no seed"):
        analysis.contrast_difference(a, {"by_seed": {7: 0.1}})


def test_the_strong_factorial_reads_the_strong_cells_only() -> None:
    # The same hand-made cells, renamed to the strong rows, beside training-sigma
    # cells of other values: strong=True reads the former, the default the latter.
    weak = _factorial_seeds()
    strong = weak.assign(row=weak["row"] + "_strong")
    noise = weak.assign(q_e5=0.5, q_s5=0.5)
    both = pd.concat([strong, noise], ignore_index=True)
    cells = analysis.factorial_cells("unused", per_seed=both, strong=True)
    assert set(cells["row"]) == {f"{r}_strong" for r in weak["row"]}
    ref = analysis.factorial_cells("unused", per_seed=weak)
    assert list(cells["q_e5_mean"]) == pytest.approx(list(ref["q_e5_mean"]))
    eff = analysis.claim_a_factorial(
        "unused", per_seed=both, metrics=("q_e5",), strong=True
    )
    ref_eff = analysis.claim_a_factorial("unused", per_seed=weak, metrics=("q_e5",))
    assert list(eff["diff"]) == pytest.approx(list(ref_eff["diff"]))
    assert list(eff["n"]) == list(ref_eff["n"])
    flat = analysis.claim_a_factorial("unused", per_seed=both, metrics=("q_e5",))
    assert flat["diff"].abs().max() == pytest.approx(0.0)  # the training-sigma cells


def _stress_seeds() -> pd.DataFrame:
    """The factorial's hand-made Q_e5 as the retest's σ 0.5 points, plus stress
    points at σ 0.9 (and one partial point, which is left out)."""
    base = _factorial_seeds()
    at_05 = base.assign(sigma=0.5, source="retest").drop(columns="q_s5")
    q_09 = {
        "ga_wlt1_b1": [0.60, 0.70, 0.50],
        "ga_w1_b1": [0.50, 0.60, 0.40],
        "ga_wlt1_b1_rob0": [0.50, 0.80],
        "ga_w1_b1_rob1": [0.55, 0.45, 0.45],
    }
    rows = [
        dict(
            env="VPush",
            row=row,
            seed=s,
            sigma=0.9,
            source="stress",
            complete=True,
            q_e5=v,
        )
        for row, vals in q_09.items()
        for s, v in enumerate(vals)
    ]
    rows.append(
        dict(
            env="VPush",
            row="ga_wlt1_b1_rob0",
            seed=2,
            sigma=0.9,
            source="stress",
            complete=False,
            q_e5=math.nan,
        )
    )
    return pd.concat([at_05, pd.DataFrame(rows)], ignore_index=True)


def test_stress_cells_and_contrasts_equal_hand_computed() -> None:
    per_seed = _stress_seeds()
    cells = analysis.stress_cells("unused", per_seed=per_seed)
    assert list(cells["sigma"]) == [0.5] * 4 + [0.9] * 4
    c = cells.set_index(["sigma", "w_lt1", "policy"])
    assert c.loc[(0.9, True, "rob0-pert1"), "seeds"] == [0, 1]  # partial seed 2 out
    assert c.loc[(0.9, False, "rob0-pert1"), "q_e5_mean"] == pytest.approx(0.5)
    assert c.loc[(0.9, False, "rob0-pert1"), "q_e5_se"] == pytest.approx(0.1 / 3**0.5)
    # At the retest's sigma the cells are the factorial's.
    f = analysis.factorial_cells("unused", per_seed=_factorial_seeds())
    at_05 = cells[cells["sigma"] == 0.5]
    assert list(at_05["q_e5_mean"]) == pytest.approx(list(f["q_e5_mean"]))

    eff = analysis.claim_a_stress("unused", per_seed=per_seed)
    at = {(r.sigma, r.contrast): r for r in eff.itertuples(index=False)}
    assert {k[1] for k in at if k[0] == 0.5} == set(analysis.FACTORIAL_CONTRASTS)
    assert (0.5, "objective (main): change") not in at  # the reference sigma
    # Objective main effect at 0.9, seeds 0-1: 0.55 - 0.525 = 0.025 and
    # 0.75 - 0.525 = 0.225; at 0.5 (the factorial test): -0.175 and -0.025.
    main = at[(0.9, "objective (main)")]
    assert main.n == 2 and main.diff == pytest.approx(0.125)
    change = at[(0.9, "objective (main): change")]
    d = np.array([0.2, 0.25])
    assert change.n == 2 and change.diff == pytest.approx(d.mean())
    t = d.mean() / (d.std(ddof=1) / math.sqrt(2))
    assert change.t == pytest.approx(t)
    assert change.p == pytest.approx(2 * stats_t_sf(abs(t), 1))
    # The paper's contrast at 0.9: 0.1 on every seed, no spread, no test.
    paper_c = at[(0.9, "paper's contrast")]
    assert paper_c.diff == pytest.approx(0.1) and math.isnan(paper_c.p)
    # Another reference sigma: the change is measured from 0.9 (so at 0.5).
    e2 = analysis.claim_a_stress("unused", per_seed=per_seed, reference_sigma=0.9)
    ch = e2[e2["contrast"] == "objective (main): change"]
    assert list(ch["sigma"]) == [0.5] and ch["diff"].iloc[0] == pytest.approx(-0.225)


def test_strong_rows_against_the_training_rows_by_hand() -> None:
    # Per seed: the strong run's retest at its own 0.9 and the paper run's stress
    # point at 0.9; the paper run's retest at 0.5 and other rows must not count.
    def pt(row: str, seed: int, sigma: float, source: str, q: float) -> dict:
        return dict(
            env="VPush", row=row, seed=seed, sigma=sigma, source=source,
            complete=True, n=400, n_designs=1, q_e5=q,
        )  # fmt: skip

    per_seed = pd.DataFrame(
        [
            pt("ga_w1_b1_strong", 0, 0.9, "retest", 0.80),
            pt("ga_w1_b1_strong", 1, 0.9, "retest", 0.70),
            pt("ga_w1_b1_strong", 2, 0.9, "retest", 0.90),  # no partner: left out
            pt("ga_w1_b1", 0, 0.9, "stress", 0.75),
            pt("ga_w1_b1", 1, 0.9, "stress", 0.55),
            pt("ga_w1_b1", 0, 0.5, "retest", 0.99),
            pt("ga_w1_b1", 1, 0.5, "retest", 0.99),
            pt("ga_wlt1_b1", 0, 0.9, "stress", 0.10),
            pt("ga_wlt1_b1_strong", 0, 0.9, "retest", 0.20),
            pt("ga_wlt1_b1_strong", 1, 0.9, "retest", 0.30),
            pt("ga_wlt1_b1", 1, 0.9, "stress", 0.15),
        ]
    )
    # The Table I runs' sigma is their retests', whatever the strong rows' say.
    assert analysis.training_sigmas(per_seed) == {"VPush": 0.5}
    assert analysis.training_sigmas(per_seed[per_seed["sigma"] > 0.5]) == {}
    # A strong factorial row pairs with its factorial row's stress point, and its
    # retest (at 0.9) does not count as a training sigma either.
    fac = pd.DataFrame(
        [
            pt("ga_w1_b1_rob1_strong", 0, 0.9, "retest", 0.60),
            pt("ga_w1_b1_rob1", 0, 0.9, "stress", 0.40),
            pt("ga_w1_b1_rob1", 0, 0.5, "retest", 0.90),
        ]
    )
    with_fac = pd.concat([per_seed, fac], ignore_index=True)
    assert analysis.training_sigmas(with_fac[with_fac["sigma"] > 0.5]) == {}
    f = analysis.strong_vs_training("unused", per_seed=with_fac)
    f = f[f["row"] == "ga_w1_b1_rob1_strong"].iloc[0]
    assert (f.policy, bool(f.w_lt1), f.n) == ("rob1-pert1", False, 1)
    assert f["diff"] == pytest.approx(0.2) and math.isnan(f.p)
    out = analysis.strong_vs_training("unused", per_seed=per_seed)
    assert list(out["row"]) == ["ga_wlt1_b1_strong", "ga_w1_b1_strong"]
    assert list(out["policy"]) == ["rob1-pert1", "rob0-pert1"]
    w1 = out[out["row"] == "ga_w1_b1_strong"].iloc[0]
    d = np.array([0.05, 0.15])
    assert (w1.method, bool(w1.w_lt1), w1.env, w1.sigma, w1.n) == (
        "ga",
        False,
        "VPush",
        0.9,
        2,
    )
    assert w1.mean_strong == pytest.approx(0.75)
    assert w1.mean_training == pytest.approx(0.65)
    assert w1["diff"] == pytest.approx(0.1)
    t = d.mean() / (d.std(ddof=1) / math.sqrt(2))
    assert w1.t == pytest.approx(t) and w1.p == pytest.approx(2 * stats_t_sf(t, 1))
    lt1 = out[out["row"] == "ga_wlt1_b1_strong"].iloc[0]
    assert lt1["diff"] == pytest.approx(0.125) and bool(lt1.w_lt1)
    # claim (a) on the strong rows: the same test as Table I's, other rows.
    table = pd.DataFrame(
        [
            dict(env="VPush", row=r, method="ga", seed=k, complete=True, q_e5=q)
            for r, qs in (
                ("ga_wlt1_b1_strong", (0.6, 0.7, 0.8)),
                ("ga_w1_b1_strong", (0.5, 0.55, 0.6)),
                ("ga_wlt1_b1", (0.0, 0.0, 0.1)),
            )
            for k, q in enumerate(qs)
        ]
    )
    a = analysis.claim_a(
        "unused", per_seed=table, metrics=("q_e5",), pairs=analysis.STRONG_PAIRS
    )
    ga = a[a["method"] == "ga"].iloc[0]
    assert ga["diff"] == pytest.approx(0.15) and ga.n_wlt1 == ga.n_w1 == 3
    res = stats.ttest_ind(
        [0.6, 0.7, 0.8], [0.5, 0.55, 0.6], equal_var=False, alternative="greater"
    )
    assert ga.welch_p == pytest.approx(res.pvalue)
    assert a[a["method"] != "ga"]["n_wlt1"].eq(0).all()


def stats_t_sf(x: float, df: int) -> float:
    from scipy import stats

    return float(stats.t.sf(x, df))


def test_table1_shows_the_paper_rows_unless_asked(tmp_path: Path) -> None:
    root = make_tree(tmp_path / "results")
    src = root / "table1" / "VPush" / "bo_w1_b1"
    dst = root / "table1" / "VPush" / "bo_w1_b1_rob1"
    dst.mkdir()
    for f in src.iterdir():
        (dst / f.name).write_bytes(f.read_bytes())
    t = analysis.table1(root)
    assert list(dict.fromkeys(t["row"])) == [r.name for r in paper.PAPER_ROWS]
    t2 = analysis.table1(root, rows=["bo_w1_b1", "bo_w1_b1_rob1"])
    a, b = _cell(t2, "bo_w1_b1"), _cell(t2, "bo_w1_b1_rob1")
    assert b["n_seeds"] == a["n_seeds"] > 0 and b["q_e5_mean"] == a["q_e5_mean"]
    assert math.isnan(b["paper_q_e5_mean"])  # not a paper row


# -- several results trees read as one -------------------------------------------------
def test_several_trees_read_as_one(tmp_path: Path) -> None:
    """Moving some seeds' files into a second tree changes nothing read from both."""
    rates = {i: 0.7 for i in [*range(5), *range(7, 12)]}
    whole = make_tree(tmp_path / "whole")
    _write_retest(whole, "mtbo_wlt1_b1", 0, rates)
    first = make_tree(tmp_path / "first")
    _write_retest(first, "mtbo_wlt1_b1", 0, rates)
    second = tmp_path / "second"
    moved = 0
    for path in sorted(first.glob("table1/VPush/*/seed[12]*.json")):
        dest = second / path.relative_to(first)
        dest.parent.mkdir(parents=True, exist_ok=True)
        path.rename(dest)
        moved += 1
    retest = first / "retest" / "VPush" / "mtbo_wlt1_b1" / "seed0.json"
    (second / "retest" / "VPush" / "mtbo_wlt1_b1").mkdir(parents=True)
    retest.rename(second / retest.relative_to(first))
    assert moved > 4  # several rows lost seeds 1 and 2 to the second tree

    both = [first, second]
    one = analysis.table1(whole)
    assert analysis.table1(first)["n_seeds"].sum() < one["n_seeds"].sum()
    pd.testing.assert_frame_equal(analysis.table1(both), one)
    pd.testing.assert_frame_equal(
        analysis.table1(both, test="retest"), analysis.table1(whole, test="retest")
    )
    pd.testing.assert_frame_equal(analysis.claim_c(both), analysis.claim_c(whole))
    pd.testing.assert_frame_equal(analysis.claim_a(both), analysis.claim_a(whole))

    with pytest.raises(ValueError, match="seed 0 of table1 is in two results trees"):
        analysis.load_table1_runs([first, whole])
    with pytest.raises(ValueError, match="seed 0 of retest is in two results trees"):
        analysis.retest_seeds([second, whole])
    with pytest.raises(ValueError, match="given twice"):
        analysis.table1([first, str(first)])
    with pytest.raises(ValueError, match="no results tree"):
        analysis.table1_seeds([])


def _write_stress(root: Path, row: str, seed: int, sigma: float, q: float) -> None:
    path = root / "stress" / "Catch" / row / f"seed{seed}" / f"sigma{sigma:.2f}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    data = dict(unit=dict(sigma=sigma, n=400), complete=True, designs=[[1.0]], q_e5=q)
    path.write_text(json.dumps(data))


def test_stress_points_of_several_trees_read_as_one(tmp_path: Path) -> None:
    """Stress points split over two trees read as the same points in one."""
    whole, first, second = (tmp_path / n for n in ("whole", "first", "second"))
    for seed in range(4):
        for row, q in (("ga_wlt1_b1", 0.7), ("ga_w1_b1", 0.6)):
            for sigma in (0.0, 0.9):
                v = q + 0.01 * seed - sigma / 10
                _write_stress(whole, row, seed, sigma, v)
                _write_stress(first if seed < 2 else second, row, seed, sigma, v)
    one = analysis.stress_seeds(whole, with_retest=False)
    assert len(one) == 16 and set(one["seed"]) == {0, 1, 2, 3}
    both = analysis.stress_seeds([first, second], with_retest=False)
    pd.testing.assert_frame_equal(both, one)
    pd.testing.assert_frame_equal(
        analysis.claim_a_stress([first, second]), analysis.claim_a_stress(whole)
    )
    dup = r"ga_wlt1_b1 seed 0 sigma0\.00 is in two results trees"
    with pytest.raises(ValueError, match=dup):
        analysis.stress_seeds([first, whole], with_retest=False)


def test_fig6_points_of_several_trees_read_as_one(tmp_path: Path) -> None:
    """Moving some seeds' sweeps into a second tree changes nothing read from both."""
    whole = make_tree(tmp_path / "whole")
    first = make_tree(tmp_path / "first")
    second = tmp_path / "second"
    moved = sorted(first.glob("fig6/VPush/rob1-pert1/seed[12]")) + sorted(
        first.glob("fig6/VPush/rob0-pert1/seed2")
    )
    for path in moved:
        dest = second / path.relative_to(first)
        dest.parent.mkdir(parents=True, exist_ok=True)
        path.rename(dest)
    assert len(moved) == 3
    one = analysis.fig6_points(whole)
    assert len(analysis.fig6_points(first)) < len(one)
    both = [first, second]
    pd.testing.assert_frame_equal(analysis.fig6_points(both), one)
    pd.testing.assert_frame_equal(
        analysis.fig6_curves(both), analysis.fig6_curves(whole)
    )
    pd.testing.assert_frame_equal(analysis.claim_b(both), analysis.claim_b(whole))
    with pytest.raises(ValueError, match=r"rob1-pert1 seed 1 sigma0\.00 is in two"):
        analysis.fig6_points([second, whole])


def test_mann_whitney_exact_for_small_groups_seeded_random_beyond() -> None:
    """5 + 5 seeds: exact enumeration; 13 + 13 (10.4M splits, which exhausted the
    memory when enumerated): a seeded random permutation test, repeatable and close
    to scipy's exact (no-ties) p-value."""
    from scipy import stats

    def per_seed(n: int, shift: float) -> tuple[pd.DataFrame, float]:
        """The two rows' per-seed values, and scipy's exact one-sided p-value."""
        rng = np.random.default_rng(n)
        wlt1, w1 = rng.normal(0.8 + shift, 0.05, n), rng.normal(0.8, 0.05, n)
        rows = [("mtbo_wlt1_b1", v) for v in wlt1] + [("mtbo_w1_b1", v) for v in w1]
        frame = pd.DataFrame(
            [
                dict(env="Catch", row=r, seed=i % n, complete=True, q_e5=v, q_s5=v)
                for i, (r, v) in enumerate(rows)
            ]
        )
        exact = stats.mannwhitneyu(wlt1, w1, alternative="greater", method="exact")
        return frame, float(exact.pvalue)

    def mwu_p(frame: pd.DataFrame) -> tuple[pd.DataFrame, float]:
        got = analysis.claim_a("unused", per_seed=frame, metrics=("q_e5",))
        return got, got[got["method"] == "mtbo"].iloc[0]["mwu_p"]

    small, exact = per_seed(5, 0.03)
    assert mwu_p(small)[1] == pytest.approx(exact)  # no ties: permutation = exact

    large, exact = per_seed(13, 0.02)
    first, p = mwu_p(large)
    pd.testing.assert_frame_equal(first, mwu_p(large)[0])
    assert 0.0 < p < 1.0
    assert p == pytest.approx(exact, abs=0.005)


# -- where the runs' d_i* land --------------------------------------------------------
_SCOOP_PROBLEM = {
    "env_id": "codesign/Scoop-v0",
    "design_space": {
        "parameters": [
            {"name": "l6", "low": 0.03, "high": 0.06},
            {"name": "kappa", "low": 0.0, "high": 30.0},
        ]
    },
}


def _write_designs(root: Path, row: str, seed: int, designs: list[list[float]]) -> None:
    """A complete Scoop run of ``row`` whose d_i* are ``designs``; test success
    0.8 + 0.04 i at iteration i."""
    path = root / "table1" / "Scoop" / row / f"seed{seed}.json"
    history = [0.8 + 0.04 * i for i in range(len(designs))]
    method = row.split("_")[0]
    write_result(path, method, seed, history, True, designs, problem=_SCOOP_PROBLEM)


def test_final_designs_by_hand(tmp_path: Path) -> None:
    # Six iterations; the last five are 1..5. Bounds within 2% of the range count:
    # 0.0305 is 0.0005 above 0.03 (range 0.03: tolerance 0.0006), 29.5 is 0.5 below 30
    # (tolerance 0.6), 29.0 is not.
    designs = [[0.045, 15.0], [0.045, 15.0], [0.0305, 29.5], [0.06, 0.0], [0.05, 29.0]]
    _write_designs(tmp_path, "mtbo_wlt1_b1", 0, [[0.04, 10.0], *designs])
    _write_designs(tmp_path, "bo_w1_b1_rob1", 3, designs[:2])
    fd = analysis.final_designs(tmp_path)
    m = fd[fd["row"] == "mtbo_wlt1_b1"]
    assert m["iteration"].tolist() == [1, 2, 3, 4, 5]
    assert m["l6"].tolist() == pytest.approx([d[0] for d in designs])
    assert m["kappa"].tolist() == pytest.approx([d[1] for d in designs])
    assert m["test_success"].tolist() == pytest.approx([0.84, 0.88, 0.92, 0.96, 1.0])
    assert m["bounds_hit"].tolist() == [
        "",
        "",
        "l6=low, kappa=high",
        "l6=high, kappa=low",
        "",
    ]
    assert m["at_bound"].tolist() == [False, False, True, True, False]
    assert set(m["w_lt1"]) == {True} and set(m["policy"]) == {"rob1-pert1"}
    b = fd[fd["row"] == "bo_w1_b1_rob1"]  # an off-paper row: w = 1, rob1-pert1
    assert b["seed"].tolist() == [3, 3] and b["method"].tolist() == ["bo", "bo"]
    assert set(b["w_lt1"]) == {False} and set(b["policy"]) == {"rob1-pert1"}
    # k, rows and a tighter tolerance
    one = analysis.final_designs(tmp_path, rows=["mtbo_wlt1_b1"], k=1, bound_tol=0.0)
    assert one["iteration"].tolist() == [5] and not one["at_bound"].any()
    tight = analysis.final_designs(tmp_path, rows=["mtbo_wlt1_b1"], bound_tol=0.01)
    assert tight["bounds_hit"].tolist()[2:4] == ["", "l6=high, kappa=low"]
    for bad in ({"k": 0}, {"k": 1.5}, {"bound_tol": 0.5}, {"bound_tol": -0.1}):
        with pytest.raises(ValueError):
            analysis.final_designs(tmp_path, **bad)
    assert analysis.final_designs(tmp_path, envs=["VPush"]).empty


def test_final_designs_needs_the_recorded_design_space(tree: Path) -> None:
    # The hand-made tree's results record no design space: a clear error, not a guess.
    with pytest.raises(ValueError, match="design space its result records 0"):
        analysis.final_designs(tree)


def _scoop_grid3(
    centre: tuple[list[bool], float],
    corner: tuple[list[bool], float],
    edge: tuple[list[bool], float],
) -> list[tuple[list[float], list[bool], list[float]]]:
    """A 3 x 3 grid over Scoop's box: (successes, q_rob) per kind of design."""
    out = []
    for l6 in (0.03, 0.045, 0.06):
        for kappa in (0.0, 15.0, 30.0):
            on = (l6 != 0.045) + (kappa != 15.0)
            suc, rob = (centre, edge, corner)[on]
            out.append(([l6, kappa], suc, [rob] * len(suc)))
    return out


def test_landscape_statistics_by_hand(tmp_path: Path) -> None:
    # Seed 0: inside 1.0, corners 0.5, edges 0.75; q_rob 0.2 / 0.8 / 0.5.
    ones, half, three = [True] * 4, [True, True, False, False], [True] * 3 + [False]
    write_landscape(tmp_path, 0, _scoop_grid3((ones, 0.2), (half, 0.8), (three, 0.5)))
    # Seed 1: success 1 everywhere (no rank correlation), same q_rob.
    write_landscape(tmp_path, 1, _scoop_grid3((ones, 0.2), (ones, 0.8), (ones, 0.5)))
    # Seed 2: interrupted after two designs; left out of the statistics.
    grid = _scoop_grid3((ones, 0.2), (half, 0.8), (three, 0.5))
    write_landscape(tmp_path, 2, grid[:2], complete=False)
    frame = analysis.landscape(tmp_path)
    assert len(frame) == 9 + 9 + 2
    s0 = frame[frame["seed"] == 0]
    assert s0["l6"].tolist() == pytest.approx([0.03] * 3 + [0.045] * 3 + [0.06] * 3)
    assert s0["n_bounds"].tolist() == [2, 1, 2, 1, 0, 1, 2, 1, 2]
    assert s0["on_boundary"].sum() == 8 and set(s0["n"]) == {4}
    assert s0["q_suc"].tolist() == pytest.approx(
        [0.5, 0.75, 0.5, 0.75, 1.0, 0.75, 0.5, 0.75, 0.5]
    )
    assert frame[frame["seed"] == 2]["complete"].tolist() == [False, False]
    per = analysis.landscape_seeds(frame).set_index("seed")
    assert list(per.index) == [0, 1]
    assert per.loc[0, "n_designs"] == 9 and per.loc[0, "n_boundary"] == 8
    assert per.loc[0, "d_suc"] == pytest.approx(0.625 - 1.0)
    assert per.loc[0, "d_suc_corner"] == pytest.approx(-0.5)
    assert per.loc[0, "d_suc_edge"] == pytest.approx(-0.25)
    assert per.loc[0, "d_rob"] == pytest.approx(0.65 - 0.2)
    assert per.loc[0, "d_rob_corner"] == pytest.approx(0.6)
    assert per.loc[0, "d_rob_edge"] == pytest.approx(0.3)
    assert per.loc[0, "rho"] == pytest.approx(-1.0)  # q_rob and success: reversed
    assert per.loc[1, "d_suc"] == 0.0 and math.isnan(per.loc[1, "rho"])
    assert len(analysis.landscape_seeds(frame, complete_only=False)) == 3
    eff = analysis.landscape_effects(frame).set_index("statistic")
    assert list(eff.index) == list(analysis.LANDSCAPE_STATISTICS)
    # d_suc over seeds 0 and 1: -0.375 and 0: mean -0.1875, t = -1 with 1 df, p = 0.5.
    assert eff.loc["d_suc", "n"] == 2
    assert eff.loc["d_suc", "mean"] == pytest.approx(-0.1875)
    assert eff.loc["d_suc", "t"] == pytest.approx(-1.0)
    assert eff.loc["d_suc", "p"] == pytest.approx(0.5)
    # d_rob is 0.45 on both seeds: no spread, no test.
    assert eff.loc["d_rob", "mean"] == pytest.approx(0.45)
    assert math.isnan(eff.loc["d_rob", "p"])
    assert eff.loc["rho", "n"] == 1 and math.isnan(eff.loc["rho", "p"])
    only0 = analysis.landscape_effects(frame, seeds=[0]).set_index("statistic")
    assert only0.loc["d_suc", "n"] == 1
    # A landscape of the same policy at another sigma is a cell of its own.
    write_landscape(
        tmp_path, 0, _scoop_grid3((half, 0.2), (ones, 0.8), (ones, 0.5)), sigma=0.6
    )
    both = analysis.landscape(tmp_path)
    assert set(both["variant"]) == {"rob1-pert1"}
    assert both.groupby("sigma").size().to_dict() == {0.1: 20, 0.6: 9}
    assert both.groupby("sigma")["default_sigma"].all().to_dict() == {
        0.1: True,
        0.6: False,
    }
    eff2 = analysis.landscape_effects(both).set_index(["sigma", "statistic"])
    assert eff2.loc[(0.1, "d_suc"), "mean"] == pytest.approx(-0.1875)  # unchanged
    assert eff2.loc[(0.6, "d_suc"), "mean"] == pytest.approx(0.5)  # 1.0 - 0.5
    assert eff2.loc[(0.6, "rho"), "n"] == 1
    assert set(analysis.landscape_means(both)["sigma"]) == {0.1, 0.6}
    none = analysis.landscape(tmp_path, variants=["rob0-pert1"])
    assert none.empty and "env" in none[none["complete"]].columns
    assert analysis.landscape_effects(none).empty
    assert analysis.landscape_means(none).empty
    # The mean landscape over the complete seeds, with S_w.
    assert analysis.landscape_coordinates(frame) == ["l6", "kappa"]
    means = analysis.landscape_means(frame, w=0.5)
    assert len(means) == 9 and set(means["n_seeds"]) == {2}
    corner = means.iloc[0]
    assert (corner["l6"], corner["kappa"], corner["n_bounds"]) == (0.03, 0.0, 2)
    assert corner["q_suc"] == pytest.approx(0.75)
    assert corner["q_suc_std"] == pytest.approx(np.std([0.5, 1.0], ddof=1))
    assert corner["s_w"] == pytest.approx(0.5 * 0.75 + 0.5 * 0.8)
    assert "s_w" not in analysis.landscape_means(frame).columns
    peaks = analysis.landscape_peaks(frame, w=0.5).set_index("peak_of")
    assert list(peaks.index) == ["q_suc", "q_rob", "s_w"]
    # success: the centre (1.0 on both seeds); q_rob: the first corner (0.8)
    assert (peaks.loc["q_suc", "l6"], peaks.loc["q_suc", "kappa"]) == (0.045, 15.0)
    assert peaks.loc["q_suc", "q_suc"] == 1.0 and peaks.loc["q_suc", "n_bounds"] == 0
    assert (peaks.loc["q_rob", "l6"], peaks.loc["q_rob", "kappa"]) == (0.03, 0.0)
    # S_0.5: centre 0.6, corners (0.75 + 0.8) / 2 = 0.775, edges (0.875 + 0.5) / 2
    assert peaks.loc["s_w", "q_rob"] == pytest.approx(0.8)
    assert list(analysis.landscape_peaks(frame)["peak_of"]) == ["q_suc", "q_rob"]
    with pytest.raises(ValueError, match="w must lie"):
        analysis.landscape_means(frame, w=2.0)


def test_landscape_cross_by_hand(tmp_path: Path) -> None:
    ones, half, three = [True] * 4, [True, True, False, False], [True] * 3 + [False]
    # The default landscape: q_rob 0.2 inside, 0.5 on edges, 0.8 at corners, success
    # the reverse (1.0 / 0.75 / 0.5); seed 1 like seed 0.
    for seed in (0, 1):
        write_landscape(
            tmp_path, seed, _scoop_grid3((ones, 0.2), (half, 0.8), (three, 0.5))
        )
    # Stream 1 at sigma 0.6: success rises outward (0.5 / 0.75 / 1.0), q_rob flat.
    # Seed 0 has every design, seed 1 only the first four, seed 2 has no partner.
    strong = _scoop_grid3((half, 0.4), (ones, 0.4), (three, 0.4))
    write_landscape(tmp_path, 0, strong, sigma=0.6, stream=1)
    write_landscape(tmp_path, 1, strong[:4], sigma=0.6, stream=1)
    write_landscape(tmp_path, 2, strong, sigma=0.6, stream=1)
    frame = analysis.landscape(tmp_path)
    assert frame.groupby("stream").size().to_dict() == {0: 18, 1: 22}
    # An env named twice (id and short name) is read once.
    twice = analysis.landscape(tmp_path, envs=["Scoop", "codesign/Scoop-v0"])
    assert twice.equals(frame)
    base = frame[frame["stream"] == 0]
    other = frame[frame["stream"] == 1]
    cross = analysis.landscape_cross(base, other).set_index("seed")
    assert list(cross.index) == [0, 1]  # seed 2 is in one frame only
    assert cross.loc[0, "n_designs"] == 9
    assert cross.loc[0, "rho"] == pytest.approx(1.0)  # the same ranks, ties included
    # Seed 1's four shared designs, in grid order (0.03, 0), (0.03, 15), (0.03, 30),
    # (0.045, 0): corner, edge, corner, edge; q_rob 0.8 0.5 0.8 0.5 and success
    # 1.0 0.75 1.0 0.75, again the same ranks.
    assert cross.loc[1, "n_designs"] == 4 and cross.loc[1, "rho"] == pytest.approx(1.0)
    # One frame twice: landscape_seeds' rho.
    same = analysis.landscape_cross(base, base).set_index("seed")
    seeds = analysis.landscape_seeds(base).set_index("seed")
    assert same["rho"].tolist() == pytest.approx(seeds["rho"].tolist())
    assert same.loc[0, "rho"] == pytest.approx(-1.0)
    # Flat q_rob: no correlation.
    assert math.isnan(analysis.landscape_cross(other, base).loc[0, "rho"])
    # Other measures: success against success across the streams (inside 1.0, edges
    # 0.75, corners 0.5 against 0.5 / 0.75 / 1.0: reversed ranks), a frame's success
    # against itself, its success against its own q_rob (the default's ρ), and the
    # flat q_rob against q_rob.
    suc = analysis.landscape_cross(base, other, x="q_suc", y="q_suc").set_index("seed")
    assert suc.loc[0, "rho"] == pytest.approx(-1.0) and suc.loc[0, "n_designs"] == 9
    itself = analysis.landscape_cross(base, base, x="q_suc", y="q_suc")
    assert itself["rho"].tolist() == pytest.approx([1.0, 1.0])
    swapped = analysis.landscape_cross(base, base, x="q_suc", y="q_rob")
    assert swapped["rho"].tolist() == pytest.approx(same["rho"].tolist())
    flat = analysis.landscape_cross(other, other, x="q_rob", y="q_rob")
    assert flat["rho"].isna().all()
    with pytest.raises(ValueError, match="x must be one of"):
        analysis.landscape_cross(base, other, x="success")
    # Two landscapes of one env in a frame would be paired wrongly: refused.
    with pytest.raises(ValueError, match="one landscape"):
        analysis.landscape_cross(frame, base)
    # The stream is a cell of its own in the effects.
    eff = analysis.landscape_effects(frame)
    assert sorted(set(zip(eff["sigma"], eff["stream"], strict=True))) == [
        (0.1, 0),
        (0.6, 1),
    ]
    # The seed test: scipy's one-sample t against 0, NaN left out.
    got = analysis.seed_test([0.5, -0.25, 1.0, math.nan])
    ref = stats.ttest_1samp([0.5, -0.25, 1.0], 0.0)
    assert got["n"] == 3 and got["mean"] == pytest.approx(1.25 / 3)
    assert got["t"] == pytest.approx(ref.statistic)
    assert got["p"] == pytest.approx(ref.pvalue)
    assert got["std"] == pytest.approx(np.std([0.5, -0.25, 1.0], ddof=1))
    assert math.isnan(analysis.seed_test([0.3])["p"])


def test_landscape_of_a_sub_box_is_a_cell_of_its_own(tmp_path: Path) -> None:
    # A sub-box landscape on the same stream as the whole box's: a cell of its own
    # (never pooled with it), labelled by its box; its designs all sit on the l6
    # bound it holds, and it pairs with the whole box's on the designs both hold.
    ones, half = [True] * 4, [True, True, False, False]
    write_landscape(tmp_path, 0, _scoop_grid3((ones, 0.2), (half, 0.8), (ones, 0.5)))
    line = [
        ([0.06, k], suc, [rob] * 4)
        for k, suc, rob in [
            (0.0, half, 0.8),
            (7.5, ones, 0.6),
            (15.0, ones, 0.5),
            (22.5, half, 0.3),
            (30.0, half, 0.1),
        ]
    ]
    write_landscape(tmp_path, 0, line, box=[("l6", 0.06, 0.06)])
    frame = analysis.landscape(tmp_path)
    assert frame.groupby("box").size().to_dict() == {"": 9, "l6=0.06": 5}
    sub = frame[frame["box"] == "l6=0.06"]
    assert sub["n_bounds"].tolist() == [2, 1, 1, 1, 2]  # l6 = 0.06 is a bound
    assert sub["kappa"].tolist() == [0.0, 7.5, 15.0, 22.5, 30.0]
    per = analysis.landscape_seeds(frame).set_index("box")
    assert per.loc["", "n_designs"] == 9 and per.loc["l6=0.06", "n_designs"] == 5
    # q_rob 0.8 0.6 0.5 0.3 0.1 against success 0.5 1 1 0.5 0.5: Spearman by hand.
    ref = stats.spearmanr([0.8, 0.6, 0.5, 0.3, 0.1], [0.5, 1, 1, 0.5, 0.5]).statistic
    assert per.loc["l6=0.06", "rho"] == pytest.approx(ref)
    means = analysis.landscape_means(frame)
    assert means.groupby("box").size().to_dict() == {"": 9, "l6=0.06": 5}
    with pytest.raises(ValueError, match="stream, box"):
        analysis.landscape_cross(frame, sub)
    whole = frame[frame["box"] == ""]
    # Shared designs (0.06, 0), (0.06, 15), (0.06, 30): whole-box q_rob 0.8 0.5 0.8
    # (corner, edge, corner) against the line's success 0.5 1 0.5.
    cross = analysis.landscape_cross(whole, sub)
    assert cross["n_designs"].tolist() == [3]
    assert cross["rho"].iloc[0] == pytest.approx(-1.0)


def test_landscape_trend_by_hand(tmp_path: Path) -> None:
    # Success along kappa on a line of the box: 1, 1, 0.5, 0.5, 0 -> falls; seed 1
    # constant (no rho); seed 2 partial (left out unless asked for).
    ones, half, none = [True] * 4, [True, True, False, False], [False] * 4
    kappas = (0.0, 7.5, 15.0, 22.5, 30.0)
    box = [("l6", 0.06, 0.06)]
    falls = [ones, ones, half, half, none]
    write_landscape(
        tmp_path,
        0,
        [
            ([0.06, k], s, [r] * 4)
            for k, s, r in zip(kappas, falls, (1, 2, 3, 4, 5), strict=True)
        ],
        box=box,
    )
    write_landscape(
        tmp_path, 1, [([0.06, k], ones, [0.5] * 4) for k in kappas], box=box
    )
    write_landscape(
        tmp_path,
        2,
        [([0.06, k], ones, [0.5] * 4) for k in kappas[:2]],
        box=box,
        complete=False,
    )
    frame = analysis.landscape(tmp_path)
    got = analysis.landscape_trend(frame, "kappa").set_index("seed")
    assert list(got.index) == [0, 1] and set(got["box"]) == {"l6=0.06"}
    ref = stats.spearmanr(kappas, [1, 1, 0.5, 0.5, 0]).statistic
    assert got.loc[0, "rho"] == pytest.approx(ref) and ref < -0.9
    assert got.loc[0, "n_designs"] == 5 and math.isnan(got.loc[1, "rho"])
    rob = analysis.landscape_trend(frame, "kappa", y="q_rob").set_index("seed")
    assert rob.loc[0, "rho"] == pytest.approx(1.0)
    # Along the held coordinate there is no trend to read.
    assert analysis.landscape_trend(frame, "l6")["rho"].isna().all()
    assert len(analysis.landscape_trend(frame, "kappa", complete_only=False)) == 3
    with pytest.raises(ValueError, match="not a design coordinate"):
        analysis.landscape_trend(frame, "width")
    with pytest.raises(ValueError, match="y must be one of"):
        analysis.landscape_trend(frame, "kappa", y="s_w")


def test_iteration_windows_and_their_contrast_by_hand(tree: Path) -> None:
    curves = analysis.iteration_seeds(tree, envs=["VPush"], rows=["mtbo_w1_b1"])
    assert set(curves["row"]) == {"mtbo_w1_b1"} and set(curves["method"]) == {"mtbo"}
    assert len(curves) == 3 * BUDGET + 4  # seeds 0-2 whole, seed 3 stopped at 4
    s1 = curves[curves["seed"] == 1].sort_values("iteration")
    assert list(s1["test_success"]) == pytest.approx(HIST[("mtbo_w1_b1", 1)])
    assert list(s1["rollouts_total"]) == [15 * (i + 1) for i in range(BUDGET)]
    assert not curves.loc[curves["seed"] == 3, "complete"].any()

    rows = ["mtbo_wlt1_b1", "mtbo_w1_b1"]
    both = analysis.iteration_seeds(tree, envs=["VPush"], rows=rows)
    means = analysis.window_means(both, {"early": (2, 5), "end": (7, 12)})
    m = means.set_index(["row", "seed"])
    h = HIST[("mtbo_wlt1_b1", 0)]
    assert m.loc[("mtbo_wlt1_b1", 0), "early"] == pytest.approx(np.mean(h[2:5]))
    assert m.loc[("mtbo_wlt1_b1", 0), "end"] == pytest.approx(np.mean(h[7:12]))
    # The partial seed 3 has iterations 2-3 of the early window and none of the end.
    assert m.loc[("mtbo_w1_b1", 3), "early"] == pytest.approx(0.2)
    assert math.isnan(m.loc[("mtbo_w1_b1", 3), "end"])
    # The end window of a 12-iteration run is Q_e5's: the same as table1_seeds'.
    per_seed = analysis.table1_seeds(tree, envs=["VPush"]).set_index(["row", "seed"])
    for key in [("mtbo_wlt1_b1", s) for s in range(3)]:
        assert m.loc[key, "end"] == pytest.approx(per_seed.loc[key, "q_e5"])
    # A window is a metric of row_contrast: w < 1 minus w = 1 early, seeds 0-2 (the
    # partial seed 3 out): per seed the means of iterations 2-4.
    d = [
        np.mean(HIST[("mtbo_wlt1_b1", s)][2:5]) - np.mean(HIST[("mtbo_w1_b1", s)][2:5])
        for s in range(3)
    ]
    c = analysis.row_contrast(means, "mtbo_wlt1_b1", "mtbo_w1_b1", metric="early")
    assert c["seeds"] == [0, 1, 2] and c["diff"] == pytest.approx(np.mean(d))
    assert c["diff_std"] == pytest.approx(np.std(d, ddof=1))
    with pytest.raises(ValueError, match="start < stop"):
        analysis.window_means(both, {"w": (5, 5)})
    with pytest.raises(ValueError, match="column name"):
        analysis.window_means(both, {"seed": (0, 5)})
    with pytest.raises(ValueError, match="not a column"):
        analysis.row_contrast(means, "mtbo_wlt1_b1", "mtbo_w1_b1", metric="late")


def test_window_frame_is_one_row_a_run_and_joins_the_retest_by_hand() -> None:
    def win(row, method, seed, window, mean, proto, done=True):
        start, stop = (int(x) for x in window.split("-"))
        return dict(
            env="Catch", row=row, method=method, seed=seed, start=start, stop=stop,
            window=window, complete=done, n=400, n_designs=3,
            mean=mean if done else math.nan, mean_protocol=proto,
        )  # fmt: skip

    windows = pd.DataFrame(
        [
            win("mtbo_wlt1_b1", "mtbo", 0, "5-15", 0.90, 0.88),
            win("mtbo_wlt1_b1", "mtbo", 0, "15-25", 0.92, 0.96),
            win("ga_w1_b1", "ga", 0, "5-15", 0.80, 0.84),
            win("ga_w1_b1", "ga", 0, "15-25", 0.85, 0.80, done=False),
            win("ga_w1_b1", "ga", 1, "5-15", 0.70, 0.72),
        ]
    )
    wide = analysis.window_frame(windows)
    # Two rows of two methods: three runs, not every row under every method.
    assert len(wide) == 3
    got = wide.set_index(["row", "seed"])
    assert got.loc[("mtbo_wlt1_b1", 0), "5-15"] == 0.90
    assert got.loc[("mtbo_wlt1_b1", 0), "method"] == "mtbo"
    assert bool(got.loc[("mtbo_wlt1_b1", 0), "complete"])
    assert not bool(got.loc[("ga_w1_b1", 0), "complete"])  # a partial window
    assert math.isnan(got.loc[("ga_w1_b1", 1), "15-25"])  # a window it lacks
    proto = analysis.window_frame(windows, value="mean_protocol")
    assert proto.set_index(["row", "seed"]).loc[("ga_w1_b1", 0), "15-25"] == 0.80
    retest = pd.DataFrame(
        [
            dict(env="Catch", row="mtbo_wlt1_b1", seed=0, complete=True, q_s5=0.7,
                 q_e5=0.95, q_s5_protocol=0.68, q_e5_protocol=1.0),
            dict(env="Catch", row="ga_w1_b1", seed=1, complete=False, q_s5=math.nan,
                 q_e5=math.nan, q_s5_protocol=0.6, q_e5_protocol=0.76),
        ]
    )  # fmt: skip
    joined = analysis.window_frame(windows, retest=retest).set_index(["row", "seed"])
    # ga_w1_b1 seed 0 has no retest: left out; seed 1's retest is partial.
    assert sorted(joined.index) == [("ga_w1_b1", 1), ("mtbo_wlt1_b1", 0)]
    assert joined.loc[("mtbo_wlt1_b1", 0), "q_e5"] == 0.95
    assert bool(joined.loc[("mtbo_wlt1_b1", 0), "complete"])
    assert not bool(joined.loc[("ga_w1_b1", 1), "complete"])
    both = analysis.window_frame(windows, value="mean_protocol", retest=retest)
    both = both.set_index(["row", "seed"])
    assert both.loc[("mtbo_wlt1_b1", 0), "q_e5"] == 1.0
    assert both.loc[("ga_w1_b1", 1), "q_s5"] == 0.6
    assert both.loc[("mtbo_wlt1_b1", 0), "5-15"] == 0.88
    with pytest.raises(ValueError, match="mean_protocol"):
        analysis.window_frame(windows, value="q_e5")
