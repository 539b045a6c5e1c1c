"""Train one universal policy π(s, δ) with TorchRL PPO (Algorithm 1, lines 1–7).

The loop reads top to bottom in named stages, as CleanRL's does:

1. *set-up*: split the seed; build the batched env with TorchRL's ``ObservationNorm``
   (statistics from a separate random-action rollout), the actor, the critic, GAE, the
   clipped PPO loss, a replay buffer sampled without replacement, the optimiser;
2. *collect* a batch with TorchRL's ``Collector`` from ``n_envs`` sub-envs, designs and
   tasks sampled per episode;
3. *advantage*: GAE over the batch and the behaviour log-probabilities in one pass;
4. *update*: ``epochs`` passes of minibatches;
5. *log* success rate, return, robustness and the loss diagnostics to CSV, TensorBoard
   and a progress bar, and *checkpoint* now and then.

Resuming (``resume=True``) restores the weights, optimiser, normaliser, torch RNG and
the environments' mid-episode state from the last checkpoint, so a killed run resumes to
exactly the parameters an uninterrupted run reaches.
"""

from __future__ import annotations

import csv
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict.nn import TensorDictModule
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
from torchrl.envs import ObservationNorm, TransformedEnv
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from codesign._io import platform_info, warn_if_kernels_moved
from codesign.envs import env_class
from codesign.policy.batched_env import BatchedEnv, EpisodeStats
from codesign.policy.checkpoint import (
    CheckpointError,
    load_checkpoint,
    package_versions,
    save_checkpoint,
)
from codesign.policy.config import PPOConfig
from codesign.policy.networks import GaussianHead, SamplingHead, make_actor, make_critic

__all__ = ["LOG_FIELDS", "TrainResult", "train"]

log = logging.getLogger(__name__)

CHECKPOINT_NAME = "checkpoint.pt"
POLICY_NAME = "policy.pt"
LOG_NAME = "progress.csv"
LOG_FIELDS = (
    "batch",
    "frames",
    "wall_time",
    "fps",
    "episodes",
    "success_rate",
    "success_rate_100",
    "episode_return",
    "episode_length",
    "robustness",
    "loss_objective",
    "loss_critic",
    "loss_entropy",
    "entropy",
    "kl_approx",
    "clip_fraction",
    "explained_variance",
    "lr",
)
# A feature with a tiny spread in the init rollout is not blown up past 1 / this; one
# that never varied there at all (std below _CONSTANT_STD) keeps scale 1.
_MIN_OBS_SCALE = 1e-2
_CONSTANT_STD = 1e-8


@dataclass(frozen=True)
class TrainResult:
    """What :func:`train` leaves behind.

    Attributes:
        policy_path: The final policy (weights, normaliser, config; no resume state).
        checkpoint_path: The last full checkpoint (resumable).
        log_path: CSV with one row per batch (the data of the paper's Fig. 5).
        frames: Frames trained.
        wall_time: Seconds of training, summed over resumed sessions.
        success_rate_100: Success rate of the last 100 finished episodes.
    """

    policy_path: Path
    checkpoint_path: Path
    log_path: Path
    frames: int
    wall_time: float
    success_rate_100: float


def _child_seeds(seed: int, n: int) -> list[int]:
    return [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(n)]


def _normaliser_stats(
    config: PPOConfig, seed: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """ObservationNorm statistics from ``norm_init_frames`` random-action frames on
    separate envs, finished episodes reset and continued (every frame counts, and
    each reset draws a new design and task).

    TorchRL's ``ObservationNorm.init_stats`` rolls out until the first episode ends,
    whatever ``num_iter`` says: on Catch that was 2416 of the 8192 frames asked for,
    all before any catch, so the features that move only once the object is in the
    basket had std 0 and were multiplied by 100 (1 / ``_MIN_OBS_SCALE``) ever after.
    """
    n = min(config.n_envs, 16)
    steps = max(2, math.ceil(config.norm_init_frames / n))
    env = BatchedEnv(config.env_id, n, config.env_constructor_kwargs, seed=seed)
    try:
        torch.manual_seed(seed)
        with torch.no_grad():
            data = env.rollout(steps, break_when_any_done=False)
    finally:
        env.close()
    obs = data["observation"].reshape(-1, data["observation"].shape[-1])
    obs = obs.to(torch.float32)
    loc = obs.mean(0)
    std = obs.std(0)
    scale = torch.where(std < _CONSTANT_STD, torch.ones_like(std), std)
    return loc, scale.clamp_min(_MIN_OBS_SCALE)


def _episode_summary(
    episodes: list[EpisodeStats], recent: list[bool], robustness: bool = True
) -> dict[str, float]:
    recent.extend(e.success for e in episodes)
    del recent[:-100]
    nan = float("nan")
    if not episodes:
        return {
            "episodes": 0,
            "success_rate": nan,
            "episode_return": nan,
            "episode_length": nan,
            "robustness": nan,
            "success_rate_100": float(np.mean(recent)) if recent else nan,
        }
    return {
        "episodes": len(episodes),
        "success_rate": float(np.mean([e.success for e in episodes])),
        "success_rate_100": float(np.mean(recent)),
        "episode_return": float(np.mean([e.ret for e in episodes])),
        "episode_length": float(np.mean([e.length for e in episodes])),
        "robustness": (
            float(np.mean([e.robustness for e in episodes])) if robustness else nan
        ),
    }


def _check_resumable(saved: dict[str, Any], config: PPOConfig, path: Path) -> None:
    old = PPOConfig.from_dict(saved["config"]).result_fields()
    new = config.result_fields()
    old.pop("total_frames")
    new.pop("total_frames")
    diff = {k: (old[k], new[k]) for k in new if old[k] != new[k]}
    if diff:
        raise CheckpointError(
            f"cannot resume {path}: the config differs in {diff} (saved, given); only "
            f"total_frames (and {sorted(PPOConfig.RESULT_NEUTRAL)}) may change on "
            "resume"
        )
    if "env_state" not in saved or "optimizer" not in saved:
        raise CheckpointError(f"{path} holds no resume state (a shipped policy?)")


def train(
    config: PPOConfig,
    out_dir: str | Path,
    *,
    resume: bool = False,
    progress: bool = True,
) -> TrainResult:
    """Train (or resume training) a universal PPO policy.

    Args:
        config: The training configuration.
        out_dir: Folder for ``checkpoint.pt`` (resumable), ``policy.pt`` (final),
            ``progress.csv`` and TensorBoard events under ``tb/``.
        resume: Continue from ``out_dir/checkpoint.pt`` if it exists (the config must
            match except ``total_frames``); start fresh otherwise.
        progress: Show a progress bar on the terminal.

    Returns:
        Paths and final figures; see :class:`TrainResult`.
    """
    env_class(config.env_id)  # an unknown env fails here, before out_dir is made
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path, log_path = out / CHECKPOINT_NAME, out / LOG_NAME
    saved = None
    if resume and ckpt_path.exists():
        saved = load_checkpoint(ckpt_path, env_id=config.env_id)
        _check_resumable(saved, config, ckpt_path)
        if saved["frames"] < config.total_frames:  # something is left to train
            warn_if_kernels_moved(saved.get("platform", {}), str(ckpt_path), log)
    elif not resume and ckpt_path.exists():
        raise FileExistsError(
            f"{ckpt_path} exists; pass resume=True (--resume) to continue it or choose "
            "another output folder"
        )
    prev_threads = torch.get_num_threads()
    torch.set_num_threads(config.torch_threads)
    # TorchRL logs its storage's allocation at INFO to stdout, which would mix into
    # a caller's output (the CLI prints JSON there): at TorchRL's own level (INFO) it
    # is raised to WARNING for the training; a level the user set is left alone.
    torchrl_log = logging.getLogger("torchrl")
    prev_level = torchrl_log.level
    if prev_level in (logging.NOTSET, logging.INFO):
        torchrl_log.setLevel(logging.WARNING)
    try:
        # The training seeds torch's global generator from config.seed; the caller's
        # generator state is restored afterwards, as the thread count and the
        # logger's level are.
        with torch.random.fork_rng(devices=[]):
            return _train(config, out, ckpt_path, log_path, saved, progress)
    finally:
        torch.set_num_threads(prev_threads)
        torchrl_log.setLevel(prev_level)


def _train(
    config: PPOConfig,
    out: Path,
    ckpt_path: Path,
    log_path: Path,
    saved: dict[str, Any] | None,
    progress: bool,
) -> TrainResult:
    from torch.utils.tensorboard import SummaryWriter
    from tqdm.auto import tqdm

    # -- set-up ------------------------------------------------------------------
    env_seed, torch_seed, norm_seed = _child_seeds(config.seed, 3)
    torch.manual_seed(torch_seed)
    if saved is None:
        loc, scale = _normaliser_stats(config, norm_seed)
    else:
        loc, scale = saved["obs_norm"]["loc"], saved["obs_norm"]["scale"]
    base_env = BatchedEnv(
        config.env_id,
        config.n_envs,
        config.env_constructor_kwargs,
        seed=env_seed,
        n_workers=config.n_workers,
    )
    spec_env = env_class(config.env_id)
    obs_norm = ObservationNorm(
        loc=loc.clone(),
        scale=scale.clone(),
        in_keys=["observation"],
        standard_normal=True,
    )
    env = TransformedEnv(base_env, obs_norm)
    obs_dim, act_dim = base_env.obs_dim, base_env.action_dim

    head = GaussianHead(obs_dim, act_dim, config.hidden_sizes, config.init_log_std)
    actor = make_actor(head, act_dim)
    critic = make_critic(obs_dim, config.hidden_sizes)
    loss_module = ClipPPOLoss(
        actor,
        critic,
        clip_epsilon=config.clip_epsilon,
        entropy_bonus=config.entropy_coeff > 0,
        entropy_coeff=config.entropy_coeff,
        critic_coeff=config.critic_coeff,
        normalize_advantage=True,
        loss_critic_type="l2",
    )
    gae = GAE(
        gamma=config.gamma,
        lmbda=config.gae_lambda,
        value_network=critic,
        average_gae=False,
    )
    optimiser = torch.optim.Adam(loss_module.parameters(), lr=config.lr)
    fpb = config.frames_per_batch
    buffer = ReplayBuffer(
        storage=LazyTensorStorage(fpb),
        sampler=SamplerWithoutReplacement(drop_last=True),
        batch_size=config.minibatch_size,
    )
    n_batches = math.ceil(config.total_frames / fpb)
    batch0, frames0, wall0, rows = 0, 0, 0.0, []
    if saved is not None:
        head.load_state_dict(saved["actor"])
        critic.load_state_dict(saved["critic"])
        optimiser.load_state_dict(saved["optimizer"])
        base_env.restore(saved["env_state"])
        batch0, frames0 = int(saved["batches"]), int(saved["frames"])
        wall0, rows = float(saved["wall_time"]), list(saved["log"])
    recent: list[bool] = [bool(s) for s in (saved or {}).get("recent_successes", [])]

    sampler_module = TensorDictModule(
        SamplingHead(head), in_keys=["observation"], out_keys=["action", "loc", "scale"]
    )
    collector = Collector(
        env,
        sampler_module,
        frames_per_batch=fpb,
        # One batch more than consumed: TorchRL shuts the collector (and its env)
        # down before yielding the last batch, and the final checkpoint still needs
        # the envs. The loop below stops after `n_batches`; the extra one is never
        # collected.
        total_frames=(max(1, n_batches - batch0) + 1) * fpb,
        auto_register_policy_transforms=False,
    )
    if saved is not None:
        torch.set_rng_state(saved["rng_torch"])

    with log_path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=LOG_FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    tb = SummaryWriter(str(out / "tb"), purge_step=batch0 or None)
    bar = tqdm(
        total=n_batches * fpb,
        initial=frames0,
        unit="frame",
        disable=not progress,
        desc=config.env_id.split("/")[-1],
        dynamic_ncols=True,
    )

    def checkpoint(batch: int, frames: int, wall: float, final: bool = False) -> None:
        payload = {
            "env_id": config.env_id,
            "config": config.to_dict(),
            "seed": config.seed,
            "design_space": spec_env.design_space.to_dict(),
            "task_space": spec_env.task_space.to_dict(),
            "obs_dim": obs_dim,
            "action_dim": act_dim,
            "actor": head.state_dict(),
            "critic": critic.state_dict(),
            "obs_norm": {"loc": loc, "scale": scale},
            "frames": frames,
            "batches": batch,
            "wall_time": wall,
            "versions": package_versions(),
            "platform": platform_info(),
            "log": rows,
            "recent_successes": list(recent),
        }
        if final:
            save_checkpoint(out / POLICY_NAME, payload)
            return
        payload.update(
            optimizer=optimiser.state_dict(),
            rng_torch=torch.get_rng_state(),
            env_state=base_env.snapshot(),
        )
        save_checkpoint(ckpt_path, payload)

    t_start = t_prev = time.perf_counter()
    batch, frames = batch0, frames0
    try:
        for data in collector:
            if batch >= n_batches:
                break
            # -- advantage -------------------------------------------------------
            frac = batch / max(1, n_batches - 1)
            lr = config.lr * (1.0 - (1.0 - config.lr_final_fraction) * frac)
            for group in optimiser.param_groups:
                group["lr"] = lr
            with torch.no_grad():
                gae(data)
                data["action_log_prob"] = actor.get_dist(data).log_prob(data["action"])
                target, value = data["value_target"], data["state_value"]
                expl_var = float(
                    1.0 - (target - value).var() / target.var().clamp_min(1e-8)
                )
            # A fresh sampler per batch: batch boundaries carry no sampler state, so a
            # resumed run draws the same minibatches as an uninterrupted one.
            buffer.empty()
            buffer.extend(data.reshape(-1))
            # -- update ----------------------------------------------------------
            sums: dict[str, float] = {}
            n_updates = config.epochs * (fpb // config.minibatch_size)
            for _ in range(n_updates):
                mb = buffer.sample()
                losses = loss_module(mb)
                total = losses["loss_objective"] + losses["loss_critic"]
                if "loss_entropy" in losses.keys():
                    total = total + losses["loss_entropy"]
                optimiser.zero_grad(set_to_none=True)
                total.backward()
                torch.nn.utils.clip_grad_norm_(
                    loss_module.parameters(), config.max_grad_norm
                )
                optimiser.step()
                for key in (
                    "loss_objective",
                    "loss_critic",
                    "loss_entropy",
                    "entropy",
                    "kl_approx",
                    "clip_fraction",
                ):
                    if key in losses.keys():
                        sums[key] = sums.get(key, 0.0) + float(
                            losses[key].detach().mean()
                        )
            collector.update_policy_weights_()
            # -- log -------------------------------------------------------------
            batch += 1
            frames += data.numel()
            wall = wall0 + time.perf_counter() - t_start
            row: dict[str, Any] = {
                "batch": batch,
                "frames": frames,
                "wall_time": round(wall, 3),
                "fps": round(data.numel() / max(1e-9, time.perf_counter() - t_prev), 1),
                **_episode_summary(
                    base_env.pop_episode_log(),
                    recent,
                    robustness=not config.skips_robustness,
                ),
                **{k: v / n_updates for k, v in sums.items()},
                "explained_variance": expl_var,
                "lr": lr,
            }
            row = {k: row.get(k, float("nan")) for k in LOG_FIELDS}
            rows.append(row)
            with log_path.open("a", newline="") as f:
                csv.DictWriter(f, fieldnames=LOG_FIELDS).writerow(row)
            for key in LOG_FIELDS[3:]:
                value = row[key]
                if isinstance(value, int | float) and math.isfinite(value):
                    tb.add_scalar(key, value, frames)
            bar.set_postfix(
                success=f"{row['success_rate_100']:.2f}",
                ret=f"{row['episode_return']:.2f}",
                refresh=False,
            )
            bar.update(data.numel())  # draws the bar with the new postfix, once
            if batch % config.checkpoint_every == 0 or batch == n_batches:
                checkpoint(batch, frames, wall)
            t_prev = time.perf_counter()
            if batch >= n_batches:
                break
        wall = wall0 + time.perf_counter() - t_start
        checkpoint(batch, frames, wall, final=True)
    finally:
        bar.close()
        tb.close()
        collector.shutdown()
        env.close()
    return TrainResult(
        policy_path=out / POLICY_NAME,
        checkpoint_path=ckpt_path,
        log_path=log_path,
        frames=frames,
        wall_time=wall,
        success_rate_100=float(np.mean(recent)) if recent else float("nan"),
    )
