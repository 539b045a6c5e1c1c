"""A frozen universal policy π(s, δ) for inference: numpy in, actions out.

:class:`UniversalPolicy` holds the actor network and TorchRL ``ObservationNorm``'s
statistics from a checkpoint and maps a batch of raw observations to actions. It is what
the evaluator rolls out; it needs no TorchRL environment.

Shipped policies live in ``codesign/policies/`` (one ``.pt`` file and a model card per
environment) and load with :meth:`UniversalPolicy.pretrained`.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import torch

from codesign.envs import ENV_IDS, own_env_id, same_env
from codesign.policy.checkpoint import CheckpointError, load_checkpoint
from codesign.policy.config import PPOConfig
from codesign.policy.networks import GaussianHead

__all__ = ["UniversalPolicy", "pretrained_path"]


def pretrained_path(env_id: str) -> Path:
    """Where the shipped policy for ``env_id`` lives (it may not exist)."""
    name = env_id.split("/")[-1].split("-v")[0].lower()
    return Path(str(resources.files("codesign") / "policies" / f"{name}.pt"))


class UniversalPolicy:
    """A frozen, design- and task-conditioned Gaussian policy.

    Args:
        payload: A checkpoint dictionary (see :mod:`codesign.policy.checkpoint`).
        source: Where it came from (for messages).
    """

    def __init__(self, payload: dict[str, Any], source: str = "<memory>") -> None:
        self.env_id: str = payload["env_id"]
        self.config = PPOConfig.from_dict(payload["config"])
        self.obs_dim = int(payload["obs_dim"])
        self.action_dim = int(payload["action_dim"])
        self.design_space_dict = payload["design_space"]
        self.task_space_dict = payload["task_space"]
        self.frames = int(payload["frames"])
        self.meta = {
            k: payload.get(k) for k in ("seed", "versions", "wall_time", "batches")
        }
        self.source = source
        self.head = GaussianHead(
            self.obs_dim,
            self.action_dim,
            self.config.hidden_sizes,
            self.config.init_log_std,
        )
        try:
            self.head.load_state_dict(payload["actor"])
        except RuntimeError as exc:
            raise CheckpointError(
                f"actor weights in {source} do not fit: {exc}"
            ) from exc
        # Inference runs in float64 and returns float32 actions: a float32 matmul's
        # result depends (in the last bits) on the batch it sits in, float64 rounding
        # to float32 hides that, so a rollout does not depend on its batch mates.
        self.head.double().eval()
        self._loc = payload["obs_norm"]["loc"].to(torch.float64).reshape(-1)
        self._scale = payload["obs_norm"]["scale"].to(torch.float64).reshape(-1)
        if self._loc.numel() != self.obs_dim or self._scale.numel() != self.obs_dim:
            raise CheckpointError(f"normaliser in {source} does not match obs_dim")

    # -- construction ------------------------------------------------------------
    @classmethod
    def load(cls, path: str | Path, *, env_id: str | None = None) -> UniversalPolicy:
        """Load a checkpoint file (``torch.load(weights_only=True)``)."""
        return cls(load_checkpoint(path, env_id=env_id), source=str(path))

    @classmethod
    def pretrained(cls, env_id: str) -> UniversalPolicy:
        """The policy shipped with codesign for ``env_id``: one of codesign's own
        envs, by its full id or its short name (``"VPush"``, ``"vpush"``, as the CLI
        takes it; :func:`~codesign.envs.own_env_id`).

        Raises:
            FileNotFoundError: if no policy is shipped for that env (train one with
                ``codesign train``).
        """
        ours = own_env_id(env_id.rpartition(":")[2])
        if ours is None:
            raise FileNotFoundError(
                f"no shipped policy for {env_id!r}: codesign ships policies for its "
                f"own envs only ({', '.join(ENV_IDS)}); train one with "
                f"`codesign train {env_id}` and pass its policy.pt (policy=... in "
                "Python, --policy to `codesign optimize`)"
            )
        path = pretrained_path(ours)
        if not path.is_file():
            raise FileNotFoundError(
                f"no shipped policy for {env_id!r} (looked for {path}); train one with "
                f"`codesign train {env_id}` and pass its policy.pt (policy=... in "
                "Python, --policy to `codesign optimize`)"
            )
        return cls.load(path, env_id=ours)

    def check_env(self, env: Any) -> None:
        """Raise ``ValueError`` unless ``env`` (unwrapped) fits this policy."""
        base = env.unwrapped
        spec_id = getattr(getattr(env, "spec", None), "id", None) or getattr(
            getattr(base, "spec", None), "id", None
        )
        if spec_id is not None and not same_env(spec_id, self.env_id):
            raise ValueError(
                f"this policy is for {self.env_id!r}, the env is {spec_id!r}"
            )
        if base.observation_space.shape != (self.obs_dim,):
            raise ValueError(
                f"policy expects {self.obs_dim} observations, env gives "
                f"{base.observation_space.shape}"
            )
        if base.design_space.to_dict() != self.design_space_dict:
            raise ValueError("the env's design space differs from the policy's")

    # -- inference ---------------------------------------------------------------
    def normalise(self, obs: torch.Tensor) -> torch.Tensor:
        """TorchRL ``ObservationNorm(standard_normal=True)``: ``(obs - loc)/scale``."""
        return (obs - self._loc) / self._scale

    @torch.no_grad()
    def act(self, obs: np.ndarray, noise: np.ndarray | None = None) -> np.ndarray:
        """Actions for a batch of raw observations.

        Args:
            obs: ``B x obs_dim`` (or ``obs_dim``) raw observations.
            noise: ``None`` for the deterministic (mean) action; else standard-normal
                draws of the same shape as the actions, giving the stochastic action
                ``loc + scale * noise`` (the caller owns the random stream, so rollouts
                stay reproducible however they are batched).

        Returns:
            Actions clipped to ``[-1, 1]``, ``B x action_dim`` (float32).
        """
        x = torch.as_tensor(np.asarray(obs, dtype=np.float64))
        squeeze = x.ndim == 1
        if squeeze:
            x = x.unsqueeze(0)
        loc, scale = self.head(self.normalise(x))
        if noise is not None:
            loc = loc + scale * torch.as_tensor(np.asarray(noise, np.float64)).reshape(
                loc.shape
            )
        out = loc.clamp(-1.0, 1.0).numpy().astype(np.float32)
        return out[0] if squeeze else out
