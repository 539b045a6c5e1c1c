"""Randomness that survives a kill: every draw is a function of (seed, stream, index).

No optimiser keeps a random stream across iterations. Iteration ``i`` of stream ``s``
draws from ``SeedSequence(seed, spawn_key=(s, i))``, so a resumed run re-creates exactly
the generator an uninterrupted run would have used. BoTorch code that draws from
torch's global generator runs inside :func:`torch_seed`, which forks (and restores)
the global state.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import torch

from codesign._checks import validate_seed

__all__ = ["child_rng", "child_seed", "torch_seed", "validate_seed"]

# Stream ids: one per purpose, so no two purposes share draws.
STREAM_INIT = 0
STREAM_ITERATION = 1
STREAM_TEST = 2


def child_seed(seed: int, *key: int) -> int:
    """A 63-bit integer seed derived from ``seed`` and the spawn key ``key``."""
    state = np.random.SeedSequence(seed, spawn_key=tuple(key)).generate_state(
        1, np.uint64
    )
    return int(state[0] >> np.uint64(1))


def child_rng(seed: int, *key: int) -> np.random.Generator:
    """A numpy generator derived from ``seed`` and the spawn key ``key``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=tuple(key)))


@contextmanager
def torch_seed(seed: int) -> Iterator[None]:
    """Seed torch's global CPU generator inside the block; restore it afterwards."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        yield
