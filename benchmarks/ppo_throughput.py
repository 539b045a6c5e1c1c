"""End-to-end PPO throughput (collection + update) on VPush: codesign vs SB3.

Runs, in one process and one after the other on the same machine:

* codesign's TorchRL PPO (``codesign.policy.train``) with the VPush paper preset, for a
  few batches, with 1 and 2 env workers;
* Stable-Baselines3's ``PPO("MlpPolicy")`` with its default settings (the reference
  code's trainer: n_steps 2048, batch 64, 10 epochs, one env) on the same env.

Frames per second are measured after a warm-up batch. Prints the figures and the ratio.
SB3 is an optional extra (``pip install -e '.[bench]'``).

    python benchmarks/ppo_throughput.py [--frames 400000] [--sb3-frames 8192]
"""

from __future__ import annotations

import argparse
import csv
import json
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import torch

import codesign  # noqa: F401  (registers the environments)
from codesign.policy import preset, train

ENV = "codesign/VPush-v0"


def codesign_fps(frames: int, n_workers: int, torch_threads: int) -> dict[str, float]:
    """Frames/s of codesign's trainer from its per-batch log (warm-up excluded)."""
    cfg = preset(
        ENV,
        "paper",
        total_frames=frames,
        n_workers=n_workers,
        torch_threads=torch_threads,
        checkpoint_every=10_000,
    )
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        train(cfg, tmp, progress=False)
        total = time.perf_counter() - t0
        rows = list(csv.DictReader((Path(tmp) / "progress.csv").open()))
    walls = [float(r["wall_time"]) for r in rows]
    n = [int(r["frames"]) for r in rows]
    steady = (n[-1] - n[0]) / (walls[-1] - walls[0]) if len(rows) > 1 else float("nan")
    return {
        "fps_steady": steady,
        "fps_including_setup": n[-1] / total,
        "frames": n[-1],
        "batches": len(rows),
    }


def sb3_fps(frames: int) -> dict[str, float]:
    """Frames/s of SB3 PPO with default settings on one VPush env."""
    from stable_baselines3 import PPO

    env = gym.make(ENV)
    model = PPO("MlpPolicy", env, seed=0, device="cpu", verbose=0)
    model.learn(total_timesteps=2048)  # warm-up: one rollout + update
    t0 = time.perf_counter()
    model.learn(total_timesteps=frames, reset_num_timesteps=False)
    dt = time.perf_counter() - t0
    env.close()
    return {"fps": frames / dt, "frames": frames}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=400_000)
    parser.add_argument("--sb3-frames", type=int, default=8192)
    parser.add_argument("--torch-threads", type=int, default=1)
    args = parser.parse_args()
    out: dict[str, object] = {
        "torch_threads": args.torch_threads,
        "cpu_threads_available": torch.get_num_threads(),
    }
    for workers in (1, 2):
        out[f"codesign_workers{workers}"] = codesign_fps(
            args.frames, workers, args.torch_threads
        )
    try:
        out["sb3_default"] = sb3_fps(args.sb3_frames)
    except ImportError:
        out["sb3_default"] = (
            "stable-baselines3 not installed (pip install -e '.[bench]')"
        )
    best = max(
        out["codesign_workers1"]["fps_steady"],  # type: ignore[index]
        out["codesign_workers2"]["fps_steady"],
    )  # type: ignore[index]
    if isinstance(out["sb3_default"], dict):
        out["ratio_best_codesign_to_sb3"] = best / out["sb3_default"]["fps"]
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
