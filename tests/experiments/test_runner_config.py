"""Experiment configs and plans: presets, validation messages, units and their deps."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from codesign.envs import env_class
from codesign.experiments import (
    FACTORIAL_ROWS,
    FIG6_SIGMAS,
    STRESS_SIGMAS,
    STRONG_FACTORIAL_ROWS,
    STRONG_ROWS,
    STRONG_SIGMAS,
    DesignSettings,
    DesignUnit,
    LandscapeSettings,
    LandscapeUnit,
    RetestUnit,
    StressUnit,
    SweepSettings,
    SweepUnit,
    Table1Row,
    TrainingSettings,
    TrainUnit,
    experiment_config,
    factorial_rows,
    plan_experiment,
)
from codesign.experiments.config import DESIGN_ROWS
from codesign.experiments.design import PAPER_SETTINGS
from codesign.experiments.units import (
    UnitConfigError,
    box_label,
    landscape_box,
    landscape_grid,
)


@pytest.mark.parametrize(
    ("args", "kwargs", "match"),
    [
        (("fig8",), {}, "unknown experiment kind 'fig8'"),
        (("fig5", "huge"), {}, "unknown preset 'huge'"),
        (("fig5", "smoke"), {"envs": ["Pong"]}, "unknown environment 'Pong'"),
        (("fig5", "smoke"), {"seeds": []}, "seeds is empty"),
        (("fig5", "smoke"), {"seeds": [0, 0]}, "repeat a seed"),
        (("fig5", "smoke"), {"seeds": [-1]}, "seeds must be integers >= 0"),
        (("fig5", "smoke"), {"envs": []}, "envs is empty"),
        (("fig6", "smoke"), {"variants": ["rob2"]}, "unknown variants"),
        (("table1", "smoke"), {"rows": ["sgd_w1_b1"]}, "unknown rows"),
        (("fig7", "smoke"), {"rows": ["ga_w1_b1"]}, "fig7 reads the Table I rows"),
        (("table1", "smoke"), {"rows": []}, "rows is empty"),
        (("factorial", "smoke"), {"rows": ["ga_w1_b1_rob2"]}, "unknown rows"),
        (("table1", "smoke"), {"sigmas": [0.9]}, "sigmas applies to kinds fig6"),
        (("stress", "smoke"), {"sigmas": [-0.5]}, "finite values >= 0"),
        (("fig6", "smoke"), {"sigmas": []}, "is empty"),
        (("fig6", "smoke"), {"variants": []}, "variants is empty"),
        (("fig5", "smoke"), {"method_configs": {}}, "method_configs applies to"),
        (("table1", "smoke"), {"method_configs": {"sgd": {}}}, "unknown methods"),
        (
            ("table1", "smoke"),
            {"method_configs": {"mtbo": {"rnak": 2}}},
            r"fields \['rnak'\] that MTBOConfig does not; it has \['n_init', 'rank'",
        ),
        (
            ("table1", "smoke"),
            {"method_configs": {"ga": {"mutation_rate": 2.0}}},
            r"method_configs\['ga'\]: mutation_rate",
        ),
    ],
)
def test_bad_configs_say_what_to_do(args: tuple, kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        experiment_config(*args, **kwargs)


def test_settings_validate() -> None:
    with pytest.raises(ValueError, match="equal at 2 decimals"):
        SweepSettings(sigmas={"codesign/VPush-v0": (0.101, 0.104)})
    with pytest.raises(ValueError, match="rollouts_per_point"):
        SweepSettings(rollouts_per_point=0)
    with pytest.raises(ValueError, match="may not set 'seed'"):
        TrainingSettings(overrides={"seed": 3})
    with pytest.raises(ValueError, match="unknown PPO preset"):
        TrainingSettings(ppo_preset="tiny")
    with pytest.raises(ValueError, match="unknown policy variant 'rob2'"):
        Table1Row("ga", True, 1.0, policy="rob2")
    env = "codesign/VPush-v0"
    for bad, match in (
        ((), "non-empty list of distinct"),
        ((0.5, 0.501), "non-empty list of distinct"),
        ((-0.1,), "finite values >= 0"),
        ((float("nan"),), "finite values >= 0"),
        (("0.5",), "must hold numbers"),
    ):
        with pytest.raises(ValueError, match=match):
            DesignSettings(stress_sigmas={env: bad})
    with pytest.raises(ValueError, match="sigma must be a number >= 0"):
        StressUnit(
            env_id=env,
            row="ga_w1_b1",
            seed=0,
            n=4,
            design_key="a",
            train_key="b",
            sigma=-1.0,
        )


def test_presets_hold_the_paper_budgets() -> None:
    paper = experiment_config("table1", "paper")
    assert paper.seeds == (0, 1, 2, 3, 4) and len(paper.envs) == 4
    frames = {
        e: paper.training.ppo_config(e, "rob1-pert1", 0).total_frames
        for e in paper.envs
    }
    assert frames == {
        "codesign/Catch-v0": 5_000_000,
        "codesign/VPush-v0": 2_500_000,
        "codesign/PandaUPush-v0": 1_000_000,
        "codesign/Scoop-v0": 500_000,
    }
    for e in paper.envs:
        assert paper.design.budget(e, "mtbo") == PAPER_SETTINGS[e].iterations
        assert paper.design.n_rollouts[e] == PAPER_SETTINGS[e].n_rollouts
    assert FIG6_SIGMAS["codesign/VPush-v0"] == tuple(k / 10 for k in range(10))
    assert FIG6_SIGMAS["codesign/Scoop-v0"][-1] == 2.4
    assert len(FIG6_SIGMAS["codesign/Scoop-v0"]) == 9
    assert FIG6_SIGMAS["codesign/PandaUPush-v0"][-1] == 3.6
    assert paper.sweep.rollouts_per_point == 50
    smoke = experiment_config("fig6", "smoke")
    assert smoke.envs == ("codesign/VPush-v0",) and smoke.seeds == (0, 1)
    assert smoke.sweep.sigmas["codesign/VPush-v0"] == (0.0, 0.5)
    assert (
        smoke.training.ppo_config("codesign/VPush-v0", "rob0-pert0", 1).total_frames
        == 2048
    )


def test_plans_have_their_units_and_dependencies() -> None:
    fig6 = plan_experiment("fig6", "smoke")
    train = [u for u in fig6.units if isinstance(u, TrainUnit)]
    points = [u for u in fig6.units if isinstance(u, SweepUnit)]
    assert len(train) == 8 and len(points) == 16
    assert fig6.units[: len(train)] == tuple(train)  # training first
    rob0 = next(u for u in train if u.variant == "rob0-pert0" and u.seed == 1)
    assert (rob0.ppo.w_rob, rob0.ppo.disturbance_sigma, rob0.ppo.seed) == (0.0, 0.0, 1)
    assert points[0].deps == ("fig5/VPush/rob1-pert1/seed0",)
    assert points[0].key == "fig6/VPush/rob1-pert1/seed0/sigma0.00"

    table1 = plan_experiment("table1", "smoke")
    runs = [u for u in table1.units if isinstance(u, DesignUnit)]
    assert len(runs) == 14
    assert {u.key for u in table1.units if isinstance(u, TrainUnit)} == {
        f"fig5/VPush/{v}/seed{k}" for v in ("rob1-pert1", "rob0-pert1") for k in (0, 1)
    }
    for u in runs:
        if "_w1_" in u.row:
            assert u.w == 1.0 and u.deps == (f"fig5/VPush/rob0-pert1/seed{u.seed}",)
        else:
            assert u.w == PAPER_SETTINGS[u.env_id].w < 1
            assert u.deps == (f"fig5/VPush/rob1-pert1/seed{u.seed}",)
    assert {u.budget for u in runs} == {6} and {u.n_rollouts for u in runs} == {2}

    fig7 = plan_experiment("fig7", "smoke", seeds=[3])
    assert [u.key for u in fig7.units] == [
        "fig5/VPush/rob1-pert1/seed3",
        "table1/VPush/mtbo_wlt1_b1/seed3",
    ]
    # The same unit is the same config whichever kind plans it.
    t = next(u for u in table1.units if u.key == "table1/VPush/mtbo_wlt1_b1/seed0")
    f = next(u for u in plan_experiment("fig7", "smoke").units if u.key == t.key)
    assert t.describe() == f.describe()

    # retest: table1's units, then one retest per run, reading that run.
    retest = plan_experiment("retest", "smoke")
    assert retest.units[: len(table1.units)] == table1.units
    tests = retest.units[len(table1.units) :]
    assert len(tests) == 14 and all(isinstance(u, RetestUnit) for u in tests)
    by_key = {u.key: u for u in runs}
    for u in tests:
        assert isinstance(u, RetestUnit)
        run = by_key[u.deps[0]]
        assert (u.row, u.seed, u.env_id) == (run.row, run.seed, run.env_id)
        assert u.train_key == run.train_key and u.n == 4 and u.k == 5
        assert u.key == f"retest/VPush/{u.row}/seed{u.seed}"
    paper_retest = plan_experiment("retest", "paper", envs=["Catch"], seeds=[0])
    assert {u.n for u in paper_retest.units if isinstance(u, RetestUnit)} == {400}

    # factorial: per method at beta = 1, the two paper rows (Table I's own units)
    # and two off-paper rows pairing each w with the other policy; all retested.
    fact = plan_experiment("factorial", "smoke", seeds=[0])
    fruns = {u.row: u for u in fact.units if isinstance(u, DesignUnit)}
    assert len(fruns) == 12
    t1 = {u.key: u for u in plan_experiment("table1", "smoke", seeds=[0]).units}
    for row, u in fruns.items():
        policy = "rob1-pert1" if row.endswith(("_wlt1_b1", "_rob1")) else "rob0-pert1"
        assert u.deps == (f"fig5/VPush/{policy}/seed0",), row
        assert (u.w < 1) == ("_wlt1_" in row) and u.beta == 1.0
        if u.key in t1:  # a paper row: the same unit as Table I's
            assert u.describe() == t1[u.key].describe()
    assert set(fruns) - {u.row for u in t1.values() if isinstance(u, DesignUnit)} == {
        f"{m}_{c}" for m in ("mtbo", "bo", "ga") for c in ("wlt1_b1_rob0", "w1_b1_rob1")
    }
    ftests = [u for u in fact.units if type(u) is RetestUnit]
    assert {u.row for u in ftests} == set(fruns) and {u.n for u in ftests} == {4}

    # stress: the factorial's units, then a test of each run at each stress sigma
    # (the retest's rollouts: n, evaluator seed), after everything it reads.
    stress = plan_experiment("stress", "smoke", seeds=[0])
    n_fact = len(fact.units)
    assert [u.key for u in stress.units[:n_fact]] == [u.key for u in fact.units]
    points = stress.units[n_fact:]
    assert all(isinstance(u, StressUnit) for u in points)
    assert len(points) == 12 * len(STRESS_SIGMAS["codesign/VPush-v0"])
    for u in points:
        assert isinstance(u, StressUnit)
        run = fruns[u.row]
        assert u.deps == (run.key,) and u.train_key == run.deps[0]
        assert u.key == f"stress/VPush/{u.row}/seed0/sigma{u.sigma:.2f}"
        d = u.describe()
        assert d["kind"] == "stress" and d["sigma"] == u.sigma and u.n == 4
        assert (
            d["evaluator_seed"]
            == RetestUnit(
                **{
                    f: getattr(u, f)
                    for f in ("env_id", "row", "seed", "n", "design_key", "train_key")
                }
            ).describe()["evaluator_seed"]
        )
    assert {u.sigma for u in points} == {0.0, 0.9}
    # --sigmas: the stress tests (or Fig. 6 points) at the given sigma only.
    only = plan_experiment("stress", "smoke", seeds=[0], sigmas=[0.9])
    assert {u.sigma for u in only.units if isinstance(u, StressUnit)} == {0.9}
    fig6 = plan_experiment("fig6", "smoke", seeds=[0], sigmas=[0.3])
    assert {u.sigma for u in fig6.units if isinstance(u, SweepUnit)} == {0.3}
    paper_stress = plan_experiment("stress", "paper", envs=["Scoop"], seeds=[0])
    assert {u.sigma for u in paper_stress.units if isinstance(u, StressUnit)} == {
        0.0,
        2.4,
    }

    paper = plan_experiment("fig6", "paper")
    assert sum(isinstance(u, TrainUnit) for u in paper.units) == 80
    assert sum(isinstance(u, SweepUnit) for u in paper.units) == 20 * (10 + 10 + 10 + 9)


def test_strong_rows_optimise_at_the_top_of_the_sweep() -> None:
    # Table I's beta = 1 rows again, with the paper's policies, but the evaluator's
    # and the test's rollouts at the top of the env's Fig. 6 sweep.
    assert set(STRONG_ROWS) == {
        f"{m}_{w}_b1_strong" for m in ("mtbo", "bo", "ga") for w in ("wlt1", "w1")
    }
    assert STRONG_SIGMAS == {e: s[-1] for e, s in FIG6_SIGMAS.items()}
    assert STRONG_SIGMAS["codesign/Scoop-v0"] == 2.4
    plan = plan_experiment("retest", "smoke", seeds=[0], rows=list(STRONG_ROWS))
    runs = {u.row: u for u in plan.units if isinstance(u, DesignUnit)}
    assert set(runs) == set(STRONG_ROWS)
    table1 = {
        u.row: u
        for u in plan_experiment("table1", "smoke", seeds=[0]).units
        if isinstance(u, DesignUnit)
    }
    for row, u in runs.items():
        paper = table1[row.removesuffix("_strong")]
        assert u.sigma == 0.9 and u.describe()["sigma"] == 0.9
        assert paper.sigma is None and paper.describe()["sigma"] is None
        # Everything else is the paper row's: w, policy, budgets, seed.
        same = {k: v for k, v in u.describe().items() if k not in ("key", "row")}
        assert same == {
            **{k: v for k, v in paper.describe().items() if k not in ("key", "row")},
            "sigma": 0.9,
        }
        assert u.key == f"table1/VPush/{row}/seed0"
    assert {u.row for u in plan.units if isinstance(u, RetestUnit)} == set(runs)
    scoop = plan_experiment(
        "table1", "paper", envs=["Scoop"], seeds=[0], rows=["ga_w1_b1_strong"]
    )
    assert [u.sigma for u in scoop.units if isinstance(u, DesignUnit)] == [2.4]
    # The factorial does not pick them up.
    fact = plan_experiment("factorial", "smoke", seeds=[0])
    assert not {u.row for u in fact.units if isinstance(u, DesignUnit)} & set(runs)
    kw = {f: getattr(paper, f) for f in paper.__dataclass_fields__ if f != "sigma"}
    for bad in (-0.1, True, float("nan"), float("inf"), "0.9"):
        with pytest.raises(ValueError, match="sigma must be"):
            DesignUnit(**kw, sigma=bad)  # type: ignore[arg-type]
    assert DesignUnit(**kw, sigma=1).sigma == 1.0


def test_strong_factorial_rows_are_the_off_paper_rows_at_strong_disturbance() -> None:
    # The factorial's two off-paper rows per method, optimised and tested at the top.
    assert set(STRONG_FACTORIAL_ROWS) == {f"{n}_strong" for n in FACTORIAL_ROWS}
    for name, row in STRONG_FACTORIAL_ROWS.items():
        base = FACTORIAL_ROWS[name.removesuffix("_strong")]
        assert row.strong and not base.strong
        assert (row.method, row.w_lt1, row.beta, row.variant) == (
            base.method, base.w_lt1, base.beta, base.variant,
        )  # fmt: skip
    # factorial_rows(strong=True): the same four cells, all optimised at the top.
    for m in ("mtbo", "bo", "ga"):
        weak, strong = factorial_rows(m), factorial_rows(m, strong=True)
        assert set(weak) == set(strong) and len(strong) == 4
        assert {c: f"{weak[c]}_strong" for c in weak} == strong
        assert all(DESIGN_ROWS[r].strong for r in strong.values())
    plan = plan_experiment(
        "retest", "smoke", seeds=[0], rows=list(STRONG_FACTORIAL_ROWS)
    )
    runs = {u.row: u for u in plan.units if isinstance(u, DesignUnit)}
    assert set(runs) == set(STRONG_FACTORIAL_ROWS)
    assert {u.sigma for u in runs.values()} == {0.9}
    rob0 = runs["ga_wlt1_b1_rob0_strong"].describe()
    assert rob0["policy"].startswith("fig5/VPush/rob0-pert1/") and rob0["w"] < 1
    rob1 = runs["ga_w1_b1_rob1_strong"].describe()
    assert rob1["policy"].startswith("fig5/VPush/rob1-pert1/") and rob1["w"] == 1
    # Neither the factorial nor the stress kind picks them up by default.
    for kind in ("factorial", "stress"):
        units = plan_experiment(kind, "smoke", seeds=[0]).units
        rows = {getattr(u, "row", None) for u in units}
        assert not rows & set(STRONG_FACTORIAL_ROWS)


def test_training_units_reserve_a_core_per_torch_thread() -> None:
    """Two trainings with 2 torch threads each must not share 2 slots (they stall)."""
    paper = plan_experiment("fig5", "paper")
    for u in paper.units:
        assert isinstance(u, TrainUnit)
        assert u.cpus == max(u.ppo.n_workers, u.ppo.torch_threads) >= 2
    sweep = next(u for u in plan_experiment("fig6", "paper").units if u.cpus == 1)
    assert isinstance(sweep, SweepUnit)


def test_w_rob_0_trainings_skip_q_rob_and_earlier_units_stay_complete(
    tmp_path: Path,
) -> None:
    """Fig. 5 plots success only: w_rob = 0 units skip Scoop's estimates, compatibly."""
    for preset in ("smoke", "paper"):
        for u in plan_experiment("fig5", preset).units:
            assert isinstance(u, TrainUnit)
            assert u.ppo.skips_robustness == (u.variant.startswith("rob0"))
            kwargs = u.ppo.env_constructor_kwargs
            skip = u.env_id == "codesign/Scoop-v0" and u.variant.startswith("rob0")
            assert kwargs.get("estimate_robustness", True) is not skip
    # A unit trained before the switch existed (its stored config lacks the field,
    # i.e. computed q_rob) is still complete, not a config conflict.
    unit = next(
        u
        for u in plan_experiment("fig5", "paper").units
        if u.key == "fig5/Scoop/rob0-pert1/seed0"
    )
    old = unit.describe()
    del old["ppo"]["log_robustness"]
    folder = tmp_path / unit.key
    folder.mkdir(parents=True)
    (folder / "unit.json").write_text(json.dumps({"unit": old, "complete": True}))
    (folder / "policy.pt").write_bytes(b"")
    assert unit.state(tmp_path) == "complete"
    old["ppo"]["lr"] = 1e-3  # a field that does change results still conflicts
    (folder / "unit.json").write_text(json.dumps({"unit": old, "complete": True}))
    with pytest.raises(UnitConfigError, match=r"ppo\.lr"):
        unit.state(tmp_path)


def test_every_public_name_resolves() -> None:
    """``codesign.experiments`` imports lazily: each public name is listed once and
    loads (a name in ``__all__`` without a target would fail only when first used)."""
    import codesign.experiments as cx
    from codesign.experiments import figures

    assert set(cx.__all__) == set(cx._LAZY)
    for name in cx.__all__:
        assert getattr(cx, name) is not None, name
    assert cx.plot_stress is figures.plot_stress
    assert cx.plot_factorial is figures.plot_factorial


def test_landscape_plan_and_settings() -> None:
    plan = plan_experiment(
        "landscape", "paper", envs=["Scoop"], seeds=[0, 1], variants=["rob1-pert1"]
    )
    train = [u for u in plan.units if isinstance(u, TrainUnit)]
    maps = [u for u in plan.units if isinstance(u, LandscapeUnit)]
    assert len(plan.units) == len(train) + len(maps) == 4
    assert [u.key for u in maps] == [
        "landscape/Scoop/rob1-pert1/seed0",
        "landscape/Scoop/rob1-pert1/seed1",
    ]
    for u, t in zip(maps, train, strict=True):
        assert u.deps == (t.key,) and u.train_frames == t.ppo.total_frames
        assert (u.grid, u.n) == (7, 32)
        d = u.describe()
        assert d["kind"] == "landscape" and d["evaluator_seed"] == u.seed + 2_000_000
    smoke = plan_experiment("landscape", "smoke", seeds=[0])
    units = [u for u in smoke.units if isinstance(u, LandscapeUnit)]
    assert {u.variant for u in units} == {
        "rob1-pert1",
        "rob0-pert1",
        "rob1-pert0",
        "rob0-pert0",
    }
    assert {(u.grid, u.n) for u in units} == {(3, 2)}
    assert experiment_config("landscape").to_dict()["landscape"]["grid"] == {
        "codesign/Catch-v0": 3,
        "codesign/VPush-v0": 13,
        "codesign/PandaUPush-v0": 3,
        "codesign/Scoop-v0": 7,
    }
    # --sigmas and --rollouts: one landscape per sigma, with its own file.
    at = plan_experiment(
        "landscape",
        "paper",
        envs=["Scoop"],
        seeds=[0],
        variants=["rob1-pert1"],
        sigmas=[0.6, 0.9],
        rollouts=16,
    )
    maps = [u for u in at.units if isinstance(u, LandscapeUnit)]
    assert [(u.sigma, u.n) for u in maps] == [(0.6, 16), (0.9, 16)]
    assert maps[0].key == "landscape/Scoop/rob1-pert1-sigma0.60/seed0"
    assert maps[0].describe()["sigma"] == 0.6
    assert (
        "sigma"
        not in plan_experiment(
            "landscape", "paper", envs=["Scoop"], seeds=[0], variants=["rob1-pert1"]
        )
        .units[-1]
        .describe()
    )
    with pytest.raises(ValueError, match="rollouts applies to kind landscape"):
        experiment_config("table1", rollouts=16)
    # --stream: the same grid on another seed stream, a file of its own.
    s1 = plan_experiment(
        "landscape",
        "paper",
        envs=["Scoop"],
        seeds=[3],
        variants=["rob1-pert1"],
        sigmas=[0.6],
        rollouts=16,
        stream=1,
    ).units[-1]
    assert isinstance(s1, LandscapeUnit) and s1.stream == 1
    assert s1.key == "landscape/Scoop/rob1-pert1-sigma0.60-stream1/seed3"
    assert s1.describe()["evaluator_seed"] == 3 + 2_000_000 + 10_000_000
    assert "stream" not in maps[0].describe()
    with pytest.raises(ValueError, match="stream applies to kind landscape"):
        experiment_config("table1", stream=1)
    with pytest.raises(ValueError, match="grid applies to kind landscape"):
        experiment_config("fig6", grid=3)
    with pytest.raises(ValueError, match="must be >= 2"):
        experiment_config("landscape", grid=1)
    with pytest.raises(ValueError, match=r"landscape\.stream"):
        LandscapeSettings(stream=-1)
    with pytest.raises(ValueError, match="sigma must be finite"):
        LandscapeUnit(**{**maps[0].__dict__, "sigma": -1.0})
    with pytest.raises(ValueError, match="must be >= 2"):
        LandscapeSettings(grid={"codesign/Scoop-v0": 1})
    with pytest.raises(ValueError, match=r"landscape\.rollouts"):
        LandscapeSettings(rollouts={"codesign/Scoop-v0": 0})


def test_landscape_grid_choice(tmp_path: Path) -> None:
    # --grid: the points per axis of every env's grid; the key is the unit's cell,
    # so a file of the same cell made with another grid is a conflict, not reused.
    plan = plan_experiment(
        "landscape",
        "paper",
        envs=["Scoop", "VPush"],
        seeds=[0],
        variants=["rob1-pert1"],
        sigmas=[0.6],
        grid=3,
        stream=2,
    )
    maps = [u for u in plan.units if isinstance(u, LandscapeUnit)]
    assert [(u.env_id, u.grid) for u in maps] == [
        ("codesign/Scoop-v0", 3),
        ("codesign/VPush-v0", 3),
    ]
    assert maps[0].key == "landscape/Scoop/rob1-pert1-sigma0.60-stream2/seed0"
    assert plan.config.to_dict()["landscape"]["grid"] == {
        "codesign/Scoop-v0": 3,
        "codesign/VPush-v0": 3,
    }
    seven = LandscapeUnit(**{**maps[0].__dict__, "grid": 7})
    path = seven.path(tmp_path)
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"unit": seven.describe(), "complete": True}))
    assert seven.state(tmp_path) == "complete"
    with pytest.raises(UnitConfigError, match="grid"):
        maps[0].state(tmp_path)


def test_landscape_sub_box(tmp_path: Path) -> None:
    # --box narrows the grid to a sub-box: a coordinate held at one value, another
    # spanning a range with the grid's points; its files are keyed by the box.
    space = env_class("codesign/Scoop-v0").design_space  # l6 0.03..0.06, kappa 0..30
    line = landscape_grid(space, 7, {"l6": 0.06})
    assert line == [[0.06, k] for k in (0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0)]
    corner = landscape_grid(space, 3, {"l6": (0.045, 0.06), "kappa": (15, 30)})
    assert corner == [[a, b] for a in (0.045, 0.0525, 0.06) for b in (15, 22.5, 30)]
    # Canonical: the space's order, floats, a full range left out.
    box = landscape_box(space, {"kappa": (15, 30), "l6": 0.06})
    assert box == (("l6", 0.06, 0.06), ("kappa", 15.0, 30.0))
    assert box_label(box) == "l6=0.06,kappa=15..30"
    assert landscape_box(space, {"kappa": (0, 30)}) == ()
    assert landscape_grid(space, 3, {"kappa": (0.0, 30.0)}) == landscape_grid(space, 3)
    assert box_label((("x", 0.1 + 0.2, 1.0),)) == "x=0.30000000000000004..1"
    # The design cap counts the coordinates the box leaves free: Catch's 5 at 5
    # points is refused, with one held it is 5 ** 4 = 625 designs.
    catch = env_class("codesign/Catch-v0").design_space
    with pytest.raises(ValueError, match="5 points on each of 5 coordinates"):
        landscape_grid(catch, 5)
    first = catch.parameters[0]
    held = landscape_grid(catch, 5, {first.name: float(first.low)})
    assert len(held) == 625 and {d[0] for d in held} == {float(first.low)}
    for bad, match in [
        ({"l7": 0.05}, r"not one of \['l6', 'kappa'\]"),
        ({"l6": 0.07}, "leaves the coordinate's bounds 0.03..0.06"),
        ({"kappa": (20, 10)}, "low 20.0 above high 10.0"),
        ({"kappa": (0, 10, 20)}, "a value or a"),
        ({"kappa": float("nan")}, "finite"),
        ({"kappa": "10"}, "numbers"),
    ]:
        with pytest.raises(ValueError, match=match):
            landscape_box(space, bad)
    plan = plan_experiment(
        "landscape",
        "paper",
        envs=["Scoop"],
        seeds=[0],
        variants=["rob1-pert1"],
        sigmas=[0.6],
        grid=7,
        stream=5,
        box={"l6": 0.06},
    )
    (unit,) = [u for u in plan.units if isinstance(u, LandscapeUnit)]
    assert unit.box == (("l6", 0.06, 0.06),)
    assert unit.key == "landscape/Scoop/rob1-pert1-sigma0.60-stream5-box-l6=0.06/seed0"
    assert unit.describe()["box"] == [["l6", 0.06, 0.06]]
    assert "box" not in LandscapeUnit(**{**unit.__dict__, "box": ()}).describe()
    assert plan.config.to_dict()["landscape"]["box"] == {
        "codesign/Scoop-v0": {"l6": [0.06, 0.06]}
    }
    assert experiment_config("landscape").landscape.box == {}
    assert "box" not in experiment_config("landscape").to_dict()["landscape"]
    # Checked against the env's space when the plan is made; the kind and the
    # spec's form when the config is.
    with pytest.raises(ValueError, match="Scoop: box coordinate 'w'"):
        plan_experiment("landscape", envs=["Scoop"], box={"w": 0.1})
    with pytest.raises(ValueError, match="box applies to kind landscape"):
        experiment_config("fig6", box={"l6": 0.06})
    with pytest.raises(ValueError, match="box is empty"):
        experiment_config("landscape", box={})
    with pytest.raises(ValueError, match=r"landscape.box\['codesign/Scoop-v0'\]"):
        LandscapeSettings(box={"codesign/Scoop-v0": {"l6": (0.06, 0.05)}})
    with pytest.raises(ValueError, match="box entries"):
        LandscapeUnit(**{**unit.__dict__, "box": (("l6", 0.06, 0.05),)})
    # A unit whose box is not the canonical one for its space is refused at run
    # time, before any rollout (its key would not be the plan's).
    odd = LandscapeUnit(**{**unit.__dict__, "box": (("kappa", 0.0, 30.0),)})
    with pytest.raises(ValueError, match="not canonical"):
        odd.run(tmp_path)
