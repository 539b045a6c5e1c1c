"""The paper's figures and Table I from a results tree (matplotlib Agg, PNG + PDF).

* :func:`plot_fig5`: success rate over training frames, 4 variants, one panel per env.
* :func:`plot_fig6`: success rate against the test disturbance σ_ε, 4 variants.
* :func:`table1_markdown` / :func:`plot_table1`: Table I with the paper's value and
  the bootstrap CI beside each cell; :func:`plot_table1_vs_paper`: every cell's mean
  against the paper's, at a glance.
* :func:`plot_fig7`: d_i* over iterations drawn as the tool, with its test success.
* :func:`plot_final_designs` / :func:`plot_landscape`: where the runs' d_i* end in the
  design box, and a policy's success and q_rob over the whole box.
* :func:`tool_polygons` / :func:`draw_design`: a design drawn from the environments'
  own geometry functions (the basket of Catch, the V of VPush, the U of Panda UPush,
  the curved fingertips of Scoop), like the paper's insets.

All numbers come from :mod:`codesign.experiments.analysis`; a panel without data says
so instead of drawing anything.
"""

from __future__ import annotations

import io
import math
import textwrap
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from PIL import Image

from codesign.envs.rendering import COLORS, Canvas
from codesign.experiments import analysis
from codesign.experiments.config import FACTORIAL_METHODS
from codesign.experiments.paper import (
    ENV_LABELS,
    PAPER_ENV_IDS,
    PAPER_ENVS,
    PAPER_N_ROLL,
    PAPER_ROWS,
    PAPER_TRAIN_SIGMA,
    PAPER_VARIANTS,
    env_short,
)

__all__ = [
    "draw_design",
    "plot_factorial",
    "plot_fig5",
    "plot_fig6",
    "plot_fig7",
    "plot_final_designs",
    "plot_landscape",
    "plot_landscape_cross",
    "plot_stress",
    "plot_table1",
    "plot_table1_vs_paper",
    "table1_display",
    "table1_markdown",
    "tool_polygons",
]

_COLORS = {
    "rob1-pert1": "tab:red",
    "rob0-pert1": "tab:blue",
    "rob1-pert0": "tab:orange",
    "rob0-pert0": "tab:cyan",
}
_LABELS = {v.name: v.label for v in PAPER_VARIANTS}
_DPI = 120
_SCOOP_GAP_MARGIN = 0.01  # m: clearance between the two fingertips' reach in drawings
_SCOOP_FINGER_SHOWN = 0.03  # m: length of finger drawn above each tip joint


def _subplots(
    n_rows: int, n_cols: int, figsize: tuple[float, float]
) -> tuple[Figure, np.ndarray]:
    # A bare Figure, not pyplot: no global backend switch, nothing left open, and a
    # notebook's inline backend stays as it is.
    fig = Figure(figsize=figsize)
    axes = fig.subplots(n_rows, n_cols, squeeze=False)
    return fig, axes


def _save(fig: Figure, path: str | Path) -> Path:
    """Write ``path`` as PNG and the same figure as PDF beside it.

    The PNG is a 256-colour palette image: a third of the bytes of matplotlib's RGBA
    PNG for these plots, with no difference to the eye (the notebooks embed it); the
    PDF is the vector original.
    """
    path = Path(path).with_suffix(".png")
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=_DPI)
    with Image.open(buf) as rgba:
        flat = Image.alpha_composite(
            Image.new("RGBA", rgba.size, "white"), rgba.convert("RGBA")
        )
        flat.convert("RGB").quantize(256).save(path, optimize=True)
    fig.savefig(path.with_suffix(".pdf"))
    return path


def _env_order(envs: Iterable[str]) -> list[str]:
    envs = list(dict.fromkeys(env_short(e) for e in envs))
    return sorted(envs, key=lambda e: (e not in PAPER_ENVS, *_index(e)))


def _index(env: str) -> tuple[int, str]:
    return (PAPER_ENVS.index(env) if env in PAPER_ENVS else 0, env)


def _no_data(ax: Any, what: str = "no data yet") -> None:
    ax.text(0.5, 0.5, what, ha="center", va="center", transform=ax.transAxes)


# =====================================================================================
# Fig. 5 and Fig. 6
# =====================================================================================
def _curve_panels(
    source: str | Path | pd.DataFrame,
    load: Any,
    envs: Iterable[str] | None,
    bands: str,
) -> tuple[pd.DataFrame, list[str], Figure, np.ndarray]:
    """Shared set-up of the Fig. 5 / Fig. 6 plots: check ``bands``, load the curves
    (``load(root, envs=...)`` unless a frame is given), one panel per env."""
    if bands not in ("paper", "all", "none"):
        raise ValueError(f"bands must be 'paper', 'all' or 'none', got {bands!r}")
    curves = source if isinstance(source, pd.DataFrame) else load(source, envs=envs)
    env_list = _env_order(envs if envs is not None else curves["env"]) or ["VPush"]
    fig, axes = _subplots(1, len(env_list), (3.6 * len(env_list), 3.2))
    return curves, env_list, fig, axes


def plot_fig5(
    source: str | Path | pd.DataFrame,
    path: str | Path,
    *,
    envs: Iterable[str] | None = None,
    bands: str = "paper",
) -> Path:
    """Fig. 5: success rate (last 100 episodes) over training frames.

    Args:
        source: A results root or a :func:`~codesign.experiments.analysis.fig5_curves`
            frame.
        path: Output PNG (a PDF is written beside it).
        envs: Envs to draw (default: those in the data, in the paper's order).
        bands: ``"paper"`` shades ±1 std only for the σ_ε > 0 variants (the paper
            omits the others' for clarity), ``"all"`` for every variant, ``"none"``.

    Returns:
        The PNG path.
    """
    curves, env_list, fig, axes = _curve_panels(
        source, analysis.fig5_curves, envs, bands
    )
    for ax, env in zip(axes[0], env_list, strict=True):
        data = curves[curves["env"] == env]
        for v in PAPER_VARIANTS:
            c = data[data["variant"] == v.name]
            c = c[c["n_seeds"] > 0]
            if c.empty:
                continue
            x = c["frames"].to_numpy(dtype=float) / 1e6
            y = c["mean"].to_numpy(dtype=float)
            n = int(c["n_seeds"].max())
            ax.plot(x, y, color=_COLORS[v.name], label=f"{v.label} (n={n})")
            if bands == "all" or (bands == "paper" and v.pert):
                s = np.nan_to_num(c["std"].to_numpy(dtype=float))
                ax.fill_between(x, y - s, y + s, color=_COLORS[v.name], alpha=0.2, lw=0)
        if data.empty:
            _no_data(ax)
        ax.set_title(
            f"{ENV_LABELS.get(env, env)} (σ_ε = {PAPER_TRAIN_SIGMA.get(env, '?')})"
        )
        ax.set_xlabel("training frames (millions)")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        if not data.empty:
            ax.legend(fontsize=7, loc="lower right")
    axes[0][0].set_ylabel("success rate")
    fig.tight_layout()
    return _save(fig, path)


def plot_fig6(
    source: str | Path | pd.DataFrame,
    path: str | Path,
    *,
    envs: Iterable[str] | None = None,
    bands: str = "paper",
) -> Path:
    """Fig. 6: test success rate against the test disturbance σ_ε.

    The line is the mean over seeds of the per-seed success rates (equal to the pooled
    rate when every seed has the same rollouts), the band ±1 std over seeds; the dotted
    line marks the training σ_ε.

    Args:
        source: A results root or a :func:`~codesign.experiments.analysis.fig6_curves`
            frame.
        path: Output PNG (a PDF is written beside it).
        envs: Envs to draw (default: those in the data, in the paper's order).
        bands: As in :func:`plot_fig5`.

    Returns:
        The PNG path.
    """
    curves, env_list, fig, axes = _curve_panels(
        source, analysis.fig6_curves, envs, bands
    )
    for ax, env in zip(axes[0], env_list, strict=True):
        data = curves[curves["env"] == env]
        for v in PAPER_VARIANTS:
            c = data[data["variant"] == v.name].sort_values("sigma")
            if c.empty:
                continue
            x = c["sigma"].to_numpy(dtype=float)
            y = c["mean"].to_numpy(dtype=float)
            n = int(c["n_seeds"].max())
            ax.plot(x, y, marker=".", color=_COLORS[v.name], label=f"{v.label} (n={n})")
            if bands == "all" or (bands == "paper" and v.pert):
                s = np.nan_to_num(c["std"].to_numpy(dtype=float))
                ax.fill_between(x, y - s, y + s, color=_COLORS[v.name], alpha=0.2, lw=0)
        if env in PAPER_TRAIN_SIGMA:
            ax.axvline(PAPER_TRAIN_SIGMA[env], color="0.4", ls=":", lw=1)
        if data.empty:
            _no_data(ax)
        else:
            ax.legend(fontsize=7, loc="lower left")
        ax.set_title(ENV_LABELS.get(env, env))
        ax.set_xlabel("test disturbance σ_ε")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("success rate")
    fig.tight_layout()
    return _save(fig, path)


# =====================================================================================
# Table I
# =====================================================================================
def _fmt(mean: float, std: float, digits: int = 2) -> str:
    if not math.isfinite(mean):
        return "–"
    s = f"{mean:.{digits}f}"
    return f"{s} ± {std:.{digits}f}" if math.isfinite(std) else s


def _cell_lines(rec: pd.Series, q: str) -> list[str]:
    """Our value, its CI and seeds, the paper's value and the difference."""
    n = int(rec["n_seeds"])
    if n == 0:
        return ["missing", "n = 0"]
    lines = [_fmt(rec[f"{q}_mean"], rec[f"{q}_std"])]
    lo, hi = rec[f"{q}_ci_low"], rec[f"{q}_ci_high"]
    ci = f"[{lo:.2f}, {hi:.2f}]" if math.isfinite(lo) else "[–]"
    lines.append(f"{ci}, n = {n}")
    pm, ps = rec.get(f"paper_{q}_mean", math.nan), rec.get(f"paper_{q}_std", math.nan)
    if math.isfinite(pm):
        d = rec[f"{q}_mean"] - pm
        lines.append(f"paper {_fmt(pm, ps)} (Δ {d:+.2f})")
    return lines


def _n_roll_lines(t: pd.DataFrame, row: str) -> list[str]:
    """The row's N̄_roll over the envs with data; the paper's on a method's first row."""
    cells = t[(t["row"] == row) & (t["n_seeds"] > 0)]
    if cells.empty:
        lines = ["missing"]
    else:
        mean = float(cells["n_roll_mean"].mean())
        cens = int(cells["n_roll_censored"].sum())
        lines = [f"{mean:.0f}", f"{len(cells)} env(s), {cens} censored"]
    spec = next((r for r in PAPER_ROWS if r.name == row), None)
    first = next((r.name for r in PAPER_ROWS if spec and r.method == spec.method), None)
    if spec is not None and row == first:
        lines.append(f"paper {PAPER_N_ROLL[spec.method]}")
    return lines


def table1_display(
    source: str | Path | pd.DataFrame, *, sep: str = "\n"
) -> pd.DataFrame:
    """Table I as strings, laid out like the paper's.

    Rows are the seven methods; columns ``(env, "Q_s5")``, ``(env, "Q_e5")`` per env
    and ``N̄_roll`` (the row's N̄_roll averaged over the envs with data). A cell holds
    mean ± std over seeds, the bootstrap CI with the number of seeds, and the paper's
    mean ± std with the difference (ours − paper), joined by ``sep``.

    Args:
        source: A results root or a :func:`~codesign.experiments.analysis.table1` frame.
        sep: Line separator inside a cell (``"<br>"`` for Markdown).
    """
    t = source if isinstance(source, pd.DataFrame) else analysis.table1(source)
    env_list = _env_order(t["env"]) if len(t) else []
    rows = list(dict.fromkeys(t["row"])) if len(t) else [r.name for r in PAPER_ROWS]
    labels = {r.name: r.label for r in PAPER_ROWS}
    cols = pd.MultiIndex.from_tuples(
        [(ENV_LABELS.get(e, e), q) for e in env_list for q in ("Q_s5", "Q_e5")]
        + [("", "N̄_roll")]
    )
    body = []
    for row in rows:
        line = []
        for env in env_list:
            rec = t[(t["row"] == row) & (t["env"] == env)]
            for q in ("q_s5", "q_e5"):
                line.append(sep.join(_cell_lines(rec.iloc[0], q)) if len(rec) else "–")
        line.append(sep.join(_n_roll_lines(t, row)))
        body.append(line)
    return pd.DataFrame(body, index=[labels.get(r, r) for r in rows], columns=cols)


def table1_markdown(source: str | Path | pd.DataFrame) -> str:
    """Table I as a Markdown table (cells with ``<br>`` line breaks).

    pandas' own ``to_markdown`` needs ``tabulate``, which codesign does not depend on.
    """
    d = table1_display(source, sep="<br>")
    head = ["Method"] + [f"{env} {q}".strip() for env, q in d.columns]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for label, vals in zip(d.index, d.to_numpy(), strict=True):
        lines.append("| " + " | ".join([str(label), *map(str, vals)]) + " |")
    return "\n".join(lines)


def plot_table1(source: str | Path | pd.DataFrame, path: str | Path) -> Path:
    """Table I as a figure (PNG + PDF), in the layout of :func:`table1_display`."""
    d = table1_display(source, sep="\n")
    head = [f"{env}\n{q}".strip() for env, q in d.columns]
    n_cols = len(head)
    fig, axes = _subplots(1, 1, (1.9 + 1.75 * n_cols, 0.7 + 0.62 * (len(d) + 1)))
    ax = axes[0][0]
    ax.axis("off")
    tab = ax.table(
        cellText=d.to_numpy().tolist(),
        rowLabels=list(d.index),
        colLabels=head,
        loc="center",
        cellLoc="center",
    )
    tab.auto_set_font_size(False)
    tab.set_fontsize(6.5)
    tab.scale(1.0, 3.2)
    ax.set_title(
        f"Table I: mean ± std over seeds, [{100 * analysis.BOOTSTRAP_LEVEL:.0f} % "
        "bootstrap CI], paper value (Δ = ours − paper)",
        fontsize=8,
    )
    fig.tight_layout()
    return _save(fig, path)


_ENV_COLORS = {
    "Catch": "tab:blue",
    "VPush": "tab:orange",
    "PandaUPush": "tab:green",
    "Scoop": "tab:purple",
}


def plot_table1_vs_paper(
    source: str | Path | pd.DataFrame, path: str | Path, **table1_kwargs: Any
) -> Path:
    """Table I at a glance: every cell's mean against the paper's (PNG + PDF).

    One panel per quantity (Q_s5, Q_e5); a point per row and env, at the paper's mean
    (x) and ours (y), with our bootstrap CI as a bar. Above the diagonal is at or above
    the paper. Filled points are the w < 1 rows, open ones w = 1. A cell below the
    paper is labelled, and each panel's title counts the cells at or above it.

    Args:
        source: A results tree (or several:
            :data:`~codesign.experiments.analysis.Roots`) or a
            :func:`~codesign.experiments.analysis.table1` frame.
        path: Where to write the PNG (the PDF goes beside it).
        table1_kwargs: Passed to :func:`~codesign.experiments.analysis.table1` when
            ``source`` is a tree (``envs``, ``seeds``, ``test``, ...).
    """
    t = (
        source
        if isinstance(source, pd.DataFrame)
        else analysis.table1(source, **table1_kwargs)
    )
    cells = t[t["n_seeds"] > 0] if "n_seeds" in t else t.iloc[:0]
    row_labels = {r.name: r.label for r in PAPER_ROWS}
    fig, axes = _subplots(1, 2, (9.6, 4.6))
    for ax, q in zip(axes[0], ("q_s5", "q_e5"), strict=True):
        label = {"q_s5": "Q_s5", "q_e5": "Q_e5"}[q]
        have = cells[cells[f"paper_{q}_mean"].notna()] if len(cells) else cells
        if have.empty:
            _no_data(ax)
            ax.set_title(label)
            continue
        lo, hi = 1.0, 0.0
        for env in _env_order(have["env"]):
            part = have[have["env"] == env]
            colour = _ENV_COLORS.get(env, "0.3")
            for w_lt1, face in ((True, colour), (False, "white")):
                sub = part[part["w_lt1"].astype(bool) == w_lt1]
                if sub.empty:
                    continue
                x = sub[f"paper_{q}_mean"].to_numpy(float)
                y = sub[f"{q}_mean"].to_numpy(float)
                err = np.vstack(
                    [y - sub[f"{q}_ci_low"].to_numpy(float),
                     sub[f"{q}_ci_high"].to_numpy(float) - y]
                )  # fmt: skip
                ax.errorbar(
                    x, y, yerr=np.nan_to_num(err), fmt="o", ms=5.5, mfc=face,
                    mec=colour, ecolor=colour, elinewidth=0.8, alpha=0.9,
                    label=f"{env}, {'w < 1' if w_lt1 else 'w = 1'}",
                )  # fmt: skip
                lo = min(lo, float(np.nanmin(x)), float(np.nanmin(y)))
                hi = max(hi, float(np.nanmax(x)), float(np.nanmax(y)))
        short = analysis.paper_shortfalls(have)
        short = short[short["quantity"] == q]
        for r in short.itertuples(index=False):
            ax.annotate(
                f"{r.env}: {row_labels.get(r.row, r.row)}",
                (r.paper, r.ours),
                xytext=(4, -10), textcoords="offset points", fontsize=6.5,
                color="0.25",
            )  # fmt: skip
        lo, hi = max(0.0, lo - 0.05), min(1.02, hi + 0.03)
        ax.plot([lo, hi], [lo, hi], color="0.5", lw=0.8, zorder=0)
        ax.fill_between([lo, hi], [lo, hi], [hi, hi], color="0.93", zorder=-1, lw=0)
        ax.set_xlim(lo, hi)
        ax.set_ylim(lo, hi)
        ax.set_aspect("equal")
        ax.set_xlabel(f"paper's {label}")
        ax.set_ylabel(f"ours: {label}, mean and bootstrap CI")
        n_seeds = sorted({int(n) for n in have["n_seeds"]})
        seeds = "/".join(str(n) for n in n_seeds)
        ax.set_title(
            f"{label}: {len(have) - len(short)} of {len(have)} cells at or above the "
            f"paper ({seeds} seeds)",
            fontsize=9,
        )
        ax.grid(alpha=0.3)
    handles, labels = axes[0][1].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=7.5,
                   frameon=False)  # fmt: skip
        fig.tight_layout(rect=(0, 0.1, 1, 1))
    else:
        fig.tight_layout()
    return _save(fig, path)


#: The factorial's cells in plot order: (w < 1?, policy) -> (label, colour, hatch).
_FACTORIAL_STYLE: dict[tuple[bool, str], tuple[str, str, str]] = {
    (True, "rob1-pert1"): ("w < 1, rob1-pert1 (paper row)", "tab:blue", ""),
    (True, "rob0-pert1"): ("w < 1, rob0-pert1", "tab:blue", "//"),
    (False, "rob1-pert1"): ("w = 1, rob1-pert1", "0.6", "//"),
    (False, "rob0-pert1"): ("w = 1, rob0-pert1 (paper row)", "0.6", ""),
}


def plot_factorial(
    source: str | Path | pd.DataFrame, path: str | Path, *, test: str = "retest"
) -> Path:
    """Claim (a)'s 2 x 2 factorial (w x policy) as bars (PNG + PDF).

    One row of panels per env, Q_s5 and Q_e5 side by side; per method four bars, the
    cells of :func:`~codesign.experiments.analysis.factorial_cells` (mean ± std over
    seeds, the seed count at the foot of each bar): colour is the objective (blue
    w < 1, grey w = 1), hatching the policy that is not the paper's pairing.

    Args:
        source: A results root or a ``factorial_cells`` frame.
        path: The PNG to write (a PDF is written beside it).
        test: For a root: ``"retest"`` or ``"protocol"`` test successes.
    """
    cells = (
        source
        if isinstance(source, pd.DataFrame)
        else analysis.factorial_cells(source, test=test)
    )
    if cells.empty:
        fig, axes = _subplots(1, 1, (6, 2.5))
        _no_data(axes[0][0], "no factorial runs yet (codesign experiment factorial)")
        return _save(fig, path)
    envs = _env_order(cells["env"])
    methods = [m for m in FACTORIAL_METHODS if m in set(cells["method"])]
    fig, axes = _subplots(len(envs), 2, (4.2 + 1.6 * len(methods), 2.9 * len(envs)))
    width = 0.2
    for i, env in enumerate(envs):
        for j, q in enumerate(("q_s5", "q_e5")):
            ax = axes[i][j]
            for k, (cell, (label, color, hatch)) in enumerate(_FACTORIAL_STYLE.items()):
                x, y, err, n = [], [], [], []
                for m_i, method in enumerate(methods):
                    rec = cells[
                        (cells["env"] == env)
                        & (cells["method"] == method)
                        & (cells["w_lt1"] == cell[0])
                        & (cells["policy"] == cell[1])
                    ]
                    if rec.empty:
                        continue
                    x.append(m_i + (k - 1.5) * width)
                    y.append(float(rec[f"{q}_mean"].iloc[0]))
                    err.append(np.nan_to_num(float(rec[f"{q}_std"].iloc[0])))
                    n.append(int(rec["n_seeds"].iloc[0]))
                ax.bar(
                    x,
                    y,
                    width,
                    yerr=err,
                    capsize=2,
                    color=color,
                    hatch=hatch,
                    edgecolor="black",
                    linewidth=0.5,
                    label=label,
                )
                for xi, ni in zip(x, n, strict=True):
                    ax.text(xi, 0.02, str(ni), ha="center", fontsize=6, color="white")
            ax.set_xticks(range(len(methods)), [m.upper() for m in methods])
            ax.set_ylim(0, 1.08)
            name = "Q_s5" if q == "q_s5" else "Q_e5"
            ax.set_ylabel(name)
            ax.set_title(f"{ENV_LABELS.get(env, env)}: {name}", fontsize=9)
            ax.grid(axis="y", alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=2, fontsize=7)
    fig.tight_layout(rect=(0, 0, 1, 0.9 if len(envs) == 1 else 0.94))
    return _save(fig, path)


def _design_space_of(env: str) -> Any:
    """The design space of a paper env (short name), or ``None`` for another env."""
    from codesign.envs import env_class

    env_id = next((e for e in PAPER_ENV_IDS if env_short(e) == env), None)
    return None if env_id is None else env_class(env_id).design_space


def plot_final_designs(
    source: pd.DataFrame,
    path: str | Path,
    *,
    x: str | None = None,
    y: str | None = None,
    rows: Sequence[str] | None = None,
) -> Path:
    """Where each run's d_i* ends, one panel per row, in the design box (PNG + PDF).

    Per seed one point: d_i* of the run's last iteration, coloured by the mean test
    success of its last iterations in ``source`` (with the default ``k``, the seed's
    Q_e5; one scale for all panels, from 0.8 or the lowest seed's mean, whichever is
    lower, to 1); the box is the design space's bounds. Panel titles give the seed
    count and how many of the frame's records sit at a bound (``at_bound``).

    Args:
        source: A :func:`~codesign.experiments.analysis.final_designs` frame of one env.
        path: The PNG to write (a PDF is written beside it).
        x, y: Design coordinates on the axes (default: the design space's first two;
            a 1-D design is drawn against the test success).
        rows: The rows, one panel each, in this order (default: the frame's rows).

    Raises:
        ValueError: The frame holds several envs, or ``x`` / ``y`` is not a coordinate.
    """
    if source.empty:
        fig, axes = _subplots(1, 1, (6, 2.5))
        _no_data(axes[0][0], "no runs")
        return _save(fig, path)
    envs = sorted(set(source["env"]))
    if len(envs) != 1:
        raise ValueError(f"plot_final_designs draws one env at a time, got {envs}")
    env = envs[0]
    space = _design_space_of(env)
    names = list(space.names) if space is not None else []
    x = x if x is not None else (names[0] if names else None)
    y = y if y is not None else (names[1] if len(names) > 1 else None)
    for c in (x, y):
        if c is not None and c not in source.columns:
            raise ValueError(f"{c!r} is not a design coordinate of {env}: {names}")
    if x is None:
        raise ValueError(f"no design coordinates known for {env}; pass x (and y)")
    rows = list(rows) if rows is not None else list(dict.fromkeys(source["row"]))
    n = len(rows)
    cols = min(n, 4)
    n_rows = -(-n // cols)
    fig, axes = _subplots(n_rows, cols, (2.7 * cols + 1.0, 2.9 * n_rows))
    fig.set_layout_engine("constrained")
    # One colour scale for every panel, down to the lowest seed's mean.
    means = source.groupby(["row", "seed"])["test_success"].mean()
    vmin = min(0.8, math.floor(float(means.min()) * 20) / 20)
    mappable = None
    for i, row in enumerate(rows):
        ax = axes[i // cols][i % cols]
        here = source[source["row"] == row].sort_values(["seed", "iteration"])
        if here.empty:
            _no_data(ax, f"{row}: no runs")
            continue
        per_seed = here.groupby("seed").agg(
            px=(x, "last"),
            py=(y, "last") if y is not None else ("test_success", "mean"),
            q=("test_success", "mean"),
        )
        mappable = ax.scatter(
            per_seed["px"],
            per_seed["py"],
            c=per_seed["q"],
            cmap="viridis",
            vmin=vmin,
            vmax=1.0,
            s=28,
            edgecolor="black",
            linewidth=0.4,
        )
        if space is not None:
            k = names.index(x)
            lo, hi = space.low, space.high
            ax.axvline(lo[k], color="0.5", lw=0.8, ls="--")
            ax.axvline(hi[k], color="0.5", lw=0.8, ls="--")
            if y is not None:
                ax.axhline(lo[names.index(y)], color="0.5", lw=0.8, ls="--")
                ax.axhline(hi[names.index(y)], color="0.5", lw=0.8, ls="--")
        ax.set_xlabel(x)
        ax.set_ylabel(y if y is not None else "test success (mean of last k)")
        bound = int(here["at_bound"].sum())
        ax.set_title(
            f"{row}\n{len(per_seed)} seeds; {bound} of {len(here)} d_i* at a bound",
            fontsize=8,
        )
    for j in range(n, axes.size):
        axes[j // cols][j % cols].set_visible(False)
    if mappable is not None:
        fig.colorbar(mappable, ax=axes.ravel().tolist(), label="test success")
    fig.suptitle(f"{ENV_LABELS.get(env, env)}: final d_i* per seed", fontsize=9)
    return _save(fig, path)


def plot_landscape(
    source: pd.DataFrame,
    path: str | Path,
    *,
    x: str | None = None,
    y: str | None = None,
    w: float | None = None,
    designs: pd.DataFrame | None = None,
) -> Path:
    """A policy's test success and q_rob over the design box, mean over seeds
    (PNG + PDF).

    One panel per quantity: q_suc, q_rob and, with ``w``, the objective
    S_w = w · q_suc + (1 − w) · q_rob; each with its own colour scale, every grid
    design's value written in its cell (up to 9 x 9) and the panel's best design
    outlined in red (of tied designs the first in grid order); ``designs`` are drawn
    as magenta rings. A 1-D box is drawn as curves (mean ± std over seeds, the best
    point starred). A box of more than two coordinates is drawn over ``x`` and
    ``y``, averaged over the others.

    Args:
        source: A :func:`~codesign.experiments.analysis.landscape` frame of one env,
            one variant, one σ_ε and one seed stream (complete units only are
            drawn).
        path: The PNG to write (a PDF is written beside it).
        x, y: Design coordinates on the axes (default: the first two).
        w: Add the S_w panel with this weight of success (in [0, 1]).
        designs: Points to mark on the 2-D panels (e.g. the runs' final d_i*): a
            frame with the ``x`` and ``y`` columns, drawn as magenta rings (a
            design marked many times is one ring).

    Raises:
        ValueError: The frame holds several envs, variants, σ_ε, streams or boxes,
            ``x`` /
            ``y`` is not a coordinate, or ``w`` is outside [0, 1].
    """
    if w is not None and not 0.0 <= float(w) <= 1.0:
        raise ValueError(f"w must lie in [0, 1], got {w!r}")
    here = source[source["complete"]] if not source.empty else source
    if here.empty:
        fig, axes = _subplots(1, 1, (6, 2.5))
        _no_data(axes[0][0], "no complete landscape")
        return _save(fig, path)
    for col in ("env", "variant", "sigma", "stream", "box"):
        found = sorted(set(here[col].round(6) if col == "sigma" else here[col]))
        if len(found) != 1:
            raise ValueError(f"plot_landscape draws one {col} at a time, got {found}")
    env, variant = here["env"].iloc[0], here["variant"].iloc[0]
    sigma = float(here["sigma"].iloc[0])
    coords = analysis.landscape_coordinates(here)
    # By default the coordinates the grid varies (a sub-box may hold one fixed).
    varying = [c for c in coords if here[c].nunique() > 1] or coords
    x = x if x is not None else varying[0]
    y = y if y is not None else (varying[1] if len(varying) > 1 else None)
    for c in (x, y):
        if c is not None and c not in coords:
            raise ValueError(f"{c!r} is not a design coordinate of {env}: {coords}")
    here = here.assign(
        s_w=(w * here["q_suc"] + (1 - w) * here["q_rob"]) if w is not None else np.nan
    )
    panels = [("q_suc", "test success"), ("q_rob", "q_rob")]
    if w is not None:
        panels.append(("s_w", f"S_w, w = {w:g}"))
    n_seeds = here["seed"].nunique()
    axes_of = [x] if y is None else [x, y]
    per_seed = here.groupby([*axes_of, "seed"])[["q_suc", "q_rob", "s_w"]].mean()
    mean = per_seed.groupby(level=axes_of).mean()
    std = per_seed.groupby(level=axes_of).std()
    fig, axes = _subplots(1, len(panels), (4.0 * len(panels), 3.4))
    fig.set_layout_engine("constrained")
    for ax, (q, label) in zip(axes[0], panels, strict=True):
        if y is None:
            xs = mean.index.to_numpy(float)
            m, sd = mean[q].to_numpy(float), std[q].to_numpy(float)
            ax.plot(xs, m, marker="o", color="tab:red")
            if n_seeds > 1:
                ax.fill_between(xs, m - sd, m + sd, color="tab:red", alpha=0.2)
            best = int(np.nanargmax(m))
            ax.plot(xs[best], m[best], marker="*", ms=14, color="black")
            ax.set_xlabel(x)
            ax.set_ylabel(label)
            continue
        grid = mean[q].unstack(level=y)
        xs, ys = grid.index.to_numpy(float), grid.columns.to_numpy(float)
        z = grid.to_numpy(float).T  # rows: y, columns: x
        mesh = ax.pcolormesh(xs, ys, z, shading="nearest", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label=label)
        if len(xs) <= 9 and len(ys) <= 9:
            lo, hi = np.nanmin(z), np.nanmax(z)
            for i, yv in enumerate(ys):
                for j, xv in enumerate(xs):
                    light = z[i, j] < lo + 0.5 * (hi - lo)
                    ax.text(
                        xv,
                        yv,
                        f"{z[i, j]:.2f}",
                        ha="center",
                        va="center",
                        fontsize=6,
                        color="white" if light else "black",
                    )
        # Ties go to the first design in grid order (x slowest), as pandas' idxmax
        # over a landscape frame breaks them.
        bj, bi = np.unravel_index(int(np.nanargmax(z.T)), z.T.shape)
        dx = (xs[-1] - xs[0]) / max(1, len(xs) - 1)
        dy = (ys[-1] - ys[0]) / max(1, len(ys) - 1)
        ax.add_patch(
            Rectangle(
                (xs[bj] - dx / 2, ys[bi] - dy / 2),
                dx,
                dy,
                fill=False,
                edgecolor="red",
                linewidth=1.8,
            )
        )
        if designs is not None and not designs.empty:
            ax.scatter(
                designs[x],
                designs[y],
                s=90,
                facecolor="none",
                edgecolor="magenta",
                linewidth=1.0,
            )
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        ax.set_title(label, fontsize=9)
    fig.suptitle(
        f"{ENV_LABELS.get(env, env)}, {variant}, σ_ε = {sigma:g}: mean over {n_seeds} "
        "seeds" + ("" if len(coords) <= len(axes_of) else " and the other coordinates"),
        fontsize=9,
    )
    return _save(fig, path)


def plot_landscape_cross(
    panels: dict[
        str,
        tuple[pd.DataFrame, pd.DataFrame] | tuple[pd.DataFrame, pd.DataFrame, str, str],
    ],
    path: str | Path,
) -> Path:
    """One landscape's measure against another's, design by design.

    One panel per entry of ``panels``: title → ``(a, b)`` or ``(a, b, x, y)``, two
    :func:`~codesign.experiments.analysis.landscape` frames of one env's grid, one
    landscape each, and the measures read (``"q_rob"`` or ``"q_suc"``; by default
    ``a``'s q_rob and ``b``'s success). A point per design at (mean ``x`` over
    ``a``'s seeds, mean ``y`` over ``b``'s), boundary designs hollow, and in the
    title the per-seed Spearman ρ
    (:func:`~codesign.experiments.analysis.landscape_cross`) as mean ± std over seeds.

    Raises:
        ValueError: ``panels`` is empty, an entry is not 2 or 4 long, a measure is
            unknown, or a frame holds several landscapes of an env.
    """
    if not panels:
        raise ValueError("panels is empty: give at least one (a, b) pair")
    label = {"q_rob": "q_rob", "q_suc": "success"}
    for name, entry in panels.items():
        if len(entry) not in (2, 4):
            raise ValueError(
                f"panel {name!r} must be (a, b) or (a, b, x, y), got {len(entry)} items"
            )
    n = len(panels)
    fig, axes = _subplots(1, n, (4.2 * n, 4.0))
    fig.set_layout_engine("constrained")
    for ax, (name, entry) in zip(axes[0], panels.items(), strict=True):
        a_frame, b_frame = entry[0], entry[1]
        x, y = (entry[2], entry[3]) if len(entry) == 4 else ("q_rob", "q_suc")
        title = "\n".join(textwrap.wrap(name, 44))
        rho = analysis.landscape_cross(a_frame, b_frame, x=x, y=y)["rho"].dropna()
        a = analysis.landscape_means(a_frame)
        b = analysis.landscape_means(b_frame)
        if a.empty or b.empty or rho.empty:
            _no_data(ax, "no complete pair of landscapes")
            ax.set_title(title, fontsize=9)
            continue
        coords = analysis.landscape_coordinates(a_frame)
        pair = (
            a[[*coords, x, "on_boundary"]]
            .rename(columns={x: "_x"})
            .merge(b[[*coords, y]].rename(columns={y: "_y"}), on=coords)
        )
        inside = pair[~pair["on_boundary"]]
        edge = pair[pair["on_boundary"]]
        ax.scatter(inside["_x"], inside["_y"], s=18, color="C0", label="inside")
        ax.scatter(
            edge["_x"],
            edge["_y"],
            s=18,
            facecolor="none",
            edgecolor="C3",
            label="on the boundary",
        )
        ax.set_xlabel(f"mean {label[x]}")
        ax.set_ylabel(f"mean {label[y]}")
        spread = f" ± {rho.std():.2f}" if len(rho) > 1 else ""
        ax.set_title(
            f"{title}\nper-seed ρ {rho.mean():+.2f}{spread} ({len(rho)} seeds, "
            f"{len(pair)} designs)",
            fontsize=9,
        )
        ax.legend(fontsize=7, loc="best")
    return _save(fig, path)


def plot_stress(source: str | Path | pd.DataFrame, path: str | Path) -> Path:
    """Q_e5 of the factorial's cells against the test disturbance σ_ε (PNG + PDF).

    One row of panels per env, one panel per method; per cell of
    :func:`~codesign.experiments.analysis.stress_cells` a line over the tested σ_ε
    (mean ± standard error over seeds). Colour is the objective (blue w < 1, grey
    w = 1), a dashed line the policy that is not the paper's pairing; a dotted
    vertical line marks the runs' own σ_ε (the retest's point).

    Args:
        source: A results root or a ``stress_cells`` frame.
        path: The PNG to write (a PDF is written beside it).
    """
    if isinstance(source, pd.DataFrame):
        cells, train_sigma = source, {}
    else:
        per_seed = analysis.stress_seeds(source)
        if not (per_seed["source"] == "stress").any():
            per_seed = per_seed.iloc[:0]  # retests alone are not a stress test
        cells = analysis.stress_cells(source, per_seed=per_seed)
        train_sigma = analysis.training_sigmas(per_seed)
    if cells.empty:
        fig, axes = _subplots(1, 1, (6, 2.5))
        _no_data(axes[0][0], "no stress tests yet (codesign experiment stress)")
        return _save(fig, path)
    envs = _env_order(cells["env"])
    methods = [m for m in FACTORIAL_METHODS if m in set(cells["method"])]
    size = (3.2 * len(methods), 2.7 * len(envs))
    fig, axes = _subplots(len(envs), len(methods), size)
    for i, env in enumerate(envs):
        for j, method in enumerate(methods):
            ax = axes[i][j]
            here = cells[(cells["env"] == env) & (cells["method"] == method)]
            span = max(float(np.ptp(cells["sigma"])), 1e-9)
            for k, (cell, (label, color, hatch)) in enumerate(_FACTORIAL_STYLE.items()):
                rec = here[(here["w_lt1"] == cell[0]) & (here["policy"] == cell[1])]
                if rec.empty:
                    continue
                ax.errorbar(  # the cells side by side at each sigma, not on top
                    rec["sigma"] + (k - 1.5) * 0.012 * span,
                    rec["q_e5_mean"],
                    yerr=np.nan_to_num(rec["q_e5_se"].to_numpy(dtype=float)),
                    color=color,
                    linestyle="--" if hatch else "-",
                    marker="o",
                    markersize=3,
                    capsize=2,
                    label=label,
                )
            if env in train_sigma:
                ax.axvline(train_sigma[env], color="0.3", linestyle=":", linewidth=0.8)
            n = sorted(set(here["n_seeds"]))
            seeds = f"{n[0]}" if len(n) == 1 else f"{n[0]}-{n[-1]}"
            ax.set_title(
                f"{ENV_LABELS.get(env, env)}: {method.upper()} ({seeds} seeds)",
                fontsize=9,
            )
            ax.set_xlabel("σ_ε in testing")
            ax.set_ylabel("Q_e5")
            ax.grid(alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=2, fontsize=7)
    fig.tight_layout(rect=(0, 0, 1, 0.86 if len(envs) == 1 else 0.92))
    return _save(fig, path)


# =====================================================================================
# Designs drawn as tools (Fig. 7)
# =====================================================================================
def _rot90(points: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
    """Turn a tool frame that opens along +x into one that opens upwards (+y)."""
    p = np.asarray(points, dtype=float)
    return np.stack([-p[:, 1], p[:, 0]], axis=1)


def _box(centre: Sequence[float], half: Sequence[float], angle: float) -> np.ndarray:
    """Rectangle corners: ``half`` = (along, across) half extents, ``angle`` in rad."""
    c, s = math.cos(angle), math.sin(angle)
    hx, hy = half
    corners = np.array([(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)])
    rot = np.array([[c, -s], [s, c]])
    return corners @ rot.T + np.asarray(centre, dtype=float)


def _scoop_polygons(design: Sequence[float]) -> list[np.ndarray]:
    from codesign.envs.scoop import FINGER_THICKNESS, tip_arc

    l6, kappa = (float(v) for v in design)
    arc = tip_arc(l6, kappa)
    # Side view (x across the gripper, z up): the left tip in its joint frame (x
    # inward, z down the finger); a box's local axes are rotated by its pitch about +y.
    left = []
    for (cx, _, cz), phi, (hx, _, hz) in zip(
        arc.centres, arc.pitch, arc.half_extents, strict=True
    ):
        c, s = math.cos(phi), math.sin(phi)
        local = np.array([(-hx, -hz), (hx, -hz), (hx, hz), (-hx, hz)])
        left.append(
            np.stack(
                [
                    local[:, 0] * c + local[:, 1] * s + cx,
                    -local[:, 0] * s + local[:, 1] * c + cz,
                ],
                axis=1,
            )
        )
    left.append(arc.chisel[:3][:, [0, 2]])
    t = FINGER_THICKNESS / 2
    left.append(
        np.array(
            [(-t, 0.0), (t, 0.0), (t, _SCOOP_FINGER_SHOWN), (-t, _SCOOP_FINGER_SHOWN)]
        )
    )
    reach = float(max(arc.points[:, 0].max(), 0.0))
    half_gap = reach + _SCOOP_GAP_MARGIN
    out = []
    for poly in left:
        out.append(np.stack([poly[:, 0] - half_gap, poly[:, 1]], axis=1))
        out.append(np.stack([half_gap - poly[:, 0], poly[:, 1]], axis=1))
    return out


def tool_polygons(env: str, design: Sequence[float]) -> list[np.ndarray]:
    """The tool of a design as filled polygons, from the env's own geometry.

    Frames (the env's length unit, y up): Catch's basket in its body frame; the V of
    VPush and the U of Panda UPush with the apex at the origin, turned so the mouth
    opens upwards; Scoop's two fingertips seen from the side (tips pointing down,
    opened so they do not touch), with a stub of each finger.

    Args:
        env: Env id or short name.
        design: The design in physical units.

    Returns:
        A list of ``k x 2`` vertex arrays.
    """
    name = env_short(env)
    if name == "Catch":
        from codesign.envs.catch import basket_pieces

        _, pieces = basket_pieces(design)
        return [np.asarray(p, dtype=float) for p in pieces]
    if name == "VPush":
        from codesign.envs.vpush import finger_polygons

        return [_rot90(p) for p in finger_polygons(float(design[0]))]
    if name == "PandaUPush":
        from codesign.envs.panda_upush import u_tool_boxes

        return [
            _rot90(_box(centre, half[:2], yaw))
            for half, centre, yaw in u_tool_boxes(design)
        ]
    if name == "Scoop":
        return _scoop_polygons(design)
    raise ValueError(
        f"no tool drawing for env {env!r}; choose one of {', '.join(PAPER_ENVS)}"
    )


def _extent(polys: Iterable[np.ndarray], margin: float = 0.08) -> tuple[tuple, tuple]:
    pts = np.vstack(list(polys))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    size = float(max(hi - lo))
    pad = margin * size + 1e-9
    mid = 0.5 * (lo + hi)
    half = 0.5 * size + pad
    return (mid[0] - half, mid[0] + half), (mid[1] - half, mid[1] + half)


def draw_design(
    env: str,
    design: Sequence[float],
    *,
    width: int = 240,
    extent: tuple[tuple[float, float], tuple[float, float]] | None = None,
) -> np.ndarray:
    """A design drawn as its tool (see :func:`tool_polygons`), as an image.

    Args:
        env: Env id or short name.
        design: The design in physical units.
        width: Image width in pixels.
        extent: ``((x_min, x_max), (y_min, y_max))`` in the env's length unit; the
            default fits the tool. Pass one extent to draw several designs to scale.

    Returns:
        ``H x W x 3`` uint8 image.
    """
    polys = tool_polygons(env, design)
    xlim, ylim = extent if extent is not None else _extent(polys)
    canvas = Canvas(xlim, ylim, width=width)
    for p in polys:
        canvas.polygon(p, fill=COLORS["tool"], outline=COLORS["text"])
    return canvas.to_array()


def _design_text(env: str, design: Sequence[float]) -> str:
    space = _design_space_of(env)
    if space is None:
        return ", ".join(f"{v:.3g}" for v in design)
    return ", ".join(f"{n}={v:.3g}" for n, v in zip(space.names, design, strict=True))


def plot_fig7(
    root: str | Path,
    path: str | Path,
    *,
    envs: Iterable[str] | None = None,
    row: str = "mtbo_wlt1_b1",
    seed: int | None = None,
    max_panels: int = 4,
) -> Path:
    """Fig. 7: the designs d_i* of one run over its iterations, with test success.

    One row of panels per env (the paper: MTBO, w < 1, β = 1), drawn to one scale per
    env; each panel is annotated with i, the test success q_suc of d_i* and the
    rollouts charged so far. The run and panels are chosen by
    :func:`~codesign.experiments.analysis.fig7_snapshots`.

    Returns:
        The PNG path.
    """
    root = Path(root)
    env_list = (
        _env_order(envs)
        if envs is not None
        else _env_order(
            p.name for p in sorted((root / "table1").glob("*")) if p.is_dir()
        )
    )
    snaps = {
        e: analysis.fig7_snapshots(root, e, row=row, seed=seed, max_panels=max_panels)
        for e in env_list
    }
    if not env_list:
        fig, axes = _subplots(1, 1, (5.0, 1.5))
        axes[0][0].axis("off")
        _no_data(axes[0][0], f"no Table I runs under {root}")
        return _save(fig, path)
    n_rows = len(env_list)
    fig, axes = _subplots(n_rows, max_panels, (2.3 * max_panels, 2.6 * n_rows))
    for ax in axes.flat:
        ax.axis("off")
    for r, env in enumerate(env_list):
        s = snaps[env]
        if not s:
            _no_data(axes[r][0], f"{ENV_LABELS.get(env, env)}: no run of {row}")
            continue
        extent = _extent(
            [p for snap in s for p in tool_polygons(env, snap.design)], margin=0.05
        )
        for c, snap in enumerate(s):
            ax = axes[r][c]
            ax.imshow(draw_design(env, snap.design, width=220, extent=extent))
            ax.set_title(
                f"{ENV_LABELS.get(env, env)}  i = {snap.iteration + 1}\n"
                f"q_suc = {snap.test_success:.2f}, {snap.rollouts_total} rollouts",
                fontsize=7,
            )
            ax.text(
                0.5,
                -0.04,
                _design_text(env, snap.design),
                fontsize=6,
                ha="center",
                va="top",
                transform=ax.transAxes,
            )
        axes[r][0].text(
            -0.08,
            0.5,
            f"seed {s[0].seed}",
            rotation=90,
            fontsize=7,
            ha="right",
            va="center",
            transform=axes[r][0].transAxes,
        )
    fig.tight_layout()
    return _save(fig, path)
