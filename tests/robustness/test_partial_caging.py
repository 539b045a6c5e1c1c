from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from codesign.robustness.partial_caging import partial_caging_score, point_in_polygon


def v_tool(alpha: float, length: float = 1.0) -> list[tuple[float, float]]:
    """A V with its apex at the origin, opening towards +x."""
    c, s = math.cos(alpha / 2), math.sin(alpha / 2)
    return [(length * c, length * s), (0.0, 0.0), (length * c, -length * s)]


def transform(points, theta: float, t: tuple[float, float]):
    c, s = math.cos(theta), math.sin(theta)
    return [(c * x - s * y + t[0], s * x + c * y + t[1]) for x, y in points]


def test_closed_form_disk_in_v() -> None:
    alpha, r, wmax = math.pi / 2, 0.15, 2 * math.sin(11 * math.pi / 24)
    tool = v_tool(alpha)
    depth_total = math.cos(alpha / 2)
    mouth = 2 * math.sin(alpha / 2)
    for x in (0.3, 0.5, 0.65):
        depth = depth_total - x
        expected = 0.5 * depth / depth_total + 0.5 * (1 - (mouth - 2 * r) / wmax)
        got = partial_caging_score(tool, (x, 0.0), r, wmax)
        assert got == pytest.approx(expected, rel=1e-12)


def test_weights() -> None:
    tool = v_tool(math.pi / 3)
    depth_only = partial_caging_score(tool, (0.5, 0.0), 0.1, 2.0, depth_weight=1.0)
    assert depth_only == pytest.approx(
        (math.cos(math.pi / 6) - 0.5) / math.cos(math.pi / 6)
    )
    clear_only = partial_caging_score(tool, (0.5, 0.0), 0.1, 2.0, depth_weight=0.0)
    assert clear_only == pytest.approx(1 - (2 * math.sin(math.pi / 6) - 0.2) / 2.0)


def test_zero_outside_and_behind() -> None:
    tool = v_tool(math.pi / 2)
    assert partial_caging_score(tool, (-0.3, 0.0), 0.15, 2.0) == 0.0  # behind the apex
    assert partial_caging_score(tool, (3.0, 0.0), 0.15, 2.0) == 0.0  # far in front
    assert partial_caging_score(tool, (0.5, 1.0), 0.15, 2.0) == 0.0  # beside a finger
    # Touching the outside of a finger is not caging, even within one radius of it.
    assert partial_caging_score(tool, (0.3, -0.4), 0.15, 2.0) == 0.0
    # Just outside the mouth (within slack) counts, with zero depth term.
    just_out = partial_caging_score(tool, (math.cos(math.pi / 4) + 0.1, 0.0), 0.15, 2.0)
    assert 0.0 < just_out < 0.5 + 1e-12


def test_monotone_in_depth() -> None:
    tool = v_tool(2 * math.pi / 3)
    xs = np.linspace(0.05, 0.55, 30)
    scores = [partial_caging_score(tool, (x, 0.0), 0.1, 2.0) for x in xs]
    assert all(a >= b for a, b in itertools.pairwise(scores))
    assert scores[0] > scores[-1]


def test_rigid_motion_invariance() -> None:
    rng = np.random.default_rng(0)
    tool = [(0.1, 0.12), (0.06, 0.05), (0.0, 0.0), (0.06, -0.05), (0.1, -0.12)]
    for _ in range(50):
        obj = (rng.uniform(-0.05, 0.15), rng.uniform(-0.15, 0.15))
        theta, t = (
            rng.uniform(-math.pi, math.pi),
            (rng.uniform(-1, 1), rng.uniform(-1, 1)),
        )
        a = partial_caging_score(tool, obj, 0.03, 0.3)
        b = partial_caging_score(
            transform(tool, theta, t), transform([obj], theta, t)[0], 0.03, 0.3
        )
        assert a == pytest.approx(b, abs=1e-12)
        # Reversing the polyline's direction changes nothing.
        assert partial_caging_score(tool[::-1], obj, 0.03, 0.3) == pytest.approx(a)


def test_u_tool_closed_form() -> None:
    # U: proximal segments at ±45° of length 0.1, distal segments parallel to the axis.
    l4, l5, a = 0.1, 0.05, math.pi / 4
    jx, jy = l4 * math.cos(a), l4 * math.sin(a)
    tool = [(jx + l5, jy), (jx, jy), (0.0, 0.0), (jx, -jy), (jx + l5, -jy)]
    r, wmax = 0.04, 0.4
    depth_total = jx + l5
    x = 0.08
    expected = 0.5 * (depth_total - x) / depth_total + 0.5 * (
        1 - (2 * jy - 2 * r) / wmax
    )
    assert partial_caging_score(tool, (x, 0.0), r, wmax) == pytest.approx(expected)


def test_values_in_unit_interval_and_bad_args() -> None:
    rng = np.random.default_rng(1)
    for _ in range(200):
        alpha = rng.uniform(math.pi / 12, 11 * math.pi / 12)
        q = partial_caging_score(v_tool(alpha), rng.uniform(-1, 2, 2), 0.15, 1.98)
        assert 0.0 <= q <= 1.0
    with pytest.raises(ValueError, match="3 points"):
        partial_caging_score([(0, 0), (1, 0)], (0, 0), 0.1, 1.0)
    with pytest.raises(ValueError, match="depth_weight"):
        partial_caging_score(v_tool(1.0), (0.5, 0), 0.1, 1.0, depth_weight=1.5)


def test_point_in_polygon() -> None:
    square = [(0, 0), (1, 0), (1, 1), (0, 1)]
    assert point_in_polygon((0.5, 0.5), square)
    assert not point_in_polygon((1.5, 0.5), square)
