"""Throughput of the VPush environment against its own pymunk scene stepped raw.

Measures, each as the median of 3 repetitions, with actions drawn up front and a random
design and task per episode (episodes of 480 control steps, the registered limit):

* ``raw``: the env's pymunk scene stepped by hand: the same bodies and constraints,
  the same 5 substeps of 1/240 s, the same velocity setting (tool frame to world
  frame, limited at the border) and the same per-substep disturbance force, and
  nothing else (no observation, reward, robustness or base-class bookkeeping);
* ``raw_api``: the same scene and calls through pymunk's public API (``Body``
  properties, ``Space.step``), as a raw pymunk script would step it;
* ``direct``: ``VPush.step`` called directly;
* ``make``: ``gymnasium.make("codesign/VPush-v0", disable_env_checker=True)`` (adds the
  TimeLimit and OrderEnforcing wrappers; resets included, as a training loop sees it);
* ``reset``: one ``reset()`` with a random design and task (builds a fresh space);
* ``design_change``: replacing the two finger shapes of a live space.

Run ``python benchmarks/env_steps_vpush.py [n_steps]``.
"""

from __future__ import annotations

import math
import statistics
import sys
import time

import gymnasium as gym
import numpy as np

import codesign  # noqa: F401  (registers the environments)
from codesign.envs import vpush
from codesign.envs.vpush import VPush

EPISODE_STEPS = 480


def _actions(n_steps: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, (n_steps, 3)).astype(np.float32)


def _raw_rate(n_steps: int, seed: int) -> float:
    """Control steps/s of the bare scene (resets excluded from the timing).

    The tool velocity is set exactly as ``VPush.step`` sets it (tool frame to world
    frame, limited at the workspace border), so the bodies move the same way and the
    physics costs the same; only the observation, reward, robustness and the
    base-class bookkeeping are left out.
    """
    env = VPush()
    env.reset(seed=seed)
    actions = _actions(n_steps, seed).astype(np.float64).tolist()
    rng, sigma = env.np_random, env.disturbance_sigma
    step, set_force = vpush._space_step, vpush._set_force
    set_vel, set_ang = vpush._set_velocity, vpush._set_angular_velocity
    get_pos, get_angle = vpush._get_position, vpush._get_angle
    dt, v_max, w_max = vpush.PHYSICS_DT, vpush.MAX_LINEAR_SPEED, vpush.MAX_ANGULAR_SPEED
    (lo, hi), inv_t = vpush.WORKSPACE, 1.0 / vpush.CONTROL_DT
    elapsed, done = 0.0, 0
    while done < n_steps:
        chunk = actions[done : done + EPISODE_STEPS]
        sp, tp, op = env._sp, env._tp, env._op
        t0 = time.perf_counter()
        for a0, a1, a2 in chunk:
            th = get_angle(tp)
            c, s = math.cos(th), math.sin(th)
            vx, vy = (c * a0 - s * a1) * v_max, (s * a0 + c * a1) * v_max
            p = get_pos(tp)
            vx = min(max(vx, (lo - p.x) * inv_t), (hi - p.x) * inv_t)
            vy = min(max(vy, (lo - p.y) * inv_t), (hi - p.y) * inv_t)
            set_vel(tp, (vx, vy))
            set_ang(tp, a2 * w_max)
            eps = rng.normal(0.0, sigma, 10).tolist()
            for k in range(0, 10, 2):
                set_force(op, (eps[k], eps[k + 1]))
                step(sp, dt)
        elapsed += time.perf_counter() - t0
        done += len(chunk)
        env.reset()
    return n_steps / elapsed


def _raw_api_rate(n_steps: int, seed: int) -> float:
    """As :func:`_raw_rate`, through pymunk's public API (``Body`` properties and
    ``Space.step``), as a raw pymunk script would step the scene."""
    env = VPush()
    env.reset(seed=seed)
    actions = _actions(n_steps, seed).astype(np.float64).tolist()
    rng, sigma = env.np_random, env.disturbance_sigma
    dt, v_max, w_max = vpush.PHYSICS_DT, vpush.MAX_LINEAR_SPEED, vpush.MAX_ANGULAR_SPEED
    (lo, hi), inv_t = vpush.WORKSPACE, 1.0 / vpush.CONTROL_DT
    elapsed, done = 0.0, 0
    while done < n_steps:
        chunk = actions[done : done + EPISODE_STEPS]
        space, tool, obj = env._space, env._tool, env._obj
        t0 = time.perf_counter()
        for a0, a1, a2 in chunk:
            th = tool.angle
            c, s = math.cos(th), math.sin(th)
            vx, vy = (c * a0 - s * a1) * v_max, (s * a0 + c * a1) * v_max
            px, py = tool.position
            vx = min(max(vx, (lo - px) * inv_t), (hi - px) * inv_t)
            vy = min(max(vy, (lo - py) * inv_t), (hi - py) * inv_t)
            tool.velocity = (vx, vy)
            tool.angular_velocity = a2 * w_max
            eps = rng.normal(0.0, sigma, 10).tolist()
            for k in range(0, 10, 2):
                obj.force = (eps[k], eps[k + 1])
                space.step(dt)
        elapsed += time.perf_counter() - t0
        done += len(chunk)
        env.reset()
    return n_steps / elapsed


def _direct_rate(n_steps: int, seed: int) -> float:
    """Control steps/s of ``VPush.step`` (resets excluded from the timing)."""
    env = VPush()
    env.reset(seed=seed)
    actions = _actions(n_steps, seed)
    elapsed, done = 0.0, 0
    while done < n_steps:
        chunk = actions[done : done + EPISODE_STEPS]
        t0 = time.perf_counter()
        for a in chunk:
            if env.step(a)[2]:
                break
        elapsed += time.perf_counter() - t0
        done += len(chunk)
        env.reset()
    return n_steps / elapsed


def _make_rate(n_steps: int, seed: int) -> float:
    """Control steps/s through ``gymnasium.make`` (resets included)."""
    env = gym.make("codesign/VPush-v0", disable_env_checker=True)
    env.reset(seed=seed)
    actions = _actions(n_steps, seed)
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return n_steps / (time.perf_counter() - t0)


def _reset_cost(n_resets: int, seed: int) -> float:
    """Seconds per ``reset()`` with a random design and task."""
    env = VPush()
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for _ in range(n_resets):
        env.reset()
    return (time.perf_counter() - t0) / n_resets


def _design_change_cost(n_changes: int, seed: int) -> float:
    """Seconds to replace the two finger shapes in a live space."""
    env = VPush()
    env.reset(seed=seed)
    alphas = np.random.default_rng(seed).uniform(
        vpush.ALPHA_MIN, vpush.ALPHA_MAX, n_changes
    )
    t0 = time.perf_counter()
    for alpha in alphas.tolist():
        env._set_design(alpha)
    return (time.perf_counter() - t0) / n_changes


def run(n_steps: int = 20000) -> dict[str, float]:
    """Median of 3 repetitions of every measurement (see the module docstring).

    Returns:
        ``raw_steps_per_s``, ``direct_steps_per_s``, ``make_steps_per_s``,
        ``raw_api_steps_per_s``, ``ratio_direct_to_raw``, ``ratio_direct_to_raw_api``,
        ``reset_s``, ``design_change_s``.
    """
    n_resets = max(50, n_steps // 100)
    reps: dict[str, list[float]] = {
        k: [] for k in ("raw", "raw_api", "direct", "make", "reset", "design")
    }
    for rep in range(3):
        reps["raw"].append(_raw_rate(n_steps, rep))
        reps["raw_api"].append(_raw_api_rate(n_steps, rep))
        reps["direct"].append(_direct_rate(n_steps, rep))
        reps["make"].append(_make_rate(n_steps, rep))
        reps["reset"].append(_reset_cost(n_resets, rep))
        reps["design"].append(_design_change_cost(n_resets, rep))
    med = {k: statistics.median(v) for k, v in reps.items()}
    return {
        "raw_steps_per_s": med["raw"],
        "raw_api_steps_per_s": med["raw_api"],
        "direct_steps_per_s": med["direct"],
        "make_steps_per_s": med["make"],
        "ratio_direct_to_raw": med["direct"] / med["raw"],
        "ratio_direct_to_raw_api": med["direct"] / med["raw_api"],
        "reset_s": med["reset"],
        "design_change_s": med["design"],
    }


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 20000
    result = run(n)
    print(f"VPush, {n} control steps x 3 repetitions (medians)")
    print(f"  raw (Chipmunk)   : {result['raw_steps_per_s']:10.0f} steps/s")
    print(f"  raw (pymunk API) : {result['raw_api_steps_per_s']:10.0f} steps/s")
    print(f"  VPush.step       : {result['direct_steps_per_s']:10.0f} steps/s")
    print(f"  gymnasium.make   : {result['make_steps_per_s']:10.0f} steps/s")
    print(f"  ratio direct/raw : {result['ratio_direct_to_raw']:10.2f}")
    print(f"  ratio direct/api : {result['ratio_direct_to_raw_api']:10.2f}")
    print(f"  reset            : {result['reset_s'] * 1e6:10.1f} µs")
    print(f"  design change    : {result['design_change_s'] * 1e6:10.1f} µs")
