"""Throughput of the Catch environment against its raw pymunk scene.

Three loops, each over the same episodes (random designs and tasks per episode, random
actions drawn up front):

* ``raw``: the env's own pymunk scene (same bodies, same substeps), stepped directly
  with the Chipmunk calls the env makes: per step only the basket velocity (20·a, 0)
  and the substeps; no observation, no reward, no disturbance. Episodes replay the
  designs, tasks and lengths of the env run.
* ``raw_api``: the same, through pymunk's public API (``basket.velocity = ...``,
  ``space.step(h)``), as a raw pymunk script would step it.
* ``env``: ``Catch.step`` called directly (``disturbance_sigma`` as given).
* ``gym``: through ``gymnasium.make("codesign/Catch-v0", disable_env_checker=True)``
  (adds the TimeLimit and OrderEnforcing wrappers).

Each figure is the median over ``repeats`` runs.
Run ``python benchmarks/env_steps_catch.py``.
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import gymnasium as gym
import numpy as np

import codesign  # noqa: F401  (registers the environments)
from codesign.envs.catch import DT, MAX_SPEED, Catch, _set_velocity, _space_step


def _env_loop(
    env: gym.Env, actions: np.ndarray, seed: int
) -> tuple[float, list[tuple[np.ndarray, int, int]]]:
    """Step ``env`` through ``actions``; return steps/s and (design, task, length)."""
    base = env.unwrapped
    episodes: list[tuple[np.ndarray, int, int]] = []
    env.reset(seed=seed)
    length = 0
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        length += 1
        if terminated or truncated:
            episodes.append((base.design.copy(), int(base.task), length))
            env.reset()
            length = 0
    elapsed = time.perf_counter() - t0
    if length:
        episodes.append((base.design.copy(), int(base.task), length))
    return len(actions) / elapsed, episodes


def _raw_loop(
    episodes: list[tuple[np.ndarray, int, int]],
    actions: np.ndarray,
    api: bool = False,
) -> float:
    """The same scenes stepped raw; scene building is timed, as in the env loop.

    With ``api=False`` (the floor) the loop makes the Chipmunk calls the env makes
    (``cpBodySetVelocity``, ``cpSpaceStep``) and nothing else; with ``api=True`` it
    uses pymunk's public API (``basket.velocity = ...``, ``space.step``), as a raw
    pymunk script would.
    """
    env = Catch(disturbance_sigma=0.0)
    h, substeps = DT / env.substeps, env.substeps
    values = actions[:, 0].astype(np.float64).tolist()
    i = 0
    t0 = time.perf_counter()
    for design, task, length in episodes:
        env._build_scene(design, task)
        env.object.velocity = (10.0, 0.0)
        if api:
            step, basket = env.space.step, env.basket
            for a in values[i : i + length]:
                basket.velocity = (MAX_SPEED * a, 0.0)
                for _ in range(substeps):
                    step(h)
        else:
            sp, bp = env._sp, env._bp
            for a in values[i : i + length]:
                _set_velocity(bp, (MAX_SPEED * a, 0.0))
                for _ in range(substeps):
                    _space_step(sp, h)
        i += length
    return i / (time.perf_counter() - t0)


def _reset_cost(seed: int, n: int = 500) -> float:
    """Microseconds per ``reset`` with a new random design and task every time."""
    env = Catch()
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    designs = Catch.design_space.sample(rng, n)
    tasks = rng.integers(0, 2, n)
    t0 = time.perf_counter()
    for d, t in zip(designs, tasks, strict=True):
        env.reset(options={"design": d, "task": int(t)})
    return (time.perf_counter() - t0) / n * 1e6


def run(n_steps: int = 20000, repeats: int = 3, seed: int = 0) -> dict[str, Any]:
    """Measure steps/s of the raw scene, the env and the gymnasium-made env.

    Args:
        n_steps: Control steps per loop and repetition.
        repeats: Repetitions; each figure is the median.
        seed: Seed of the actions and of the env's resets.

    Returns:
        Medians in steps/s (``raw``, ``env``, ``env_sigma0``, ``gym``), the cost of a
        reset with a new design in microseconds (``reset_us``), the ratios
        ``env_sigma0 / raw`` and ``env / raw``, the per-repetition values under
        ``runs``, and the mean episode length.
    """
    actions = (
        np.random.default_rng(seed).uniform(-1, 1, (n_steps, 1)).astype(np.float32)
    )
    runs: dict[str, list[float]] = {
        "raw": [],
        "raw_api": [],
        "env": [],
        "env_sigma0": [],
        "gym": [],
        "reset_us": [],
    }
    mean_len = 0.0
    for _ in range(repeats):
        fps, episodes = _env_loop(Catch(disturbance_sigma=0.0), actions, seed)
        runs["env_sigma0"].append(fps)
        runs["raw"].append(_raw_loop(episodes, actions))
        runs["raw_api"].append(_raw_loop(episodes, actions, api=True))
        mean_len = n_steps / max(1, len(episodes))
        runs["env"].append(_env_loop(Catch(), actions, seed)[0])
        made = gym.make("codesign/Catch-v0", disable_env_checker=True)
        runs["gym"].append(_env_loop(made, actions, seed)[0])
        runs["reset_us"].append(_reset_cost(seed))
    med = {k: statistics.median(v) for k, v in runs.items()}
    return {
        **med,
        "ratio_env_sigma0_over_raw": med["env_sigma0"] / med["raw"],
        "ratio_env_over_raw": med["env"] / med["raw"],
        "ratio_env_over_raw_api": med["env"] / med["raw_api"],
        "mean_episode_length": mean_len,
        "n_steps": n_steps,
        "repeats": repeats,
        "runs": runs,
    }


if __name__ == "__main__":
    r = run()
    print(
        f"Catch, {r['n_steps']} steps x {r['repeats']} repetitions (median), "
        f"mean episode length {r['mean_episode_length']:.0f} steps"
    )
    print(f"  raw scene (Chipmunk)   {r['raw']:>9.0f} steps/s")
    print(f"  raw scene (pymunk API) {r['raw_api']:>9.0f} steps/s")
    print(f"  Catch env, sigma=0     {r['env_sigma0']:>9.0f} steps/s")
    print(f"  Catch env, sigma=0.5   {r['env']:>9.0f} steps/s")
    print(f"  gymnasium.make         {r['gym']:>9.0f} steps/s")
    print(f"  ratio env(sigma=0)/raw {r['ratio_env_sigma0_over_raw']:.2f}")
    print(f"  ratio env(sigma=0.5)/raw {r['ratio_env_over_raw']:.2f}")
    print(f"  ratio env(sigma=0.5)/raw_api {r['ratio_env_over_raw_api']:.2f}")
    print(f"  reset with a new design {r['reset_us']:>8.0f} us")
