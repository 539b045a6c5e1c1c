"""VPush: a V-shaped tool pushes an object into a goal, top-down, in pymunk.

The paper's VPush (§V-A.2) with the reference's numbers (PyBullet there, pymunk here;
``reference-notes.md`` §3): a 5 m x 5 m table seen from above, a kinematic V whose
opening angle is the design, a light circle or square pushed to a circular goal, ground
friction through the standard pymunk top-down pattern, and a random force on the object
every physics substep. See :class:`VPush` for the full description.

Speed: the scene is built with pymunk's public API; the hot loop (5 substeps a control
step, the per-substep disturbance, the state reads) calls the Chipmunk functions of
pymunk's own cffi module directly (``pymunk._chipmunk_cffi.lib``), which skips about
1.5 µs of Python bookkeeping per ``Space.step`` that this scene does not need (no
collision callbacks, no post-step additions or removals). That ties the module to
pymunk 7's internals (``Space._space``, ``Body._body``); the tests catch a break.
"""

from __future__ import annotations

import math
import pickle
from typing import Any, ClassVar

import numpy as np
import pymunk

from codesign.envs._pymunk import dispose_space
from codesign.envs._pymunk import get_angle as _get_angle
from codesign.envs._pymunk import get_position as _get_position
from codesign.envs._pymunk import get_velocity as _get_velocity
from codesign.envs._pymunk import set_angular_velocity as _set_angular_velocity
from codesign.envs._pymunk import set_force as _set_force
from codesign.envs._pymunk import set_velocity as _set_velocity
from codesign.envs._pymunk import space_step as _space_step
from codesign.envs.base import CodesignEnv, SimStep
from codesign.envs.rendering import COLORS, Canvas
from codesign.robustness.partial_caging import (
    partial_caging_score,
    point_in_polygon,
    segment_distance,
)
from codesign.spaces import DesignSpace, Parameter, TaskSpace

__all__ = ["VPush", "VPushScriptedController"]

# -- world and physics (SI units) ------------------------------------------------
WORKSPACE = (0.0, 5.0)  # m: the table is [0, 5] x [0, 5]
PHYSICS_DT = 1.0 / 240.0  # s, one physics substep (the reference's)
SUBSTEPS = 5  # physics substeps per control step (the reference's frame skip)
CONTROL_DT = SUBSTEPS * PHYSICS_DT  # s, ≈ 20.8 ms (48 Hz control)
GRAVITY = 9.81  # m/s², only the normal force of the ground friction (top-down view)
COLLISION_SLOP = 0.002  # m, allowed contact overlap (pymunk's default 0.1 is in pixels)
SOLVER_ITERATIONS = 10  # pymunk's default

# -- tool ------------------------------------------------------------------------
FINGER_LENGTH = 1.0  # m, inner edge of each finger, apex to tip
FINGER_THICKNESS = 0.1  # m, extruded outward so that the inside of the V is clean
ALPHA_MIN = math.pi / 12  # rad, smallest opening angle
ALPHA_MAX = 11 * math.pi / 12  # rad, largest opening angle
# The reference sets lateral friction 40/77 on the plane and on the object and 0.47 on
# the tool; PyBullet (Bullet's default combiner) multiplies the two bodies'
# coefficients, so the effective contact coefficients are the products below.
REFERENCE_PLANE_FRICTION = 40.0 / 77.0  # ≈ 0.519, plane and object (reference)
REFERENCE_TOOL_FRICTION = 0.47  # tool (the reference's URDF)
CONTACT_FRICTION = REFERENCE_TOOL_FRICTION * REFERENCE_PLANE_FRICTION  # ≈ 0.244
MAX_LINEAR_SPEED = 1.0  # m/s, per tool-frame axis, at action ±1
MAX_ANGULAR_SPEED = 0.4  # rad/s, at action ±1

# -- object ----------------------------------------------------------------------
OBJECT_SIZE = 0.15  # m, circle radius / square half-side
OBJECT_MASS = 0.05  # kg
GROUND_FRICTION = REFERENCE_PLANE_FRICTION**2  # ≈ 0.270, object-table, effective
# Spinning friction of a flat disk of radius r under uniform pressure: (2/3)·μ·m·g·r.
SPIN_FRICTION_TORQUE = 2.0 / 3.0 * GROUND_FRICTION * OBJECT_MASS * GRAVITY * OBJECT_SIZE
CAGE_RADIUS = 0.15  # m, the caging radius of both objects (half the mouth they need)

# -- start and goal (the reference's spreads) --------------------------------------
OBJECT_START_MEAN = (2.5, 2.5)  # m
OBJECT_START_STD = 0.3  # m, per axis
TOOL_START_MEAN = (1.0, 2.5)  # m
TOOL_START_STD = 0.3  # m, per axis
TOOL_START_YAW_STD = math.pi / 6  # rad
MIN_START_DISTANCE = 1.1  # m, apex to object centre
START_CLEARANCE = 0.02  # m, the object may not touch the tool at the start
GOAL_CENTER = (4.5, 2.5)  # m
GOAL_SPREAD_X = (-0.2, 0.1)  # m, uniform offset
GOAL_SPREAD_Y = (-0.3, 0.3)  # m, uniform offset
GOAL_RADIUS = 0.4  # m

# -- robustness and reward -------------------------------------------------------
MAX_MOUTH_WIDTH = 2.0 * FINGER_LENGTH * math.sin(ALPHA_MAX / 2)  # m, widest mouth in D
DEPTH_WEIGHT = 0.5  # weight of the depth term in q_pc
APPROACH_GAIN = 1.0  # reward per metre the object comes closer to the V's seat point
PUSH_GAIN = 2.0  # reward per metre the object comes closer to the goal
ALIGN_GAIN = 0.5  # reward per π rad the V axis turns towards the object-goal line
DEFAULT_W_INT = 1.0
DEFAULT_W_SUC = 10.0
DEFAULT_W_ROB = 0.01

_CIRCLE, _SQUARE = 0, 1
_MID = 0.5 * (WORKSPACE[0] + WORKSPACE[1])
_HALF = 0.5 * (WORKSPACE[1] - WORKSPACE[0])
_INV_CONTROL_DT = 1.0 / CONTROL_DT
_CAGE_REACH_SQ = (FINGER_LENGTH + CAGE_RADIUS) ** 2


def finger_polygons(
    alpha: float,
    length: float = FINGER_LENGTH,
    thickness: float = FINGER_THICKNESS,
) -> tuple[list[tuple[float, float]], list[tuple[float, float]]]:
    """The two convex finger quadrilaterals of a V, in the tool frame.

    The apex is the origin and the V opens along +x; each finger's inner edge runs from
    the apex along ±α/2 and the thickness is extruded along its outer normal, so the
    inside of the V is exactly the wedge between the inner edges.

    Args:
        alpha: Opening angle α3, rad.
        length: Finger length (inner edge), m.
        thickness: Finger thickness, m.

    Returns:
        ``(left, right)`` finger vertices (4 each, counter-clockwise), m; left is +y.
    """
    c, s = math.cos(alpha / 2), math.sin(alpha / 2)
    lc, ls, ts, tc = length * c, length * s, thickness * s, thickness * c
    left = [(0.0, 0.0), (lc, ls), (lc - ts, ls + tc), (-ts, tc)]
    right = [(0.0, 0.0), (-ts, -tc), (lc - ts, -ls - tc), (lc, -ls)]
    return left, right


def seat_distance(alpha: float) -> float:
    """Apex-to-centre distance of a disk of radius ``CAGE_RADIUS`` seated in the V, m.

    The disk touches both inner edges when it fits (``r / sin(α/2)``), else it rests
    on the two tips (``L cos(α/2) + r`` bounds it).
    """
    half = alpha / 2
    return min(
        CAGE_RADIUS / math.sin(half), FINGER_LENGTH * math.cos(half) + CAGE_RADIUS
    )


def _polygon_distance(p: tuple[float, float], poly: list[tuple[float, float]]) -> float:
    """Distance from ``p`` to a convex polygon (0 inside)."""
    if point_in_polygon(p, poly):
        return 0.0
    n = len(poly)
    return min(segment_distance(p, poly[i], poly[(i + 1) % n]) for i in range(n))


class VPush(CodesignEnv):
    """Planar pushing with a V-shaped tool (pymunk, top-down).

    ## Description

    A kinematic V-shaped tool moves on a 5 m x 5 m table seen from above and pushes a
    light object (a circle or a square) into a circular goal on the right. The V's
    opening angle α3 is the design. The object slides on the table with Coulomb
    friction; a random planar force disturbs it every physics substep. Physics: pymunk,
    substep 1/240 s, 5 substeps per control step (48 Hz control, ≈ 20.8 ms), no gravity
    in the plane.

    * Tool: two convex finger polygons on one kinematic body, built in memory from the
      design (no files, no mesh decomposition). Each finger's inner edge is
      ``FINGER_LENGTH`` = 1.0 m long at ±α3/2 from the V axis; the thickness
      ``FINGER_THICKNESS`` = 0.1 m is extruded outward. The body's origin is the apex;
      the tool frame's +x is the V axis (the opening direction). No restitution.
    * Friction coefficients: the reference sets lateral friction 40/77 on the plane
      and on the object and 0.47 on the tool, and PyBullet multiplies the two bodies'
      coefficients, so the *effective* coefficients are object-table
      (40/77)² ≈ 0.270 and tool-object 0.47·40/77 ≈ 0.244; those are used here
      (pymunk also multiplies: tool shapes 0.244, object shape 1.0). Check: under
      σ_ε = 0.5 N a free object drifts a median 0.18 m in 5 s here (20 runs) and
      0.155 m in a PyBullet 3.2.7 scene with the reference's settings (10 runs per
      shape); at 1.0 N 0.99 m here and 0.77-0.84 m there. With μ = 0.519 it would
      drift only 0.05 m at 0.5 N.
    * Object: mass 0.05 kg; a disk of radius 0.15 m or a square of half-side 0.15 m.
    * Ground friction: a ``PivotJoint`` and a ``GearJoint`` from a static body to the
      object, both with ``max_bias = 0``, the pivot's ``max_force`` = μ·m·g
      (μ ≈ 0.270: 0.132 N) and the gear's ``max_force`` = the spinning friction of a
      flat disk under uniform pressure, (2/3)·μ·m·g·r ≈ 0.0132 N·m. A sliding object
      decelerates at μ·g ≈ 2.65 m/s² and stops when not pushed (from 0.5 m/s within
      5 cm).
    * Workspace: the apex is kept inside [0, 5]² by limiting the commanded velocity
      (a kinematic body would pass through walls); there are no walls for the object.
    * Disturbance: a force ε ~ N(0, σ_ε² I₂) N on the object's centre, drawn from
      ``self.np_random`` for every physics substep and held for that substep (the
      reference's force per 1/240 s substep). σ_ε = ``disturbance_sigma``, default
      0.5 N (the paper's). Per control step that is an impulse of std ≈ 0.0104 N·s per
      axis, a velocity kick of std ≈ 0.21 m/s on the 0.05 kg object; the ground
      friction (0.132 N) is weaker than a typical draw, so the object wanders.

    ## Design Parameters

    | name | unit | bounds | description |
    |---|---|---|---|
    | alpha3 | rad | [π/12, 11π/12] | opening angle of the V (between the inner edges) |

    ## Tasks

    ``TaskSpace.finite(["circle", "square"])``: index 0 a disk of radius 0.15 m, index 1
    a square of half-side 0.15 m; both 0.05 kg. Encoded one-hot in the observation.

    ## Action Space

    ``Box(-1, 1, (3,), float32)`` = (v2, v3, ω1): the tool's linear velocity along its
    own axes (forward along the V axis, sideways to the left) scaled by 1 m/s, and its
    angular velocity about the apex scaled by 0.4 rad/s (the reference's bounds).
    The linear velocity is in the **tool frame**: "push forward" is the same action
    wherever the tool points, which is easier to learn than world-frame commands. It is
    turned into a world velocity once per control step (the tool turns at most
    0.008 rad within a step) and limited so the apex stays in the workspace.

    ## Observation Space

    ``Box(-inf, inf, (19,), float32)``: 16 state values, then α3 scaled to [0, 1], then
    the task one-hot (2). All O(1):

    | index | value | unit / scaling |
    |---|---|---|
    | 0, 1 | apex x, y | (p − 2.5) / 2.5 |
    | 2, 3 | cos θ, sin θ of the tool yaw | |
    | 4, 5 | object centre x, y | (p − 2.5) / 2.5 |
    | 6, 7 | object velocity, tool frame | m/s |
    | 8, 9 | goal centre x, y | (p − 2.5) / 2.5 |
    | 10, 11 | object centre relative to the apex, tool frame | m |
    | 12, 13 | goal relative to the object centre, tool frame | m |
    | 14, 15 | cos 4(ψ − θ), sin 4(ψ − θ) | square's yaw ψ relative to the tool |

    (14, 15 use the square's 4-fold symmetry; they are 0, 0 for the circle.)

    ## Rewards

    reward = w_int·R_int + w_suc·R_suc + w_rob·R_rob (``info`` reports the terms).

    * R_int = Φ(s') − Φ(s), potential-based shaping with
      Φ = −(1.0·d_seat + 2.0·d_goal + 0.5·|Δθ|/π) (``APPROACH_GAIN``, ``PUSH_GAIN``,
      ``ALIGN_GAIN``, per metre and per π rad): d_seat is the distance (m) from the
      object centre to the V's *seat point* (the point on the V axis where a disk of
      radius 0.15 m rests in the V, see :func:`seat_distance`), so it rewards the tool
      approaching the object from the right side; d_goal the object-goal distance (m);
      Δθ the angle between the V axis and the object-goal direction, **wrapped** to
      (−π, π] (the reference did not wrap it, nor reset its shaping state; here Φ is
      recomputed at every reset). Over an episode R_int sums to Φ(end) − Φ(start),
      typically 3-6.
    * R_suc = 1 on the success step, else 0.
    * R_rob = this step's q_rob ∈ [0, 1] (below).

    Default weights w_int = 1, w_suc = 10, w_rob = 0.01. Why: a whole episode's shaped
    return is O(1-10) (R_int 3-6 plus the bonus 10), and the success bonus dominates the
    robustness term: even q_rob = 1 on every one of the 480 steps of the time limit
    gives w_rob·480 = 4.8 < w_suc = 10, so holding the object caged without finishing
    can never pay more than finishing (a policy that finishes also collects R_rob until
    then). No time penalty: termination by leaving the table must not look attractive.

    Robustness: ``info["robustness"]`` = :func:`~codesign.robustness.partial_caging.
    partial_caging_score` of the V's inner edge polyline [left tip, apex, right tip]
    (world frame), the object centre, the caging radius 0.15 m (both tasks), the widest
    mouth in D (2·L·sin(11π/24) ≈ 1.983 m) and ``depth_weight`` (default 0.5).
    Objects farther than L + 0.15 m from the apex score exactly 0 without the call.
    Note that the clearance term alone gives a narrow V (mouth < 0.3 m) q ≈ 0.5 for an
    object resting at its mouth, with zero depth.

    ## Starting State

    All from ``self.np_random``, the reference's spreads: object centre ~ N(2.5, 0.3²)
    per axis, yaw ~ U(0, 2π); apex x ~ N(1, 0.3²), y ~ N(2.5, 0.3²), yaw ~ N(0, (π/6)²),
    resampled until the apex is ≥ 1.1 m from the object centre, inside the table, and
    the tool is ≥ 2 cm clear of the object (the reference allowed overlaps at the
    start); goal = (4.5, 2.5) + (U(−0.2, 0.1), U(−0.3, 0.3)) m, radius 0.4 m. Everything
    starts at rest.

    ## Episode End

    * Terminated, success: the object centre is within 0.4 m of the goal centre.
    * Terminated, failure: the object centre leaves [0, 5]². (The apex cannot leave: its
      velocity is limited at the border.)
    * Truncated: the registration's ``max_episode_steps`` = 480 (10 s at 48 Hz); a
      competent push takes 3-5 s.

    ## Arguments

    * ``w_int``, ``w_suc``, ``w_rob``: reward weights (defaults 1, 10, 0.01).
    * ``disturbance_sigma``: σ_ε, N per axis, per physics substep (default 0.5; 0 off).
    * ``depth_weight``: weight of the depth term of q_pc (default 0.5).
    * ``render_mode``: ``None`` or ``"rgb_array"`` (480 x 480 top-down frames).

    Physical constants are the module constants of :mod:`codesign.envs.vpush`.

    ## Notes

    * Privileged state for scripted control and tests: :attr:`tool_pose`,
      :attr:`object_pose`, :attr:`object_velocity`, :attr:`goal`, :attr:`seat`,
      :meth:`tool_polyline`, :meth:`robustness`, :meth:`potential`, :meth:`place`.
    * Every reset builds a fresh pymunk space, so an episode does not depend on the
      ones before it (cost: about 0.2-0.35 ms a reset).
    * Pickling (and ``copy.deepcopy``) round-trips mid-episode: the copy continues
      bit-identically. pymunk cannot save the friction joints' warm-start impulses or
      its internal contact order, so pickling rebuilds the *original's* scene from the
      same saved bytes as the copy's; the physical state is unchanged, but the
      original's continuation differs in the last bits from an unpickled run.

    ## Version History

    * v0: first version (pymunk; the reference's PyBullet numbers).
    """

    design_space: ClassVar[DesignSpace] = DesignSpace(
        [
            Parameter(
                "alpha3",
                ALPHA_MIN,
                ALPHA_MAX,
                unit="rad",
                description="opening angle of the V between the inner edges",
            )
        ]
    )
    task_space: ClassVar[TaskSpace] = TaskSpace.finite(
        ["circle", "square"],
        description="disk of radius 0.15 m / square of half-side 0.15 m, 0.05 kg",
    )
    state_dim: ClassVar[int] = 16
    action_dim: ClassVar[int] = 3
    default_disturbance_sigma: ClassVar[float] = 0.5
    metadata: dict[str, Any] = {  # noqa: RUF012  (gymnasium reads it per class)
        "render_modes": ["rgb_array"],
        "render_fps": round(1.0 / CONTROL_DT),
    }

    def __init__(
        self,
        *,
        w_int: float = DEFAULT_W_INT,
        w_suc: float = DEFAULT_W_SUC,
        w_rob: float = DEFAULT_W_ROB,
        disturbance_sigma: float | None = None,
        depth_weight: float = DEPTH_WEIGHT,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(
            w_int=w_int,
            w_suc=w_suc,
            w_rob=w_rob,
            disturbance_sigma=disturbance_sigma,
            render_mode=render_mode,
        )
        if not 0.0 <= depth_weight <= 1.0:
            raise ValueError(f"depth_weight must lie in [0, 1], got {depth_weight!r}")
        self.depth_weight = float(depth_weight)
        self.goal = (GOAL_CENTER[0], GOAL_CENTER[1])
        self._task_id = int(self.task)
        self._phi = 0.0
        self._build_scene(float(self.design[0]), int(self.task), (1.0, 2.5, 0.0))

    # -- scene -------------------------------------------------------------------
    def _build_scene(
        self, alpha: float, task: int, tool_pose: tuple[float, float, float]
    ) -> None:
        """A fresh pymunk space for (design, task): tool at ``tool_pose``, object at 0.

        A fresh space per episode keeps an episode independent of the ones before it
        (no cached contacts, no warm-started joint impulses, no spatial-index history).
        """
        dispose_space(getattr(self, "_space", None))
        space = pymunk.Space()
        space.iterations = SOLVER_ITERATIONS
        space.collision_slop = COLLISION_SLOP
        ground = pymunk.Body(body_type=pymunk.Body.STATIC)
        space.add(ground)

        if task == _CIRCLE:
            moment = pymunk.moment_for_circle(OBJECT_MASS, 0.0, OBJECT_SIZE)
        else:
            moment = pymunk.moment_for_box(OBJECT_MASS, (2 * OBJECT_SIZE,) * 2)
        obj = pymunk.Body(OBJECT_MASS, moment)
        if task == _CIRCLE:
            shape: pymunk.Shape = pymunk.Circle(obj, OBJECT_SIZE)
        else:
            shape = pymunk.Poly.create_box(obj, (2 * OBJECT_SIZE,) * 2)
        shape.friction = 1.0
        shape.elasticity = 0.0
        space.add(obj, shape)

        tool = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        tool.position = tool_pose[:2]
        tool.angle = tool_pose[2]
        space.add(tool)

        self._space, self._ground, self._tool = space, ground, tool
        self._obj, self._obj_shape = obj, shape
        self._fingers: list[pymunk.Poly] = []
        self._joints: list[pymunk.Constraint] = []
        self._add_friction_joints()
        self._set_design(alpha)
        self._bind_pointers()

    def _add_friction_joints(self) -> None:
        """(Re)create the top-down ground friction joints (fresh solver state)."""
        if self._joints:
            self._space.remove(*self._joints)
        pivot = pymunk.PivotJoint(self._ground, self._obj, (0.0, 0.0), (0.0, 0.0))
        pivot.max_bias = 0.0  # no position correction: a pure velocity brake
        pivot.max_force = GROUND_FRICTION * OBJECT_MASS * GRAVITY
        gear = pymunk.GearJoint(self._ground, self._obj, 0.0, 1.0)
        gear.max_bias = 0.0
        gear.max_force = SPIN_FRICTION_TORQUE
        self._joints = [pivot, gear]
        self._space.add(pivot, gear)

    def _set_design(self, alpha: float) -> None:
        """Replace the two finger shapes by those of opening angle ``alpha``."""
        if self._fingers:
            self._space.remove(*self._fingers)
        self._fingers = []
        for verts in finger_polygons(alpha):
            finger = pymunk.Poly(self._tool, verts, radius=0.0)
            finger.friction = CONTACT_FRICTION
            finger.elasticity = 0.0
            self._fingers.append(finger)
        self._space.add(*self._fingers)
        half = alpha / 2
        self._alpha = alpha
        self._lc = FINGER_LENGTH * math.cos(half)  # tips in the tool frame: (lc, ±ls)
        self._ls = FINGER_LENGTH * math.sin(half)
        self._seat = seat_distance(alpha)

    def _bind_pointers(self) -> None:
        # Chipmunk handles for the hot loop; cdata cannot be pickled (see __getstate__).
        self._sp = self._space._space
        self._tp = self._tool._body
        self._op = self._obj._body

    # -- pickling ----------------------------------------------------------------
    _SCENE: ClassVar[tuple[str, ...]] = (
        "_space",
        "_ground",
        "_obj",
        "_obj_shape",
        "_tool",
        "_fingers",
        "_joints",
    )

    def __getstate__(self) -> dict[str, Any]:
        # pymunk pickles bodies, shapes, constraints and cached contacts, but not the
        # joints' accumulated impulses (their warm start), and a rebuilt space has its
        # own spatial-index and contact order. So the original, too, continues from
        # the rebuilt scene: original and copy then step identically. The physical
        # state is untouched; only solver warm starts and orders are renewed.
        blob = pickle.dumps(tuple(getattr(self, k) for k in self._SCENE))
        dispose_space(self._space)
        for key, value in zip(self._SCENE, pickle.loads(blob), strict=True):
            setattr(self, key, value)
        self._bind_pointers()
        state = {k: v for k, v in self.__dict__.items() if k not in self._SCENE}
        for key in ("_sp", "_tp", "_op"):  # cdata handles cannot be pickled
            del state[key]
        state["_scene_blob"] = blob
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        state = dict(state)
        scene = pickle.loads(state.pop("_scene_blob"))
        self.__dict__.update(state)
        for key, value in zip(self._SCENE, scene, strict=True):
            setattr(self, key, value)
        self._bind_pointers()

    # -- privileged state (scripted controller, tests) ---------------------------
    @property
    def tool_pose(self) -> tuple[float, float, float]:
        """Apex position (m) and tool yaw θ (rad; the V axis direction)."""
        p = self._tool.position
        return float(p.x), float(p.y), float(self._tool.angle)

    @property
    def object_pose(self) -> tuple[float, float, float]:
        """Object centre (m) and yaw (rad)."""
        p = self._obj.position
        return float(p.x), float(p.y), float(self._obj.angle)

    @property
    def object_velocity(self) -> tuple[float, float]:
        """Object centre velocity in the world frame, m/s."""
        v = self._obj.velocity
        return float(v.x), float(v.y)

    @property
    def seat(self) -> float:
        """Apex-to-centre distance of a seated object for the current design, m."""
        return self._seat

    def tool_polyline(self) -> list[tuple[float, float]]:
        """The V's inner edges ``[left tip, apex, right tip]`` in the world frame, m."""
        tx, ty, th = self.tool_pose
        c, s = math.cos(th), math.sin(th)
        lc, ls = self._lc, self._ls
        return [
            (tx + c * lc - s * ls, ty + s * lc + c * ls),
            (tx, ty),
            (tx + c * lc + s * ls, ty + s * lc - c * ls),
        ]

    def finger_vertices(self) -> list[list[tuple[float, float]]]:
        """The finger shapes' vertices in the tool frame, as pymunk holds them, m."""
        return [
            [(float(v.x), float(v.y)) for v in f.get_vertices()] for f in self._fingers
        ]

    def place(
        self,
        *,
        tool_pose: tuple[float, float, float] | None = None,
        object_pose: tuple[float, float, float] | None = None,
        object_velocity: tuple[float, float] = (0.0, 0.0),
        goal: tuple[float, float] | None = None,
    ) -> np.ndarray:
        """Move the tool (at rest), the object or the goal; return the new state.

        For tests and demonstrations. Poses are ``(x, y, yaw)`` in m and rad; a placed
        object gets ``object_velocity`` (m/s, world frame). The shaping potential is
        re-based, so the next step's R_int is measured from here.
        """
        if tool_pose is not None:
            self._tool.position = tool_pose[:2]
            self._tool.angle = tool_pose[2]
            self._tool.velocity = (0.0, 0.0)
            self._tool.angular_velocity = 0.0
            self._space.reindex_shapes_for_body(self._tool)
        if object_pose is not None:
            self._obj.position = object_pose[:2]
            self._obj.angle = object_pose[2]
            self._obj.velocity = object_velocity
            self._obj.angular_velocity = 0.0
            self._space.reindex_shapes_for_body(self._obj)
        if goal is not None:
            self.goal = (float(goal[0]), float(goal[1]))
        self._add_friction_joints()
        state, self._phi, *_ = self._measure()
        self._obs_buf[: self.state_dim] = state
        return np.asarray(state, dtype=np.float32)

    def object_near_outside(self, clearance: float) -> bool:
        """Whether the object is outside the V and within ``clearance`` of a finger.

        ``clearance`` is measured from the object's circumcircle, m.
        """
        tx, ty, th = self.tool_pose
        ox, oy, _ = self.object_pose
        c, s = math.cos(th), math.sin(th)
        dx, dy = ox - tx, oy - ty
        local = (c * dx + s * dy, c * dy - s * dx)
        if abs(math.atan2(local[1], local[0])) < self._alpha / 2:
            return False
        reach = OBJECT_SIZE * (1.0 if self._task_id == _CIRCLE else math.sqrt(2.0))
        left, right = finger_polygons(self._alpha)
        gap = min(_polygon_distance(local, left), _polygon_distance(local, right))
        return gap < reach + clearance

    def robustness(self) -> float:
        """The current q_rob (the value ``info["robustness"]`` reports)."""
        return self._measure()[2]

    def potential(self) -> float:
        """The current shaping potential Φ (R_int is its change over a step)."""
        return self._measure()[1]

    # -- CodesignEnv hooks ---------------------------------------------------------
    def _reset_sim(self, design: np.ndarray, task: int | float) -> np.ndarray:
        rng = self.np_random
        alpha, task = float(design[0]), int(task)
        ox, oy = rng.normal(OBJECT_START_MEAN, OBJECT_START_STD).tolist()
        oyaw = float(rng.uniform(0.0, 2 * math.pi))
        left, right = finger_polygons(alpha)
        # Circumradius of the object: the start clearance must hold for any yaw.
        reach = OBJECT_SIZE * (1.0 if task == _CIRCLE else math.sqrt(2.0))
        lo, hi = WORKSPACE
        while True:
            tx, ty = rng.normal(TOOL_START_MEAN, TOOL_START_STD).tolist()
            tyaw = float(rng.normal(0.0, TOOL_START_YAW_STD))
            if not (lo <= tx <= hi and lo <= ty <= hi):
                continue
            dx, dy = ox - tx, oy - ty
            if math.hypot(dx, dy) < MIN_START_DISTANCE:
                continue
            c, s = math.cos(tyaw), math.sin(tyaw)
            local = (c * dx + s * dy, -s * dx + c * dy)
            if min(_polygon_distance(local, left), _polygon_distance(local, right)) >= (
                reach + START_CLEARANCE
            ):
                break
        gx = GOAL_CENTER[0] + float(rng.uniform(*GOAL_SPREAD_X))
        gy = GOAL_CENTER[1] + float(rng.uniform(*GOAL_SPREAD_Y))
        self.goal = (gx, gy)

        self._task_id = task
        self._build_scene(alpha, task, (tx, ty, tyaw))
        self._obj.position = (ox, oy)
        self._obj.angle = oyaw
        self._space.reindex_shapes_for_body(self._obj)
        state, self._phi, *_ = self._measure()
        return np.asarray(state, dtype=np.float32)

    def _step_sim(self, action: tuple[float, ...]) -> SimStep:
        a_fwd, a_side, a_turn = action
        tp, sp = self._tp, self._sp
        th = _get_angle(tp)
        c, s = math.cos(th), math.sin(th)
        v_fwd, v_side = a_fwd * MAX_LINEAR_SPEED, a_side * MAX_LINEAR_SPEED
        vx, vy = c * v_fwd - s * v_side, s * v_fwd + c * v_side
        # Keep the apex on the table over this control step (walls would not stop a
        # kinematic body).
        p = _get_position(tp)
        lo, hi = WORKSPACE
        vmin, vmax = (lo - p.x) * _INV_CONTROL_DT, (hi - p.x) * _INV_CONTROL_DT
        vx = vmin if vx < vmin else vmax if vx > vmax else vx
        vmin, vmax = (lo - p.y) * _INV_CONTROL_DT, (hi - p.y) * _INV_CONTROL_DT
        vy = vmin if vy < vmin else vmax if vy > vmax else vy
        _set_velocity(tp, (vx, vy))
        _set_angular_velocity(tp, a_turn * MAX_ANGULAR_SPEED)
        if self.disturbance_sigma > 0.0:
            op = self._op
            eps = self.np_random.normal(0.0, self.disturbance_sigma, 2 * SUBSTEPS)
            eps = eps.tolist()
            for k in range(0, 2 * SUBSTEPS, 2):
                _set_force(op, (eps[k], eps[k + 1]))  # held for this substep only
                _space_step(sp, PHYSICS_DT)
        else:
            for _ in range(SUBSTEPS):
                _space_step(sp, PHYSICS_DT)

        state, phi, q, success, failure = self._measure()
        reward_int = phi - self._phi
        self._phi = phi
        return SimStep(
            state, reward_int, 1.0 if success else 0.0, q, q, success, failure, {}
        )

    def _measure(self) -> tuple[list[float], float, float, bool, bool]:
        """State vector, potential Φ, q_rob, success and failure, read from the sim."""
        tp, op = self._tp, self._op
        p = _get_position(tp)
        tx, ty = p.x, p.y
        th = _get_angle(tp)
        p = _get_position(op)
        ox, oy = p.x, p.y
        v = _get_velocity(op)
        gx, gy = self.goal
        c, s = math.cos(th), math.sin(th)
        dx, dy = ox - tx, oy - ty
        lx, ly = c * dx + s * dy, c * dy - s * dx
        gdx, gdy = gx - ox, gy - oy
        glx, gly = c * gdx + s * gdy, c * gdy - s * gdx
        if self._task_id == _SQUARE:
            rel = 4.0 * (_get_angle(op) - th)
            sq_c, sq_s = math.cos(rel), math.sin(rel)
        else:
            sq_c = sq_s = 0.0
        state = [
            (tx - _MID) / _HALF,
            (ty - _MID) / _HALF,
            c,
            s,
            (ox - _MID) / _HALF,
            (oy - _MID) / _HALF,
            c * v.x + s * v.y,
            c * v.y - s * v.x,
            (gx - _MID) / _HALF,
            (gy - _MID) / _HALF,
            lx,
            ly,
            glx,
            gly,
            sq_c,
            sq_s,
        ]
        d_goal = math.hypot(gdx, gdy)
        # atan2 of the goal direction in the tool frame is the wrapped angle between
        # the V axis and the object-goal line.
        misalign = abs(math.atan2(gly, glx))
        phi = -(
            APPROACH_GAIN * math.hypot(lx - self._seat, ly)
            + PUSH_GAIN * d_goal
            + ALIGN_GAIN * misalign / math.pi
        )
        if dx * dx + dy * dy > _CAGE_REACH_SQ:
            # Farther than L + r from the apex: neither inside the V nor within one
            # radius of its mouth, so partial_caging_score is exactly 0.
            q = 0.0
        else:
            lc, ls = self._lc, self._ls
            q = partial_caging_score(
                (
                    (tx + c * lc - s * ls, ty + s * lc + c * ls),
                    (tx, ty),
                    (tx + c * lc + s * ls, ty + s * lc - c * ls),
                ),
                (ox, oy),
                CAGE_RADIUS,
                MAX_MOUTH_WIDTH,
                depth_weight=self.depth_weight,
            )
        lo, hi = WORKSPACE
        success = d_goal < GOAL_RADIUS
        failure = not (lo <= ox <= hi and lo <= oy <= hi)
        return state, phi, q, success, failure

    def _render_frame(self) -> np.ndarray:
        lo, hi = WORKSPACE
        canvas = Canvas((lo, hi), (lo, hi), width=480)
        canvas.circle(
            self.goal,
            GOAL_RADIUS,
            fill=(214, 240, 190),
            outline=COLORS["goal"],
            width=2,
        )
        tx, ty, th = self.tool_pose
        c, s = math.cos(th), math.sin(th)
        for verts in self.finger_vertices():
            canvas.polygon(
                [(tx + c * x - s * y, ty + s * x + c * y) for x, y in verts],
                fill=COLORS["tool"],
            )
        ox, oy, oyaw = self.object_pose
        if self._task_id == _CIRCLE:
            canvas.circle((ox, oy), OBJECT_SIZE, fill=COLORS["object"])
        else:
            c, s = math.cos(oyaw), math.sin(oyaw)
            h = OBJECT_SIZE
            canvas.polygon(
                [
                    (ox + c * x - s * y, oy + s * x + c * y)
                    for x, y in ((h, h), (-h, h), (-h, -h), (h, -h))
                ],
                fill=COLORS["object"],
            )
        if self._measure()[2] > 0.0:
            canvas.circle((ox, oy), 0.03, fill=COLORS["cage"])
        return canvas.to_array()

    def scripted_controller(self) -> VPushScriptedController:
        """Align the V with the object-goal line, approach from behind, push."""
        return VPushScriptedController()


class VPushScriptedController:
    """A state machine with proportional control for :class:`VPush`.

    *Approach*: drive the apex to a staging point ``back_off`` behind the object's seat
    on the object-goal line, turning the V axis onto that line. *Push*: move along the
    line at ``push_speed`` while steering the apex sideways onto the line through the
    object and turning the V towards the goal; fall back to *approach* when the
    object is lost (off the axis or far from the seat). While approaching it backs
    away first if the object lies beside a finger, which would otherwise drag it
    along. It reads the unwrapped env's privileged state (:attr:`VPush.tool_pose`,
    :attr:`VPush.object_pose`, :attr:`VPush.goal`, :attr:`VPush.seat`).

    Measured (seeds 0-99 per task, random designs, the 480-step limit): 100/100
    successes for both tasks at σ_ε = 0 and at σ_ε = 0.5 N, 91 (circle) and 93 (square)
    at 0.9 N; a median of about 220 steps (4.6 s) to success. The closed-loop
    re-aiming absorbs the paper's σ_ε = 0.5 N; only stronger disturbances hurt it.

    Args:
        back_off: Staging distance behind the seated position, m.
        push_speed: Forward speed while pushing, m/s.
        k_pos: Position gain, 1/s.
        k_lat: Lateral gain while pushing, 1/s.
        k_yaw: Yaw gain, 1/s.
        clearance: While approaching, back away when the object is nearer than this
            to the outside of a finger, m.
    """

    def __init__(
        self,
        back_off: float = 0.3,
        push_speed: float = 0.6,
        k_pos: float = 3.0,
        k_lat: float = 4.0,
        k_yaw: float = 3.0,
        clearance: float = 0.15,
    ) -> None:
        self.back_off, self.push_speed, self.clearance = back_off, push_speed, clearance
        self.k_pos, self.k_lat, self.k_yaw = k_pos, k_lat, k_yaw
        self.pushing = False

    def reset(self, env: CodesignEnv) -> None:
        self.pushing = False

    def act(self, env: CodesignEnv) -> np.ndarray:
        if not isinstance(env, VPush):
            raise TypeError(f"VPushScriptedController drives VPush, got {type(env)}")
        tx, ty, th = env.tool_pose
        ox, oy, _ = env.object_pose
        gx, gy = env.goal
        seat = env.seat
        ux, uy = gx - ox, gy - oy
        norm = math.hypot(ux, uy) or 1.0
        ux, uy = ux / norm, uy / norm
        # Apex relative to the object along the push line (u) and across it (n).
        ax, ay = tx - ox, ty - oy
        along, lat = ax * ux + ay * uy, ay * ux - ax * uy
        yaw_err = math.atan2(
            math.sin(math.atan2(uy, ux) - th), math.cos(math.atan2(uy, ux) - th)
        )

        if self.pushing and (abs(lat) > 0.25 or -along > seat + self.back_off + 0.3):
            self.pushing = False
        if not self.pushing:
            sx, sy = ox - (seat + self.back_off) * ux, oy - (seat + self.back_off) * uy
            ex, ey = sx - tx, sy - ty
            vx, vy = self.k_pos * ex, self.k_pos * ey
            if env.object_near_outside(self.clearance):
                # The object is beside a finger, not in the V: back away from it
                # first, or the finger would drag it along.
                dist = math.hypot(ax, ay) or 1.0
                vx, vy = MAX_LINEAR_SPEED * ax / dist, MAX_LINEAR_SPEED * ay / dist
            elif math.hypot(ex, ey) < 0.08 and abs(yaw_err) < 0.08:
                self.pushing = True
        if self.pushing:
            # Forward along the line, sideways onto the line through the object.
            vx = self.push_speed * ux + self.k_lat * lat * uy
            vy = self.push_speed * uy - self.k_lat * lat * ux
        speed = math.hypot(vx, vy)
        if speed > MAX_LINEAR_SPEED:
            vx, vy = vx * MAX_LINEAR_SPEED / speed, vy * MAX_LINEAR_SPEED / speed
        c, s = math.cos(th), math.sin(th)
        action = (
            (c * vx + s * vy) / MAX_LINEAR_SPEED,
            (c * vy - s * vx) / MAX_LINEAR_SPEED,
            self.k_yaw * yaw_err / MAX_ANGULAR_SPEED,
        )
        return np.clip(np.array(action, dtype=np.float32), -1.0, 1.0)
