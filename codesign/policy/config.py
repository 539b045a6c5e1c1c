"""Configuration of universal-policy training: one frozen dataclass and named presets.

Every field has a docstring; the ``codesign train`` CLI is generated from them. Presets
(:func:`preset`) give a *smoke* configuration that finishes in seconds and a *paper*
configuration per environment.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

__all__ = ["PRESETS", "PPOConfig", "field_docs", "preset"]


@dataclass(frozen=True)
class PPOConfig:
    """PPO over designs and tasks sampled each episode (Algorithm 1, lines 1–7)."""

    env_id: str = "codesign/VPush-v0"
    """Registered environment id (a short name of codesign's own, ``"VPush"``, is
    taken for its full id)."""

    total_frames: int = 5_000_000
    """Environment steps (frames) to train for, rounded up to whole batches of
    ``n_envs x frames_per_env``."""

    seed: int = 0
    """The one integer seed, split with ``SeedSequence`` into env, torch, init seeds."""

    w_rob: float | None = None
    """Robustness reward weight (``0`` is the paper's w_rob = 0 variant); ``None`` keeps
    the environment's default."""

    disturbance_sigma: float | None = None
    """Disturbance σ_ε during training (``0`` is the σ_ε = 0 variant); ``None`` keeps
    the
    environment's default (the paper's value)."""

    n_envs: int = 256
    """Sub-environments stepped together in one batch (amortises TorchRL's overhead)."""

    n_workers: int = 1
    """Processes that step the sub-environments (``n_envs`` split between them);
    1 steps them in the training process."""

    frames_per_env: int = 64
    """Steps per sub-environment per collection batch (the rollout length T)."""

    epochs: int = 5
    """Passes over each batch of data."""

    minibatch_size: int = 4096
    """Frames per gradient step (large minibatches keep the update fast on CPU)."""

    lr: float = 3e-4
    """Adam learning rate (linearly annealed to ``lr_final_fraction * lr``)."""

    lr_final_fraction: float = 0.1
    """Learning-rate fraction left at the end of training."""

    gamma: float = 0.99
    """Discount factor."""

    gae_lambda: float = 0.95
    """GAE λ."""

    clip_epsilon: float = 0.2
    """PPO ratio clip."""

    entropy_coeff: float = 0.0
    """Entropy bonus coefficient."""

    critic_coeff: float = 0.5
    """Value-loss coefficient."""

    max_grad_norm: float = 0.5
    """Gradient-norm clip."""

    hidden_sizes: tuple[int, ...] = (64, 64)
    """Hidden layer widths of the actor and of the critic MLPs (separate networks)."""

    init_log_std: float = -0.5
    """Initial log standard deviation of the Gaussian policy (state independent)."""

    norm_init_frames: int = 8192
    """Random-action frames used to initialise TorchRL's ``ObservationNorm``."""

    checkpoint_every: int = 10
    """Write a checkpoint every this many batches (and at the end)."""

    torch_threads: int = 2
    """``torch.set_num_threads`` during training."""

    env_kwargs: dict[str, Any] = field(default_factory=dict)
    """Further keyword arguments for the environment constructor."""

    log_robustness: bool = True
    """Compute q_rob for the log's ``robustness`` column when w_rob = 0 (the reward
    does not use it then). ``False`` passes the env's ``robustness_off_kwargs`` in
    that case (Scoop: no energy-margin estimates, about 2.8x cheaper steps once the
    policy holds the cube), trains the same parameters and logs ``robustness`` as NaN.
    No effect when w_rob > 0."""

    def __post_init__(self) -> None:
        from codesign.envs import own_env_id

        # "VPush", "catch" name our envs here as everywhere else in the API
        object.__setattr__(self, "env_id", own_env_id(self.env_id) or self.env_id)
        positive = (
            "total_frames",
            "n_envs",
            "n_workers",
            "frames_per_env",
            "epochs",
            "minibatch_size",
            "norm_init_frames",
            "checkpoint_every",
            "torch_threads",
        )
        for name in positive:
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if self.n_envs % self.n_workers:
            raise ValueError(
                f"n_envs ({self.n_envs}) must be divisible by n_workers "
                f"({self.n_workers})"
            )
        if self.minibatch_size > self.frames_per_batch:
            raise ValueError(
                f"minibatch_size ({self.minibatch_size}) exceeds frames per batch "
                f"({self.frames_per_batch} = n_envs x frames_per_env); lower it"
            )
        for name, low, high in (
            ("gamma", 0.0, 1.0),
            ("gae_lambda", 0.0, 1.0),
            ("lr_final_fraction", 0.0, 1.0),
        ):
            value = getattr(self, name)
            if not low <= value <= high:
                raise ValueError(f"{name} must lie in [{low}, {high}], got {value}")
        for name in ("lr", "clip_epsilon", "max_grad_norm"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        for name in ("entropy_coeff", "critic_coeff"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if not isinstance(self.log_robustness, bool):
            raise ValueError(
                f"log_robustness must be True or False, got {self.log_robustness!r}"
            )
        if self.w_rob is not None and not (
            math.isfinite(self.w_rob) and self.w_rob >= 0
        ):
            raise ValueError(f"w_rob must be >= 0, got {self.w_rob}")
        if self.disturbance_sigma is not None and not (
            math.isfinite(self.disturbance_sigma) and self.disturbance_sigma >= 0
        ):
            raise ValueError(
                f"disturbance_sigma must be >= 0, got {self.disturbance_sigma}"
            )
        if not self.hidden_sizes or any(h < 1 for h in self.hidden_sizes):
            raise ValueError(
                f"hidden_sizes must be positive widths, got {self.hidden_sizes}"
            )
        object.__setattr__(
            self, "hidden_sizes", tuple(int(h) for h in self.hidden_sizes)
        )

    @property
    def frames_per_batch(self) -> int:
        """Frames collected per batch: ``n_envs * frames_per_env``."""
        return self.n_envs * self.frames_per_env

    @property
    def env_constructor_kwargs(self) -> dict[str, Any]:
        """Keyword arguments passed to the environment constructor."""
        kwargs = dict(self.env_kwargs)
        if self.w_rob is not None:
            kwargs["w_rob"] = self.w_rob
        if self.disturbance_sigma is not None:
            kwargs["disturbance_sigma"] = self.disturbance_sigma
        if self.skips_robustness:
            from codesign.envs import env_class

            kwargs.update(env_class(self.env_id).robustness_off_kwargs)
        return kwargs

    @property
    def skips_robustness(self) -> bool:
        """Whether q_rob goes uncomputed: w_rob = 0 and ``log_robustness`` is off."""
        return self.w_rob == 0 and not self.log_robustness

    #: Fields that change how fast training runs but not what it computes (tests
    #: check that 1 and 2 env workers, and ``log_robustness`` on and off at w_rob = 0,
    #: train to identical parameters; the latter changes the log's ``robustness``
    #: column only); a run may be resumed with other values of these.
    RESULT_NEUTRAL: ClassVar[frozenset[str]] = frozenset(
        {"n_workers", "log_robustness"}
    )

    def result_fields(self) -> dict[str, Any]:
        """:meth:`to_dict` without the :attr:`RESULT_NEUTRAL` fields."""
        d = self.to_dict()
        for name in self.RESULT_NEUTRAL:
            d.pop(name)
        return d

    def replace(self, **changes: Any) -> PPOConfig:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (what a checkpoint and a run folder store)."""
        d = dataclasses.asdict(self)
        d["hidden_sizes"] = list(self.hidden_sizes)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> PPOConfig:
        """The config :meth:`to_dict` wrote (``ValueError`` for an unknown field)."""
        known = {f.name for f in fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown PPOConfig fields {sorted(unknown)}")
        d = dict(d)
        if "hidden_sizes" in d:
            d["hidden_sizes"] = tuple(d["hidden_sizes"])
        return cls(**d)


def field_docs() -> dict[str, str]:
    """Field name -> its docstring (read from the source), for the CLI's ``--help``."""
    import ast
    import inspect
    import textwrap

    tree = ast.parse(textwrap.dedent(inspect.getsource(PPOConfig)))
    docs: dict[str, str] = {}
    body = tree.body[0].body  # type: ignore[attr-defined]
    for node, nxt in itertools.pairwise(body):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(nxt, ast.Expr)
            and isinstance(nxt.value, ast.Constant)
        ):
            docs[node.target.id] = " ".join(str(nxt.value.value).split())
    return docs


# Per-environment paper presets: what differs from the defaults. Frame budgets follow
# the reference (reference-notes §1: Catch 5e6, VPush 5e6 requested / 1.8e6 used,
# Panda 1e6, Scoop 2e6), adjusted to our measured learning curves: VPush plateaus near
# 2.5e6 frames, Catch was still rising at 4e6, Scoop reached 0.96 training success at
# 1.3e5 frames (so 5e5, not the reference's 2e6).
PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    # The planar envs step in ~15 µs: on this 2-core VM a second env-worker process
    # loses more to the per-step wake-up latency (~1.5 ms) than it gains (measured:
    # VPush PPO 20.5k frames/s with 1 worker, 15.8k with 2). The pybullet envs step
    # 30-100x slower, so 2 workers pay off there.
    "codesign/Catch-v0": {"paper": {"total_frames": 6_000_000}},
    "codesign/VPush-v0": {"paper": {"total_frames": 4_000_000}},
    # The pybullet envs step 20-50x slower than the planar ones: fewer envs, longer
    # rollouts and more epochs per batch (the update is cheap next to collection).
    "codesign/PandaUPush-v0": {
        "paper": {
            "total_frames": 1_000_000,
            "n_envs": 32,
            "frames_per_env": 128,
            "minibatch_size": 1024,
            "epochs": 10,
            "n_workers": 2,
        }
    },
    "codesign/Scoop-v0": {
        "paper": {
            "total_frames": 500_000,
            "n_envs": 32,
            "frames_per_env": 128,
            "minibatch_size": 1024,
            "epochs": 10,
            "n_workers": 2,
        }
    },
}

_SMOKE: dict[str, Any] = {
    "total_frames": 2048,
    "n_envs": 8,
    "frames_per_env": 64,
    "epochs": 2,
    "minibatch_size": 256,
    "norm_init_frames": 256,
    "checkpoint_every": 2,
}


def preset(env_id: str, name: str = "paper", **overrides: Any) -> PPOConfig:
    """A named configuration for an environment.

    Args:
        env_id: Registered environment id, or the short name of one of codesign's
            (``"VPush"``).
        name: ``"smoke"`` (seconds, for tests) or ``"paper"``.
        **overrides: Fields to change on top of the preset.

    Raises:
        ValueError: for an unknown preset name.
    """
    from codesign.envs import own_env_id

    env_id = own_env_id(env_id) or env_id
    if name == "smoke":
        values: dict[str, Any] = dict(_SMOKE)
    elif name == "paper":
        values = dict(PRESETS.get(env_id, {}).get("paper", {}))
    else:
        raise ValueError(f"unknown preset {name!r}; choose 'smoke' or 'paper'")
    values.update(overrides)
    return PPOConfig(env_id=env_id, **values)
