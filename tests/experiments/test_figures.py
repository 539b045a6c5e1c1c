"""Every figure function writes a non-empty PNG (and PDF) from a hand-made tree."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from PIL import Image
from results_tree import make_tree, write_landscape, write_result

from codesign.envs import env_class
from codesign.envs.rendering import COLORS
from codesign.experiments import analysis, figures, paper

# Valid designs per env (physical units); the middle of the box and two others.
DESIGNS = {
    "Catch": [
        [7.0, 7.0, 7.0, 2.0, 2.0],
        [5.0, 9.0, 6.0, 1.6, 3.0],
        [10.0, 5.0, 5.0, 3.1, 2.5],
    ],
    "VPush": [[0.3], [1.5], [2.8]],
    "PandaUPush": [
        [1.0, 0.5, 0.06, 0.03],
        [1.57, 0.0, 0.085, 0.04],
        [2.6, 1.0, 0.12, 0.0],
    ],
    "Scoop": [[0.03, 0.0], [0.045, 15.0], [0.06, 30.0]],
}


@pytest.fixture(scope="module")
def tree(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_tree(tmp_path_factory.mktemp("results"))


def _png_ok(path: Path) -> None:
    assert path.suffix == ".png" and path.stat().st_size > 2000
    assert path.with_suffix(".pdf").stat().st_size > 1000
    with Image.open(path) as im:
        assert im.size[0] > 100 and im.size[1] > 100


def test_fig5_fig6_table1_write_pngs(tree: Path, tmp_path: Path) -> None:
    _png_ok(figures.plot_fig5(tree, tmp_path / "fig5.png"))
    _png_ok(figures.plot_fig5(tree, tmp_path / "fig5b", bands="all"))
    _png_ok(figures.plot_fig6(tree, tmp_path / "fig6.png"))
    curves = analysis.fig6_curves(tree)
    _png_ok(figures.plot_fig6(curves, tmp_path / "fig6c.png", envs=["VPush", "Catch"]))
    _png_ok(figures.plot_table1(tree, tmp_path / "table1.png"))
    # The claim (a) factorial from per-seed values (GA, the four cells).
    per_seed = pd.DataFrame(
        [
            dict(env=env, row=row, seed=s, complete=True, q_s5=0.5 + 0.1 * s, q_e5=0.8)
            for env in ("Catch", "VPush")
            for row in ("ga_wlt1_b1", "ga_w1_b1", "ga_wlt1_b1_rob0", "ga_w1_b1_rob1")
            for s in range(3)
        ]
    )
    cells = analysis.factorial_cells(tree, per_seed=per_seed)
    assert len(cells) == 8
    _png_ok(figures.plot_factorial(cells, tmp_path / "factorial.png"))
    # Q_e5 against the test sigma: the same values as retest and stress points.
    stress = pd.concat(
        [
            per_seed.drop(columns="q_s5").assign(sigma=sigma, source=source)
            for sigma, source in ((0.0, "stress"), (0.5, "retest"), (0.9, "stress"))
        ],
        ignore_index=True,
    )
    cells = analysis.stress_cells(tree, per_seed=stress)
    assert len(cells) == 24 and set(cells["sigma"]) == {0.0, 0.5, 0.9}
    _png_ok(figures.plot_stress(cells, tmp_path / "stress.png"))
    with pytest.raises(ValueError, match="bands"):
        figures.plot_fig5(tree, tmp_path / "x.png", bands="some")


def test_figures_of_an_empty_tree_say_no_data(tmp_path: Path) -> None:
    plots = (figures.plot_fig5, figures.plot_fig6, figures.plot_fig7)
    more = (figures.plot_table1, figures.plot_factorial, figures.plot_stress)
    for plot in (*plots, *more):
        _png_ok(plot(tmp_path, tmp_path / f"{plot.__name__}.png"))
    md = figures.table1_markdown(tmp_path)
    assert md.count("missing") == len(paper.PAPER_ROWS) and "paper 1140" in md


def test_table1_markdown_has_ours_paper_ci_and_seeds(tree: Path) -> None:
    md = figures.table1_markdown(tree)
    lines = md.splitlines()
    assert len(lines) == 2 + len(paper.PAPER_ROWS)
    assert lines[0].startswith("| Method | VPush Q_s5 | VPush Q_e5 | N̄_roll")
    mtbo = next(line for line in lines if line.startswith("| MTBO, w < 1, β = 1 |"))
    # Q_s5 over seeds 0-2 is 0.62 ± 0.09; the paper's is 0.82 ± 0.11.
    assert "0.62 ± 0.09<br>[" in mtbo and "n = 3" in mtbo
    assert "paper 0.82 ± 0.11 (Δ -0.20)" in mtbo
    assert "75<br>" in mtbo  # N̄_roll
    first = next(line for line in lines if line.startswith("| MTBO, w < 1, β = 0 |"))
    assert "missing" in first and "paper 650" in first
    d = figures.table1_display(tree)
    assert d.shape == (7, 3) and d.index[0] == "MTBO, w < 1, β = 0"


@pytest.mark.parametrize("env", sorted(DESIGNS))
def test_draw_design_every_env(env: str) -> None:
    env_id = next(e for e in paper.PAPER_ENV_IDS if paper.env_short(e) == env)
    space = env_class(env_id).design_space
    images = []
    for d in DESIGNS[env]:
        space.validate(d)  # the designs drawn are designs of the env
        img = figures.draw_design(env_id, d, width=200)
        assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[1] == 200
        tool = np.all(img == np.array(COLORS["tool"], dtype=np.uint8), axis=-1)
        assert 0.005 < tool.mean() < 0.8, (env, d, tool.mean())
        images.append(img)
    # Different designs give different drawings.
    assert not np.array_equal(images[0], images[-1])
    # To a shared scale, a drawing keeps its size whatever the other designs are.
    polys = [p for d in DESIGNS[env] for p in figures.tool_polygons(env, d)]
    xs, ys = np.vstack(polys).T
    extent = ((xs.min(), xs.max()), (ys.min(), ys.max()))
    assert figures.draw_design(env, DESIGNS[env][0], extent=extent).shape[1] == 240


@pytest.mark.parametrize("alpha", [0.5, 1.5, 2.5])
def test_vpush_drawing_is_the_envs_v_mouth_up(alpha: float) -> None:
    from codesign.envs.vpush import FINGER_LENGTH, FINGER_THICKNESS

    pts = np.vstack(figures.tool_polygons("VPush", [alpha]))
    c, s = np.cos(alpha / 2), np.sin(alpha / 2)
    # Apex at the origin, tips up at L cos(α/2), outer corners at ±(L sin + t cos).
    assert pts[:, 1].max() == pytest.approx(FINGER_LENGTH * c)
    assert np.ptp(pts[:, 0]) == pytest.approx(
        2 * (FINGER_LENGTH * s + FINGER_THICKNESS * c)
    )


def test_tool_polygons_unknown_env() -> None:
    with pytest.raises(ValueError, match="no tool drawing"):
        figures.tool_polygons("Pendulum", [1.0])


def test_fig7_for_all_four_envs(tmp_path: Path) -> None:
    for env, designs in DESIGNS.items():
        hist = [0.3, 0.5, 0.5, 0.7, 0.8, 0.8]
        steps = [designs[0], designs[0], designs[1], designs[1], designs[2], designs[2]]
        path = tmp_path / "table1" / env / "mtbo_wlt1_b1" / "seed0.json"
        write_result(path, "mtbo", 0, hist, True, designs=steps)
    out = figures.plot_fig7(tmp_path, tmp_path / "fig7.png")
    _png_ok(out)
    with Image.open(out) as im:
        assert im.size[1] > 4 * 200  # one row of panels per env
    snaps = analysis.fig7_snapshots(tmp_path, "Scoop")
    assert [s.iteration for s in snaps] == [0, 2, 4]
    assert [s.test_success for s in snaps] == [0.3, 0.5, 0.8]


def test_plot_final_designs(tmp_path: Path) -> None:
    def frame(env: str, names: list[str], designs: list[list[float]]) -> pd.DataFrame:
        recs = [
            dict(
                env=env,
                row=row,
                seed=seed,
                iteration=it,
                **dict(zip(names, d, strict=True)),
                test_success=0.9,
                at_bound=False,
            )
            for row in ("mtbo_wlt1_b1", "mtbo_w1_b1")
            for seed in (0, 1)
            for it, d in enumerate(designs)
        ]
        return pd.DataFrame(recs)

    scoop = frame("Scoop", ["l6", "kappa"], DESIGNS["Scoop"])
    _png_ok(figures.plot_final_designs(scoop, tmp_path / "scoop.png"))
    assert (tmp_path / "scoop.pdf").is_file()
    # one panel per asked row, a row without runs says so
    rows = ["mtbo_w1_b1", "bo_w1_b1"]
    _png_ok(figures.plot_final_designs(scoop, tmp_path / "two.png", rows=rows))
    (name,) = env_class("codesign/VPush-v0").design_space.names
    vpush = frame("VPush", [name], DESIGNS["VPush"])  # 1-D: against test success
    vpush["test_success"] = 0.3  # below the colour scale's default floor of 0.8
    _png_ok(figures.plot_final_designs(vpush, tmp_path / "vpush.png"))
    _png_ok(figures.plot_final_designs(scoop.iloc[:0], tmp_path / "empty.png"))
    with pytest.raises(ValueError, match="one env at a time"):
        figures.plot_final_designs(pd.concat([scoop, vpush]), tmp_path / "x.png")
    with pytest.raises(ValueError, match="not a design coordinate"):
        figures.plot_final_designs(scoop, tmp_path / "x.png", y="alpha")


def test_plot_landscape(tmp_path: Path) -> None:
    tree = tmp_path / "tree"
    for seed in (0, 1):
        designs = [
            (
                [l6, kappa],
                [True, bool(seed) or kappa < 30.0],
                [l6 * 10 + kappa / 100] * 2,
            )
            for l6 in (0.03, 0.045, 0.06)
            for kappa in (0.0, 15.0, 30.0)
        ]
        write_landscape(tree, seed, designs)
    frame = analysis.landscape(tree)
    finals = pd.DataFrame({"l6": [0.06, 0.03], "kappa": [30.0, 0.0]})
    out = figures.plot_landscape(frame, tmp_path / "scoop.png", w=0.5, designs=finals)
    _png_ok(out)
    # 1-D: curves over the coordinate
    vpush = tmp_path / "vpush"
    params = [{"name": "alpha3", "low": 0.26, "high": 2.88}]
    for seed in (0, 1):
        designs = [([a], [True, a > 1.0], [a / 3] * 2) for a in (0.26, 1.57, 2.88)]
        write_landscape(vpush, seed, designs, env="VPush", parameters=params)
    _png_ok(figures.plot_landscape(analysis.landscape(vpush), tmp_path / "v.png"))
    # more coordinates than axes: averaged over the others
    four = frame.assign(l5=0.0, l4=0.1)
    _png_ok(figures.plot_landscape(four, tmp_path / "four.png", x="l6", y="l4"))
    _png_ok(figures.plot_landscape(frame.iloc[:0], tmp_path / "empty.png"))
    with pytest.raises(ValueError, match="one env at a time"):
        both = pd.concat([frame, analysis.landscape(vpush)])
        figures.plot_landscape(both, tmp_path / "x.png")
    with pytest.raises(ValueError, match="one sigma at a time"):
        figures.plot_landscape(
            pd.concat([frame, frame.assign(sigma=0.6)]), tmp_path / "x.png"
        )
    with pytest.raises(ValueError, match="not a design coordinate"):
        figures.plot_landscape(frame, tmp_path / "x.png", x="alpha3")
    with pytest.raises(ValueError, match=r"w must lie in \[0, 1\]"):
        figures.plot_landscape(frame, tmp_path / "x.png", w=1.5)
    # One landscape's q_rob against another's success (here the same one, and an
    # empty pair, drawn as "no data").
    cross = figures.plot_landscape_cross(
        {"same": (frame, frame), "none": (frame, frame.iloc[:0])}, tmp_path / "c.png"
    )
    _png_ok(cross)
    # Other measures: success against success, q_rob against q_rob.
    both = figures.plot_landscape_cross(
        {
            "success": (frame, frame, "q_suc", "q_suc"),
            "q_rob": (frame, frame, "q_rob", "q_rob"),
        },
        tmp_path / "r.png",
    )
    _png_ok(both)
    with pytest.raises(ValueError, match="panels is empty"):
        figures.plot_landscape_cross({}, tmp_path / "c.png")
    with pytest.raises(ValueError, match=r"must be \(a, b\) or \(a, b, x, y\)"):
        figures.plot_landscape_cross(
            {"bad": (frame, frame, "q_suc")}, tmp_path / "c.png"
        )
    with pytest.raises(ValueError, match="y must be one of"):
        figures.plot_landscape_cross(
            {"bad": (frame, frame, "q_suc", "success")}, tmp_path / "c.png"
        )
    with pytest.raises(ValueError, match="one landscape"):
        figures.plot_landscape_cross(
            {"mixed": (pd.concat([frame, frame.assign(sigma=0.6)]), frame)},
            tmp_path / "c.png",
        )


def test_plot_landscape_of_a_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # A sub-box holding l6 at one value is a line along kappa: by default drawn as
    # curves over kappa (the coordinate the grid varies), not as a 1-column map.
    line = [([0.06, k], [True, k < 20], [k / 30] * 2) for k in (0.0, 10.0, 20.0, 30.0)]
    for seed in (0, 1):
        write_landscape(tmp_path, seed, line, box=[("l6", 0.06, 0.06)])
    frame = analysis.landscape(tmp_path)
    drawn = []
    real = figures._subplots

    def spy(*args: object) -> object:
        fig, axes = real(*args)  # type: ignore[arg-type]
        drawn.append(axes)
        return fig, axes

    monkeypatch.setattr(figures, "_subplots", spy)
    _png_ok(figures.plot_landscape(frame, tmp_path / "line.png"))
    (axes,) = drawn
    assert [ax.get_xlabel() for ax in axes[0]] == ["kappa", "kappa"]
    xs, ys = axes[0][0].lines[0].get_data()
    assert list(xs) == [0.0, 10.0, 20.0, 30.0] and list(ys) == [1.0, 1.0, 0.5, 0.5]
    with pytest.raises(ValueError, match="one box at a time"):
        figures.plot_landscape(
            pd.concat([frame, frame.assign(box="")]), tmp_path / "x.png"
        )


def test_saved_pngs_are_palette_images_true_to_the_figure(tmp_path: Path) -> None:
    import io

    from matplotlib.figure import Figure

    fig = Figure(figsize=(4, 3))
    ax = fig.subplots()
    x = np.linspace(0, 6, 200)
    for k in range(6):
        ax.plot(x, np.sin(x + k), label=f"k={k}")
    ax.fill_between(x, -0.5, 0.5, alpha=0.3)
    ax.legend()
    path = figures._save(fig, tmp_path / "f")
    _png_ok(path)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=figures._DPI)
    with Image.open(path) as saved, Image.open(buf) as full:
        assert saved.mode == "P" and saved.size == full.size
        a = np.asarray(saved.convert("RGB"), dtype=float)
        b = np.asarray(full.convert("RGB"), dtype=float)
    # 256 colours: a few levels off at most, on average well under one.
    assert np.abs(a - b).mean() < 1.0 and np.percentile(np.abs(a - b), 99) < 16
    assert path.stat().st_size < len(buf.getvalue())


def test_table1_vs_paper_plots_the_tree_and_an_empty_one(
    tree: Path, tmp_path: Path
) -> None:
    _png_ok(figures.plot_table1_vs_paper(tree, tmp_path / "vs.png"))
    _png_ok(figures.plot_table1_vs_paper(tree, tmp_path / "vs2.png", envs=["VPush"]))
    table = analysis.table1(tree)
    _png_ok(figures.plot_table1_vs_paper(table, tmp_path / "vs3.png"))
    _png_ok(figures.plot_table1_vs_paper(tmp_path / "empty", tmp_path / "none.png"))
