from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from codesign.robustness.energy_bounded import (
    basket_distance,
    energy_bounded_score,
    escape_height,
    max_escape_height,
)

G = 9.81


def box_basket(width: float, left: float, right: float) -> list[tuple[float, float]]:
    """Vertical-sided basket: base [-w/2, w/2] at y = 0, side heights left/right."""
    h = width / 2
    return [(-h, left), (-h, 0.0), (h, 0.0), (h, right)]


def leaning_basket(
    base: float, length: float, alpha: float
) -> list[tuple[float, float]]:
    """Symmetric basket whose sides make the angle alpha with the base."""
    h = base / 2
    dx, dy = -length * math.cos(alpha), length * math.sin(alpha)
    return [(-h - dx, dy), (-h, 0.0), (h, 0.0), (h + dx, dy)]


def move(points, theta: float, t: tuple[float, float]):
    c, s = math.cos(theta), math.sin(theta)
    return [(c * x - s * y + t[0], s * x + c * y + t[1]) for x, y in points]


def test_closed_form_disk_at_known_depth() -> None:
    basket = box_basket(8.0, left=8.0, right=6.0)  # lower rim: the right side, 6
    r, m = 2.0, 0.5
    for y, p1 in ((2.0, 6.0), (4.0, 4.0), (7.0, 1.0)):
        got = energy_bounded_score(basket, (0.0, y), r, m, max_height=10.0, gravity=G)
        assert got.escape_height == pytest.approx(p1, rel=1e-12)
        assert got.escape_energy == pytest.approx(m * G * p1, rel=1e-12)
        assert got.score == pytest.approx(p1 / 10.0, rel=1e-12)


def test_closed_form_leaning_sides() -> None:
    alpha, length = 3 * math.pi / 4, 10.0
    basket = leaning_basket(6.0, length, alpha)
    r = 3.0
    resting = escape_height(basket, (0.0, r), r)
    assert resting == pytest.approx(length * math.sin(alpha), rel=1e-12)  # 7.071


def test_disk_on_a_basket_too_narrow_for_it() -> None:
    # A disk of radius 3 on a 5-wide basket with 6-high walls rests on the two rim
    # corners, its centre sqrt(9 - 2.5²) above the rim: it must rise the rest of r.
    basket = box_basket(5.0, 6.0, 6.0)
    y = 6.0 + math.sqrt(9.0 - 2.5**2)
    assert escape_height(basket, (0.0, y), 3.0) == pytest.approx(6.0 + 3.0 - y)
    # With a slack below the centre's distance to the basket it does not count.
    assert escape_height(basket, (0.0, y), 3.0, slack=1.0) == 0.0


def test_zero_outside_the_basket() -> None:
    basket = box_basket(8.0, 6.0, 6.0)
    r = 3.0
    assert escape_height(basket, (30.0, 3.0), r) == 0.0  # far away
    # Touching the outside of a 0.5-thick wall: centre r + 0.5 from the inner edge.
    assert escape_height(basket, (4.0 + 0.5 + r, 3.0), r) == 0.0
    assert escape_height(basket, (0.0, -5.0), r) == 0.0  # below the base
    # Above the escape height (still falling): zero, inside or not.
    assert escape_height(basket, (0.0, 6.0 + r + 0.01), r) == 0.0
    # A flat plate (both "sides" flat) cages nothing for an object resting on it.
    plate = leaning_basket(6.0, 5.0, math.pi)
    assert escape_height(plate, (0.0, r), r) == pytest.approx(0.0, abs=1e-12)


def test_monotone_in_depth() -> None:
    basket = leaning_basket(7.0, 8.0, 2.0)
    r = 3.0
    ys = np.linspace(r, 8.0 * math.sin(2.0) + r + 1.0, 60)
    p = [escape_height(basket, (0.0, float(y)), r) for y in ys]
    assert all(a >= b for a, b in itertools.pairwise(p))
    assert p[0] > 0.0 and p[-1] == 0.0
    inside = [v for v in p if v > 0.0]
    assert all(a > b for a, b in itertools.pairwise(inside))


@pytest.mark.parametrize("seed", range(5))
def test_invariant_under_translation_and_mirror(seed: int) -> None:
    rng = np.random.default_rng(seed)
    basket = leaning_basket(6.0, 9.0, 1.9)
    center = (float(rng.uniform(-2, 2)), float(rng.uniform(3, 8)))
    ref = escape_height(basket, center, 3.0)
    assert ref > 0.0
    t = (float(rng.uniform(-50, 50)), float(rng.uniform(-50, 50)))
    moved = move(basket, 0.0, t)
    got = escape_height(moved, (center[0] + t[0], center[1] + t[1]), 3.0)
    assert got == pytest.approx(ref, rel=1e-9, abs=1e-9)
    # Mirror about a vertical line: a reflection keeps heights, so p1 is unchanged.
    mirrored = [(-x, y) for x, y in reversed(basket)]
    assert escape_height(mirrored, (-center[0], center[1]), 3.0) == pytest.approx(ref)


def test_rotation_needs_gravity_rotated_too() -> None:
    """Gravity fixes "up": rotating basket and object alone changes p1; rotating
    gravity with them (the ``up`` vector) gives the same p1 (a rigid motion of the
    whole scene)."""
    basket = leaning_basket(6.0, 9.0, 1.9)
    center = (0.5, 4.0)
    ref = escape_height(basket, center, 3.0)
    theta, t = 0.7, (3.0, -2.0)
    moved = move(basket, theta, t)
    c = move([center], theta, t)[0]
    up = (-math.sin(theta), math.cos(theta))
    assert escape_height(moved, c, 3.0, up=up) == pytest.approx(ref, rel=1e-9)
    assert escape_height(moved, c, 3.0) != pytest.approx(ref, rel=1e-3)


def test_normalisation() -> None:
    assert max_escape_height(10.0, math.pi / 2, math.pi) == 10.0
    assert max_escape_height(10.0, 2.0, 3.0) == pytest.approx(10.0 * math.sin(2.0))
    assert max_escape_height(4.0, 0.2, 0.5) == pytest.approx(4.0 * math.sin(0.5))
    # An object pushed into the base (penetration) cannot score above 1.
    basket = box_basket(8.0, 10.0, 10.0)
    got = energy_bounded_score(basket, (0.0, 2.5), 3.0, 1.0, max_height=10.0)
    assert got.escape_height > 10.0 and got.score == 1.0
    for bad in ((10.0, 2.0, 1.0), (10.0, -0.1, 1.0), (0.0, 1.0, 2.0)):
        with pytest.raises(ValueError):
            max_escape_height(*bad)
    with pytest.raises(ValueError, match="max_height"):
        energy_bounded_score(basket, (0.0, 3.0), 3.0, 1.0, max_height=0.0)


def test_basket_distance() -> None:
    basket = box_basket(8.0, 6.0, 6.0)
    assert basket_distance(basket, (0.0, 3.0)) == 0.0
    assert basket_distance(basket, (0.0, 8.0)) == pytest.approx(2.0)  # above the rim
    assert basket_distance(basket, (7.0, 3.0)) == pytest.approx(3.0)  # beside a side
    assert basket_distance(basket, (7.0, 10.0)) == pytest.approx(5.0)  # off a corner
    # A precomputed distance is used as given.
    assert escape_height(basket, (0.0, 3.0), 3.0, distance=99.0) == 0.0
