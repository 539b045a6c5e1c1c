"""Catch: a basket moving along a table catches an object thrown from a height (pymunk).

The paper's first environment (§V-A.1), rebuilt on pymunk 7 with the reference's
numbers (Box2D there; see ``reference-notes.md`` §2) and its known bugs fixed.
See :class:`Catch` for the full description.

The hot loop (the basket velocity, the physics substeps, the state reads, the kick)
calls the Chipmunk functions of pymunk's own cffi module directly (through
:mod:`codesign.envs._pymunk`), as :mod:`codesign.envs.vpush` does: ``Space.step`` and
the ``Body`` properties wrap them in Python bookkeeping this scene does not need (no
bodies are added or removed during a step, no post-step callbacks), which cost more
than the physics itself here (a Catch substep is about 0.6 µs of Chipmunk).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import pymunk

from codesign.envs._pymunk import dispose_space
from codesign.envs._pymunk import get_angle as _get_angle
from codesign.envs._pymunk import get_angular_velocity as _get_angular_velocity
from codesign.envs._pymunk import get_position as _get_position
from codesign.envs._pymunk import get_velocity as _get_velocity
from codesign.envs._pymunk import set_velocity as _set_velocity
from codesign.envs._pymunk import space_step as _space_step
from codesign.envs.base import CodesignEnv, SimStep
from codesign.envs.rendering import COLORS, Canvas
from codesign.robustness.energy_bounded import (
    DEFAULT_SLACK_FRACTION,
    EnergyBoundedScore,
    basket_distance,
    energy_bounded_score,
    max_escape_height,
)
from codesign.spaces import DesignSpace, Parameter, TaskSpace

__all__ = ["Catch", "CatchScriptedController"]

# -- world (reference units: 1 unit = 1 m, g = 9.81 units/s²) --------------------------
#: Horizontal extent of the world, units. The object leaving it ends the episode.
WORLD_X = (-40.0, 40.0)
#: Vertical extent of the world, units.
WORLD_Y = (0.0, 60.0)
#: Gravitational acceleration, units/s² (pointing down).
GRAVITY = 9.81
#: Control frequency, Hz; one env step is 1/60 s.
CONTROL_HZ = 60
#: Control period, s.
DT = 1.0 / CONTROL_HZ
#: Bottom and top of the static table slab, units (80 wide, 0.5 thick).
TABLE_BOTTOM, TABLE_TOP = 4.0, 4.5
#: Reference friction coefficients (Box2D): object 1.0, basket and table 0.6.
OBJECT_FRICTION, BASKET_FRICTION, TABLE_FRICTION = 1.0, 0.6, 0.6
#: pymunk collision types of the object and the table (the table contact ends the
#: episode; it is detected by a ``begin`` collision callback, not by geometry).
OBJECT_COLLISION_TYPE, TABLE_COLLISION_TYPE = 1, 2

# -- basket ----------------------------------------------------------------------------
#: Thickness of the basket's base and side walls, units (reference: 0.5).
WALL_THICKNESS = 0.5
#: Height of the basket's inner base surface (its body origin), units: the base rests
#: on the table top.
BASKET_Y = TABLE_TOP + WALL_THICKNESS
#: Start x of the basket's base centre, units.
BASKET_START_X = 25.0
#: Basket speed at action ±1, units/s (reference: v1 = 20·a).
MAX_SPEED = 20.0

# -- object ----------------------------------------------------------------------------
#: Object size, units: the circle's radius and the square's half-side (reference: 3).
OBJECT_SIZE = 3.0
#: Object density, mass per unit area (reference: 0.01).
OBJECT_DENSITY = 0.01
#: Object start position, units (top left).
OBJECT_START = (-30.0, 50.0)
#: Mean and standard deviation of each of the two draws that make up the throw speed
#: vx = N(10, 3²) + N(0, 3²), units/s (the reference's two draws).
THROW_SPEED_MEAN, THROW_SPEED_STD = 10.0, 3.0

# -- success and robustness -------------------------------------------------------
#: Slack of the "in the basket" test for success, units (reference: 2).
SUCCESS_SLACK = 2.0
#: Slack of the basket region for the robustness score, units (reference: 0.9·3).
ROBUSTNESS_SLACK = DEFAULT_SLACK_FRACTION * OBJECT_SIZE

# -- observation scales (each chosen so the entry is O(1)) -------------------------
POS_SCALE_X, POS_SCALE_Y = 40.0, 60.0  # units
VEL_SCALE_X, VEL_SCALE_Y = 20.0, 30.0  # units/s (basket top speed, landing speed)
TIME_SCALE = 3.0  # s, about the fall time
ANG_VEL_SCALE = 10.0  # rad/s

_TABLE_VERTICES = (
    (WORLD_X[0], TABLE_BOTTOM),
    (WORLD_X[1], TABLE_BOTTOM),
    (WORLD_X[1], TABLE_TOP),
    (WORLD_X[0], TABLE_TOP),
)
_NO_CAGE = EnergyBoundedScore(0.0, 0.0, 0.0)
#: Standard normals drawn per block for the disturbance (an even number: 2 per step).
_NOISE_BLOCK = 128
_LENGTH_BOUNDS = (5.0, 10.0)
_ANGLE_BOUNDS = (math.pi / 2, math.pi)


def _flag_table_contact(
    arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any
) -> None:
    """pymunk ``begin`` callback: the object touched the table."""
    data["table"] = True


def basket_pieces(
    design: np.ndarray | Sequence[float],
) -> tuple[list[tuple[float, float]], list[list[tuple[float, float]]]]:
    """The basket geometry of a design, in the basket's body frame.

    The body frame's origin is the centre of the base's top (inner) face, x along the
    table, y up. The right side (length l2, angle α1) is hinged at ``(l1/2, 0)``, the
    left side (l3, α2) at ``(-l1/2, 0)``; each side leans outward by ``α - π/2``.

    Args:
        design: ``[l1, l2, l3, alpha1, alpha2]`` in units and radians.

    Returns:
        ``(inner, pieces)``: the inner polyline ``[left tip, left hinge, right hinge,
        right tip]`` (the basket's interior is this polyline closed by the rim line)
        and the three convex pieces (base, right side, left side) as 4-vertex lists,
        each ``WALL_THICKNESS`` thick on the outside of the inner polyline.
    """
    l1, l2, l3, a1, a2 = (float(v) for v in design)
    w, h = WALL_THICKNESS, 0.5 * l1
    # Right side: inner edge from the hinge r0 along (-cos α1, sin α1); outward normal.
    r0 = (h, 0.0)
    r1 = (h - l2 * math.cos(a1), l2 * math.sin(a1))
    rn = (w * math.sin(a1), w * math.cos(a1))
    # Left side: the mirror image.
    q0 = (-h, 0.0)
    q1 = (-h + l3 * math.cos(a2), l3 * math.sin(a2))
    qn = (-w * math.sin(a2), w * math.cos(a2))
    base = [(-h, 0.0), (h, 0.0), (h, -w), (-h, -w)]
    right = [r0, r1, (r1[0] + rn[0], r1[1] + rn[1]), (r0[0] + rn[0], r0[1] + rn[1])]
    left = [q0, (q0[0] + qn[0], q0[1] + qn[1]), (q1[0] + qn[0], q1[1] + qn[1]), q1]
    return [q1, q0, r0, r1], [base, right, left]


class Catch(CodesignEnv):
    """Catch a thrown object with a basket that slides along a table.

    ## Description

    An object (a circle or a square) is thrown horizontally from the top left of the
    world and falls under gravity. A basket made of a base and two side walls slides
    along a table at the bottom, driven by its horizontal velocity, and must catch the
    object and hold it. The tool design is the basket's shape (SPEC §2.1, paper
    §V-A.1). Physics is pymunk 7 at 60 Hz; the basket is a *kinematic* body held on the
    table (its vertical velocity is always 0, as the reference forces it), made of
    three convex pieces built in memory from the design (no files, no meshes).

    **Physics**: 60 Hz control, ``substeps`` = 2 pymunk steps of 1/120 s each, 10
    solver iterations (pymunk's default), restitution 0. Two substeps because the
    object lands at about 29 units/s: with one step of 1/60 s it sinks up to 0.44
    units into the 0.5-thick base at the catch (measured, scripted catches, 60
    episodes), a hair from reaching the table through it; with two the deepest
    overlap is 0.09 (pymunk's collision slop is 0.1) without disturbance and 0.29 at
    the default σ_ε = 0.5, whose vertical kicks push the object in (scripted catches,
    60 episodes each; at σ_ε = 2 the deepest of 100 is 0.41, and none goes through).
    Each reset builds a fresh
    pymunk space (table, basket, object), so an episode is bit-for-bit independent
    of the ones before it; this costs about as much as a few control steps (see
    ``benchmarks/env_steps_catch.py``, ``reset_us``).

    **Units**: the reference's world units, x ∈ [-40, 40], y ∈ [0, 60], g = 9.81
    units/s², so 1 unit = 1 m and velocities are m/s physically; masses follow from
    the density 0.01 per unit area.

    ## Design Parameters

    | name | unit | bounds | meaning |
    |---|---|---|---|
    | ``l1`` | units | [5, 10] | base length |
    | ``l2`` | units | [5, 10] | right side length |
    | ``l3`` | units | [5, 10] | left side length |
    | ``alpha1`` | rad | [π/2, π] | angle between base and right side |
    | ``alpha2`` | rad | [π/2, π] | angle between base and left side |

    Sides lean outward for α > π/2 (α = π is a flat flange). The walls are
    ``WALL_THICKNESS`` = 0.5 thick, outside the inner polyline.

    ## Tasks

    ``TaskSpace.finite(["circle", "square"])``: a disk of radius 3 (mass π·9·0.01 ≈
    0.283) or a square of half-side 3 (mass 0.36), friction 1.0.

    ## Action Space

    ``Box(-1, 1, (1,))``: the basket's horizontal velocity v1 = 20·a units/s, held
    for the control step (all substeps). The whole basket is kept inside the world
    x ∈ [-40, 40] by limiting the velocity at the ends
    (:attr:`basket_x_limits`), so an object inside it cannot leave the world.

    ## Observation Space

    ``Box(-inf, inf, (21,), float32)``: 14 state entries, then the design scaled to
    [0, 1]^5, then the one-hot task (2). State, each scaled to O(1):

    | idx | entry | scale |
    |---|---|---|
    | 0, 1 | object position x, y | /40, /60 |
    | 2, 3 | object velocity vx, vy | /20, /30 |
    | 4 | basket x (base centre) | /40 |
    | 5 | basket velocity | /20 |
    | 6, 7 | object position relative to the basket (x, y above the base) | /40, /60 |
    | 8 | predicted touchdown x relative to the basket | /40 |
    | 9 | predicted time to touchdown | /3 s |
    | 10, 11 | sin, cos of the object's angle | 1 |
    | 12 | object angular velocity | /10 rad/s |
    | 13 | hold progress: consecutive in-basket steps / ``hold_steps`` | 1 |

    The touchdown prediction is ballistic from the object's *current* state every step
    (so disturbances are accounted for): the time τ at which its centre would reach
    ``BASKET_Y + 3`` (where it rests on the base) and x + vx·τ; once below that height
    τ = 0 and the touchdown x is the object's x. The hold progress makes the success
    rule Markov.

    ## Rewards

    ``reward = w_int·R_int + w_suc·R_suc + w_rob·R_rob`` with

    * ``R_int = (d_prev - d) / distance_scale``, d = |touchdown x - basket x|: a
      potential-based difference, positive when the basket closes in on the predicted
      touchdown point (then, once the object is down, on the object). It sums over an
      episode to (d_0 - d_end) / distance_scale, about +2.5 for the usual start (d_0 ≈
      25), so it is O(1) per episode and cannot be farmed. ``d_prev`` is reset with
      every episode (the reference never reset it).
    * ``R_suc = 1`` on the success step, else 0.
    * ``R_rob = q_rob``, the step's normalised energy-bounded caging score (below).

    Default weights ``w_int = 1, w_suc = 10, w_rob = 0.04``: a catch earns 10 for
    success, up to 0.04·60 = 2.4 of robustness during the hold, and about 2.5 of
    shaping. The robustness reward cannot make "never finishing" more attractive than
    succeeding: an episode that keeps the object in the basket without ever
    completing the hold could collect at most ``w_rob · (T_max - hold_steps)`` more
    robustness reward than one that succeeds (it succeeds no earlier than step
    ``hold_steps``; T_max = 300 steps from the registry), which is 0.04·240 = 9.6 <
    ``w_suc`` = 10, and in practice the object cannot enter a basket before step
    ~155 (the fall), so the real margin is 0.04·(300 - 155 - 60) ≈ 3.4 against 10.
    Keep ``w_suc ≥ w_rob·(T_max - hold_steps)`` when changing them (a test checks
    the defaults against the registry's limit).

    ## Robustness

    ``info["robustness"]`` = q_rob = p1 / p1_max, where p1 is how far the object's
    centre must rise to escape over the lower rim (min rim-tip height + 3 - centre
    height, when the centre is within ``ROBUSTNESS_SLACK`` = 2.7 of the basket's
    interior polygon; else 0) and p1_max = 10 · sin(π/2) = 10, the deepest the design
    space allows (:func:`~codesign.robustness.energy_bounded.max_escape_height`).
    ``info["escape_energy"]`` = q_eb = m·g·p1 (mass·units²/s²).

    ## Disturbance

    Every control step, after the physics (as in the reference), the object's
    velocity gets a random kick ε ~ N(0, σ_ε² I₂) units/s in the plane (x and y);
    the observation shows the kicked velocity the next step starts from. σ_ε =
    ``disturbance_sigma``, default 0.5 (the paper's; the reference kicks x only).
    The normals come from ``self.np_random`` in blocks of 128 (one draw per 64 steps,
    cheaper than two per step; a fresh block after every reset). A velocity kick of
    σ = 0.5 units/s every 1/60 s is a random walk: over the 2.9 s fall it spreads the
    touchdown point by several units, which the per-step prediction follows.

    ## Starting State

    The object at (-30, 50), angle 0, velocity (vx, 0) with vx = N(10, 3²) + N(0, 3²)
    units/s (two draws from ``self.np_random``); the basket at rest with its base
    centre at x = 25 on the table (its inner base surface at y = 5), or further left
    for the widest designs, whose right end would otherwise stick out of the world.

    ## Episode End

    * Success (terminated): the object's centre is within ``SUCCESS_SLACK`` = 2 of the
      basket's interior polygon for ``hold_steps`` *consecutive* control steps (default
      60 = 1.0 s; the reference counted 250 steps cumulatively).
    * Failure (terminated): the object touches the table (a pymunk contact with the
      table shape, i.e. it landed outside the basket), or its centre leaves the world
      x ∈ [-40, 40], y ∈ [0, 60].
    * Truncation: only by the registry's time limit (``max_episode_steps`` = 300 = 5 s)
      or the base class's physics guard.

    ## Arguments

    | argument | default | meaning |
    |---|---|---|
    | ``w_int`` | 1.0 | weight of R_int |
    | ``w_suc`` | 10.0 | weight of R_suc |
    | ``w_rob`` | 0.04 | weight of R_rob (0 removes it) |
    | ``disturbance_sigma`` | 0.5 | σ_ε of the velocity kick, units/s (0: off) |
    | ``hold_steps`` | 60 | consecutive in-basket control steps for success |
    | ``distance_scale`` | 10.0 | units per unit of R_int potential |
    | ``substeps`` | 2 | pymunk steps per control step (dt = 1/120 s each) |
    | ``render_mode`` | None | ``None`` or ``"rgb_array"`` |

    Physical constants (module level, units): ``GRAVITY`` 9.81, ``TABLE_TOP`` 4.5,
    ``WALL_THICKNESS`` 0.5, ``MAX_SPEED`` 20, ``OBJECT_SIZE`` 3, ``OBJECT_DENSITY``
    0.01, friction 1.0 (object) and 0.6 (basket, table) combined as Box2D does,
    √(0.6·1.0) ≈ 0.775 per contact (pymunk multiplies the two shapes' values, so the
    basket and table shapes carry √0.6 and the object 1.0), restitution 0.

    ## Version History

    * v0: first version (pymunk 7.4).
    """

    design_space: ClassVar[DesignSpace] = DesignSpace(
        [
            Parameter("l1", *_LENGTH_BOUNDS, unit="units", description="base length"),
            Parameter(
                "l2", *_LENGTH_BOUNDS, unit="units", description="right side length"
            ),
            Parameter(
                "l3", *_LENGTH_BOUNDS, unit="units", description="left side length"
            ),
            Parameter(
                "alpha1",
                *_ANGLE_BOUNDS,
                unit="rad",
                description="base-to-right-side angle",
            ),
            Parameter(
                "alpha2",
                *_ANGLE_BOUNDS,
                unit="rad",
                description="base-to-left-side angle",
            ),
        ]
    )
    task_space: ClassVar[TaskSpace] = TaskSpace.finite(
        ["circle", "square"],
        description="thrown object: disk r=3 or square half-side 3",
    )
    state_dim: ClassVar[int] = 14
    action_dim: ClassVar[int] = 1
    default_disturbance_sigma: ClassVar[float] = 0.5
    metadata: dict[str, Any] = {  # noqa: RUF012  (gymnasium reads it per class)
        "render_modes": ["rgb_array"],
        "render_fps": CONTROL_HZ,
    }

    #: p1_max, the largest escape height the design space allows, units.
    max_escape_height: ClassVar[float] = max_escape_height(
        max(_LENGTH_BOUNDS), *_ANGLE_BOUNDS
    )

    def __init__(
        self,
        *,
        w_int: float = 1.0,
        w_suc: float = 10.0,
        w_rob: float = 0.04,
        disturbance_sigma: float | None = None,
        hold_steps: int = 60,
        distance_scale: float = 10.0,
        substeps: int = 2,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(
            w_int=w_int,
            w_suc=w_suc,
            w_rob=w_rob,
            disturbance_sigma=disturbance_sigma,
            render_mode=render_mode,
        )
        if not (isinstance(hold_steps, int) and hold_steps >= 1):
            raise ValueError(f"hold_steps must be an int >= 1, got {hold_steps!r}")
        if not (math.isfinite(distance_scale) and distance_scale > 0):
            raise ValueError(f"distance_scale must be positive, got {distance_scale!r}")
        if not (isinstance(substeps, int) and substeps >= 1):
            raise ValueError(f"substeps must be an int >= 1, got {substeps!r}")
        self.hold_steps = hold_steps
        self.distance_scale = float(distance_scale)
        self.substeps = substeps
        self._h = DT / substeps

        # Set by the table-contact callback. The same dict is the callback's data, so
        # it travels with the space when the env is pickled (a clone flags itself).
        self._contact = {"table": False}
        self._geometry_key: tuple[float, ...] | None = None
        self._inner: list[tuple[float, float]] = []
        self._pieces: list[list[tuple[float, float]]] = []
        self._x_lo, self._x_hi = WORLD_X
        self._bb = (0.0, 0.0, 0.0)

        # Per-episode quantities, set by _reset_sim / _observe.
        self._y_touch = BASKET_Y + OBJECT_SIZE
        self._square = False
        self._hold = 0
        self._d_prev = 0.0
        self._v = 0.0
        self.touchdown_x = 0.0
        self.touchdown_time = 0.0
        self.in_basket = False
        self._opos = OBJECT_START
        self._rob = _NO_CAGE
        self._bx = BASKET_START_X
        self._noise: list[float] = []
        self._noise_at = 0
        self._d = 0.0
        self._build_scene(self.design, int(self.task))

    # -- scene building ------------------------------------------------------------
    def _set_geometry(self, design: np.ndarray) -> None:
        """Compute (and keep) the basket geometry of a design; no-op if unchanged."""
        key = tuple(float(v) for v in design)
        if key == self._geometry_key:
            return
        self._inner, self._pieces = basket_pieces(key)
        self._geometry_key = key
        # The whole basket stays inside the world (so an object in it cannot leave).
        xs = [x for verts in self._pieces for x, _ in verts]
        self._x_lo, self._x_hi = WORLD_X[0] - min(xs), WORLD_X[1] - max(xs)
        # Bounding box of the interior grown by the larger slack: outside it neither
        # the success test nor the robustness score can be non-zero.
        grow = max(SUCCESS_SLACK, ROBUSTNESS_SLACK)
        xs = [p[0] for p in self._inner]
        ytop = max(p[1] for p in self._inner)
        self._bb = (min(xs) - grow, max(xs) + grow, ytop + grow)

    def _build_scene(self, design: np.ndarray, task: int) -> None:
        """Build a fresh pymunk space for (design, task), all in memory.

        A new space per episode (rather than swapping shapes in a long-lived one)
        makes an episode bit-for-bit independent of what ran before it: pymunk's
        shape ids and spatial index depend on the history of additions and removals,
        which changed contact results in the last digits (measured: 3 of 20 seeded
        episodes differed after other episodes in a reused space). The whole build
        costs about as much as two control steps' worth of Python per episode
        (see ``benchmarks/env_steps_catch.py``).
        """
        self._set_geometry(design)
        dispose_space(getattr(self, "space", None))
        space = pymunk.Space()
        space.gravity = (0.0, -GRAVITY)
        table = pymunk.Poly(space.static_body, _TABLE_VERTICES)
        table.friction = math.sqrt(TABLE_FRICTION)
        table.collision_type = TABLE_COLLISION_TYPE

        basket = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        basket.position = (min(BASKET_START_X, self._x_hi), BASKET_Y)
        pieces = [pymunk.Poly(basket, verts) for verts in self._pieces]
        for piece in pieces:
            piece.friction = math.sqrt(BASKET_FRICTION)

        if self.task_space.names[task] == "circle":
            mass = OBJECT_DENSITY * math.pi * OBJECT_SIZE**2
            obj = pymunk.Body(mass, pymunk.moment_for_circle(mass, 0.0, OBJECT_SIZE))
            shape: pymunk.Shape = pymunk.Circle(obj, OBJECT_SIZE)
        else:
            side = 2.0 * OBJECT_SIZE
            mass = OBJECT_DENSITY * side * side
            obj = pymunk.Body(mass, pymunk.moment_for_box(mass, (side, side)))
            shape = pymunk.Poly.create_box(obj, (side, side))
        shape.friction = OBJECT_FRICTION
        shape.collision_type = OBJECT_COLLISION_TYPE
        obj.position = OBJECT_START

        space.add(table, basket, *pieces, obj, shape)
        space.on_collision(
            OBJECT_COLLISION_TYPE,
            TABLE_COLLISION_TYPE,
            begin=_flag_table_contact,
            data=self._contact,
        )
        self.space, self.basket, self.object = space, basket, obj
        # Chipmunk handles of the hot loop (kept alive by the pymunk objects above).
        self._sp, self._bp, self._op = space._space, basket._body, obj._body
        self._basket_shapes, self._object_shape = pieces, shape
        self._square = self.task_space.names[task] == "square"
        self._mass = mass

    # -- pickling ----------------------------------------------------------------------
    _HANDLES: ClassVar[tuple[str, ...]] = ("_sp", "_bp", "_op")

    def __getstate__(self) -> dict[str, Any]:
        # cffi pointers cannot be pickled; pymunk pickles the space and its bodies.
        return {k: v for k, v in self.__dict__.items() if k not in self._HANDLES}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        if "space" in state:
            self._sp = self.space._space
            self._bp, self._op = self.basket._body, self.object._body

    # -- CodesignEnv hooks -----------------------------------------------------------
    def _reset_sim(self, design: np.ndarray, task: int | float) -> np.ndarray:
        self._build_scene(design, int(task))
        rng = self.np_random
        vx = float(rng.normal(THROW_SPEED_MEAN, THROW_SPEED_STD)) + float(
            rng.normal(0.0, THROW_SPEED_STD)
        )
        self.object.velocity = (vx, 0.0)
        self._v = 0.0
        self._hold = 0
        self._contact["table"] = False
        self._noise, self._noise_at = [], 0  # the next step draws a fresh block
        state = self._observe(0.0)
        self._d_prev = self._d
        return np.asarray(state, dtype=np.float32)

    def _step_sim(self, action: tuple[float, ...]) -> SimStep:
        bx = self._bx
        v = MAX_SPEED * float(action[0])
        # Keep the whole basket inside the world: never step past the ends.
        lo, hi = (self._x_lo - bx) * CONTROL_HZ, (self._x_hi - bx) * CONTROL_HZ
        v = lo if v < lo else (hi if v > hi else v)
        _set_velocity(self._bp, (v, 0.0))
        self._v = v
        sp, h = self._sp, self._h
        for _ in range(self.substeps):
            _space_step(sp, h)
        state = self._observe(self.disturbance_sigma)

        d = self._d
        reward_int = (self._d_prev - d) / self.distance_scale
        self._d_prev = d
        success = self._hold >= self.hold_steps
        ox, oy = self._opos
        failure = not success and (
            self._contact["table"]
            or not (WORLD_X[0] <= ox <= WORLD_X[1] and WORLD_Y[0] <= oy <= WORLD_Y[1])
        )
        rob = self._rob
        return SimStep(
            state,
            reward_int,
            1.0 if success else 0.0,
            rob.score,
            rob.score,
            success,
            failure,
            {"escape_energy": rob.escape_energy, "in_basket": self.in_basket},
        )

    def _observe(self, sigma: float) -> tuple[float, ...]:
        """Read the scene after the physics, kick the object, update the derived state.

        The disturbance is applied here, after the physics step as in the reference:
        the object's velocity gets ε ~ N(0, sigma² I₂) and the observation (and the
        touchdown prediction) show the kicked velocity the next step starts from.
        Updates the touchdown prediction, the hold counter and the caging score, and
        returns the state part of the observation.
        """
        op = self._op
        p, v = _get_position(op), _get_velocity(op)
        ox, oy, ovx, ovy = p.x, p.y, v.x, v.y
        if sigma > 0.0:
            i = self._noise_at
            if i >= len(self._noise):
                # Standard normals from self.np_random, drawn in blocks: one draw per
                # block instead of two per step (the stream is the same on every run).
                self._noise = self.np_random.standard_normal(_NOISE_BLOCK).tolist()
                i = 0
            ovx += sigma * self._noise[i]
            ovy += sigma * self._noise[i + 1]
            self._noise_at = i + 2
            _set_velocity(op, (ovx, ovy))
        theta = _get_angle(op)
        bx = _get_position(self._bp).x
        self._bx = bx
        rx, ry = ox - bx, oy - BASKET_Y
        # Ballistic touchdown from the current state: y(τ) = y_touch.
        dh = oy - self._y_touch
        if dh > 0.0:
            tau = (ovy + math.sqrt(ovy * ovy + 2.0 * GRAVITY * dh)) / GRAVITY
            x_land = ox + ovx * tau
        else:
            tau, x_land = 0.0, ox
        self.touchdown_x, self.touchdown_time = x_land, tau
        self._d = abs(x_land - bx)
        bb_x0, bb_x1, bb_y1 = self._bb
        if bb_x0 <= rx <= bb_x1 and ry <= bb_y1:
            dist = basket_distance(self._inner, (rx, ry))
            self._rob = energy_bounded_score(
                self._inner,
                (rx, ry),
                OBJECT_SIZE,
                self._mass,
                max_height=self.max_escape_height,
                gravity=GRAVITY,
                slack=ROBUSTNESS_SLACK,
                distance=dist,
            )
        else:  # far from the basket: not in it, and no caging
            dist = math.inf
            self._rob = _NO_CAGE
        in_basket = dist <= SUCCESS_SLACK
        self.in_basket = in_basket
        self._hold = self._hold + 1 if in_basket else 0
        self._opos = (ox, oy)
        return (
            ox / POS_SCALE_X,
            oy / POS_SCALE_Y,
            ovx / VEL_SCALE_X,
            ovy / VEL_SCALE_Y,
            bx / POS_SCALE_X,
            self._v / VEL_SCALE_X,
            rx / POS_SCALE_X,
            ry / POS_SCALE_Y,
            (x_land - bx) / POS_SCALE_X,
            tau / TIME_SCALE,
            math.sin(theta),
            math.cos(theta),
            _get_angular_velocity(op) / ANG_VEL_SCALE,
            self._hold / self.hold_steps,
        )

    # -- geometry access (tests, controller, plots) ------------------------------------
    @property
    def basket_x_limits(self) -> tuple[float, float]:
        """The range of the basket's base-centre x that keeps the base on the table."""
        return self._x_lo, self._x_hi

    def basket_polygon(self) -> list[tuple[float, float]]:
        """The basket's inner polyline in world coordinates, rim tip to rim tip."""
        bx, by = self.basket.position
        return [(x + bx, y + by) for x, y in self._inner]

    def basket_shape_vertices(self) -> list[list[tuple[float, float]]]:
        """World vertices of the basket's three convex pieces (base, right, left)."""
        body = self.basket
        pieces = []
        for shape in self._basket_shapes:
            world = [body.local_to_world(v) for v in shape.get_vertices()]
            pieces.append([(p.x, p.y) for p in world])
        return pieces

    def _render_frame(self) -> np.ndarray:
        canvas = Canvas(WORLD_X, WORLD_Y, width=480)
        canvas.polygon(
            [
                (WORLD_X[0], TABLE_BOTTOM),
                (WORLD_X[1], TABLE_BOTTOM),
                (WORLD_X[1], TABLE_TOP),
                (WORLD_X[0], TABLE_TOP),
            ],
            fill=COLORS["static"],
        )
        inner = self.basket_polygon()
        if self.in_basket:
            canvas.polygon(inner, fill=COLORS["cage"])
        for verts in self.basket_shape_vertices():
            canvas.polygon(verts, fill=COLORS["tool"])
        # Predicted touchdown point of the object's centre.
        canvas.circle(
            (self.touchdown_x, self._y_touch),
            0.8,
            fill=None,
            outline=COLORS["goal"],
            width=2,
        )
        canvas.segment(
            (self.touchdown_x, TABLE_TOP),
            (self.touchdown_x, self._y_touch - 0.8),
            0.15,
            COLORS["goal"],
        )
        obj = self.object
        if self._square:
            world = [obj.local_to_world(v) for v in self._object_shape.get_vertices()]
            canvas.polygon([(p.x, p.y) for p in world], fill=COLORS["object"])
        else:
            canvas.circle(tuple(obj.position), OBJECT_SIZE, fill=COLORS["object"])
            tip = obj.local_to_world((OBJECT_SIZE, 0.0))  # shows the spin
            canvas.segment(tuple(obj.position), tuple(tip), 0.3, COLORS["background"])
        return canvas.to_array()

    def scripted_controller(self) -> CatchScriptedController:
        """A controller that moves under the predicted landing point, then holds."""
        return CatchScriptedController()


class CatchScriptedController:
    """Move under the predicted touchdown point, match the object's speed, then hold.

    * Approach: a proportional controller drives the basket to the point where the
      object will be ``match_time`` seconds before touchdown (x_land - vx·match_time).
    * Catch: in the last ``match_time`` seconds the basket follows the object's x with
      the object's horizontal speed as feed-forward, so it lands at zero relative
      horizontal speed (a soft catch: nothing rolls over a shallow rim).
    * Hold: once down, keep following the object (same feed-forward), so it stays at
      rest relative to the basket until the hold is complete, but brake at
      ``brake`` units/s² in time to stop before the end of the table.

    Reads the unwrapped env's privileged state (touchdown prediction, bodies).

    Args:
        gain: Proportional gain, 1/s.
        match_time: Length of the speed-matching phase before touchdown, s.
        brake: Deceleration used to stop before the end of the table, units/s².
    """

    def __init__(
        self, gain: float = 6.0, match_time: float = 0.5, brake: float = 10.0
    ) -> None:
        self.gain = float(gain)
        self.match_time = float(match_time)
        self.brake = float(brake)

    def reset(self, env: CodesignEnv) -> None:
        """Nothing to reset: the controller is memoryless."""

    def act(self, env: CodesignEnv) -> np.ndarray:
        assert isinstance(env, Catch)
        ovx = env.object.velocity.x
        ox = env.object.position.x
        bx = env.basket.position.x
        tau = env.touchdown_time
        if tau > self.match_time:
            target, feed = env.touchdown_x - ovx * self.match_time, 0.0
        else:
            target, feed = ox, ovx
        v = feed + self.gain * (target - bx)
        # Never faster than what still lets the basket stop before the table's end.
        lo, hi = env.basket_x_limits
        v_hi = math.sqrt(2.0 * self.brake * max(0.0, hi - bx))
        v_lo = -math.sqrt(2.0 * self.brake * max(0.0, bx - lo))
        v = v_lo if v < v_lo else (v_hi if v > v_hi else v)
        return np.array([max(-1.0, min(1.0, v / MAX_SPEED))], dtype=np.float32)
