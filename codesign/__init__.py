"""codesign: co-design of manipulation tools and their control policies for robustness.

Environments (registered with Gymnasium as ``codesign/<Name>-v0``), caging-based
robustness scores, a universal design- and task-conditioned PPO policy, and multi-task
Bayesian design optimisation. See the README for the quickstart.
"""

from __future__ import annotations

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
