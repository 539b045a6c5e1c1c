"""The universal policy: TorchRL PPO over designs and tasks, and its frozen evaluator.

* :func:`train` with a :class:`PPOConfig` (presets via :func:`preset`) trains π(s, δ);
* :class:`UniversalPolicy` loads a checkpoint (or a shipped policy) for inference;
* :class:`PolicyEvaluator` turns it into a black-box score of design-task pairs.

Importing this package imports torch and TorchRL; :mod:`codesign.bo` does not need it.
"""

from __future__ import annotations

from codesign.policy.checkpoint import CheckpointError, load_checkpoint
from codesign.policy.config import PPOConfig, preset
from codesign.policy.evaluator import PairScore, PolicyEvaluator, Recording, Rollout
from codesign.policy.trainer import TrainResult, train
from codesign.policy.universal import UniversalPolicy

__all__ = [
    "CheckpointError",
    "PPOConfig",
    "PairScore",
    "PolicyEvaluator",
    "Recording",
    "Rollout",
    "TrainResult",
    "UniversalPolicy",
    "load_checkpoint",
    "preset",
    "train",
]
