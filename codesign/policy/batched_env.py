"""A batched TorchRL environment over N instances of one registered codesign env.

TorchRL's per-call overhead (about 230 µs a step here) is 10x the physics of one planar
env, and ``ParallelEnv`` is slower than a single env on 2 cores (stack-notes §1–2). So
N Gymnasium envs are stepped by one :mod:`codesign.envs.stepper` call (in this process,
or split over worker processes sharing memory) and TorchRL sees one batched tensordict
per step: its overhead is paid once per N frames. The sub-envs are the
registered environments themselves (``gymnasium.make``, with their ``TimeLimit``): no
second implementation of any physics, reward or observation exists.

Partial resets follow TorchRL's ``"_reset"`` mask. Finished episodes' statistics
(return, length, success, mean robustness) are kept in :attr:`BatchedEnv.episode_log`
for the trainer to read after each batch. :meth:`BatchedEnv.snapshot` and
:meth:`BatchedEnv.restore` capture the full mid-episode state (sub-envs pickled), which
is what makes an interrupted training resume to the identical result.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from codesign.envs.stepper import make_stepper

__all__ = ["BatchedEnv", "EpisodeStats"]


@dataclass(frozen=True)
class EpisodeStats:
    """Statistics of one finished episode.

    Attributes:
        ret: Undiscounted return.
        length: Number of steps.
        success: Whether the episode ended in success (``info["is_success"]``).
        robustness: Mean step robustness over the engaged steps (robustness > 0), 0
            if never engaged (SPEC §5's q_rob).
        truncated: Ended by the time limit (or a physics error) rather than a
            terminal state.
    """

    ret: float
    length: int
    success: bool
    robustness: float
    truncated: bool


class BatchedEnv(EnvBase):
    """``batch_size = [n_envs]`` TorchRL env over ``gymnasium.make(env_id)`` instances.

    Args:
        env_id: A registered id, e.g. ``"codesign/VPush-v0"``.
        n_envs: Number of sub-environments stepped together.
        env_kwargs: Keyword arguments for every sub-env (``w_rob``,
            ``disturbance_sigma``, ...).
        seed: Seed for the sub-envs' first resets (split with ``SeedSequence``);
            ``set_seed`` may replace it before the first reset.
        reset_options: ``options`` passed to every sub-env reset (e.g. a fixed
            design and task); ``None`` samples them (universal training).
        n_workers: Processes stepping the sub-envs (1: this process). Results are
            identical for any number of workers.
    """

    def __init__(
        self,
        env_id: str,
        n_envs: int,
        env_kwargs: dict[str, Any] | None = None,
        seed: int = 0,
        reset_options: dict[str, Any] | None = None,
        n_workers: int = 1,
    ) -> None:
        if n_envs < 1:
            raise ValueError(f"n_envs must be >= 1, got {n_envs}")
        super().__init__(batch_size=torch.Size([n_envs]), device="cpu")
        self.env_id = env_id
        self.env_kwargs = dict(env_kwargs or {})
        self.reset_options = reset_options
        self.stepper = make_stepper(env_id, n_envs, n_workers, self.env_kwargs)
        self.obs_dim = self.stepper.obs_dim
        self.action_dim = self.stepper.act_dim
        n = n_envs
        self.observation_spec = Composite(
            observation=Unbounded(shape=(n, self.obs_dim), dtype=torch.float32),
            shape=(n,),
        )
        self.action_spec = Bounded(
            low=-1.0, high=1.0, shape=(n, self.action_dim), dtype=torch.float32
        )
        self.reward_spec = Unbounded(shape=(n, 1), dtype=torch.float32)
        self.done_spec = Composite(
            done=Categorical(2, shape=(n, 1), dtype=torch.bool),
            terminated=Categorical(2, shape=(n, 1), dtype=torch.bool),
            truncated=Categorical(2, shape=(n, 1), dtype=torch.bool),
            shape=(n,),
        )
        self._ret = np.zeros(n)
        self._len = np.zeros(n, dtype=np.int64)
        self._rob_sum = np.zeros(n)
        self._rob_n = np.zeros(n, dtype=np.int64)
        self._pending_seeds: list[int | None] = [None] * n
        self._restored = False
        self.episode_log: list[EpisodeStats] = []
        self._set_seed(seed)

    @property
    def envs(self) -> list[Any]:
        """The sub-environments (in-process stepping only)."""
        envs = getattr(self.stepper, "envs", None)
        if envs is None:
            raise AttributeError("the sub-envs live in worker processes")
        return envs

    # -- TorchRL hooks -----------------------------------------------------------
    def _set_seed(self, seed: int | None) -> None:
        children = np.random.SeedSequence(0 if seed is None else seed).spawn(
            self.batch_size[0]
        )
        self._pending_seeds = [int(c.generate_state(1)[0]) for c in children]

    def _reset(
        self, tensordict: TensorDictBase | None = None, **kwargs: Any
    ) -> TensorDictBase:
        n = self.batch_size[0]
        if self._restored:
            # The first reset after `restore` hands back the restored observations.
            self._restored = False
        else:
            mask = None
            if tensordict is not None and "_reset" in tensordict.keys():
                mask = tensordict.get("_reset").reshape(n).numpy()
            idx = np.arange(n) if mask is None else np.flatnonzero(mask)
            jobs = []
            for i in idx.tolist():
                jobs.append((i, self._pending_seeds[i]))
                self._pending_seeds[i] = None
            self.stepper.reset(jobs, self.reset_options)
            self._ret[idx] = 0.0
            self._len[idx] = 0
            self._rob_sum[idx] = 0.0
            self._rob_n[idx] = 0
        false = torch.zeros((n, 1), dtype=torch.bool)
        return TensorDict(
            {
                "observation": torch.from_numpy(self.stepper.buffers.obs.copy()),
                "done": false,
                "terminated": false.clone(),
                "truncated": false.clone(),
            },
            batch_size=self.batch_size,
        )

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        b = self.stepper.buffers
        b.action[:] = tensordict.get("action").numpy()
        self.stepper.step()
        reward, term, trunc = b.reward.copy(), b.terminated.copy(), b.truncated.copy()
        self._ret += reward
        self._len += 1
        engaged = b.robustness > 0.0
        self._rob_sum += np.where(engaged, b.robustness, 0.0)
        self._rob_n += engaged
        done = term | trunc
        for i in np.flatnonzero(done).tolist():
            rob = self._rob_sum[i] / self._rob_n[i] if self._rob_n[i] else 0.0
            self.episode_log.append(
                EpisodeStats(
                    ret=float(self._ret[i]),
                    length=int(self._len[i]),
                    success=bool(b.success[i]),
                    robustness=float(rob),
                    truncated=bool(trunc[i] and not term[i]),
                )
            )
        return TensorDict(
            {
                "observation": torch.from_numpy(b.obs.copy()),
                "reward": torch.from_numpy(reward).unsqueeze(-1),
                "done": torch.from_numpy(done).unsqueeze(-1),
                "terminated": torch.from_numpy(term).unsqueeze(-1),
                "truncated": torch.from_numpy(trunc).unsqueeze(-1),
            },
            batch_size=self.batch_size,
        )

    # -- episode statistics ------------------------------------------------------
    def pop_episode_log(self) -> list[EpisodeStats]:
        """Return and clear the statistics of episodes finished since the last call."""
        log, self.episode_log = self.episode_log, []
        return log

    # -- exact resume ------------------------------------------------------------
    def snapshot(self) -> dict[str, Any]:
        """The full mid-episode state, as checkpoint-friendly data (bytes, tensors)."""
        return {
            "envs": self.stepper.snapshot(),
            "obs": torch.from_numpy(self.stepper.buffers.obs.copy()),
            "ret": torch.from_numpy(self._ret.copy()),
            "len": torch.from_numpy(self._len.copy()),
            "rob_sum": torch.from_numpy(self._rob_sum.copy()),
            "rob_n": torch.from_numpy(self._rob_n.copy()),
            "pending_seeds": list(self._pending_seeds),
        }

    def restore(self, state: dict[str, Any]) -> None:
        """Restore :meth:`snapshot` output; the next reset returns the restored state.

        Only restore snapshots you wrote yourself: the sub-envs are unpickled.
        """
        n = self.batch_size[0]
        if len(state["envs"]) != n:
            raise ValueError(
                f"snapshot holds {len(state['envs'])} envs, this batch has {n}"
            )
        self.stepper.restore(state["envs"])
        self.stepper.buffers.obs[:] = state["obs"].numpy()
        self._ret[:] = state["ret"].numpy()
        self._len[:] = state["len"].numpy()
        self._rob_sum[:] = state["rob_sum"].numpy()
        self._rob_n[:] = state["rob_n"].numpy()
        self._pending_seeds = list(state["pending_seeds"])
        self._restored = True

    def close(self, *, raise_if_closed: bool = True) -> None:
        self.stepper.close()
        super().close(raise_if_closed=raise_if_closed)
