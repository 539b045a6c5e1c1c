"""pymunk helpers shared by the planar environments."""

from __future__ import annotations

import pymunk
from pymunk._chipmunk_cffi import lib as _cp

__all__ = [
    "dispose_space",
    "get_angle",
    "get_angular_velocity",
    "get_position",
    "get_velocity",
    "set_angular_velocity",
    "set_force",
    "set_velocity",
    "space_step",
]

# Chipmunk entry points for the envs' hot loops. ``Space.step`` and the ``Body``
# properties wrap these in Python bookkeeping (locking, deferred additions, post-step
# callbacks, vector conversions) that a scene which adds or removes nothing during a
# step does not need, and which costs more than a small scene's physics. They take
# pymunk 7's internal handles (``Space._space``, ``Body._body``); the env tests catch
# a break. Bodies set this way are the same bodies pymunk's API reads.
space_step = _cp.cpSpaceStep
set_force = _cp.cpBodySetForce
set_velocity = _cp.cpBodySetVelocity
set_angular_velocity = _cp.cpBodySetAngularVelocity
get_position = _cp.cpBodyGetPosition
get_velocity = _cp.cpBodyGetVelocity
get_angle = _cp.cpBodyGetAngle
get_angular_velocity = _cp.cpBodyGetAngularVelocity


def dispose_space(space: pymunk.Space | None) -> None:
    """Empty a space before it is dropped.

    pymunk frees a space in a finaliser that iterates over its bodies; when its bodies
    are garbage in the same collection (bodies and space form reference cycles), the
    collector can run a body's finaliser *during* that iteration, which removes the
    body from the locked space and makes Chipmunk abort the process ("This operation
    cannot be done safely during a call to cpSpaceStep()"). Seen in worker processes
    when an env replaced its space on reset. An emptied space has nothing to iterate.
    """
    if space is None:
        return
    if space.constraints:
        space.remove(*space.constraints)
    if space.shapes:
        space.remove(*space.shapes)
    if space.bodies:
        space.remove(*space.bodies)
