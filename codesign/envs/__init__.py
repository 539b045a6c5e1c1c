"""codesign environments, registered with Gymnasium under the ``codesign/`` namespace.

Registration uses string entry points, so ``import codesign`` imports neither pymunk nor
pybullet; ``gymnasium.make("codesign/VPush-v0")`` imports the one it needs.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

from gymnasium.envs.registration import register, registry

if TYPE_CHECKING:
    from codesign.envs.base import CodesignEnv

__all__ = [
    "CHECKS",
    "ENV_IDS",
    "ContractError",
    "check_contract",
    "env_class",
    "own_env_id",
    "registered_envs",
    "same_env",
]

# (id, entry point, max_episode_steps). The time limit lives here, never in `step`.
_REGISTRY: tuple[tuple[str, str, int], ...] = (
    ("codesign/Catch-v0", "codesign.envs.catch:Catch", 300),
    ("codesign/VPush-v0", "codesign.envs.vpush:VPush", 480),
    ("codesign/Scoop-v0", "codesign.envs.scoop:Scoop", 200),
    ("codesign/PandaUPush-v0", "codesign.envs.panda_upush:PandaUPush", 300),
)

#: The ids of codesign's own environments, the paper's four.
ENV_IDS: tuple[str, ...] = tuple(env_id for env_id, _, _ in _REGISTRY)

for _env_id, _entry_point, _max_steps in _REGISTRY:
    if _env_id not in registry:
        register(id=_env_id, entry_point=_entry_point, max_episode_steps=_max_steps)


def own_env_id(name: str) -> str | None:
    """The full id of one of codesign's own envs named ``name``, else ``None``.

    ``"VPush"``, ``"vpush"``, ``"VPush-v0"`` and ``"codesign/VPush-v0"`` all give
    ``"codesign/VPush-v0"``; a name in another namespace (``"my/VPush-v0"``) is
    another env and gives ``None``, as do ``"module:..."`` and a version that is not
    registered (``"VPush-v1"``).
    """
    if name in ENV_IDS:
        return name
    if ":" in name or ("/" in name and name.split("/")[0].lower() != "codesign"):
        return None
    key = name.split("/")[-1].lower()
    for env_id in ENV_IDS:
        full = env_id.split("/")[-1].lower()
        if key in (full, full.rpartition("-v")[0]):
            return env_id
    return None


def same_env(a: str, b: str) -> bool:
    """Whether two env ids name the same registration (``"mod:my/Env-v0"`` and
    ``"my/Env-v0"`` do: the module part only says what to import)."""
    return a.rpartition(":")[2] == b.rpartition(":")[2]


def env_class(env_id: str) -> type[CodesignEnv]:
    """The environment class registered under ``env_id`` (imports its module).

    Its class attributes (``design_space``, ``task_space``, ...) describe the env
    without building one. ``env_id`` may name the module that registers it, as
    ``gymnasium.make`` allows: ``"my_package.envs:my/Reach-v0"`` imports
    ``my_package.envs`` first. That form works in spawned workers too, which import
    nothing of the caller's.

    Raises:
        ValueError: an id that nothing registers (after importing its module), or an
            env that is not a :class:`~codesign.envs.base.CodesignEnv`.
    """
    import importlib

    from gymnasium.envs.registration import load_env_creator, registry

    from codesign.envs.base import CodesignEnv

    module, _, name = env_id.rpartition(":")
    if module:
        importlib.import_module(module)
    if name not in registry:
        raise ValueError(
            f"no environment is registered as {name!r}; register a CodesignEnv "
            "subclass with gymnasium.register, or pass 'module:id' to import the "
            "module that registers it"
        )
    entry = registry[name].entry_point
    cls = load_env_creator(entry) if isinstance(entry, str) else entry
    if not (isinstance(cls, type) and issubclass(cls, CodesignEnv)):
        raise ValueError(
            f"{name!r} is registered to {entry!r}, which is not a CodesignEnv; "
            "codesign trains and scores subclasses of codesign.envs.base.CodesignEnv"
        )
    return cast("type[CodesignEnv]", cls)


def registered_envs() -> tuple[str, ...]:
    """The ids of the registered CodesignEnv subclasses, sorted.

    These are codesign's own four and every other whose class is already imported,
    or registered as a class rather than a ``"module:Class"`` string: finding out
    what a string names means importing its module, and Gymnasium registers dozens
    (some of which need simulators not installed). Import the module that registers
    your env first to have it listed.
    """
    import sys

    from gymnasium.envs.registration import load_env_creator, registry

    from codesign.envs.base import CodesignEnv

    found = set(ENV_IDS)
    for env_id, spec in registry.items():
        entry: object = spec.entry_point
        if isinstance(entry, str):
            if entry.partition(":")[0] not in sys.modules:
                continue
            try:
                entry = load_env_creator(entry)
            except (AttributeError, ImportError, ValueError):
                continue
        if isinstance(entry, type) and issubclass(entry, CodesignEnv):
            found.add(env_id)
    return tuple(sorted(found))


# After env_class: the checker imports it (and no simulator).
from codesign.envs.checker import CHECKS, ContractError, check_contract  # noqa: E402
