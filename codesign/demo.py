"""The scripted-controller demo: every environment is solvable before any learning.

:func:`run_demo` runs each environment's scripted controller on seeded episodes per
task,
with and without the paper's disturbance, writes an animated GIF and a filmstrip PNG of
one episode per environment, and returns the success rates.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

import gymnasium as gym
import numpy as np

from codesign._checks import validate_seed
from codesign.envs import ENV_IDS, env_class
from codesign.envs.base import CodesignEnv
from codesign.envs.rendering import save_animation

__all__ = ["run_demo", "scripted_success_rate"]

log = logging.getLogger(__name__)


def scripted_success_rate(
    env_id: str,
    task: int | float,
    episodes: int,
    *,
    seed: int = 0,
    disturbance_sigma: float | None = None,
) -> float:
    """Success rate of the env's scripted controller on ``episodes`` seeded episodes."""
    env = gym.make(
        env_id, disable_env_checker=True, disturbance_sigma=disturbance_sigma
    )
    base = cast(CodesignEnv, env.unwrapped)
    ctrl = base.scripted_controller()
    wins = 0
    try:
        for k in range(episodes):
            env.reset(seed=seed + k, options={"task": task})
            ctrl.reset(base)
            while True:
                _, _, terminated, truncated, info = env.step(ctrl.act(base))
                if terminated or truncated:
                    wins += bool(info["is_success"])
                    break
    finally:
        env.close()
    return wins / episodes


def _record(env_id: str, seed: int, every: int = 4) -> list[np.ndarray]:
    env = gym.make(env_id, disable_env_checker=True, render_mode="rgb_array")
    base = cast(CodesignEnv, env.unwrapped)
    ctrl = base.scripted_controller()
    env.reset(seed=seed)
    ctrl.reset(base)
    frames = [cast(np.ndarray, env.render())]
    step = 0
    try:
        while True:
            _, _, terminated, truncated, _ = env.step(ctrl.act(base))
            step += 1
            if step % every == 0 or terminated or truncated:
                frames.append(cast(np.ndarray, env.render()))
            if terminated or truncated:
                break
    finally:
        env.close()
    return frames


def run_demo(
    out_dir: Path,
    *,
    episodes: int = 20,
    seed: int = 0,
    env_ids: Sequence[str] | None = None,
) -> dict[str, Any]:
    """Run the scripted controllers; write frames and ``summary.json`` to ``out_dir``.

    Args:
        out_dir: Output folder (created).
        episodes: Seeded episodes per environment, task and disturbance setting.
        seed: First episode seed.
        env_ids: Environments (default: every registered one).

    Returns:
        Per env: success rate per task without and with the default disturbance, and
        the written files.

    Raises:
        ValueError: ``episodes`` or ``seed`` not a non-negative integer (``episodes``
            at least 1).
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be an integer >= 1, got {episodes!r}")
    seed = validate_seed(seed)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    summary: dict[str, Any] = {}
    for env_id in env_ids or ENV_IDS:
        cls = env_class(env_id)
        tasks = cls.task_space.grid(3)
        label = cls.task_space.label
        sigma = cls.default_disturbance_sigma
        rates: dict[str, Any] = {}
        for task in tasks:
            rates[label(task)] = {
                "no_disturbance": scripted_success_rate(
                    env_id, task, episodes, seed=seed, disturbance_sigma=0.0
                ),
                f"sigma={sigma:g}": scripted_success_rate(
                    env_id, task, episodes, seed=seed
                ),
            }
        stem = env_id.split("/")[-1]
        files = save_animation(_record(env_id, seed), out_dir / stem)
        summary[env_id] = {"success_rate": rates, "episodes": episodes, **files}
        log.info("%s: %s", env_id, rates)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary
