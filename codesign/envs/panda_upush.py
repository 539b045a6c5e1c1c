"""Panda UPush: a Franka Panda pushes a 2.5D object to a goal with a U-shaped tool.

The environment of the paper's §V-A.3 (SPEC §2.3), in pybullet. See
:class:`PandaUPush` for the full description. Module contents:

* the design space {α4, α5, l4, l5} of the symmetric U tool and its geometry
  (:func:`u_tool_polyline`, :func:`u_tool_boxes`);
* the five task objects (:data:`OBJECTS`): footprint polygons, masses, caging radii;
* :class:`PandaUPush`, the environment, and its scripted controller.

Physics in one paragraph: one headless ``DIRECT`` client per environment. The arm is
kinematic: every control step its seven joints are set to the inverse-kinematics
solution for the commanded end-effector pose (it sleeps in the dynamics world and
collides with nothing). The tool is one dynamic multibody (a compound of boxes built in
memory) held at the hand's pose by a fixed constraint whose world target follows the
hand, interpolated over the physics substeps. The object is a planar (x, y, yaw)
multibody resting on the table; table friction acts through force-limited joint motors.
Only the tool and the object collide, so the only contact manifold is theirs.
"""

from __future__ import annotations

import itertools
import logging
import math
from array import array
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, ClassVar

import numpy as np

from codesign.envs._bullet import (
    connect_direct,
    disconnect,
    is_connected,
    pybullet_data_path,
    quiet_stdout,
)
from codesign.envs._bullet import pybullet as pb
from codesign.envs.base import CodesignEnv, ScriptedController, SimStep
from codesign.envs.rendering import COLORS, Canvas
from codesign.robustness.partial_caging import partial_caging_score, point_in_polygon
from codesign.spaces import Constraint, DesignSpace, Parameter, TaskSpace

__all__ = [
    "MAX_MOUTH_WIDTH",
    "OBJECTS",
    "ObjectSpec",
    "PandaUPush",
    "tip_half_width",
    "u_tool_boxes",
    "u_tool_depth",
    "u_tool_polyline",
]

logger = logging.getLogger(__name__)

# -- timing and control ---------------------------------------------------------------
CONTROL_PERIOD = 0.1  # s: 10 Hz control, as the reference
MAX_SPEED = 0.1  # m/s per axis of the tool-frame planar velocity (reference)
MAX_YAW_RATE = 0.5  # rad/s (reference)
HEADING_HOME = -math.pi / 2  # rad: start heading of the tool axis (pushes towards -y)
HEADING_RANGE = 3.0  # rad: heading target within HOME ± this (joint 7 binds first)
GRAVITY = 9.81  # m/s^2: loads the table friction (the world itself has none)
JOINT_ERP = 0.8  # error reduction of non-contact constraints (tool hold: 0.2 mm lag)

# -- scene geometry (world frame: arm base at the origin, table top at z = 0) ---------
TABLE_TOP_Z = 0.0  # m
EE_HEIGHT = 0.10  # m: panda_grasptarget above the table (object tops are at 0.064 m)
TOOL_Z = 0.03  # m: centre height of the U's segments (they span 0.02..0.04 m)
SEGMENT_THICKNESS = 0.01  # m (reference)
SEGMENT_HEIGHT = 0.02  # m (reference)
MIN_TIP_HALF_WIDTH = 0.02  # m: l4·sin(α4/2) + l5·sin(α5) must reach this (reference)
OBJECT_HEIGHT = 0.064  # m (reference)
WORKSPACE_X = (0.20, 0.75)  # m: EE or object outside ends the episode (reference)
WORKSPACE_Y = (-0.40, 0.40)  # m
GOAL_TOLERANCE = 0.05  # m: planar object-goal distance for success (reference)

# -- dynamics --------------------------------------------------------------------------
OBJECT_FRICTION = 40.0 / 77.0  # lateral friction of object and table (reference)
TABLE_FRICTION = 40.0 / 77.0
TOOL_FRICTION = 0.2  # tool lateral friction (reference); pybullet multiplies pairs
TOOL_MASS = 1.0  # kg
TOOL_MAX_FORCE = 100.0  # N: force limit of the constraint holding the tool at the hand
# m: Bullet's collision margin of convex hulls; hull footprints are inset by it
HULL_MARGIN = 0.001
DISTURBANCE_DURATION = 0.002  # s: the reference's force acted for one 1/500 s substep

# -- start-state distribution ----------------------------------------------------------
START_EE_X = (0.30, 0.60)  # m (reference)
START_EE_Y = (0.20, 0.30)  # m (reference)
START_HEADING_SPREAD = math.pi / 18  # rad: heading ~ HOME + U(-spread, spread)
START_OBJECT_GAP = (0.02, 0.08)  # m: caging circle ahead of the mouth line
START_OBJECT_LATERAL = (-0.03, 0.03)  # m: object offset across the tool axis
START_CLEARANCE = 0.002  # m: the object starts at least this far from the tool
START_GOAL_DISTANCE = (0.10, 0.30)  # m: goal beyond the object
START_GOAL_ANGLE = math.pi / 4  # rad: goal direction within ± this of the tool axis
# m: the goal region, where the arm can still get behind the object (at EE_HEIGHT it
# cannot reach x < 0.27 m near y = 0, nor the far corners of the workspace)
START_GOAL_X = (0.30, 0.70)
START_GOAL_Y = (-0.35, 0.35)

# -- reward shaping --------------------------------------------------------------------
K_OBJECT_GOAL = 4.0  # 1/m: potential weight of the object-goal distance
K_TOOL_SEAT = 2.0  # 1/m: potential weight of the tool's distance to its pushing seat
K_HEADING = 0.2  # 1/rad: potential weight of the heading error to the push direction
DEFAULT_TIME_PENALTY = 0.03  # per step, part of R_int (see the class docstring)

# -- simulator housekeeping ------------------------------------------------------------
SHAPE_BUDGET = 256  # tool shapes made before resetSimulation frees them (never freed)
PANDA_URDF = "franka_panda/panda.urdf"
MOVABLE_JOINTS = (0, 1, 2, 3, 4, 5, 6, 9, 10)  # the 9 DOF IK reports
EE_LINK = 11  # panda_grasptarget
FINGER_OPENING = 0.02  # m per finger
MOUNT_YAW = math.pi  # rad: tool axis = hand x-axis turned by this (centres joint 7)
IK_ITERATIONS = 5  # damped-least-squares iterations per control step
IK_DAMPING = 1e-3  # joint damping of the IK (small: converges to < 0.01 mm in 5 steps)
IK_RESIDUAL = 1e-6  # m
# Joint angles (rad) with the EE at (0.45, 0.25, EE_HEIGHT), heading HOME: the middle of
# the start region, found once with pybullet's null-space IK; joint 7 sits mid-range.
Q_NEUTRAL = (0.1441, 0.3189, 0.3422, -2.3437, -0.2185, 2.6351, -0.1234, 0.02, 0.02)

_GROUP_TOOL, _GROUP_OBJECT = 1, 2
_WS_CENTER = (
    0.5 * (WORKSPACE_X[0] + WORKSPACE_X[1]),
    0.5 * (WORKSPACE_Y[0] + WORKSPACE_Y[1]),
)
_WS_HALF = (
    0.5 * (WORKSPACE_X[1] - WORKSPACE_X[0]),
    0.5 * (WORKSPACE_Y[1] - WORKSPACE_Y[0]),
)
_REL_SCALE = 0.1  # m: object-in-tool-frame observation scale (about a tool's size)
_GOAL_REL_SCALE = 0.25  # m: goal-relative-to-object observation scale


_Design = Sequence[float] | np.ndarray  # alpha4, alpha5, l4, l5


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


# =====================================================================================
# Tool geometry
# =====================================================================================
def tip_half_width(design: _Design) -> float:
    """Lateral coordinate of the distal tips, l4·sin(α4/2) + l5·sin(α5), metres."""
    a4, a5, l4, l5 = (float(x) for x in design)
    return l4 * math.sin(a4 / 2.0) + l5 * math.sin(a5)


def u_tool_depth(design: _Design) -> float:
    """Depth of the U: the tips' coordinate along the tool axis, metres."""
    a4, a5, l4, l5 = (float(x) for x in design)
    return l4 * math.cos(a4 / 2.0) + l5 * math.cos(a5)


def u_tool_polyline(design: _Design) -> np.ndarray:
    """Inner edges of the U, tool frame: ``[tip_L, joint_L, apex, joint_R, tip_R]``.

    The tool frame has its origin at the apex (where the inner edges of the proximal
    segments meet) and its +x axis along the pushing axis, out through the mouth.

    Returns:
        ``5 x 2`` array, metres.
    """
    a4, a5, l4, l5 = (float(x) for x in design)
    jx, jy = l4 * math.cos(a4 / 2.0), l4 * math.sin(a4 / 2.0)
    tx, ty = jx + l5 * math.cos(a5), jy + l5 * math.sin(a5)
    return np.array([(tx, ty), (jx, jy), (0.0, 0.0), (jx, -jy), (tx, -ty)])


def u_tool_boxes(
    design: _Design,
) -> list[tuple[tuple[float, float, float], tuple[float, float], float]]:
    """The boxes the tool is built from, in the tool frame.

    Each segment is a box of length l, thickness ``SEGMENT_THICKNESS`` and height
    ``SEGMENT_HEIGHT`` whose inner face lies exactly on the inner edge of
    :func:`u_tool_polyline`; the thickness extrudes outwards. A distal segment shorter
    than 0.1 mm is left out.

    Returns:
        ``[(half_extents (x, y, z), centre (x, y), yaw), ...]``, metres and radians:
        proximal left, proximal right, then distal left and right if present.
    """
    a4, a5, l4, l5 = (float(x) for x in design)
    t = SEGMENT_THICKNESS
    poly = u_tool_polyline(design)
    out = []
    segments = [(poly[2], a4 / 2.0, l4, 1.0), (poly[2], -a4 / 2.0, l4, -1.0)]
    if l5 > 1e-4:
        segments += [(poly[1], a5, l5, 1.0), (poly[3], -a5, l5, -1.0)]
    for start, yaw, length, side in segments:
        c, s = math.cos(yaw), math.sin(yaw)
        # Outward normal: away from the tool axis on either side.
        nx, ny = -s * side, c * side
        cx = start[0] + 0.5 * length * c + 0.5 * t * nx
        cy = start[1] + 0.5 * length * s + 0.5 * t * ny
        out.append(((0.5 * length, 0.5 * t, 0.5 * SEGMENT_HEIGHT), (cx, cy), yaw))
    return out


def _segments_do_not_cross(design: np.ndarray) -> float:
    return tip_half_width(design) - MIN_TIP_HALF_WIDTH


_DESIGN_SPACE = DesignSpace(
    [
        Parameter(
            "alpha4",
            math.pi / 6,
            5 * math.pi / 6,
            "rad",
            "angle between the two proximal segments",
        ),
        Parameter(
            "alpha5",
            -math.pi / 3,
            math.pi / 3,
            "rad",
            "absolute angle of each distal segment to the tool axis (>0 opens)",
        ),
        Parameter("l4", 0.05, 0.12, "m", "length of each proximal segment"),
        Parameter("l5", 0.0, 0.08, "m", "length of each distal segment"),
    ],
    constraints=[
        Constraint(
            "segments_do_not_cross",
            _segments_do_not_cross,
            f"the distal tips' lateral coordinate l4·sin(alpha4/2) + l5·sin(alpha5) "
            f"must be at least {MIN_TIP_HALF_WIDTH} m (otherwise the distal segments "
            f"cross or the mouth closes)",
        )
    ],
)

# The widest mouth the design box allows: every term of the tip's lateral coordinate
# is largest at its upper bound (sin is increasing on both angle ranges).
MAX_MOUTH_WIDTH = 2.0 * tip_half_width(_DESIGN_SPACE.high)


# =====================================================================================
# Task objects
# =====================================================================================
@dataclass(frozen=True)
class ObjectSpec:
    """One task object: a convex prism of height ``OBJECT_HEIGHT``.

    Attributes:
        name: Task name.
        mass: kg (the reference's measured masses of the real objects).
        caging_radius: Half the object's width across the mouth, m (reference table).
        footprint: Convex footprint polygon, counter-clockwise, centroid at the
            origin, m (a 64-gon for the circle; used for drawing and inertia).
        kind: ``"cylinder"``, ``"box"`` or ``"hull"`` (the collision primitive).
        size: Radius (cylinder) or half extents (box), m; unused for hulls.
    """

    name: str
    mass: float
    caging_radius: float
    footprint: tuple[tuple[float, float], ...]
    kind: str
    size: tuple[float, ...] = ()

    @cached_property
    def inertia_zz(self) -> float:
        """Moment of inertia about the vertical axis through the centroid, kg m^2."""
        return (
            self.mass
            * _polygon_polar_moment(self.footprint)
            / _polygon_area(self.footprint)
        )

    @cached_property
    def torsion_radius(self) -> float:
        """Mean distance of the footprint from its centroid, m.

        Under uniform pressure the table's friction torque on a spinning object is
        μ·m·g times this radius (2r/3 for a disk).
        """
        return _polygon_mean_radius(self.footprint)


def _polygon_area(poly: Sequence[Sequence[float]]) -> float:
    x, y = np.asarray(poly, dtype=float).T
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _polygon_centroid(poly: Sequence[Sequence[float]]) -> tuple[float, float]:
    x, y = np.asarray(poly, dtype=float).T
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cross = x * y1 - x1 * y
    a = 0.5 * cross.sum()
    return float(((x + x1) * cross).sum() / (6 * a)), float(
        ((y + y1) * cross).sum() / (6 * a)
    )


def _polygon_polar_moment(poly: Sequence[Sequence[float]]) -> float:
    """∫(x² + y²) dA over the polygon, about the origin, m^4."""
    x, y = np.asarray(poly, dtype=float).T
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cross = x * y1 - x1 * y
    ix = (cross * (y * y + y * y1 + y1 * y1)).sum() / 12.0
    iy = (cross * (x * x + x * x1 + x1 * x1)).sum() / 12.0
    return float(ix + iy)


def _polygon_mean_radius(poly: Sequence[Sequence[float]], n: int = 301) -> float:
    """(1/A)∫|r| dA over a convex polygon, by a fine grid (computed once per object)."""
    pts = np.asarray(poly, dtype=float)
    lo, hi = pts.min(0), pts.max(0)
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n))
    inside = np.ones_like(gx, dtype=bool)
    for a, b in zip(pts, np.roll(pts, -1, axis=0), strict=True):
        inside &= (b[0] - a[0]) * (gy - a[1]) - (b[1] - a[1]) * (gx - a[0]) >= 0.0
    return float(np.hypot(gx[inside], gy[inside]).mean())


def _regular_polygon(rx: float, ry: float, n: int) -> tuple[tuple[float, float], ...]:
    return tuple(
        (rx * math.cos(2 * math.pi * i / n), ry * math.sin(2 * math.pi * i / n))
        for i in range(n)
    )


def _centered(poly: Sequence[Sequence[float]]) -> tuple[tuple[float, float], ...]:
    cx, cy = _polygon_centroid(poly)
    return tuple((float(x - cx), float(y - cy)) for x, y in poly)


def _inset(poly: Sequence[Sequence[float]], d: float) -> list[tuple[float, float]]:
    """Move every edge of a convex CCW polygon inwards by ``d`` (a hull's margin)."""
    pts = np.asarray(poly, dtype=float)
    n = len(pts)
    lines = []
    for i in range(n):
        a, b = pts[i], pts[(i + 1) % n]
        t = (b - a) / np.linalg.norm(b - a)
        normal = np.array([-t[1], t[0]])  # inward for a CCW polygon
        lines.append((a + d * normal, t))
    out = []
    for i in range(n):
        (p0, t0), (p1, t1) = lines[i - 1], lines[i]
        # Intersect p0 + s t0 with p1 + u t1.
        mat = np.array([t0, -t1]).T
        s = np.linalg.solve(mat, p1 - p0)[0]
        out.append((float(p0[0] + s * t0[0]), float(p0[1] + s * t0[1])))
    return out


_QUAD_VERTICES = ((-0.036, -0.052), (0.016, -0.033), (0.044, 0.028), (-0.019, 0.047))

OBJECTS: tuple[ObjectSpec, ...] = (
    ObjectSpec(
        "circle", 0.079, 0.04, _regular_polygon(0.04, 0.04, 64), "cylinder", (0.04,)
    ),
    ObjectSpec(
        "rectangle",
        0.116,
        0.029,
        ((-0.029, -0.0655), (0.029, -0.0655), (0.029, 0.0655), (-0.029, 0.0655)),
        "box",
        (0.029, 0.0655),
    ),
    ObjectSpec(
        "square",
        0.104,
        0.04,
        ((-0.04, -0.04), (0.04, -0.04), (0.04, 0.04), (-0.04, 0.04)),
        "box",
        (0.04, 0.04),
    ),
    ObjectSpec("oval", 0.111, 0.04, _regular_polygon(0.04, 0.06, 32), "hull"),
    ObjectSpec(
        "irregular_quadrilateral", 0.084, 0.027, _centered(_QUAD_VERTICES), "hull"
    ),
)
OBJECT_NAMES = tuple(o.name for o in OBJECTS)


# =====================================================================================
# The environment
# =====================================================================================
class PandaUPush(CodesignEnv):
    """Panda UPush: push a 2.5D object into a goal region with a U-shaped tool.

    ## Description

    A Franka Emika Panda (``franka_panda/panda.urdf`` from ``pybullet_data``, fixed
    base at the origin) holds a symmetric U-shaped tool at a fixed height above a table
    and pushes one of five objects to a goal, in pybullet (SPEC §2.3, paper §V-A.3).

    *Arm.* The commanded end-effector pose (EE at ``EE_HEIGHT`` = 0.10 m, pointing
    down) is tracked through pybullet's inverse kinematics (damped least squares, 5
    iterations from the current joints) at 10 Hz. The arm is kinematic: every control
    step its joints are set to the solution, clipped to the joint limits; it sleeps in
    the dynamics world and collides with nothing (it stays above the 0.064 m objects).
    The hand's pose is the forward kinematics of the clipped solution, so the tool
    goes only where the arm reaches: at this height not x < 0.27 m near y = 0, nor the
    far corners of the workspace (radius > 0.81 m). Measured over random actions
    (``benchmarks/env_steps_panda_upush.py``): the hand lands within 0.001 mm of its
    target (99th percentile) inside the reachable workspace.

    *Tool.* One dynamic multibody of ``TOOL_MASS`` = 1 kg, a compound of boxes built
    in memory, held at the hand's pose (hand frame turned by ``MOUNT_YAW``, lowered to
    ``TOOL_Z``) by a fixed constraint of at most ``TOOL_MAX_FORCE`` = 100 N whose world
    target follows the hand, interpolated over the substeps; it trails the hand by
    0.2 mm at full speed (0.35 mm at most). Why not a torque-driven arm with the tool
    on a link constraint: the arm's articulated dynamics and the link constraint cost
    about 60 µs per substep, too much for 1,000 control steps per second at 10 Hz
    control; this way only the tool-object contact is simulated, and fully.

    *Object.* A prism of height ``OBJECT_HEIGHT`` modelled as a planar body: prismatic
    x, prismatic y and revolute z joints on a base at the table (a 2.5D object cannot
    tip; as a free body its flat single-point contacts sank 7 mm into the table and
    tilted by 2° at a 100 Hz step). Table friction is Coulomb friction at those joints:
    the x/y motor force limits share μ·m·g along the sliding direction (equally at
    rest), the yaw motor is limited to μ·m·g·r̄ with r̄ the footprint's mean radius
    (uniform pressure), μ = (40/77)² ≈ 0.27 being the reference's object-table friction
    as pybullet combines it (the product of both lateral frictions); tool-object
    friction is 0.2·40/77 ≈ 0.10 likewise. Only tool and object collide.

    *Physics step.* ``substeps`` steps of ``CONTROL_PERIOD / substeps`` (default 10 of
    10 ms), ``solver_iterations`` (default 20) solver iterations, no gravity (nothing
    responds to it: the arm is kinematic, the tool held, the object's weight enters the
    friction only). Against 40 substeps with 50 iterations, over 40 scripted pushes:
    the same success rate, the object's final position replayed open loop within
    0.4 mm (median), tool-object penetration at most 0.6 mm (0.1 mm for the fine step).

    ## Design Parameters

    | name   | unit | bounds       | meaning                                      |
    |--------|------|--------------|----------------------------------------------|
    | alpha4 | rad  | [π/6, 5π/6]  | angle between the two proximal segments      |
    | alpha5 | rad  | [-π/3, π/3]  | absolute angle of a distal segment to the axis |
    | l4     | m    | [0.05, 0.12] | proximal segment length                      |
    | l5     | m    | [0, 0.08]    | distal segment length                        |

    Two proximal segments of length l4 leave the apex at ±α4/2 about the tool axis; two
    distal segments of length l5 start at their ends at the absolute angles ±α5
    (reference; α5 > 0 opens the mouth). Segments are 0.01 m thick (extruded outwards
    from the inner edges) and 0.02 m tall. Constraint ``segments_do_not_cross``: the
    tips' lateral coordinate l4·sin(α4/2) + l5·sin(α5) ≥ 0.02 m (the reference's
    training threshold); sampling rejects violating designs and ``reset`` raises
    ``ValueError`` on them. A tool shape is built once per design and cached; pybullet
    never frees shapes, so after ``SHAPE_BUDGET`` = 256 new designs the next reset
    calls ``resetSimulation`` and reloads the scene (0.16 s).

    ## Tasks

    ``circle`` (cylinder r 0.04 m, 0.079 kg), ``rectangle`` (0.058 × 0.131 m,
    0.116 kg), ``square`` (0.08 × 0.08 m, 0.104 kg), ``oval`` (0.08 × 0.12 m ellipse as
    a 32-gon, 0.111 kg), ``irregular_quadrilateral`` (the reference's four vertices,
    0.084 kg); caging radii 0.04, 0.029, 0.04, 0.04, 0.027 m (reference). Hulls are
    built from vertices in memory, inset by Bullet's 1 mm collision margin.

    ## Action Space

    ``Box(-1, 1, (3,))``: the tool's planar velocity (forward along its axis, lateral
    to its left) and yaw rate, **in the tool frame**, scaled to at most 0.1 m/s per
    axis and 0.5 rad/s (reference). The tool frame makes a command mean the same
    wherever the object lies, as the tool-frame observations do. The target is the
    hand's current pose advanced by the command over 0.1 s (no wind-up); its heading
    stays within −π/2 ± 3 rad (joint 7's limits bind first in most places).

    ## Observation Space

    ``state_dim`` = 19 float32 values, then the design (unit cube) and the one-hot task:
    tool apex position (x, y) scaled to [-1, 1] over the workspace; cos, sin of the tool
    heading; object position (scaled likewise); cos, sin of the object's yaw; object
    velocity (vx, vy per 0.1 m/s, yaw rate per 0.5 rad/s); goal position (scaled); the
    object's position in the tool frame (per 0.1 m); cos, sin of the object's yaw
    relative to the tool; the goal relative to the object in the tool frame (per
    0.25 m).

    ## Rewards

    ``reward = w_int·R_int + w_suc·R_suc + w_rob·R_rob`` with

    * ``R_int = Φ(s') − Φ(s) − time_penalty``, a potential difference with
      Φ = −(4/m·d(object, goal) + 2/m·d(apex, seat) + 0.2/rad·|heading error|), where
      the seat is the point on the object-goal line, behind the object, where the apex
      sits once the object rests in the U, and the heading error is to the object-goal
      direction: the tool is drawn behind the object with its mouth facing the goal,
      then the object to the goal. The potential part sums to Φ(end) − Φ(start).
    * ``R_suc`` = +1 on success, −1 on failure (leaving the workspace), else 0.
    * ``R_rob`` = this step's partial caging score q_rob ∈ [0, 1] (SPEC §2.2): the U's
      inner-edge polyline in the world from the tool's actual pose, the mouth between
      the distal tips, depth along the tool's pushing axis (the reference measured it
      across), the task's caging radius, ``MAX_MOUTH_WIDTH`` = 0.370 m from the
      design bounds, depth weight ``depth_weight``.

    Never finishing is never attractive with the default weights: a step costs
    ``w_int·time_penalty`` = 0.03 and the robustness term pays at most ``w_rob`` =
    0.03, so a perfectly caged idle step at best breaks even, while success pays
    ``w_suc`` = 10; and leaving the workspace (−10) costs more than the time penalty of
    a whole episode (9 over the 300-step limit), so giving up never pays either.
    Weights with ``w_rob > w_int·time_penalty`` are accepted with a logged warning.

    ## Starting State

    EE at x ~ U(0.30, 0.60), y ~ U(0.20, 0.30) m (reference), heading −π/2 + U(±π/18)
    (the reference: −π/2 exactly). Unlike the reference, whose object ignored the
    tool's position, the object spawns in front of the tool's mouth: its caging
    circle ``U(0.02, 0.08)`` m ahead of the mouth line, ``U(−0.03, 0.03)`` m off the
    axis, yaw U(−π, π). The caging radius is half the object's narrow width, so a
    turned rectangle or quadrilateral can reach into the mouth from there (about 1 %
    of resets): such an object is moved straight ahead along the tool axis until it
    clears the tool by 2 mm (no random draw, so every other episode is as drawn; the
    goal stays where it was drawn, at least 0.08 m away). The goal lies
    ``U(0.10, 0.30)`` m beyond the object within ±π/4 of the tool axis,
    rejection-sampled into x ∈ [0.30, 0.70], y ∈ [−0.35, 0.35] m, where the arm can
    still get behind the object. All draws use ``np_random``.

    ## Episode End

    Terminated on success (object centre within 0.05 m of the goal, in the plane) or
    failure (tool apex or object centre outside x ∈ [0.20, 0.75], y ∈ [−0.4, 0.4] m).
    Truncated by the registration's time limit, 300 steps = 30 s (the reference allowed
    500): about seven times the 43 steps the scripted controller needs on average.

    ## Disturbance

    With σ_ε > 0, every control step draws ε ~ N(0, σ_ε² I₂) N: a planar force on the
    object acting for ``DISTURBANCE_DURATION`` = 2 ms per control step, as in the
    reference (whose force lasted one 1/500 s substep): the impulse ε·2 ms is delivered
    in the first physics substep (force ε·2 ms/dt), whatever the substep. σ_ε = 1.8 N
    by default (the paper's). That impulse is small (its std 3.6 mN·s, mostly taken by
    the table friction): the scripted pushes succeed as often with it as without.

    ## Arguments

    | argument            | default     | meaning                                  |
    |---------------------|-------------|------------------------------------------|
    | w_int, w_suc, w_rob | 1, 10, 0.03 | reward weights                           |
    | disturbance_sigma   | 1.8         | σ_ε in N; 0 turns the disturbance off    |
    | time_penalty        | 0.03        | per-step cost inside R_int               |
    | depth_weight        | 0.5         | weight of the depth term of q_rob        |
    | substeps            | 10          | physics substeps per 0.1 s control step  |
    | solver_iterations   | 20          | constraint-solver iterations per substep |
    | render_mode         | None        | ``"rgb_array"``: a top-down drawing      |

    Pickling rebuilds the scene and replays the episode from its start with the
    recorded actions and disturbances (pybullet's state, contact caches included,
    cannot be pickled); every episode starts from the same simulator state whatever
    came before, so the copy continues bit for bit (checked on unpickling).

    ## Version History

    * v0: first version.
    """

    design_space: ClassVar[DesignSpace] = _DESIGN_SPACE
    task_space: ClassVar[TaskSpace] = TaskSpace.finite(
        OBJECT_NAMES, description="the object pushed (its cross-section)"
    )
    state_dim: ClassVar[int] = 19
    action_dim: ClassVar[int] = 3
    default_disturbance_sigma: ClassVar[float] = 1.8
    metadata: dict[str, Any] = {  # noqa: RUF012  (gymnasium reads it per class)
        "render_modes": ["rgb_array"],
        "render_fps": round(1.0 / CONTROL_PERIOD),
    }

    # Attributes that live in the physics client; rebuilt on unpickling.
    _SIM_ATTRS: ClassVar[tuple[str, ...]] = (
        "_client",
        "_robot",
        "_goal_marker",
        "_tool_body",
        "_tool_constraint",
        "_tool_design",
        "_object_body",
        "_shape_cache",
        "_object_shapes",
        "_shapes_made",
        "_world_resets",
    )

    def __init__(
        self,
        *,
        w_int: float = 1.0,
        w_suc: float = 10.0,
        w_rob: float = 0.03,
        disturbance_sigma: float | None = None,
        render_mode: str | None = None,
        time_penalty: float = DEFAULT_TIME_PENALTY,
        depth_weight: float = 0.5,
        substeps: int = 10,
        solver_iterations: int = 20,
    ) -> None:
        super().__init__(
            w_int=w_int,
            w_suc=w_suc,
            w_rob=w_rob,
            disturbance_sigma=disturbance_sigma,
            render_mode=render_mode,
        )
        if not (math.isfinite(time_penalty) and time_penalty >= 0):
            raise ValueError(
                f"time_penalty must be a finite number >= 0, got {time_penalty!r}"
            )
        if not 0.0 <= depth_weight <= 1.0:
            raise ValueError(f"depth_weight must lie in [0, 1], got {depth_weight!r}")
        if int(substeps) != substeps or substeps < 1:
            raise ValueError(f"substeps must be a positive integer, got {substeps!r}")
        if int(solver_iterations) != solver_iterations or solver_iterations < 1:
            raise ValueError(
                "solver_iterations must be a positive integer, got "
                f"{solver_iterations!r}"
            )
        if self.w_rob > self.w_int * time_penalty:
            logger.warning(
                "w_rob=%g exceeds w_int*time_penalty=%g: a step with the object caged "
                "pays more than it costs, so never finishing can look attractive",
                self.w_rob,
                self.w_int * time_penalty,
            )
        self.time_penalty = float(time_penalty)
        self.depth_weight = float(depth_weight)
        self.substeps = int(substeps)
        self.solver_iterations = int(solver_iterations)
        self.physics_dt = CONTROL_PERIOD / self.substeps

        # Episode state (plain Python; pickled as is).
        self._episode: dict[str, Any] | None = None
        self._log = array("d")  # per step: action (3), disturbance (2, NaN if none)
        self._hand = np.zeros(3)  # kinematic hand / tool target: x, y, heading
        self._tool_pose = np.zeros(3)  # the tool's actual pose: x, y, heading
        self._object_state = np.zeros(6)  # x, y, yaw, vx, vy, yaw rate
        self._goal = np.zeros(2)
        self._seat = 0.0
        self._potential = 0.0
        self._closed = False

        self._init_sim_attrs()
        self._build_world()

    # -- world construction ----------------------------------------------------------
    def _init_sim_attrs(self) -> None:
        self._client = -1
        self._robot = -1
        self._goal_marker = -1
        self._tool_body: int | None = None
        self._tool_constraint: int | None = None
        self._tool_design: tuple[float, ...] | None = None
        self._object_body: int | None = None
        self._shape_cache: dict[tuple[float, ...], int] = {}
        self._object_shapes: dict[int, int] = {}
        self._shapes_made = 0
        self._world_resets = 0

    def _build_world(self) -> None:
        self._client = connect_direct()
        self._load_static_scene()

    def _load_static_scene(self) -> None:
        """Physics settings, table, goal marker and the (kinematic) arm."""
        cid = self._client
        # No body responds to gravity here (the arm is kinematic, the tool is held by
        # its constraint, the object's weight only loads the table friction, which is
        # modelled explicitly), and without it the idle arm cannot sag while it waits
        # to fall asleep, so the world's state is the same whatever its history.
        pb.setGravity(0.0, 0.0, 0.0, physicsClientId=cid)
        pb.setPhysicsEngineParameter(
            fixedTimeStep=self.physics_dt,
            numSolverIterations=self.solver_iterations,
            deterministicOverlappingPairs=1,
            erp=JOINT_ERP,
            physicsClientId=cid,
        )
        # Table and goal marker are visual only: nothing collides with them.
        table = pb.createVisualShape(
            pb.GEOM_BOX,
            halfExtents=(0.5, 0.6, 0.02),
            rgbaColor=(0.8, 0.75, 0.65, 1),
            physicsClientId=cid,
        )
        pb.createMultiBody(
            0.0,
            -1,
            table,
            basePosition=(0.5, 0.0, TABLE_TOP_Z - 0.02),
            physicsClientId=cid,
        )
        marker = pb.createVisualShape(
            pb.GEOM_CYLINDER,
            radius=GOAL_TOLERANCE,
            length=0.002,
            rgbaColor=(0.45, 0.82, 0.09, 0.6),
            physicsClientId=cid,
        )
        self._goal_marker = pb.createMultiBody(
            0.0,
            -1,
            marker,
            basePosition=(0.5, 0.0, TABLE_TOP_Z + 0.001),
            physicsClientId=cid,
        )
        with quiet_stdout():
            self._robot = pb.loadURDF(
                pybullet_data_path(PANDA_URDF),
                useFixedBase=True,
                flags=pb.URDF_ENABLE_SLEEPING,
                physicsClientId=cid,
            )
        robot = self._robot
        n_joints = pb.getNumJoints(robot, physicsClientId=cid)
        for link in range(-1, n_joints):
            pb.setCollisionFilterGroupMask(robot, link, 0, 0, physicsClientId=cid)
        pb.setJointMotorControlArray(
            robot,
            list(range(n_joints)),
            pb.VELOCITY_CONTROL,
            forces=[0.0] * n_joints,
            physicsClientId=cid,
        )
        # The arm is set kinematically; asleep, it costs nothing in stepSimulation.
        pb.changeDynamics(
            robot,
            -1,
            activationState=pb.ACTIVATION_STATE_SLEEP
            | pb.ACTIVATION_STATE_DISABLE_WAKEUP,
            physicsClientId=cid,
        )
        info = [pb.getJointInfo(robot, j, physicsClientId=cid) for j in MOVABLE_JOINTS]
        self._q_low = [i[8] for i in info]
        self._q_high = [i[9] for i in info]
        self._ik_damping = [IK_DAMPING] * len(MOVABLE_JOINTS)
        self._set_arm(Q_NEUTRAL)

    def _reset_world(self) -> None:
        """Free every collision shape (pybullet never frees them) and reload."""
        pb.resetSimulation(physicsClientId=self._client)
        self._tool_body = self._tool_constraint = self._object_body = None
        self._tool_design = None
        self._shape_cache.clear()
        self._object_shapes.clear()
        self._shapes_made = 0
        self._world_resets += 1
        self._load_static_scene()

    def _tool_shape(self, design: np.ndarray) -> int:
        key = tuple(float(x) for x in design)
        shape = self._shape_cache.get(key)
        if shape is None:
            boxes = u_tool_boxes(design)
            shape = pb.createCollisionShapeArray(
                [pb.GEOM_BOX] * len(boxes),
                halfExtents=[b[0] for b in boxes],
                collisionFramePositions=[(b[1][0], b[1][1], 0.0) for b in boxes],
                collisionFrameOrientations=[
                    (0.0, 0.0, math.sin(b[2] / 2), math.cos(b[2] / 2)) for b in boxes
                ],
                physicsClientId=self._client,
            )
            self._shape_cache[key] = shape
            self._shapes_made += 1
        return shape

    def _object_shape(self, task: int) -> int:
        shape = self._object_shapes.get(task)
        if shape is None:
            spec = OBJECTS[task]
            cid = self._client
            if spec.kind == "cylinder":
                shape = pb.createCollisionShape(
                    pb.GEOM_CYLINDER,
                    radius=spec.size[0],
                    height=OBJECT_HEIGHT,
                    physicsClientId=cid,
                )
            elif spec.kind == "box":
                shape = pb.createCollisionShape(
                    pb.GEOM_BOX,
                    halfExtents=(*spec.size, OBJECT_HEIGHT / 2),
                    physicsClientId=cid,
                )
            else:  # a convex hull of the extruded footprint, built from vertices
                ring = _inset(spec.footprint, HULL_MARGIN)
                h = OBJECT_HEIGHT / 2 - HULL_MARGIN
                verts = [(x, y, z) for z in (-h, h) for x, y in ring]
                shape = pb.createCollisionShape(
                    pb.GEOM_MESH, vertices=verts, physicsClientId=cid
                )
            self._object_shapes[task] = shape
        return shape

    # -- kinematics --------------------------------------------------------------------
    def _set_arm(self, q: Sequence[float]) -> None:
        pb.resetJointStatesMultiDof(
            self._robot,
            MOVABLE_JOINTS,
            [[float(v)] for v in q],
            physicsClientId=self._client,
        )
        self._q = [float(v) for v in q]

    def _hand_pose(self, heading_hint: float) -> np.ndarray:
        """Forward kinematics: the tool target (x, y, heading) of the current joints."""
        state = pb.getLinkState(
            self._robot,
            EE_LINK,
            computeForwardKinematics=1,
            physicsClientId=self._client,
        )
        (x, y, _), (qx, qy, qz, qw) = state[4], state[5]
        # The hand's x-axis heading turned by the mount yaw, unwrapped near the hint.
        axis = math.atan2(2.0 * (qx * qy + qw * qz), 1.0 - 2.0 * (qy * qy + qz * qz))
        heading = heading_hint + _wrap(axis + MOUNT_YAW - heading_hint)
        return np.array([x, y, heading])

    def _solve_ik(self, x: float, y: float, heading: float) -> list[float]:
        axis = heading - MOUNT_YAW
        # EE pointing down (roll π), its x axis at `axis`: Rz(axis)·Rx(π).
        orn = (math.cos(axis / 2), math.sin(axis / 2), 0.0, 0.0)
        # Plain damped least squares from the current joints: pybullet's null-space
        # variant converges far more slowly (0.6 mm median residual after 20
        # iterations, against < 0.01 mm here); joint limits are enforced by clipping.
        q = pb.calculateInverseKinematics(
            self._robot,
            EE_LINK,
            (x, y, EE_HEIGHT),
            orn,
            jointDamping=self._ik_damping,
            maxNumIterations=IK_ITERATIONS,
            residualThreshold=IK_RESIDUAL,
            physicsClientId=self._client,
        )
        arm = [
            min(max(v, lo), hi)
            for v, lo, hi in zip(q[:7], self._q_low, self._q_high, strict=False)
        ]
        # The fingers do not move the EE; the IK's values for them depend on its
        # history, so they are held fixed.
        return [*arm, FINGER_OPENING, FINGER_OPENING]

    # -- episode start (deterministic given the episode record) ------------------------
    def _start_episode(self, episode: dict[str, Any]) -> None:
        """Place arm, tool, object and goal for ``episode``; no random draws.

        Tool and object are removed and re-created every episode, in the same order,
        so each episode starts from the same simulator state whatever came before: the
        condition for seeded determinism and for replay-based pickling.
        """
        cid = self._client
        design = np.asarray(episode["design"], dtype=float)
        task = int(episode["task"])
        if self._shapes_made >= SHAPE_BUDGET and tuple(design) not in self._shape_cache:
            self._reset_world()
        if self._tool_constraint is not None:
            pb.removeConstraint(self._tool_constraint, physicsClientId=cid)
        if self._tool_body is not None:
            pb.removeBody(self._tool_body, physicsClientId=cid)
        if self._object_body is not None:
            pb.removeBody(self._object_body, physicsClientId=cid)
        self._tool_body = self._tool_constraint = self._object_body = None

        # Arm: from the neutral pose, iterate the IK onto the start pose.
        x0, y0, h0 = episode["ee"]
        self._set_arm(Q_NEUTRAL)
        for _ in range(12):
            self._set_arm(self._solve_ik(x0, y0, h0))
            hand = self._hand_pose(h0)
            if (
                math.hypot(hand[0] - x0, hand[1] - y0) < 1e-4
                and abs(hand[2] - h0) < 1e-3
            ):
                break
        self._hand = hand

        # Tool: one compound body, held by a fixed constraint at the hand's pose.
        shape = self._tool_shape(design)
        quat = (0.0, 0.0, math.sin(hand[2] / 2), math.cos(hand[2] / 2))
        tool = pb.createMultiBody(
            TOOL_MASS,
            shape,
            -1,
            basePosition=(hand[0], hand[1], TOOL_Z),
            baseOrientation=quat,
            physicsClientId=cid,
        )
        pb.changeDynamics(
            tool,
            -1,
            lateralFriction=TOOL_FRICTION,
            linearDamping=0.0,
            angularDamping=0.0,
            activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING,
            physicsClientId=cid,
        )
        pb.setCollisionFilterGroupMask(
            tool, -1, _GROUP_TOOL, _GROUP_OBJECT, physicsClientId=cid
        )
        cons = pb.createConstraint(
            tool,
            -1,
            -1,
            -1,
            pb.JOINT_FIXED,
            (0, 0, 0),
            (0, 0, 0),
            (hand[0], hand[1], TOOL_Z),
            (0, 0, 0, 1),
            quat,
            physicsClientId=cid,
        )
        pb.changeConstraint(cons, maxForce=TOOL_MAX_FORCE, physicsClientId=cid)
        self._tool_body, self._tool_constraint = tool, cons
        self._tool_design = tuple(float(v) for v in design)

        # Object: a planar (x, y, yaw) body on a base at the table.
        spec = OBJECTS[task]
        izz = spec.inertia_zz
        obj = pb.createMultiBody(
            0.0,
            -1,
            -1,
            basePosition=(0.0, 0.0, TABLE_TOP_Z + OBJECT_HEIGHT / 2),
            linkMasses=[0.0, 0.0, spec.mass],
            linkCollisionShapeIndices=[-1, -1, self._object_shape(task)],
            linkVisualShapeIndices=[-1, -1, -1],
            linkPositions=[(0, 0, 0)] * 3,
            linkOrientations=[(0, 0, 0, 1)] * 3,
            linkInertialFramePositions=[(0, 0, 0)] * 3,
            linkInertialFrameOrientations=[(0, 0, 0, 1)] * 3,
            linkParentIndices=[0, 1, 2],
            linkJointTypes=[pb.JOINT_PRISMATIC, pb.JOINT_PRISMATIC, pb.JOINT_REVOLUTE],
            linkJointAxis=[(1, 0, 0), (0, 1, 0), (0, 0, 1)],
            physicsClientId=cid,
        )
        for link in (-1, 0, 1, 2):
            pb.changeDynamics(
                obj,
                link,
                linearDamping=0.0,
                angularDamping=0.0,
                jointDamping=0.0,
                activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING,
                physicsClientId=cid,
            )
        pb.changeDynamics(
            obj,
            2,
            lateralFriction=OBJECT_FRICTION,
            localInertiaDiagonal=(izz, izz, izz),
            physicsClientId=cid,
        )
        pb.setCollisionFilterGroupMask(
            obj, 2, _GROUP_OBJECT, _GROUP_TOOL, physicsClientId=cid
        )
        ox, oy, oyaw = episode["object"]
        for joint, value in enumerate((ox, oy, oyaw)):
            pb.resetJointState(obj, joint, value, 0.0, physicsClientId=cid)
        self._object_body = obj
        self._friction_force = OBJECT_FRICTION * TABLE_FRICTION * spec.mass * GRAVITY
        self._friction_torque = self._friction_force * spec.torsion_radius

        gx, gy = episode["goal"]
        pb.resetBasePositionAndOrientation(
            self._goal_marker,
            (gx, gy, TABLE_TOP_Z + 0.001),
            (0, 0, 0, 1),
            physicsClientId=cid,
        )
        self._goal = np.array([gx, gy], dtype=float)
        self._read_state()

    def _clear_start(self, heading: float) -> None:
        """Move an object that starts within ``START_CLEARANCE`` of the tool straight
        ahead along the tool axis until it clears it; ``self._episode`` records where
        it ends, so a replay starts there. No random draws: a clear start is
        untouched."""
        cid, episode = self._client, self._episode
        assert episode is not None
        c, s = math.cos(heading), math.sin(heading)
        moved = False
        for _ in range(50):
            points = pb.getClosestPoints(
                self._tool_body,
                self._object_body,
                START_CLEARANCE,
                linkIndexB=2,
                physicsClientId=cid,
            )
            gap = min((p[8] for p in points), default=START_CLEARANCE)
            if gap >= START_CLEARANCE - 1e-6:
                break
            ox, oy, oyaw = episode["object"]
            step = START_CLEARANCE - gap + 1e-4
            ox, oy = ox + step * c, oy + step * s
            episode["object"] = (ox, oy, oyaw)
            for joint, value in enumerate((ox, oy)):
                pb.resetJointState(
                    self._object_body, joint, value, 0.0, physicsClientId=cid
                )
            moved = True
        if moved:
            self._read_state()

    # -- one control step of physics (deterministic given its inputs) ------------------
    def _advance(
        self, action: Sequence[float] | np.ndarray, force: np.ndarray | None
    ) -> None:
        """Track the commanded tool velocity for one control step.

        Args:
            action: ``(3,)`` in [-1, 1]: forward and lateral velocity in the tool frame,
                yaw rate.
            force: ``(2,)`` disturbance ε in N (acts for ``DISTURBANCE_DURATION``), or
                ``None``.
        """
        cid, T = self._client, CONTROL_PERIOD
        vf, vl, w = (
            float(action[0]) * MAX_SPEED,
            float(action[1]) * MAX_SPEED,
            float(action[2]) * MAX_YAW_RATE,
        )
        x, y, h = self._hand
        c, s = math.cos(h), math.sin(h)
        tx, ty = x + (c * vf - s * vl) * T, y + (s * vf + c * vl) * T
        th = min(
            max(h + w * T, HEADING_HOME - HEADING_RANGE), HEADING_HOME + HEADING_RANGE
        )
        self._set_arm(self._solve_ik(tx, ty, th))
        new = self._hand_pose(th)

        # Table friction: split the Coulomb force along the sliding direction.
        vx, vy = self._object_state[3], self._object_state[4]
        speed = math.hypot(vx, vy)
        f = self._friction_force
        fx, fy = (
            (f * abs(vx) / speed, f * abs(vy) / speed)
            if speed > 1e-4
            else (f * math.sqrt(0.5), f * math.sqrt(0.5))
        )
        obj, tool_cons = self._object_body, self._tool_constraint
        pb.setJointMotorControlArray(
            obj,
            (0, 1, 2),
            pb.VELOCITY_CONTROL,
            targetVelocities=(0.0, 0.0, 0.0),
            forces=(fx, fy, self._friction_torque),
            physicsClientId=cid,
        )

        n = self.substeps
        dx, dy, dh = new[0] - x, new[1] - y, new[2] - h
        change, step = pb.changeConstraint, pb.stepSimulation
        for k in range(1, n + 1):
            f_k = k / n
            hk = h + f_k * dh
            change(
                tool_cons,
                (x + f_k * dx, y + f_k * dy, TOOL_Z),
                (0.0, 0.0, math.sin(hk / 2), math.cos(hk / 2)),
                maxForce=TOOL_MAX_FORCE,
                physicsClientId=cid,
            )
            if k == 1 and force is not None:
                # The same impulse as the reference's ε acting for 2 ms.
                scale = DISTURBANCE_DURATION / self.physics_dt
                ox, oy = self._object_state[0], self._object_state[1]
                pb.applyExternalForce(
                    obj,
                    2,
                    (float(force[0]) * scale, float(force[1]) * scale, 0.0),
                    (ox, oy, TABLE_TOP_Z + OBJECT_HEIGHT / 2),
                    pb.WORLD_FRAME,
                    physicsClientId=cid,
                )
            step(physicsClientId=cid)
        self._hand = new
        self._read_state()

    def _read_state(self) -> None:
        cid = self._client
        (px, py, _), (qx, qy, qz, qw) = pb.getBasePositionAndOrientation(
            self._tool_body, physicsClientId=cid
        )
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        ref = self._hand[2]
        self._tool_pose = np.array([px, py, ref + _wrap(yaw - ref)])
        js = pb.getJointStates(self._object_body, (0, 1, 2), physicsClientId=cid)
        self._object_state = np.array(
            [js[0][0], js[1][0], js[2][0], js[0][1], js[1][1], js[2][1]]
        )

    # -- CodesignEnv hooks ------------------------------------------------------------
    def _reset_sim(self, design: np.ndarray, task: int | float) -> np.ndarray:
        self._check_open()
        rng = self.np_random
        task = int(task)
        spec = OBJECTS[task]
        x0 = float(rng.uniform(*START_EE_X))
        y0 = float(rng.uniform(*START_EE_Y))
        h0 = HEADING_HOME + float(
            rng.uniform(-START_HEADING_SPREAD, START_HEADING_SPREAD)
        )
        c, s = math.cos(h0), math.sin(h0)
        ahead = (
            u_tool_depth(design)
            + spec.caging_radius
            + float(rng.uniform(*START_OBJECT_GAP))
        )
        side = float(rng.uniform(*START_OBJECT_LATERAL))
        ox, oy = x0 + ahead * c - side * s, y0 + ahead * s + side * c
        oyaw = float(rng.uniform(-math.pi, math.pi))
        (lo_x, hi_x), (lo_y, hi_y) = START_GOAL_X, START_GOAL_Y
        for _ in range(100):
            dist = float(rng.uniform(*START_GOAL_DISTANCE))
            ang = h0 + float(rng.uniform(-START_GOAL_ANGLE, START_GOAL_ANGLE))
            gx, gy = ox + dist * math.cos(ang), oy + dist * math.sin(ang)
            if lo_x <= gx <= hi_x and lo_y <= gy <= hi_y:
                break
        else:  # practically never: the region's centre or a far corner instead
            candidates = [
                (0.5 * (lo_x + hi_x), 0.5 * (lo_y + hi_y)),
                (lo_x, lo_y),
                (hi_x, lo_y),
            ]
            gx, gy = next(
                (g for g in candidates if math.hypot(g[0] - ox, g[1] - oy) >= 0.1),
                candidates[-1],
            )
        self._episode = {
            "design": [float(v) for v in design],
            "task": task,
            "ee": (x0, y0, h0),
            "object": (ox, oy, oyaw),
            "goal": (gx, gy),
        }
        self._log = array("d")
        self._start_episode(self._episode)
        self._clear_start(h0)
        a4 = float(design[0])
        # Where the apex sits behind the object centre once the object rests in the U.
        self._seat = min(spec.caging_radius / math.sin(a4 / 2), u_tool_depth(design))
        self._potential = self._potential_of()
        return self._state()

    def _step_sim(self, action: tuple[float, ...]) -> SimStep:
        self._check_open()
        if self._episode is None:
            raise RuntimeError("call reset() before step()")
        force = None
        if self.disturbance_sigma > 0.0:
            force = self.np_random.normal(0.0, self.disturbance_sigma, size=2)
        self._log.extend(
            (
                *(float(v) for v in action),
                *((math.nan, math.nan) if force is None else force),
            )
        )
        self._advance(action, force)

        q_rob = self._robustness()
        d_goal = float(np.hypot(*(self._object_state[:2] - self._goal)))
        success = d_goal < GOAL_TOLERANCE
        failure = not success and not (
            self._in_workspace(self._tool_pose)
            and self._in_workspace(self._object_state)
        )
        potential = self._potential_of()
        reward_int = potential - self._potential - self.time_penalty
        self._potential = potential
        reward_suc = 1.0 if success else (-1.0 if failure else 0.0)
        info = {"object_goal_distance": d_goal}
        return SimStep(
            self._state(), reward_int, reward_suc, q_rob, q_rob, success, failure, info
        )

    def _render_frame(self) -> np.ndarray:
        self._check_open()
        canvas = Canvas((0.10, 0.85), (-0.48, 0.48), width=400)
        (x0, x1), (y0, y1) = WORKSPACE_X, WORKSPACE_Y
        for a, b in (
            ((x0, y0), (x1, y0)),
            ((x1, y0), (x1, y1)),
            ((x1, y1), (x0, y1)),
            ((x0, y1), (x0, y0)),
        ):
            canvas.segment(a, b, 0.004, COLORS["static"])
        canvas.circle(tuple(self._goal), GOAL_TOLERANCE, COLORS["goal"])
        if self._episode is not None:
            links = pb.getLinkStates(
                self._robot, list(range(9)), physicsClientId=self._client
            )
            pts = [(0.0, 0.0)] + [(ls[4][0], ls[4][1]) for ls in links]
            for a, b in itertools.pairwise(pts):
                canvas.segment(a, b, 0.03, (186, 189, 182))
            ox, oy, oyaw = self._object_state[:3]
            c, s = math.cos(oyaw), math.sin(oyaw)
            spec = OBJECTS[int(self.task)]
            canvas.polygon(
                [
                    (ox + c * px - s * py, oy + s * px + c * py)
                    for px, py in spec.footprint
                ],
                COLORS["object"],
            )
            tx, ty, th = self._tool_pose
            c, s = math.cos(th), math.sin(th)
            for (hx, hy, _), (bx, by), yaw in u_tool_boxes(self.design):
                cb, sb = math.cos(yaw), math.sin(yaw)
                corners = [
                    (bx + cb * u - sb * v, by + sb * u + cb * v)
                    for u, v in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))
                ]
                canvas.polygon(
                    [(tx + c * u - s * v, ty + s * u + c * v) for u, v in corners],
                    COLORS["tool"],
                )
            if self._robustness() > 0.0:
                canvas.circle((ox, oy), 0.006, COLORS["cage"])
        return canvas.to_array()

    def scripted_controller(self) -> ScriptedController:
        """Push along the object-goal line (see :class:`PushAlongLineController`)."""
        return PushAlongLineController()

    # -- quantities ------------------------------------------------------------------
    @property
    def tool_pose(self) -> np.ndarray:
        """The tool's actual planar pose (apex x, y in m; heading in rad), a copy."""
        return self._tool_pose.copy()

    @property
    def object_pose(self) -> np.ndarray:
        """The object's planar pose (x, y in m; yaw in rad), a copy."""
        return self._object_state[:3].copy()

    @property
    def goal(self) -> np.ndarray:
        """The goal position (x, y), m, a copy."""
        return self._goal.copy()

    @property
    def caging_radius(self) -> float:
        """The current object's caging radius, m."""
        return OBJECTS[int(self.task)].caging_radius

    @property
    def hand_pose(self) -> np.ndarray:
        """The hand's (kinematic) pose as a tool target: x, y (m), heading (rad)."""
        return self._hand.copy()

    @property
    def client_id(self) -> int:
        """The pybullet physics client of this environment (-1 once closed)."""
        return self._client

    def tool_polyline_world(self) -> np.ndarray:
        """The U's inner-edge polyline (``5 x 2``, m) at the tool's actual pose."""
        x, y, h = self._tool_pose
        c, s = math.cos(h), math.sin(h)
        poly = u_tool_polyline(self.design)
        return np.column_stack(
            (x + c * poly[:, 0] - s * poly[:, 1], y + s * poly[:, 0] + c * poly[:, 1])
        )

    def _robustness(self) -> float:
        return partial_caging_score(
            self.tool_polyline_world().tolist(),
            self._object_state[:2].tolist(),
            self.caging_radius,
            MAX_MOUTH_WIDTH,
            depth_weight=self.depth_weight,
        )

    def object_in_tool(self) -> bool:
        """True if the object centre lies inside the U (between its inner edges)."""
        return point_in_polygon(
            (float(self._object_state[0]), float(self._object_state[1])),
            [tuple(p) for p in self.tool_polyline_world()],
        )

    @staticmethod
    def _in_workspace(pose: np.ndarray) -> bool:
        return (
            WORKSPACE_X[0] <= pose[0] <= WORKSPACE_X[1]
            and WORKSPACE_Y[0] <= pose[1] <= WORKSPACE_Y[1]
        )

    def _push_frame(self) -> tuple[float, float, float]:
        """Unit push direction (object to goal) and its angle."""
        dx, dy = self._goal - self._object_state[:2]
        d = math.hypot(dx, dy)
        if d < 1e-9:
            h = self._tool_pose[2]
            return math.cos(h), math.sin(h), h
        return dx / d, dy / d, math.atan2(dy, dx)

    def _potential_of(self) -> float:
        ux, uy, angle = self._push_frame()
        ox, oy = self._object_state[:2]
        d_goal = math.hypot(self._goal[0] - ox, self._goal[1] - oy)
        sx, sy = ox - ux * self._seat, oy - uy * self._seat
        tx, ty, th = self._tool_pose
        d_seat = math.hypot(tx - sx, ty - sy)
        return -(
            K_OBJECT_GOAL * d_goal
            + K_TOOL_SEAT * d_seat
            + K_HEADING * abs(_wrap(th - angle))
        )

    def _state(self) -> np.ndarray:
        tx, ty, th = self._tool_pose
        ox, oy, oyaw, vx, vy, w = self._object_state
        gx, gy = self._goal
        c, s = math.cos(th), math.sin(th)
        cx, cy = _WS_CENTER
        hx, hy = _WS_HALF
        rx, ry = ox - tx, oy - ty
        gdx, gdy = gx - ox, gy - oy
        rel_yaw = oyaw - th
        return np.array(
            [
                (tx - cx) / hx,
                (ty - cy) / hy,
                c,
                s,
                (ox - cx) / hx,
                (oy - cy) / hy,
                math.cos(oyaw),
                math.sin(oyaw),
                vx / MAX_SPEED,
                vy / MAX_SPEED,
                w / MAX_YAW_RATE,
                (gx - cx) / hx,
                (gy - cy) / hy,
                (c * rx + s * ry) / _REL_SCALE,
                (-s * rx + c * ry) / _REL_SCALE,
                math.cos(rel_yaw),
                math.sin(rel_yaw),
                (c * gdx + s * gdy) / _GOAL_REL_SCALE,
                (-s * gdx + c * gdy) / _GOAL_REL_SCALE,
            ],
            dtype=np.float32,
        )

    # -- lifecycle ---------------------------------------------------------------------
    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("this PandaUPush environment is closed")

    def close(self) -> None:
        """Disconnect the physics client (idempotent)."""
        if not getattr(self, "_closed", True):
            disconnect(self._client)
            self._client = -1
            self._closed = True
        super().close()

    def __del__(self) -> None:
        # A forgotten close() must not leak a physics client.
        client = getattr(self, "_client", -1)
        if client >= 0 and is_connected(client):
            disconnect(client)

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        for key in self._SIM_ATTRS:
            state.pop(key, None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._init_sim_attrs()
        if self._closed:
            return
        self._build_world()
        if self._episode is None:
            return
        expected = (
            self._hand.copy(),
            self._tool_pose.copy(),
            self._object_state.copy(),
        )
        self._start_episode(self._episode)
        log = np.frombuffer(self._log, dtype=np.float64).reshape(-1, 5)
        for row in log:
            self._advance(row[:3], None if math.isnan(row[3]) else row[3:5])
        got = (self._hand, self._tool_pose, self._object_state)
        if not all(np.array_equal(a, b) for a, b in zip(expected, got, strict=True)):
            raise RuntimeError(
                "replaying the episode did not reproduce the pickled state; the "
                "simulator is not deterministic here"
            )


class PushAlongLineController:
    """Scripted pushing: line the mouth up behind the object, facing the goal, push.

    Reads the environment's privileged state. With u the unit object-goal direction,
    the tool turns its axis onto u and slides sideways onto the object-goal line; while
    its tips are not yet behind the object and it is misaligned, it backs off along -u;
    once aligned it pushes along u, slowing near the goal.
    """

    gain_lateral = 3.0  # 1/s
    gain_heading = 2.0  # 1/s
    push_speed = 0.08  # m/s

    def reset(self, env: CodesignEnv) -> None:
        pass

    def act(self, env: CodesignEnv) -> np.ndarray:
        assert isinstance(env, PandaUPush)
        tx, ty, th = env.tool_pose
        ox, oy = env.object_pose[:2]
        ux, uy, angle = env._push_frame()
        nx, ny = -uy, ux
        rx, ry = tx - ox, ty - oy
        along, lat = rx * ux + ry * uy, rx * nx + ry * ny
        r = env.caging_radius
        depth = u_tool_depth(env.design)
        half_mouth = tip_half_width(env.design)
        head_err = _wrap(angle - th)
        inside = env.object_in_tool()
        aligned = (
            abs(lat) < max(0.01, 0.5 * (half_mouth - 0.5 * r)) and abs(head_err) < 0.35
        )
        tips_behind = along + depth < -(r + 0.01)
        d_goal = math.hypot(*(env.goal - env.object_pose[:2]))
        v_lat = -self.gain_lateral * lat
        if inside or aligned:
            v_push = min(self.push_speed, max(0.03, 1.5 * d_goal))
            v_along = v_push
        elif tips_behind:
            v_along = 0.0
        else:
            v_along = -0.06
        vx, vy = v_along * ux + v_lat * nx, v_along * uy + v_lat * ny
        c, s = math.cos(th), math.sin(th)
        forward, left = c * vx + s * vy, -s * vx + c * vy
        w = self.gain_heading * head_err
        return np.clip(
            np.array([forward / MAX_SPEED, left / MAX_SPEED, w / MAX_YAW_RATE]),
            -1.0,
            1.0,
        ).astype(np.float32)
