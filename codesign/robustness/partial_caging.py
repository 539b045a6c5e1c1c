"""Partial caging score q_pc for planar pushing with an open, concave tool (V or U).

The paper (§IV-C.2, after Varava et al.'s partial caging) scores a push by the escape
path an object would have to take out of the tool: its *length* (how deep the object
sits inside the tool, measured from the mouth) and its *clearance* (how narrow the mouth
is compared with the object). Here both are normalised to [0, 1] and averaged:

    depth_term     = clip(depth(object centre from the mouth line) / tool depth, 0, 1)
    clearance_term = clip(1 - (mouth width - object width) / max mouth width, 0, 1)
    q_pc           = w · depth_term + (1 - w) · clearance_term      (w = depth_weight)

and q_pc = 0 when the object is not inside the tool: its centre must lie in the region
bounded by the tool's polyline and its mouth line, or within ``slack`` of the mouth
segment (one object radius by default, as the reference code does; unlike the reference,
an object touching the *outside* of the tool does not count).

The tool is given as a polyline in the plane that runs from one mouth tip, through the
back of the tool, to the other mouth tip: ``[tip_L, apex, tip_R]`` for a V,
``[tip_L, joint_L, apex, joint_R, tip_R]`` for the U tool of Panda UPush. The mouth line
joins the first and last points; the tool's depth is the largest distance of a polyline
point behind the mouth line. Everything is computed with Python floats: the function
runs every control step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = ["partial_caging_score", "point_in_polygon", "segment_distance"]

Point = tuple[float, float]


def segment_distance(p: Point, a: Point, b: Point) -> float:
    """Euclidean distance from point ``p`` to the segment ``a``–``b``."""
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    px, py = p[0] - ax, p[1] - ay
    den = dx * dx + dy * dy
    t = 0.0 if den == 0.0 else max(0.0, min(1.0, (px * dx + py * dy) / den))
    return math.hypot(px - t * dx, py - t * dy)


def point_in_polygon(p: Point, polygon: Sequence[Point]) -> bool:
    """Even-odd rule test of whether ``p`` lies inside a simple polygon."""
    x, y = p
    inside = False
    n = len(polygon)
    x0, y0 = polygon[n - 1]
    for i in range(n):
        x1, y1 = polygon[i]
        if (y1 > y) != (y0 > y) and x < (x0 - x1) * (y - y1) / (y0 - y1) + x1:
            inside = not inside
        x0, y0 = x1, y1
    return inside


def partial_caging_score(
    tool: Sequence[Sequence[float]],
    center: Sequence[float],
    radius: float,
    max_mouth_width: float,
    *,
    depth_weight: float = 0.5,
    slack: float | None = None,
) -> float:
    """Partial caging score q_pc ∈ [0, 1] of a disk-like object in an open tool.

    Args:
        tool: ``k x 2`` polyline (k ≥ 3) in world coordinates from one mouth tip through
            the back of the tool to the other tip, metres.
        center: Object centre ``(x, y)``, metres, same frame.
        radius: The object's caging radius (half its width across the mouth), metres.
        max_mouth_width: The largest mouth width the design space allows, metres; it
            normalises the clearance term.
        depth_weight: Weight w of the depth term; ``1 - w`` weighs the clearance.
        slack: How far outside the mouth the centre may be and still count as
            inside, metres; defaults to ``radius``.

    Returns:
        The score, 0 when the object is not inside the tool.
    """
    pts: list[Point] = [(float(p[0]), float(p[1])) for p in tool]
    if len(pts) < 3:
        raise ValueError(f"a tool polyline needs at least 3 points, got {len(pts)}")
    if not 0.0 <= depth_weight <= 1.0:
        raise ValueError(f"depth_weight must lie in [0, 1], got {depth_weight}")
    if max_mouth_width <= 0.0:
        raise ValueError(f"max_mouth_width must be positive, got {max_mouth_width}")
    slack = radius if slack is None else slack
    c: Point = (float(center[0]), float(center[1]))

    (lx, ly), (rx, ry) = pts[0], pts[-1]
    mouth = math.hypot(rx - lx, ry - ly)
    if mouth <= 0.0:
        return 0.0
    # Unit normal of the mouth line pointing into the tool (towards its back).
    nx, ny = -(ry - ly) / mouth, (rx - lx) / mouth
    mid_x, mid_y = 0.5 * (lx + rx), 0.5 * (ly + ry)
    back = [(px - mid_x) * nx + (py - mid_y) * ny for px, py in pts[1:-1]]
    if sum(back) < 0.0:  # the polyline runs the other way round: flip the normal
        nx, ny = -nx, -ny
        back = [-b for b in back]
    tool_depth = max(back)
    if tool_depth <= 0.0:
        return 0.0

    # Outside the tool region only the mouth is forgiving: an object touching the
    # outside of a finger is not caged at all, one about to enter the mouth is.
    if not point_in_polygon(c, pts) and segment_distance(c, pts[-1], pts[0]) > slack:
        return 0.0
    depth = (c[0] - mid_x) * nx + (c[1] - mid_y) * ny
    depth_term = min(1.0, max(0.0, depth / tool_depth))
    clearance_term = min(1.0, max(0.0, 1.0 - (mouth - 2.0 * radius) / max_mouth_width))
    return depth_weight * depth_term + (1.0 - depth_weight) * clearance_term
