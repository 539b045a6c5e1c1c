"""Policy checkpoints: atomic writes, ``weights_only`` loads, and clear refusals.

A checkpoint is one ``torch.save`` file holding only tensors, numbers, strings, bytes
and containers, so :func:`load_checkpoint` reads it with
``torch.load(weights_only=True)``
(no code runs on load). It holds the actor and critic weights, the observation
normaliser's state, the training config, the env id, the design and task spaces, package
versions, the seed, and — for resuming only — the optimiser, the torch RNG state and a
snapshot of the environments (pickled bytes, unpickled only by ``train(resume=True)``).
Shipped policies carry no resume state.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

from codesign._io import atomic_write, package_versions
from codesign.envs import same_env

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "CheckpointError",
    "load_checkpoint",
    "package_versions",
    "save_checkpoint",
]

FORMAT = "codesign-policy"
FORMAT_VERSION = 1
_REQUIRED = (
    "format",
    "format_version",
    "env_id",
    "config",
    "actor",
    "critic",
    "obs_norm",
    "design_space",
    "task_space",
    "obs_dim",
    "action_dim",
    "frames",
)


class CheckpointError(ValueError):
    """A checkpoint that cannot be used: unreadable, truncated, or for another env."""


def save_checkpoint(path: str | os.PathLike[str], payload: dict[str, Any]) -> Path:
    """Write ``payload`` atomically: to a temporary file, fsync, then rename.

    A crash mid-write leaves the previous checkpoint intact.
    """
    payload = {"format": FORMAT, "format_version": FORMAT_VERSION, **payload}
    return atomic_write(path, lambda fh: torch.save(payload, fh))


def load_checkpoint(
    path: str | os.PathLike[str], *, env_id: str | None = None
) -> dict[str, Any]:
    """Read and check a checkpoint with ``torch.load(weights_only=True)``.

    Args:
        path: The checkpoint file.
        env_id: If given, the env the checkpoint must belong to.

    Raises:
        FileNotFoundError: no such file.
        CheckpointError: the file is truncated or corrupt, is not a codesign policy
            checkpoint, has an unknown format version, or belongs to another env.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint at {path}")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for damaged files
        raise CheckpointError(
            f"checkpoint {path} is truncated or corrupt and cannot be read "
            f"({type(exc).__name__}: {exc}); retrain or pick an earlier checkpoint"
        ) from exc
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not a codesign policy checkpoint")
    if payload.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(
            f"{path} has format version {payload.get('format_version')}, this codesign "
            f"reads version {FORMAT_VERSION}"
        )
    missing = [k for k in _REQUIRED if k not in payload]
    if missing:
        raise CheckpointError(f"checkpoint {path} lacks the entries {missing}")
    if env_id is not None and not same_env(payload["env_id"], env_id):
        raise CheckpointError(
            f"checkpoint {path} holds a policy for {payload['env_id']!r}, not "
            f"{env_id!r}; pass a checkpoint trained on {env_id!r}"
        )
    return payload
