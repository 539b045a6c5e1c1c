"""Scoop: a parallel gripper with curved fingertips scoops up a cube (pybullet, 3-D).

See :class:`Scoop` for the environment's documentation. Everything is in SI units at
real scale (metres, kilograms, seconds, real gravity); see "Physics" in the class
docstring for why the reference's ×10 world is not copied.
"""

from __future__ import annotations

import contextlib
import functools
import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any, ClassVar, NamedTuple

import numpy as np
import pybullet as pb
from pybullet_utils.bullet_client import BulletClient

from codesign.envs._bullet import quiet_stdout
from codesign.envs.base import CodesignEnv, ScriptedController, SimStep
from codesign.robustness.energy_margin import EnergyMargin, energy_margin_score
from codesign.spaces import DesignSpace, Parameter, TaskSpace

__all__ = ["Scoop", "ScoopScriptedController", "tip_arc"]

# -- physics ---------------------------------------------------------------------
GRAVITY = 9.81  # m/s^2, real gravity (the reference's ×10 world behaved like g/10)
# 1/720 s substeps: at 1/240 s a dropped 1-2 cm cube settled up to 5 mm into the table
# (median 3.6 mm under the default disturbance); at 1/720 s the worst was 0.9 mm.
TIME_STEP = 1.0 / 720.0  # s, physics substep
SUBSTEPS = 36  # substeps per control step -> 20 Hz control
CONTROL_DT = TIME_STEP * SUBSTEPS  # s
DISTURBANCE_SUBSTEPS = 3  # a disturbance force is drawn every 1/240 s (the reference's)
SOLVER_ITERATIONS = 20  # sequential-impulse iterations per substep
COLLISION_MARGIN = 0.0005  # m, convex margin of every gripper and cube shape
TOUCH_DISTANCE = 0.0005  # m, a contact point closer than this counts as touching

# -- gripper geometry (hand frame: z up, fingers close along x) ----------------------
PALM_HALF_EXTENTS = (0.095, 0.015, 0.01)  # m
FINGER_MOUNT_X = 0.09  # m, half-gap of a fully open finger (closing joint at 0)
FINGER_LENGTH = 0.06  # m, finger from the palm's underside to the tip joint
FINGER_THICKNESS = 0.006  # m (along x)
FINGER_WIDTH = 0.025  # m (along y)
TIP_THICKNESS = 0.003  # m, thickness of each fingertip box
TIP_WIDTH = 0.04  # m, fingertip width (along y), twice the largest cube
TIP_SEGMENTS = 6  # boxes per fingertip arc
CHISEL_LENGTH = 0.005  # m, the tapered end of each fingertip (part of l6)
TIP_CLEARANCE = 0.0015  # m, the closing target keeps the two tips this far apart
HAND_TO_TIP_JOINT = PALM_HALF_EXTENTS[2] + FINGER_LENGTH  # m, hand origin to tip axis

# -- joints: ranges, speed limits (action scale) and force limits --------------------
HAND_Z_RANGE = (0.06, 0.30)  # m, height of the hand origin above the table
YAW_RANGE = (-math.pi, math.pi)  # rad
FINGER_RANGE = (0.0, FINGER_MOUNT_X - 0.004)  # m, closing travel of each finger
TIP_RANGE = (0.0, 1.75)  # rad, inward rotation of a tip from pointing straight down
V6_MAX = 0.1  # m/s, hand vertical speed
OMEGA3_MAX = 1.0  # rad/s, hand yaw rate
V7_MAX = 0.1  # m/s, closing speed of each finger
OMEGA4_MAX = 2.0  # rad/s, tip joint speed
FORCE_LIMITS = (30.0, 2.0, 1.0, 0.1, 1.0, 0.1)  # N or N·m: lift, yaw, fingers, tips
_TARGET_LOW = np.array([HAND_Z_RANGE[0], YAW_RANGE[0], FINGER_RANGE[0], TIP_RANGE[0]])
_TARGET_HIGH = np.array([HAND_Z_RANGE[1], YAW_RANGE[1], FINGER_RANGE[1], TIP_RANGE[1]])
POSITION_GAIN = 0.03  # position-motor gain: a 1/(0.03*720) s = 46 ms tracking lag
TARGET_BAND = (0.01, 0.3, 0.003, 0.05)  # m / rad, how far a target may lead its joint

# -- masses and friction ------------------------------------------------------------
CUBE_DENSITY = 1050.0  # kg/m^3 (ABS plastic): 1.05 g (1 cm) to 8.4 g (2 cm)
# kg, by link: carriage, palm, finger L, tip L, chisel L, finger R, tip R, chisel R
LINK_MASSES = (1.0, 0.2, 0.02, 0.005, 0.0005, 0.02, 0.005, 0.0005)
FRICTION_CUBE = 0.6  # Bullet multiplies the two bodies' coefficients:
FRICTION_TABLE = 0.5  # cube-table 0.30
FRICTION_TIP = 1.0  # cube-tip 0.60 (rubber-coated tips), tip-table 0.50
FRICTION_FINGER = 0.8  # cube-finger 0.48

# -- task, start and episode end -----------------------------------------------------
LIFT_TARGET = 0.06  # m, lift of the cube above its start height for success
HOLD_TIME = 1.0  # s, consecutive time above LIFT_TARGET for success
HOLD_STEPS = round(HOLD_TIME / CONTROL_DT)  # control steps
ESCAPE_DISTANCE = 0.02  # m, energy margin: a cube this far from its held place escaped
TABLE_HALF_SIZE = 0.15  # m, the table top is [-0.15, 0.15]^2: beyond it, the cube fell
START_CUBE_XY = 0.005  # m, cube start offset from under the hand, uniform per axis
START_CUBE_YAW = math.pi / 8  # rad, cube start yaw, uniform in [-this, this]
START_TIP_ANGLE = math.pi / 6  # rad, the reference's initial tip angle
START_HALF_GAP = 0.08  # m, half-gap between the open fingers at the start
START_CLEARANCE = (0.02, 0.04)  # m, tips' lowest point above the cube top, uniform

# -- joint indices in the gripper multibody ---------------------------------------
LIFT, YAW, FINGER_L, TIP_L, CHISEL_L, FINGER_R, TIP_R, CHISEL_R = range(8)
_JOINTS = [LIFT, YAW, FINGER_L, TIP_L, FINGER_R, TIP_R]  # the moving ones
_ALL_LINKS = list(range(8))
TIP_COLOUR = [0.2, 0.4, 0.8, 1.0]
# Triangles of the chisel prism (vertices: 0-2 one side's profile, 3-5 the other).
_PRISM_TRIANGLES = [
    0,
    1,
    2,
    3,
    5,
    4,
    0,
    3,
    4,
    0,
    4,
    1,
    1,
    4,
    5,
    1,
    5,
    2,
    2,
    5,
    3,
    2,
    3,
    0,
]

# -- observation scales ---------------------------------------------------------------
POS_SCALE = 0.05  # m
VEL_SCALE = 0.2  # m/s
ANG_VEL_SCALE = 10.0  # rad/s
HEIGHT_SCALE = 0.1  # m


class TipArc(NamedTuple):
    """Geometry of a left fingertip in its joint frame (x inward, z down the finger).

    Attributes:
        centres: ``n x 3`` box centres (m).
        pitch: ``n`` box rotations about +y (rad); a box's long axis is its local z.
        half_extents: ``n x 3`` box half extents (m).
        chisel: ``6 x 3`` vertices of the chisel edge (a triangular prism, m) that
            continues the arc and ends in a sharp edge on the outer face.
        points: ``m x 2`` (x, z) points along the centre line and the chisel edge,
            for reach and drawing.
        end: (x, z) of the chisel edge, the tip's free end (m).
        centroid: (x, y, z) of the arc (m), the tip link's centre of mass.
    """

    centres: np.ndarray
    pitch: np.ndarray
    half_extents: np.ndarray
    chisel: np.ndarray
    points: np.ndarray
    end: np.ndarray
    centroid: np.ndarray


@functools.lru_cache(maxsize=256)
def tip_arc(length: float, kappa: float, n: int = TIP_SEGMENTS) -> TipArc:
    """The fingertip: ``n`` thin boxes along a circular arc, then a chisel edge.

    The centre line starts at the tip joint heading straight down (-z) and bends
    towards the inside (+x) with curvature ``kappa``: the heading after arc length s is
    κ·s. The arc is ``length - CHISEL_LENGTH`` long; the chisel continues straight
    along the end heading for ``CHISEL_LENGTH`` and tapers the tip's thickness to an
    edge on its outer face (like a fingernail), so that pushed along the table it
    slides under an object instead of butting against it. ``kappa = 0`` is a straight
    tip; the whole tip turns by κ·(l6 - CHISEL_LENGTH).

    Args:
        length: Tip length l6 (m), arc plus chisel.
        kappa: Curvature κ (1/m), >= 0.
        n: Number of boxes.

    Returns:
        The :class:`TipArc` (cached per design).
    """
    arc_len = length - CHISEL_LENGTH
    s = np.linspace(0.0, arc_len, 4 * n + 1)
    if kappa > 1e-9:
        x, z = (1.0 - np.cos(kappa * s)) / kappa, -np.sin(kappa * s) / kappa
    else:
        x, z = np.zeros_like(s), -s
    line = np.stack([x, z], axis=1)
    knots = line[::4]
    a, b = knots[:-1], knots[1:]
    chord = b - a
    chord_len = np.hypot(chord[:, 0], chord[:, 1])
    dpsi = kappa * arc_len / n
    # Lengthen each box so neighbours overlap on the outside of the bend.
    half_len = 0.5 * chord_len + 0.5 * TIP_THICKNESS * abs(math.tan(dpsi / 2)) + 1e-4
    mid = 0.5 * (a + b)
    # A box's long axis is local -z; rotating by φ about +y points it at
    # (-sin φ, -cos φ), so the heading (sin ψ, -cos ψ) needs φ = -ψ.
    pitch = -np.arctan2(chord[:, 0], -chord[:, 1])
    centres = np.stack([mid[:, 0], np.zeros(n), mid[:, 1]], axis=1)
    half_extents = np.stack(
        [np.full(n, TIP_THICKNESS / 2), np.full(n, TIP_WIDTH / 2), half_len], axis=1
    )
    psi = kappa * arc_len
    head = np.array([math.sin(psi), -math.cos(psi)])  # (x, z) heading at the arc end
    inner = np.array([math.cos(psi), math.sin(psi)])  # towards the bend's inside
    base, half_t = line[-1], TIP_THICKNESS / 2
    edge = base + CHISEL_LENGTH * head - inner * half_t
    profile = (base + inner * half_t, base - inner * half_t, edge)
    chisel = np.array(
        [[p[0], y, p[1]] for y in (-TIP_WIDTH / 2, TIP_WIDTH / 2) for p in profile]
    )
    points = np.vstack([line, edge])
    centroid = np.array([mid[:, 0].mean(), 0.0, mid[:, 1].mean()])
    return TipArc(centres, pitch, half_extents, chisel, points, edge, centroid)


def _tip_reach(arc: TipArc, angle: float) -> float:
    """How far (m) inward of its joint a left tip reaches when rotated by ``angle``."""
    c, s = math.cos(angle), math.sin(angle)
    x = arc.points[:, 0] * c - arc.points[:, 1] * s
    # The centre line is half a thickness inside the surface; the chisel edge is on it.
    return max(float(x[:-1].max()) + TIP_THICKNESS / 2, float(x[-1]))


def _tip_depth(arc: TipArc, angle: float) -> float:
    """How far (m) below its joint a left tip reaches when rotated by ``angle``."""
    c, s = math.cos(angle), math.sin(angle)
    z = arc.points[:, 0] * s + arc.points[:, 1] * c
    return max(float(-z[:-1].min()) + TIP_THICKNESS / 2, float(-z[-1]))


class _Scene:
    """One pybullet world holding the table, the gripper and the cube, and its queries.

    The env owns a main scene and, for the energy-margin estimates, a shadow scene in
    a second client that is rebuilt and set to the main scene's state for every
    estimate, so estimating never touches the main world (whose contact caches a
    ``saveState``/``restoreState`` round trip does not restore exactly).
    """

    def __init__(self, client: BulletClient) -> None:
        self.client = client
        # The raw client id: BulletClient's per-call wrapping costs more than the
        # call itself in the substep loops, which use pybullet's functions directly.
        self.cid: int = client._client

    def build(self, design: np.ndarray, side: float, visual: bool) -> None:
        """(Re)build the whole world for a design and a cube side (m)."""
        c = self.client
        c.resetSimulation()
        c.setGravity(0.0, 0.0, -GRAVITY)
        c.setTimeStep(TIME_STEP)
        c.setPhysicsEngineParameter(numSolverIterations=SOLVER_ITERATIONS)

        plane = c.createCollisionShape(pb.GEOM_PLANE)
        self.table = c.createMultiBody(0.0, plane)
        c.changeDynamics(self.table, -1, lateralFriction=FRICTION_TABLE)

        arc = tip_arc(float(design[0]), float(design[1]))
        self.arc = arc
        n = len(arc.pitch)
        tip_shapes, tip_visuals = [], []
        for mirror in (1.0, -1.0):
            pos = (arc.centres * [mirror, 1.0, 1.0]).tolist()
            orn = [c.getQuaternionFromEuler([0.0, mirror * a, 0.0]) for a in arc.pitch]
            tip_shapes.append(
                c.createCollisionShapeArray(
                    [pb.GEOM_BOX] * n,
                    halfExtents=arc.half_extents.tolist(),
                    collisionFramePositions=pos,
                    collisionFrameOrientations=orn,
                )
            )
            if visual:
                tip_visuals.append(
                    c.createVisualShapeArray(
                        [pb.GEOM_BOX] * n,
                        halfExtents=arc.half_extents.tolist(),
                        visualFramePositions=pos,
                        visualFrameOrientations=orn,
                    )
                )
        chisels, chisel_visuals = [], []
        for mirror in (1.0, -1.0):
            verts = (arc.chisel * [mirror, 1.0, 1.0]).tolist()
            chisels.append(c.createCollisionShape(pb.GEOM_MESH, vertices=verts))
            if visual:
                chisel_visuals.append(
                    c.createVisualShape(
                        pb.GEOM_MESH,
                        vertices=verts,
                        indices=_PRISM_TRIANGLES,
                        rgbaColor=TIP_COLOUR,
                    )
                )
        palm_he = list(PALM_HALF_EXTENTS)
        finger_he = [FINGER_THICKNESS / 2, FINGER_WIDTH / 2, FINGER_LENGTH / 2]
        finger_at = [0.0, 0.0, -FINGER_LENGTH / 2]
        palm = c.createCollisionShape(pb.GEOM_BOX, halfExtents=palm_he)
        finger = c.createCollisionShape(
            pb.GEOM_BOX, halfExtents=finger_he, collisionFramePosition=finger_at
        )
        visuals = [-1] * 8
        if visual:
            grey = [0.55, 0.55, 0.6, 1.0]
            palm_v = c.createVisualShape(
                pb.GEOM_BOX, halfExtents=palm_he, rgbaColor=grey
            )
            finger_v = c.createVisualShape(
                pb.GEOM_BOX,
                halfExtents=finger_he,
                visualFramePosition=finger_at,
                rgbaColor=grey,
            )
            visuals = [-1, palm_v, finger_v, tip_visuals[0], chisel_visuals[0]]
            visuals += [finger_v, tip_visuals[1], chisel_visuals[1]]
        ident = [0.0, 0.0, 0.0, 1.0]
        tip_com = arc.centroid.tolist()
        end_at = [float(arc.end[0]), 0.0, float(arc.end[1])]
        flip = np.array([-1.0, 1.0, 1.0])
        # Links in pybullet's depth-first order, so link index == position here.
        links = [  # (mass, shape, visual, position, centre of mass, parent, type, axis)
            (LIFT, -1, [0, 0, 0], [0, 0, 0], 0, pb.JOINT_PRISMATIC, [0, 0, 1]),
            (YAW, palm, [0, 0, 0], [0, 0, 0], LIFT + 1, pb.JOINT_REVOLUTE, [0, 0, 1]),
            (
                FINGER_L,
                finger,
                [-FINGER_MOUNT_X, 0.0, -PALM_HALF_EXTENTS[2]],
                finger_at,
                YAW + 1,
                pb.JOINT_PRISMATIC,
                [1, 0, 0],
            ),
            (
                TIP_L,
                tip_shapes[0],
                [0.0, 0.0, -FINGER_LENGTH],
                tip_com,
                FINGER_L + 1,
                pb.JOINT_REVOLUTE,
                [0, -1, 0],
            ),
            (
                CHISEL_L,
                chisels[0],
                [0, 0, 0],
                end_at,
                TIP_L + 1,
                pb.JOINT_FIXED,
                [0, 0, 0],
            ),
            (
                FINGER_R,
                finger,
                [FINGER_MOUNT_X, 0.0, -PALM_HALF_EXTENTS[2]],
                finger_at,
                YAW + 1,
                pb.JOINT_PRISMATIC,
                [-1, 0, 0],
            ),
            (
                TIP_R,
                tip_shapes[1],
                [0.0, 0.0, -FINGER_LENGTH],
                (np.array(tip_com) * flip).tolist(),
                FINGER_R + 1,
                pb.JOINT_REVOLUTE,
                [0, 1, 0],
            ),
            (
                CHISEL_R,
                chisels[1],
                [0, 0, 0],
                (np.array(end_at) * flip).tolist(),
                TIP_R + 1,
                pb.JOINT_FIXED,
                [0, 0, 0],
            ),
        ]
        assert [link[0] for link in links] == list(range(len(links)))
        # Collision shapes sit in the link frame; the inertial frames only move each
        # link's centre of mass to its shape's centroid. Positive joint values: up,
        # counter-clockwise, closing, tips inward.
        self.gripper = c.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=-1,
            baseVisualShapeIndex=-1,
            basePosition=[0.0, 0.0, 0.0],
            baseOrientation=ident,
            linkMasses=[LINK_MASSES[link[0]] for link in links],
            linkCollisionShapeIndices=[link[1] for link in links],
            linkVisualShapeIndices=[visuals[link[0]] for link in links],
            linkPositions=[link[2] for link in links],
            linkOrientations=[ident] * len(links),
            linkInertialFramePositions=[link[3] for link in links],
            linkInertialFrameOrientations=[ident] * len(links),
            linkParentIndices=[link[4] for link in links],
            linkJointTypes=[link[5] for link in links],
            linkJointAxis=[link[6] for link in links],
            flags=pb.URDF_USE_SELF_COLLISION
            | pb.URDF_USE_SELF_COLLISION_EXCLUDE_ALL_PARENTS,
        )
        g = self.gripper
        # The carriage has no shape, so it needs an explicit inertia.
        c.changeDynamics(g, LIFT, localInertiaDiagonal=[0.01, 0.01, 0.01])
        ranges = (
            HAND_Z_RANGE,
            YAW_RANGE,
            FINGER_RANGE,
            TIP_RANGE,
            FINGER_RANGE,
            TIP_RANGE,
        )
        for j, (lo, hi) in zip(_JOINTS, ranges, strict=True):
            c.changeDynamics(
                g,
                j,
                jointLowerLimit=lo,
                jointUpperLimit=hi,
                collisionMargin=COLLISION_MARGIN,
                linearDamping=0.0,
                angularDamping=0.0,
            )
        # The closing target keeps the tips TIP_CLEARANCE apart, so the left and right
        # tips need no collision test between them: it halved the cost of a substep
        # with the cube held (0.085 -> 0.043 ms).
        for a in (TIP_L, CHISEL_L):
            for b in (TIP_R, CHISEL_R):
                c.setCollisionFilterPair(g, g, a, b, enableCollision=0)
        for j in (FINGER_L, FINGER_R):
            c.changeDynamics(g, j, lateralFriction=FRICTION_FINGER)
        for j in (TIP_L, TIP_R, CHISEL_L, CHISEL_R):
            c.changeDynamics(
                g, j, lateralFriction=FRICTION_TIP, collisionMargin=COLLISION_MARGIN
            )

        half = side / 2
        self.side = side
        self.cube_z0 = half
        self.cube_mass = CUBE_DENSITY * side**3
        box = c.createCollisionShape(pb.GEOM_BOX, halfExtents=[half] * 3)
        cube_v = -1
        if visual:
            cube_v = c.createVisualShape(
                pb.GEOM_BOX, halfExtents=[half] * 3, rgbaColor=[0.8, 0.1, 0.1, 1.0]
            )
            c.changeVisualShape(self.table, -1, rgbaColor=[0.9, 0.9, 0.85, 1.0])
            for j in (TIP_L, TIP_R):
                c.changeVisualShape(g, j, rgbaColor=TIP_COLOUR)
        self.cube = c.createMultiBody(self.cube_mass, box, cube_v, [0.0, 0.0, half])
        c.changeDynamics(
            self.cube,
            -1,
            lateralFriction=FRICTION_CUBE,
            collisionMargin=COLLISION_MARGIN,
            linearDamping=0.0,
            angularDamping=0.0,
        )

    # -- motors ----------------------------------------------------------------------
    def set_motors(self, target: np.ndarray, velocity: np.ndarray) -> None:
        """Position motors on all six joints; the mirrored pairs share a target."""
        t = [target[0], target[1], target[2], target[3], target[2], target[3]]
        v = [
            velocity[0],
            velocity[1],
            velocity[2],
            velocity[3],
            velocity[2],
            velocity[3],
        ]
        self.client.setJointMotorControlArray(
            self.gripper,
            _JOINTS,
            pb.POSITION_CONTROL,
            targetPositions=t,
            targetVelocities=v,
            forces=list(FORCE_LIMITS),
            positionGains=[POSITION_GAIN] * 6,
            velocityGains=[1.0] * 6,
        )

    def push_cube(self, force: list[float]) -> None:
        """A world-frame force (N) through the cube's centre, for the next substep."""
        cid = self.cid
        pos = pb.getBasePositionAndOrientation(self.cube, physicsClientId=cid)[0]
        pb.applyExternalForce(
            self.cube, -1, force, pos, pb.WORLD_FRAME, physicsClientId=cid
        )

    def substep(self) -> None:
        pb.stepSimulation(physicsClientId=self.cid)

    # -- state ---------------------------------------------------------------------
    def get_state(self) -> tuple[Any, ...]:
        """Everything dynamic: cube pose and velocity, joint positions, velocities."""
        c = self.client
        pos, orn = c.getBasePositionAndOrientation(self.cube)
        lin, ang = c.getBaseVelocity(self.cube)
        joints = tuple(s[:2] for s in c.getJointStates(self.gripper, _JOINTS))
        return pos, orn, lin, ang, joints

    def set_state(self, state: tuple[Any, ...]) -> None:
        pos, orn, lin, ang, joints = state
        c = self.client
        c.resetBasePositionAndOrientation(self.cube, pos, orn)
        c.resetBaseVelocity(self.cube, lin, ang)
        for j, (q, dq) in zip(_JOINTS, joints, strict=True):
            c.resetJointState(self.gripper, j, q, dq)

    def joints(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions and velocities, indexed by link (``LIFT``..``CHISEL_R``)."""
        states = self.client.getJointStates(self.gripper, _ALL_LINKS)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def cube_pose(self) -> tuple[np.ndarray, tuple[float, ...]]:
        pos, orn = self.client.getBasePositionAndOrientation(self.cube)
        return np.array(pos), orn

    def hand_pose(self) -> tuple[np.ndarray, float]:
        """World position of the tip axes' midpoint, and the hand yaw."""
        q, _ = self.joints()
        return np.array([0.0, 0.0, q[LIFT] - HAND_TO_TIP_JOINT]), float(q[YAW])

    def cube_in_hand(self) -> tuple[np.ndarray, np.ndarray]:
        """Cube position (m) and orientation (xyzw) in the hand frame (tip axes)."""
        c = self.client
        pos, orn = c.getBasePositionAndOrientation(self.cube)
        origin, yaw = self.hand_pose()
        inv_pos, inv_orn = c.invertTransform(
            origin.tolist(), c.getQuaternionFromEuler([0.0, 0.0, yaw])
        )
        rel_pos, rel_orn = c.multiplyTransforms(inv_pos, inv_orn, pos, orn)
        return np.array(rel_pos), np.array(rel_orn)

    def lift(self) -> float:
        """Height of the cube's centre above its resting height on the table (m)."""
        return float(
            self.client.getBasePositionAndOrientation(self.cube)[0][2] - self.cube_z0
        )

    def touching(self, other: int) -> bool:
        points = self.client.getContactPoints(bodyA=self.cube, bodyB=other)
        return any(p[8] < TOUCH_DISTANCE for p in points)

    def held(self) -> bool:
        """The cube touches the gripper and not the table."""
        return self.touching(self.gripper) and not self.touching(self.table)

    def tip_ends(self) -> np.ndarray:
        """``2 x 3`` world positions of the left and right tip ends."""
        c = self.client
        ends = []
        for link, mirror in ((TIP_L, 1.0), (TIP_R, -1.0)):
            st = c.getLinkState(self.gripper, link, computeForwardKinematics=True)
            local = [mirror * self.arc.end[0], 0.0, self.arc.end[1]]
            ends.append(c.multiplyTransforms(st[4], st[5], local, [0, 0, 0, 1])[0])
        return np.array(ends)


class _EscapeSim:
    """The :class:`~codesign.robustness.energy_margin.EscapeSimulator` of a Scoop.

    It runs in the shadow scene. One estimator step is one control step (36
    substeps) of the gripper holding its joint targets, with a constant acceleration
    ε = (ε_x, ε_z) (m/s²) on the cube, i.e. the force m·(ε_x·x̂_hand + ε_z·ẑ): in the
    gripper's closing plane, where the tip shape cages. (Along the tips' width a scoop
    never cages; a push there meets friction alone, the same for every design.) The
    cube has escaped when its lift fell below half the lift at the sampled state, it
    moved more than ``escape_distance`` (m) relative to the hand, or it touches the
    table.
    """

    disturbance_dim = 2

    def __init__(self, scene: _Scene, escape_distance: float) -> None:
        self.scene = scene
        self.escape_distance = escape_distance
        self.lift0 = scene.lift()
        self.rel0 = scene.cube_in_hand()[0]
        _, yaw = scene.hand_pose()
        self.x_axis = np.array([math.cos(yaw), math.sin(yaw), 0.0])

    def save_state(self) -> int:
        return self.scene.client.saveState()

    def restore_state(self, state: int) -> None:
        self.scene.client.restoreState(stateId=state)

    def release_state(self, state: int) -> None:
        self.scene.client.removeState(state)

    def disturb_and_step(self, epsilon: np.ndarray) -> None:
        s = self.scene
        eps_x, eps_z = (float(e) for e in epsilon)
        force = (s.cube_mass * (eps_x * self.x_axis + [0.0, 0.0, eps_z])).tolist()
        for _ in range(SUBSTEPS):
            s.push_cube(force)
            s.substep()

    def escaped(self) -> bool:
        s = self.scene
        if s.lift() < 0.5 * self.lift0 or s.touching(s.table):
            return True
        moved = s.cube_in_hand()[0] - self.rel0
        return float(np.linalg.norm(moved)) > self.escape_distance


class Scoop(CodesignEnv):
    """Scoop a cube off a table with a curved-tip parallel gripper and hold it up.

    ## Description

    A parallel scoop gripper (paper §V-A.4, Fig. 4-d) hangs above a table on which
    lies a cube. The gripper is one pybullet multibody on a fixed mount: a vertical
    prismatic carriage (hand height), a yaw joint carrying the palm, two mirrored
    prismatic fingers closing along the hand's x axis, and at the end of each finger a
    revolute fingertip that swings inward. Each fingertip is a circular arc of
    curvature κ built from 6 thin boxes (a compound collision shape made in memory),
    ended by a 5 mm chisel edge (an in-memory convex hull, like a fingernail) that
    slides under the cube when pushed along the table; arc plus chisel are l6 long.
    The agent lowers the hand, closes the fingers so that the chisels slide under the
    cube, swings the tips in and lifts the cube 6 cm for 1 s. One command drives both
    fingers and one both tips (mirrored).

    ## Design Parameters

    | name  | unit | bounds       | meaning                                            |
    |-------|------|--------------|----------------------------------------------------|
    | l6    | m    | [0.03, 0.06] | fingertip length (arc + 5 mm chisel)               |
    | kappa | 1/m  | [0, 30]      | fingertip curvature; 0 is straight, 30 at l6 =    |
    |       |      |              | 0.06 turns the tip by 1.65 rad (a deep cup)       |

    ## Tasks

    H = the cube's side length l7 ∈ [0.01, 0.02] m (continuous; the paper's l7). The
    cube is ABS plastic (1050 kg/m³): 1.05 g to 8.4 g.

    ## Action Space

    ``Box(-1, 1, (4,))``, scaled to: hand vertical velocity v6 (±0.1 m/s), hand yaw
    rate ω3 (±1 rad/s), finger closing velocity v7 (±0.1 m/s per finger, positive
    closes), tip joint velocity ω4 (±2 rad/s, positive swings the tips inward). Each
    command is integrated into a joint position target, clipped to the joint range
    and to a band around the joint's position (10 mm, 0.3 rad, 3 mm, 0.05 rad), so a
    blocked finger squeezes with its force limit instead of winding up and springing
    back. Position motors (gain 0.03 per 1/720 s substep: a 46 ms lag, no jerks) with
    force limits 30 N (lift), 2 N·m (yaw), 1 N (each finger), 0.1 N·m (each tip). The
    closing target also stops where the two tips would come within 1.5 mm.

    ## Observation Space

    32 state values (float32, O(1)), then the design in [0, 1]² and the task in [0, 1]:

    | index | value                                                     | scale      |
    |-------|-----------------------------------------------------------|------------|
    | 0-2   | cube position in the hand frame, from the tip axes' mid   | / 0.05 m   |
    | 3-6   | cube orientation in the hand frame, quaternion, w >= 0    | 1          |
    | 7-8   | sin, cos of 4·(cube yaw - hand yaw) (the cube's symmetry) | 1          |
    | 9-11  | cube linear velocity in the hand frame                    | / 0.2 m/s  |
    | 12-14 | cube angular velocity in the hand frame                   | / 10 rad/s |
    | 15    | tip-axis height above the table                           | / 0.1 m    |
    | 16    | hand yaw                                                  | / π        |
    | 17    | finger closing (mean of both), joint range -> [-1, 1]     |            |
    | 18    | tip angle (mean of both), joint range -> [-1, 1]          |            |
    | 19-22 | joint velocities: lift, yaw, finger (mean), tip (mean)    | / maxima   |
    | 23-28 | left and right tip ends relative to the cube, hand frame  | / 0.05 m   |
    | 29    | lift of the cube above its start height                   | / 0.06 m   |
    | 30    | hold progress (consecutive steps above the target / 20)   |            |
    | 31    | held: the cube touches the gripper and not the table      | 0 or 1     |

    ## Rewards

    reward = w_int·R_int + w_suc·R_suc + w_rob·R_rob, with

    * R_int = Φ(s') - Φ(s), potential-based shaping (it sums to Φ(end) - Φ(start)
      over an episode, so it cannot be farmed): Φ = -d_tip/0.05 (mean distance of the
      two tip ends to the cube's bottom edges, each clipped at 0.1 m) +
      2·min(lift/0.06, 1.2) + 0.5·[held].
    * R_suc = 1 on the success step.
    * R_rob = Ψ(s') - Ψ(s) with Ψ = q_em·(hold progress): the robustness of the hold,
      earned as the hold progresses. It telescopes too, so holding without finishing,
      or dropping and re-lifting, earns nothing extra: its episode sum is the last
      q_em at success (at most 1), less if the episode ends otherwise.

    ## Robustness

    ``info["robustness"]`` is the energy-margin score q_em
    (:func:`codesign.robustness.energy_margin_score`) of the current hold, estimated
    on the first held control step and then every ``robustness_every`` held steps (and
    kept in between; 0 whenever the cube is not held). Each of the K =
    ``robustness_samples`` samples pushes the cube with a constant acceleration
    ε ~ N(0, σ_em² I₂) in the gripper's closing plane (hand x and world z; σ_em =
    ``robustness_sigma``, m/s²) while the gripper holds its targets, for at most T_max
    = ``robustness_horizon`` control steps; the cube has escaped when its lift falls
    below half the sampled lift, it moves more than 2 cm relative to the hand, or it
    touches the table. Along the tips' width (hand y) every scoop is open and only
    friction holds, the same for every design, so that axis is left out. The
    estimate runs in a shadow pybullet world, rebuilt and set to the main world's
    state each time, so the rollout itself is never touched (a ``saveState`` /
    ``restoreState`` round trip in the main world changed the later trajectory through
    its contact caches). The disturbances come from a generator seeded from
    ``np_random`` at reset, so the main random stream is untouched. Measured cost
    (this machine): see ``benchmarks/env_steps_scoop.py``. With a trained policy the
    estimates are most of a rollout's cost: 32 rollouts of the Fig. 5 ``rob0-pert1``
    seed-0 policy (1124 steps, every one a success) took 5.7-5.8 ms of CPU per step
    with them and 2.1 ms without. ``estimate_robustness=False``
    (:attr:`robustness_off_kwargs`) switches them off for runs that never read q_rob
    (a w_rob = 0 training, a success-only evaluation): the trajectories are the same
    (the estimates never touch the main world or ``np_random``), and
    ``info["robustness"]`` and ``reward_rob`` read 0.

    ## Disturbance

    σ_ε (``disturbance_sigma``, default 0.1, the paper's) is a force in units of the
    cube's weight m·g: every 1/240 s (3 substeps) the cube receives a new force
    F ~ N(0, (σ_ε·m·g)² I₃) (world frame, through its centre), drawn from
    ``np_random``. This is the reference's ratio (0.1 N on 0.1 kg under 9.81 m/s²)
    and time scale. At σ_ε = 0.1 the per-axis std is 1.0 mN (1 cm cube) to 8.2 mN
    (2 cm cube); at the Fig. 6 sweep's 2.4 it is 25 to 198 mN.

    ## Physics

    Real scale, real gravity (9.81 m/s²). Time step 1/720 s, 36 substeps per 20 Hz
    control step, 20 solver iterations, convex margin 0.5 mm on gripper and cube,
    tips 3 mm thick and 4 cm wide. At 1/240 s a 1-2 cm cube dropped on the table
    under the default disturbance settled up to 5 mm into it (median 3.6 mm over 30
    drops); at 1/720 s the worst was 0.9 mm (median 0.3 mm); more solver iterations
    did not help, a smaller step did. The left and right tips are not tested for
    collision with each other (the closing target keeps them 1.5 mm apart); that
    halves the cost of a substep with the cube held. Friction coefficients (Bullet
    multiplies the two bodies'): cube 0.6, table 0.5, tips 1.0 (rubber-coated),
    fingers 0.8, so cube-table 0.30, cube-tip 0.60, cube-finger 0.48. Link masses:
    carriage 1 kg, palm 0.2 kg, fingers 20 g, tips 5 g. The reference scaled the
    geometry ×10 and kept g = 9.81, i.e. its world behaved like g/10; here a cube
    falls at the real rate relative to its size.

    ## Starting State

    The world is rebuilt (``resetSimulation``) at every reset. The cube lies on the
    table within ±5 mm of the hand axis with yaw in ±π/8; the hand is at yaw 0, the
    fingers open (half-gap 8 cm), the tips at π/6 inward, their lowest point 2-4 cm
    above the cube's top.

    ## Episode End

    * Success (terminated): the cube is held with a lift >= 0.06 m for 20 consecutive
      control steps (1.0 s).
    * Failure (terminated): the cube leaves the table top ([-0.15, 0.15]² m) or
      falls through it.
    * Truncation: the registration's time limit (200 control steps, 10 s).

    ## Pickling

    pybullet cannot be pickled: a pickled Scoop keeps the episode's start (the
    ``np_random`` state before the reset's draws, design, task) and its actions, and
    unpickling rebuilds the world and replays them (bit-identical, since the world is
    rebuilt at every reset and estimates never touch it); the counters, the last
    q_em and its random stream are restored as pickled. It costs about one control
    step per step of the episode so far.

    ## Arguments

    | argument            | default | meaning                                        |
    |---------------------|---------|------------------------------------------------|
    | w_int, w_suc, w_rob | 1, 5, 1 | reward weights                                 |
    | disturbance_sigma   | 0.1     | σ_ε in units of the cube's weight (see above)  |
    | robustness_samples  | 4       | K, Monte Carlo samples per estimate            |
    | robustness_sigma    | 9.81    | σ_em in m/s² (1 g) per closing-plane axis      |
    | robustness_horizon  | 8       | T_max in control steps (0.4 s)                 |
    | robustness_every    | 10      | held control steps between estimates (2 Hz)    |
    | estimate_robustness | True    | False: no estimates, q_rob and reward_rob 0    |
    | render_mode         | None    | ``"rgb_array"``: a 320 x 240 TinyRenderer view |

    ## Version History

    * v0: first version.
    """

    design_space: ClassVar[DesignSpace] = DesignSpace(
        [
            Parameter("l6", 0.03, 0.06, unit="m", description="fingertip arc length"),
            Parameter(
                "kappa", 0.0, 30.0, unit="1/m", description="fingertip curvature"
            ),
        ]
    )
    task_space: ClassVar[TaskSpace] = TaskSpace.interval(
        "l7", 0.01, 0.02, unit="m", description="cube side length"
    )
    state_dim: ClassVar[int] = 32
    action_dim: ClassVar[int] = 4
    default_disturbance_sigma: ClassVar[float] = 0.1
    robustness_off_kwargs: ClassVar[Mapping[str, Any]] = MappingProxyType(
        {"estimate_robustness": False}
    )
    metadata: dict[str, Any] = {  # noqa: RUF012  (gymnasium reads it per class)
        "render_modes": ["rgb_array"],
        "render_fps": 20,
    }

    def __init__(
        self,
        *,
        w_int: float = 1.0,
        w_suc: float = 5.0,
        w_rob: float = 1.0,
        disturbance_sigma: float | None = None,
        robustness_samples: int = 4,
        robustness_sigma: float = GRAVITY,
        robustness_horizon: int = 8,
        robustness_every: int = 10,
        estimate_robustness: bool = True,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(
            w_int=w_int,
            w_suc=w_suc,
            w_rob=w_rob,
            disturbance_sigma=disturbance_sigma,
            render_mode=render_mode,
        )
        if int(robustness_samples) != robustness_samples or robustness_samples < 1:
            raise ValueError(
                "robustness_samples must be an integer >= 1, got "
                f"{robustness_samples!r}"
            )
        if not (math.isfinite(robustness_sigma) and robustness_sigma >= 0):
            raise ValueError(
                "robustness_sigma must be a finite number >= 0, got "
                f"{robustness_sigma!r}"
            )
        for name, value in (
            ("robustness_horizon", robustness_horizon),
            ("robustness_every", robustness_every),
        ):
            if int(value) != value or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        self.robustness_samples = int(robustness_samples)
        self.robustness_sigma = float(robustness_sigma)
        self.robustness_horizon = int(robustness_horizon)
        self.robustness_every = int(robustness_every)
        if not isinstance(estimate_robustness, bool | np.bool_):
            raise ValueError(
                "estimate_robustness must be True or False, got "
                f"{estimate_robustness!r}"
            )
        self.estimate_robustness = bool(estimate_robustness)
        self._client: BulletClient | None = None
        self._episode: dict[str, Any] | None = None
        self._connect()

    # -- pybullet lifecycle ------------------------------------------------------------
    def _connect(self) -> None:
        with quiet_stdout():
            self._client = BulletClient(connection_mode=pb.DIRECT)
        self._scene: _Scene = _Scene(self._client)
        self._shadow: _Scene | None = None

    def close(self) -> None:
        for scene in (self._scene, self._shadow):
            if scene is not None and scene.client is not None:
                with contextlib.suppress(pb.error):
                    scene.client.disconnect()
        # A closed env has no scene; using it afterwards is an error.
        self._client = None
        self._scene = None  # type: ignore[assignment]
        self._shadow = None
        super().close()

    def __getstate__(self) -> dict[str, Any]:
        """Pickle without the physics clients: the episode is rebuilt by replay.

        pybullet's state cannot be pickled, so the copy keeps how the episode began
        (the ``np_random`` state before the scene's random draws, design and task)
        and every action since; :meth:`__setstate__` rebuilds the scene and replays
        them. The world is rebuilt from scratch at every reset and the robustness
        estimates never touch it, so the replay repeats exactly the same pybullet
        calls and the copy is bit-identical to the original. Unpickling costs about
        one control step per step of the episode so far.
        """
        state = self.__dict__.copy()
        for key in ("_client", "_scene", "_shadow"):
            state[key] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._connect()
        episode = self._episode
        if episode is None:
            return
        final_rng = self.np_random.bit_generator.state
        self.np_random.bit_generator.state = episode["rng_state"]
        self._reset_sim(self.design, self.task)
        for action in episode["actions"]:
            self._step_sim(action, estimate=False)
        if self.np_random.bit_generator.state != final_rng:
            raise RuntimeError("Scoop: replaying the episode did not reproduce it")
        # The physics is back; the Python-side state (counters, the last q_em, its
        # random stream, the observation buffer) is taken as pickled.
        for key, value in state.items():
            if key not in ("_client", "_scene", "_shadow"):
                self.__dict__[key] = value

    # -- CodesignEnv hooks ------------------------------------------------------------
    def _reset_sim(self, design: np.ndarray, task: int | float) -> np.ndarray:
        rng = self.np_random
        self._episode = {"rng_state": rng.bit_generator.state, "actions": []}
        side = float(task)
        scene = self._scene
        assert scene is not None, "the environment is closed"
        scene.build(design, side, visual=self.render_mode is not None)
        self._shadow_key: tuple[float, ...] | None = None
        cube_xy = rng.uniform(-START_CUBE_XY, START_CUBE_XY, size=2)
        cube_yaw = rng.uniform(-START_CUBE_YAW, START_CUBE_YAW)
        clearance = rng.uniform(*START_CLEARANCE)
        # A child stream for the energy-margin disturbances, seeded once here, so the
        # estimates never consume np_random.
        self._em_rng = np.random.default_rng(int(rng.integers(2**63)))
        c = scene.client
        c.resetBasePositionAndOrientation(
            scene.cube,
            [float(cube_xy[0]), float(cube_xy[1]), scene.cube_z0],
            c.getQuaternionFromEuler([0.0, 0.0, float(cube_yaw)]),
        )
        hand_z = (
            side
            + clearance
            + _tip_depth(scene.arc, START_TIP_ANGLE)
            + HAND_TO_TIP_JOINT
        )
        finger = FINGER_MOUNT_X - START_HALF_GAP
        q0 = [hand_z, 0.0, finger, START_TIP_ANGLE, finger, START_TIP_ANGLE]
        for j, v in zip(_JOINTS, q0, strict=True):
            c.resetJointState(scene.gripper, j, v, 0.0)
        self._target = np.array([hand_z, 0.0, finger, START_TIP_ANGLE])
        self._command = np.zeros(4)
        scene.set_motors(self._target, self._command)
        self._hold = 0
        self._held_now = False
        self._since_estimate = 0
        self._q_em = 0.0
        self._phi = self._potential()
        self._psi = 0.0
        return self._state()

    def _update_targets(self, action: np.ndarray) -> None:
        """Integrate the commanded velocities into the joint position targets."""
        scene = self._scene
        command = action * np.array([V6_MAX, OMEGA3_MAX, V7_MAX, OMEGA4_MAX])
        q, _ = scene.joints()
        actual = np.array(
            [
                q[LIFT],
                q[YAW],
                0.5 * (q[FINGER_L] + q[FINGER_R]),
                0.5 * (q[TIP_L] + q[TIP_R]),
            ]
        )
        band = np.array(TARGET_BAND)
        target = self._target + command * CONTROL_DT
        target = np.clip(target, actual - band, actual + band)
        target = np.clip(target, _TARGET_LOW, _TARGET_HIGH)
        # Keep the tips apart: the tip angle may not grow past what the current gap
        # allows, and the closing target stops where the tips would touch.
        gap = FINGER_MOUNT_X - actual[2]
        if _tip_reach(scene.arc, target[3]) + TIP_CLEARANCE / 2 > gap:
            target[3] = min(target[3], max(self._target[3], actual[3]))
        max_close = (
            FINGER_MOUNT_X - _tip_reach(scene.arc, target[3]) - TIP_CLEARANCE / 2
        )
        target[2] = min(target[2], max(max_close, FINGER_RANGE[0]))
        self._target = target
        self._command = command

    def _advance(self, action: np.ndarray) -> None:
        """Act and simulate one control step: targets, motors, disturbance, substeps."""
        scene = self._scene
        self._update_targets(action)
        scene.set_motors(self._target, self._command)
        forces = None
        if self.disturbance_sigma > 0:
            scale = self.disturbance_sigma * scene.cube_mass * GRAVITY
            n_draws = SUBSTEPS // DISTURBANCE_SUBSTEPS
            forces = scale * self.np_random.standard_normal((n_draws, 3))
        for i in range(SUBSTEPS):
            if forces is not None:
                scene.push_cube(forces[i // DISTURBANCE_SUBSTEPS].tolist())
            scene.substep()

    def _step_sim(
        self, action: Sequence[float] | np.ndarray, estimate: bool = True
    ) -> SimStep:
        scene = self._scene
        assert scene is not None and self._episode is not None, "reset() first"
        action = np.array(action, dtype=np.float64)
        self._episode["actions"].append(action)
        self._advance(action)

        pos, _ = scene.cube_pose()
        lift = scene.lift()
        self._held_now = scene.held()
        lifted = lift >= LIFT_TARGET and self._held_now
        self._hold = self._hold + 1 if lifted else 0
        success = self._hold >= HOLD_STEPS
        off_table = max(abs(pos[0]), abs(pos[1])) > TABLE_HALF_SIZE
        failure = off_table or pos[2] < -scene.side

        # Robustness: sampled while held, kept between samples, 0 when not held.
        if not self._held_now:
            self._q_em, self._since_estimate = 0.0, 0
        elif estimate and self.estimate_robustness:
            if self._since_estimate == 0:
                self._q_em = self.energy_margin().score
            self._since_estimate = (self._since_estimate + 1) % self.robustness_every

        phi = self._potential()
        reward_int, self._phi = phi - self._phi, phi
        psi = self._q_em * min(self._hold / HOLD_STEPS, 1.0)
        reward_rob, self._psi = psi - self._psi, psi
        return SimStep(
            state=self._state(),
            reward_int=float(reward_int),
            reward_suc=1.0 if success else 0.0,
            reward_rob=float(reward_rob),
            robustness=float(self._q_em),
            success=bool(success),
            failure=bool(failure),
            info={"lift": float(lift), "held": bool(self._held_now)},
        )

    # -- robustness -----------------------------------------------------------------
    def energy_margin(
        self,
        n_samples: int | None = None,
        sigma: float | None = None,
        t_max: int | None = None,
        rng: np.random.Generator | None = None,
    ) -> EnergyMargin:
        """Estimate q_em from the current state, in the shadow scene.

        The shadow scene (a second pybullet client) is rebuilt for the episode's
        design and set to the main scene's state; the main scene is not touched.

        Args:
            n_samples: K (default ``robustness_samples``).
            sigma: σ_em in m/s² (default ``robustness_sigma``).
            t_max: T_max in control steps (default ``robustness_horizon``).
            rng: Disturbance generator (default the env's energy-margin stream, which
                is seeded at reset and never touches ``np_random``).

        Returns:
            The :class:`~codesign.robustness.energy_margin.EnergyMargin` estimate.
        """
        shadow = self._prepare_shadow()
        return energy_margin_score(
            _EscapeSim(shadow, escape_distance=ESCAPE_DISTANCE),
            self._em_rng if rng is None else rng,
            n_samples=self.robustness_samples if n_samples is None else n_samples,
            sigma=self.robustness_sigma if sigma is None else sigma,
            t_max=self.robustness_horizon if t_max is None else t_max,
        )

    def _prepare_shadow(self) -> _Scene:
        """The shadow scene, rebuilt from scratch and set to the main scene's state.

        Rebuilding every time (about 3 ms) makes each estimate independent of earlier
        ones: nothing lingers in the shadow world's contact caches.
        """
        if self._shadow is None:
            with quiet_stdout():
                self._shadow = _Scene(BulletClient(connection_mode=pb.DIRECT))
        main, shadow = self._scene, self._shadow
        shadow.build(self.design, main.side, visual=False)
        shadow.set_state(main.get_state())
        shadow.set_motors(self._target, np.zeros(4))  # hold still while disturbed
        return shadow

    # -- observation and shaping ----------------------------------------------------
    def _potential(self) -> float:
        """Φ of the shaping reward (see Rewards): approach, lift, held."""
        scene = self._scene
        ends = scene.tip_ends()
        _, yaw = scene.hand_pose()
        cube, _ = scene.cube_pose()
        half = scene.side / 2
        x_axis = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        bottom = cube - [0.0, 0.0, half]
        goals = (bottom - half * x_axis, bottom + half * x_axis)
        dist = [
            min(float(np.linalg.norm(e - g)), 0.1)
            for e, g in zip(ends, goals, strict=True)
        ]
        lift = min(max(scene.lift(), 0.0) / LIFT_TARGET, 1.2)
        return (
            -float(np.mean(dist)) / POS_SCALE + 2.0 * lift + 0.5 * float(self._held_now)
        )

    def _state(self) -> np.ndarray:
        scene = self._scene
        c = scene.client
        q, dq = scene.joints()
        origin, yaw = scene.hand_pose()
        rel_pos, rel_orn = scene.cube_in_hand()
        if rel_orn[3] < 0:
            rel_orn = -rel_orn
        cube, cube_orn = scene.cube_pose()
        lin, ang = c.getBaseVelocity(scene.cube)
        cy, sy = math.cos(yaw), math.sin(yaw)
        rot_t = np.array(
            [[cy, sy, 0.0], [-sy, cy, 0.0], [0.0, 0.0, 1.0]]
        )  # world->hand
        dyaw = 4.0 * (c.getEulerFromQuaternion(cube_orn)[2] - yaw)
        ends = (rot_t @ (scene.tip_ends() - cube).T).T
        finger = 0.5 * (q[FINGER_L] + q[FINGER_R])
        tip = 0.5 * (q[TIP_L] + q[TIP_R])
        state = np.concatenate(
            [
                rel_pos / POS_SCALE,
                rel_orn,
                [math.sin(dyaw), math.cos(dyaw)],
                rot_t @ np.array(lin) / VEL_SCALE,
                rot_t @ np.array(ang) / ANG_VEL_SCALE,
                [
                    origin[2] / HEIGHT_SCALE,
                    yaw / math.pi,
                    _to_sym(finger, FINGER_RANGE),
                    _to_sym(tip, TIP_RANGE),
                ],
                [
                    dq[LIFT] / V6_MAX,
                    dq[YAW] / OMEGA3_MAX,
                    0.5 * (dq[FINGER_L] + dq[FINGER_R]) / V7_MAX,
                    0.5 * (dq[TIP_L] + dq[TIP_R]) / OMEGA4_MAX,
                ],
                ends.reshape(-1) / POS_SCALE,
                [
                    scene.lift() / LIFT_TARGET,
                    self._hold / HOLD_STEPS,
                    float(self._held_now),
                ],
            ]
        )
        return state.astype(np.float32)

    # -- rendering -------------------------------------------------------------------
    def _render_frame(self) -> np.ndarray:
        """A 320 x 240 side view (TinyRenderer, works without a display)."""
        c = self._scene.client
        origin, _ = self._scene.hand_pose()
        target = [0.0, 0.0, 0.5 * max(float(origin[2]), 0.02)]
        view = c.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=target,
            distance=0.32,
            yaw=0.0,
            pitch=-15.0,
            roll=0.0,
            upAxisIndex=2,
        )
        proj = c.computeProjectionMatrixFOV(
            fov=45.0, aspect=4 / 3, nearVal=0.01, farVal=2.0
        )
        width, height = 320, 240
        img = c.getCameraImage(
            width,
            height,
            viewMatrix=view,
            projectionMatrix=proj,
            renderer=pb.ER_TINY_RENDERER,
        )
        rgba = np.asarray(img[2], dtype=np.uint8).reshape(height, width, 4)
        return np.ascontiguousarray(rgba[:, :, :3])

    def scripted_controller(self) -> ScriptedController:
        return ScoopScriptedController()


def _to_sym(x: float, bounds: tuple[float, float]) -> float:
    """Map ``bounds`` linearly onto [-1, 1]."""
    return 2.0 * (x - bounds[0]) / (bounds[1] - bounds[0]) - 1.0


class ScoopScriptedController:
    """Align, descend, close (the tips slide under the cube), swing in, lift, hold.

    It reads the unwrapped env's privileged state (cube pose, joints, design) and
    returns actions in [-1, 1] by proportional control of each joint. The tip angles
    follow the design: while closing, the tip's free end meets the table at about
    ``SCOOP_END_ANGLE`` from vertical (a shallow wedge); while lifting, the tip ends
    point at ``HOLD_END_ANGLE`` (about horizontal), so a curved tip forms a cup.
    """

    SCOOP_END_ANGLE = 1.35  # rad from vertical, heading of the tip end while closing
    HOLD_END_ANGLE = 1.4  # rad from vertical, heading of the tip end while lifting
    TABLE_GAP = 0.0  # m, the tips' lowest point above the table while closing
    GAIN = 0.5  # fraction of a joint error corrected per control step
    CLOSE_SPEED = 0.5  # closing command while the tips slide under the cube

    def reset(self, env: CodesignEnv) -> None:
        assert isinstance(env, Scoop)
        turn = float(env.design[1]) * (float(env.design[0]) - CHISEL_LENGTH)
        self.scoop_angle = float(np.clip(self.SCOOP_END_ANGLE - turn, 0.0, 1.5))
        self.hold_angle = float(np.clip(self.HOLD_END_ANGLE - turn, 0.0, 1.5))
        self.phase = "align"
        self.lift_start = 0.0
        self.steps_in_phase = 0

    def _toward(self, err: float, vmax: float) -> float:
        return float(np.clip(self.GAIN * err / (vmax * CONTROL_DT), -1.0, 1.0))

    def act(self, env: CodesignEnv) -> np.ndarray:
        assert isinstance(env, Scoop) and env._scene is not None
        scene = env._scene
        q, _ = scene.joints()
        finger = 0.5 * (q[FINGER_L] + q[FINGER_R])
        tip = 0.5 * (q[TIP_L] + q[TIP_R])
        cube, cube_orn = scene.cube_pose()
        cube_yaw = scene.client.getEulerFromQuaternion(cube_orn)[2]
        dyaw = (cube_yaw - q[YAW] + math.pi / 4) % (math.pi / 2) - math.pi / 4
        arc, side = scene.arc, scene.side
        tip_joint_z = q[LIFT] - HAND_TO_TIP_JOINT
        table_goal = self.TABLE_GAP + _tip_depth(arc, tip)
        a = np.zeros(4)
        self.steps_in_phase += 1
        phase = self.phase
        if phase == "align":
            a[1] = self._toward(dyaw, OMEGA3_MAX)
            a[3] = self._toward(self.scoop_angle - tip, OMEGA4_MAX)
            open_finger = FINGER_MOUNT_X - (side / 2 + _tip_reach(arc, tip) + 0.006)
            a[2] = self._toward(open_finger - finger, V7_MAX)
            if abs(dyaw) < 0.03 and abs(tip - self.scoop_angle) < 0.05:
                phase = "descend"
        elif phase == "descend":
            a[1] = self._toward(dyaw, OMEGA3_MAX)
            a[3] = self._toward(self.scoop_angle - tip, OMEGA4_MAX)
            a[0] = self._toward(table_goal - tip_joint_z, V6_MAX)
            if abs(table_goal - tip_joint_z) < 0.002:
                phase = "close"
        elif phase == "close":
            a[0] = self._toward(table_goal - tip_joint_z, V6_MAX)
            a[2] = self.CLOSE_SPEED
            a[3] = self._toward(self.scoop_angle - tip, OMEGA4_MAX)
            ends = scene.tip_ends()
            under = np.linalg.norm((ends - cube)[:, :2], axis=1).max() < 0.3 * side
            if under or self.steps_in_phase > 30:
                phase = "scoop"
        elif phase == "scoop":
            a[0] = self._toward(table_goal - tip_joint_z, V6_MAX)
            a[2] = self.CLOSE_SPEED
            a[3] = self._toward(self.hold_angle - tip, OMEGA4_MAX)
            if tip > self.hold_angle - 0.05 or self.steps_in_phase > 20:
                phase = "lift"
                self.lift_start = q[LIFT]
        else:  # lift, then hold
            a[3] = self._toward(self.hold_angle - tip, OMEGA4_MAX)
            a[0] = self._toward(self.lift_start + LIFT_TARGET + 0.02 - q[LIFT], V6_MAX)
        if phase != self.phase:
            self.phase, self.steps_in_phase = phase, 0
        return np.clip(a, -1.0, 1.0).astype(np.float32)
