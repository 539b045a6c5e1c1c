"""Energy-bounded caging score q_eb for an object held in a basket under gravity.

The paper (§IV-C.1, after Mahler et al.'s energy-bounded caging) scores a catch by the
least energy the object needs to escape from the basket: ``q_eb = m·g·p1``, where
``p1`` is how far the object's centre must *rise* to get out over the basket's lower
rim. For a disk of radius ``r`` (or any object whose smallest centre-to-boundary
distance is ``r``; a square of half-side ``r`` is the reference's second object), the
highest point of the cheapest escape path lies directly above the lower rim tip, at
height ``rim + r``, so

    p1 = max(0, min(up·tip_a, up·tip_b) + r - up·c)      if c is in the basket region
    p1 = 0                                              otherwise

where ``c`` is the object's centre, ``tip_a``/``tip_b`` are the basket's two rim tips
and ``up = -g/|g|``. This is a lower bound on the true escape height for a square (a
square resting on a rim face-down needs exactly ``r``), and exact for a disk over a
thin rim. The basket region is the polygon enclosed by the basket's inner polyline and
its rim line, grown by ``slack``: the reference uses ``0.9·r``, which counts an object
sitting on a basket too narrow for it (its centre less than ``r`` above the rim) but
not one that touches the *outside* of a side wall (its centre is ``r`` plus the wall
thickness away from the inner edge).

Normalisation: an object resting on the base has its centre ``r`` above the base, so
``p1 <= min(side heights)``. A side of length ``l`` at angle ``α`` to the base is
``l·sin α`` high, hence the largest depth a design space allows is

    p1_max = l_max · max_{α ∈ [α_low, α_high]} sin α      (:func:`max_escape_height`)

(10 for Catch: lengths up to 10, angles in [π/2, π]) and the normalised score is
``q_rob = clip(p1 / p1_max, 0, 1) = q_eb / (m·g·p1_max)``.

Invariance: ``p1`` is a difference of heights, so it is unchanged by any translation
of basket and object together and by a mirror image about a vertical line. A rotation
of basket and object alone changes it, because gravity fixes what "rise" means; rotating
``up`` with them restores it (the tests check both).

Every function works on Python floats (no numpy, no allocation in the common path):
the environment calls them every control step. Points may be given in any frame that
is a translation of the world frame (e.g. the basket's body frame), as long as the
basket and the object use the same one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from codesign.robustness.partial_caging import point_in_polygon, segment_distance

__all__ = [
    "EnergyBoundedScore",
    "basket_distance",
    "energy_bounded_score",
    "escape_height",
    "max_escape_height",
]

Point = tuple[float, float]

#: Default slack, as a fraction of the object radius (the reference's 0.9·r).
DEFAULT_SLACK_FRACTION = 0.9


class EnergyBoundedScore(NamedTuple):
    """The energy-bounded caging score of one object pose.

    Attributes:
        escape_height: p1, how far the object's centre must rise to escape over the
            lower rim, in length units (0 when the object is not in the basket).
        escape_energy: q_eb = m·g·p1, in mass · length² / time² (J in SI units).
        score: The normalised q_rob = p1 / p1_max, clipped to [0, 1].
    """

    escape_height: float
    escape_energy: float
    score: float


def basket_distance(basket: Sequence[Point], point: Sequence[float]) -> float:
    """Distance from ``point`` to the basket region (0 inside it).

    Args:
        basket: ``k x 2`` inner polyline (k ≥ 3) from one rim tip through the bottom of
            the basket to the other rim tip; the region is this polyline closed by the
            rim line (tip to tip).
        point: ``(x, y)`` in the same frame.

    Returns:
        0.0 if the point lies inside the closed polygon (even-odd rule), else its
        Euclidean distance to the polygon's boundary.
    """
    p = (float(point[0]), float(point[1]))
    if point_in_polygon(p, basket):
        return 0.0
    best = math.inf
    a = basket[-1]  # the closing edge (rim line) first
    for b in basket:
        d = segment_distance(p, a, b)
        if d < best:
            best = d
        a = b
    return best


def escape_height(
    basket: Sequence[Point],
    center: Sequence[float],
    radius: float,
    *,
    slack: float | None = None,
    up: tuple[float, float] = (0.0, 1.0),
    distance: float | None = None,
) -> float:
    """p1: how far the object's centre must rise to escape over the lower rim.

    Args:
        basket: ``k x 2`` inner polyline, rim tip to rim tip (see
            :func:`basket_distance`), length units.
        center: The object's centre ``(x, y)``, same frame.
        radius: The object's caging radius ``r`` (disk radius, square half-side).
        slack: How far outside the basket polygon the centre may be and still count
            as in the basket; defaults to ``0.9 · radius`` (the reference's).
        up: Unit vector against gravity, in the same frame.
        distance: ``basket_distance(basket, center)`` if the caller has it already.

    Returns:
        p1 ≥ 0 in length units; 0 when the object is not in the basket region or
        already at or above its escape height.
    """
    ux, uy = up
    cx, cy = float(center[0]), float(center[1])
    a, b = basket[0], basket[-1]
    rim = min(a[0] * ux + a[1] * uy, b[0] * ux + b[1] * uy)
    p1 = rim + radius - (cx * ux + cy * uy)
    if p1 <= 0.0:  # at or above the escape height (e.g. still falling from above)
        return 0.0
    if slack is None:
        slack = DEFAULT_SLACK_FRACTION * radius
    if distance is None:
        distance = basket_distance(basket, (cx, cy))
    return p1 if distance <= slack else 0.0


def energy_bounded_score(
    basket: Sequence[Point],
    center: Sequence[float],
    radius: float,
    mass: float,
    *,
    max_height: float,
    gravity: float = 9.81,
    slack: float | None = None,
    up: tuple[float, float] = (0.0, 1.0),
    distance: float | None = None,
) -> EnergyBoundedScore:
    """The energy-bounded caging score q_eb = m·g·p1 and its normalised q_rob.

    Args:
        basket: ``k x 2`` inner polyline, rim tip to rim tip (see
            :func:`basket_distance`), length units.
        center: The object's centre ``(x, y)``, same frame.
        radius: The object's caging radius ``r``, length units.
        mass: The object's mass.
        max_height: p1_max, the largest escape height the design space allows (see
            :func:`max_escape_height`), length units; must be positive.
        gravity: Magnitude g of the gravitational acceleration.
        slack: See :func:`escape_height`.
        up: Unit vector against gravity, in the same frame.
        distance: ``basket_distance(basket, center)`` if the caller has it already.

    Returns:
        ``EnergyBoundedScore(escape_height=p1, escape_energy=m·g·p1,
        score=clip(p1 / max_height, 0, 1))``.
    """
    if not max_height > 0.0:
        raise ValueError(f"max_height must be positive, got {max_height!r}")
    p1 = escape_height(basket, center, radius, slack=slack, up=up, distance=distance)
    score = p1 / max_height
    return EnergyBoundedScore(p1, mass * gravity * p1, 1.0 if score > 1.0 else score)


def max_escape_height(
    side_length_max: float, angle_low: float, angle_high: float
) -> float:
    """p1_max = l_max · max sin α over α ∈ [angle_low, angle_high].

    The deepest an object resting on the base can sit below the lower rim is the
    height of the lower side, ``l·sin α``; this is its maximum over the design box.

    Args:
        side_length_max: Upper bound of the side lengths, length units.
        angle_low: Lower bound of the base-to-side angle, radians, in [0, π].
        angle_high: Upper bound of the base-to-side angle, radians, in [0, π].

    Returns:
        p1_max in length units.
    """
    if not 0.0 <= angle_low <= angle_high <= math.pi:
        raise ValueError(
            f"angle bounds must satisfy 0 <= low <= high <= π, got [{angle_low}, "
            f"{angle_high}]"
        )
    if not side_length_max > 0.0:
        raise ValueError(f"side_length_max must be positive, got {side_length_max}")
    if angle_low <= math.pi / 2 <= angle_high:
        best_sin = 1.0
    else:
        best_sin = max(math.sin(angle_low), math.sin(angle_high))
    return side_length_max * best_sin
