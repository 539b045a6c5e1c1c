"""codesign environments, registered with Gymnasium under the ``codesign/`` namespace.

Registration uses string entry points, so ``import codesign`` imports neither pymunk nor
pybullet; ``gymnasium.make("codesign/VPush-v0")`` imports the one it needs.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

from gymnasium.envs.registration import register, registry

if TYPE_CHECKING:
    from codesign.envs.base import CodesignEnv

__all__ = ["ENV_IDS", "env_class"]

# (id, entry point, max_episode_steps). The time limit lives here, never in `step`.
_REGISTRY: tuple[tuple[str, str, int], ...] = (
    ("codesign/Catch-v0", "codesign.envs.catch:Catch", 300),
    ("codesign/VPush-v0", "codesign.envs.vpush:VPush", 480),
    ("codesign/Scoop-v0", "codesign.envs.scoop:Scoop", 200),
    ("codesign/PandaUPush-v0", "codesign.envs.panda_upush:PandaUPush", 300),
)

ENV_IDS: tuple[str, ...] = tuple(env_id for env_id, _, _ in _REGISTRY)

for _env_id, _entry_point, _max_steps in _REGISTRY:
    if _env_id not in registry:
        register(id=_env_id, entry_point=_entry_point, max_episode_steps=_max_steps)


def env_class(env_id: str) -> type[CodesignEnv]:
    """The environment class registered under ``env_id`` (imports its module).

    Its class attributes (``design_space``, ``task_space``, ...) describe the env
    without building one.
    """
    from gymnasium.envs.registration import load_env_creator, spec

    entry = spec(env_id).entry_point
    cls = load_env_creator(entry) if isinstance(entry, str) else entry
    return cast("type[CodesignEnv]", cls)
