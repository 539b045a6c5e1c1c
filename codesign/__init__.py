"""codesign: co-design of manipulation tools and their control policies for robustness.

Environments (registered with Gymnasium as ``codesign/<Name>-v0``), caging-based
robustness scores, a universal design- and task-conditioned PPO policy, and multi-task
Bayesian design optimisation. See the README for the quickstart.
"""

from __future__ import annotations

import os

# torch's CPU build runs its intra-op threads on GNU OpenMP, whose idle threads spin by
# default: a training's two threads then take cycles from whatever else runs (the env
# stepping on the main thread, a second runner, the test suite's other worker). On this
# project's 2-core machine PPO trains 1.05-1.5x faster alone and 2.0-2.4x faster beside
# a busy process when idle threads sleep instead, with the same results
# (benchmarks/omp_wait_policy.py). OpenMP reads the policy once, when torch loads it,
# so it is set here, before anything imports torch, unless the user has set it; the
# runner's spawned workers and the CLI inherit it.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from codesign import envs as envs  # registers the environments
from codesign.spaces import Constraint, DesignSpace, Parameter, TaskSpace

__version__ = "0.1.0"

__all__ = [
    "Constraint",
    "DesignSpace",
    "Parameter",
    "TaskSpace",
    "__version__",
    "envs",
    "optimize_design",
]


def __getattr__(name: str) -> object:
    # `optimize_design` pulls in torch, TorchRL and BoTorch: import it on first use so
    # that `import codesign` (and gymnasium.make) stays light.
    if name == "optimize_design":
        from codesign.experiments.design import optimize_design

        return optimize_design
    raise AttributeError(f"module 'codesign' has no attribute {name!r}")


def __dir__() -> list[str]:
    # the lazy name too, so that tab completion and dir() show the main entry point
    return sorted(set(globals()) | set(__all__))
