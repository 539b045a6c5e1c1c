"""pymunk helpers shared by the planar environments."""

from __future__ import annotations

import pymunk

__all__ = ["dispose_space"]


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
