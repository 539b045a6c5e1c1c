"""Throughput of the Panda UPush environment against its own pybullet scene stepped raw.

Measures, each as the median of ``repeats`` runs, with random actions drawn up front
and a random design and task per episode (episodes end on termination or at the
registered 300 steps; resets are timed separately, not inside the step rates):

* ``raw``: the env's physics core alone, ``PandaUPush._advance``: the same arm, tool,
  object, IK, friction motors, 10 substeps and state read-back, and nothing else (no
  observation, reward, partial caging score, disturbance draw, action log or
  base-class bookkeeping). Calling the env's own method keeps one source of truth for
  the physics;
* ``direct``: ``PandaUPush.step`` called directly (default disturbance σ = 1.8 N);
* ``make``: through ``gymnasium.make("codesign/PandaUPush-v0",
  disable_env_checker=True)`` (adds the TimeLimit and OrderEnforcing wrappers);
* ``reset_same_design``: ``reset`` with a fixed design (cached tool shape; tool and
  object bodies are re-created every episode);
* ``reset_new_design``: ``reset`` with a fresh random design (a new compound shape);
* ``world_reset``: ``resetSimulation`` and reloading the arm, which frees the tool
  shapes pybullet never frees (once per ``SHAPE_BUDGET`` designs);
* tracking: how far the hand (the IK solution's forward kinematics) lands from the
  commanded target, and how far the tool trails the hand, over random actions;
* physics quality of the default step (10 substeps of 10 ms, 20 solver iterations)
  against a fine one (40 of 2.5 ms, 50 iterations) over scripted pushes: success rates,
  the object's final position when the fine run's actions are replayed open loop, and
  the deepest tool-object penetration.

Rates are reported in wall-clock time and in this process's CPU time (the machine is
shared; CPU time is the steadier per-core figure).
Run ``python benchmarks/env_steps_panda_upush.py [n_steps]``.
"""

from __future__ import annotations

import math
import statistics
import sys
import time
from typing import Any

import gymnasium as gym
import numpy as np

import codesign  # noqa: F401  (registers the environments)
from codesign.envs import panda_upush
from codesign.envs._bullet import pybullet as pb
from codesign.envs.panda_upush import PandaUPush

EPISODE_STEPS = 300
ENV_ID = "codesign/PandaUPush-v0"


def _actions(n_steps: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, (n_steps, 3)).astype(np.float32)


def _step_loop(env: gym.Env, actions: np.ndarray, seed: int) -> tuple[float, float]:
    """Control steps/s (wall, CPU) of ``env.step``, resets excluded."""
    env.reset(seed=seed)
    wall = cpu = 0.0
    length = 0
    for a in actions:
        w0, c0 = time.perf_counter(), time.process_time()
        _, _, terminated, truncated, _ = env.step(a)
        wall += time.perf_counter() - w0
        cpu += time.process_time() - c0
        length += 1
        if terminated or truncated or length >= EPISODE_STEPS:
            env.reset()
            length = 0
    return len(actions) / wall, len(actions) / cpu


def _raw_loop(actions: np.ndarray, seed: int) -> tuple[float, float]:
    """Control steps/s of the physics core alone, episodes as long as the limit."""
    env = PandaUPush(disturbance_sigma=0.0)
    env.reset(seed=seed)
    advance = env._advance
    wall = cpu = 0.0
    for i in range(0, len(actions), EPISODE_STEPS):
        chunk = actions[i : i + EPISODE_STEPS].astype(np.float64)
        w0, c0 = time.perf_counter(), time.process_time()
        for a in chunk:
            advance(a, None)
        wall += time.perf_counter() - w0
        cpu += time.process_time() - c0
        env.reset()
    env.close()
    return len(actions) / wall, len(actions) / cpu


def _tracking(actions: np.ndarray, seed: int) -> dict[str, float]:
    """Hand-to-target and tool-to-hand distances over random-action episodes."""
    env = PandaUPush()
    env.reset(seed=seed)
    hand_err, tool_lag, heading_err, all_err = [], [], [], []
    T = panda_upush.CONTROL_PERIOD
    length = 0
    for a in actions:
        x, y, h = env.hand_pose
        c, s = math.cos(h), math.sin(h)
        vf, vl = a[0] * panda_upush.MAX_SPEED, a[1] * panda_upush.MAX_SPEED
        tx, ty = x + (c * vf - s * vl) * T, y + (s * vf + c * vl) * T
        th = h + a[2] * panda_upush.MAX_YAW_RATE * T
        _, _, terminated, truncated, _ = env.step(a)
        hx, hy, hh = env.hand_pose
        all_err.append(math.hypot(hx - tx, hy - ty))
        # The core of the workspace; its corners and the strip near the base are
        # beyond the arm's reach at this height (reported separately as the max).
        if 0.3 <= tx <= 0.65 and abs(ty) <= 0.3:
            hand_err.append(math.hypot(hx - tx, hy - ty))
            heading_err.append(abs(hh - th))
        tool_lag.append(math.hypot(*(env.tool_pose[:2] - env.hand_pose[:2])))
        length += 1
        if terminated or truncated or length >= EPISODE_STEPS:
            env.reset()
            length = 0
    env.close()
    mm = 1e3
    return {
        "hand_error_median_mm": float(np.median(hand_err) * mm),
        "hand_error_p99_mm": float(np.percentile(hand_err, 99) * mm),
        "hand_error_max_anywhere_mm": float(np.max(all_err) * mm),
        "heading_error_p99_deg": float(np.degrees(np.percentile(heading_err, 99))),
        "tool_lag_median_mm": float(np.median(tool_lag) * mm),
        "tool_lag_max_mm": float(np.max(tool_lag) * mm),
    }


def _physics_quality(episodes_per_task: int, seed: int) -> dict[str, float]:
    """The default physics step against a fine one, over scripted pushes (σ = 0)."""
    fine = PandaUPush(disturbance_sigma=0.0, substeps=40, solver_iterations=50)
    default = PandaUPush(disturbance_sigma=0.0)
    out: dict[str, list[float]] = {"fine": [], "default": [], "dev": [], "pen": []}
    for env, name in ((fine, "fine"), (default, "default")):
        ctrl = env.scripted_controller()
        for task in range(env.task_space.n_tasks):
            for ep in range(episodes_per_task):
                env.reset(seed=seed + ep, options={"task": task})
                ctrl.reset(env)
                actions = []
                for _ in range(EPISODE_STEPS):
                    actions.append(ctrl.act(env))
                    _, _, terminated, _, info = env.step(actions[-1])
                    contacts = pb.getContactPoints(
                        env._tool_body, env._object_body, physicsClientId=env.client_id
                    )
                    if name == "default" and contacts:
                        out["pen"].append(-min(c[8] for c in contacts))
                    if terminated:
                        break
                out[name].append(float(info["is_success"]))
                if name == "fine":  # replay these actions open loop, default step
                    end = env.object_pose[:2]
                    default.reset(seed=seed + ep, options={"task": task})
                    for a in actions:
                        default.step(a)
                    out["dev"].append(float(np.hypot(*(default.object_pose[:2] - end))))
    fine.close()
    default.close()
    return {
        "quality_success_fine": float(np.mean(out["fine"])),
        "quality_success_default": float(np.mean(out["default"])),
        "quality_open_loop_dev_median_mm": float(np.median(out["dev"]) * 1e3),
        "quality_open_loop_dev_p90_mm": float(np.percentile(out["dev"], 90) * 1e3),
        "quality_penetration_max_mm": float(max(out["pen"]) * 1e3),
    }


def _reset_costs(n: int, seed: int) -> dict[str, float]:
    """Median seconds of a reset with a fixed design, a new design, a world reset."""
    env = PandaUPush()
    rng = np.random.default_rng(seed)
    design = env.design_space.sample(rng)
    env.reset(seed=seed, options={"design": design})
    same, new, world = [], [], []
    for i in range(n):
        t0 = time.perf_counter()
        env.reset(options={"design": design, "task": i % 5})
        same.append(time.perf_counter() - t0)
    for _ in range(n):
        d = env.design_space.sample(rng)
        t0 = time.perf_counter()
        env.reset(options={"design": d})
        new.append(time.perf_counter() - t0)
    for _ in range(max(3, n // 10)):
        t0 = time.perf_counter()
        env._reset_world()
        world.append(time.perf_counter() - t0)
    env.close()
    return {
        "reset_same_design_ms": statistics.median(same) * 1e3,
        "reset_new_design_ms": statistics.median(new) * 1e3,
        "world_reset_ms": statistics.median(world) * 1e3,
    }


def run(n_steps: int = 3000, repeats: int = 3, seed: int = 0) -> dict[str, Any]:
    """Run the benchmark and return the medians (see the module docstring).

    Args:
        n_steps: Control steps per loop and repeat.
        repeats: Repetitions; every figure is their median.
        seed: Seed of the actions and of the episodes.

    Returns:
        Rates in control steps/s (``*_steps_per_s`` wall clock, ``*_cpu_steps_per_s``
        process CPU time), the overhead ratios env/raw, reset costs in ms and the
        tracking errors in mm / degrees.
    """
    actions = _actions(n_steps, seed)
    rows: dict[str, list[float]] = {}

    def add(name: str, rates: tuple[float, float]) -> None:
        rows.setdefault(f"{name}_steps_per_s", []).append(rates[0])
        rows.setdefault(f"{name}_cpu_steps_per_s", []).append(rates[1])

    for r in range(repeats):
        add("raw", _raw_loop(actions, seed + r))
        env = PandaUPush()
        add("direct", _step_loop(env, actions, seed + r))
        env.close()
        genv = gym.make(ENV_ID, disable_env_checker=True)
        add("make", _step_loop(genv, actions, seed + r))
        genv.close()
    out: dict[str, Any] = {k: statistics.median(v) for k, v in rows.items()}
    out["direct_over_raw"] = out["direct_cpu_steps_per_s"] / out["raw_cpu_steps_per_s"]
    out["make_over_raw"] = out["make_cpu_steps_per_s"] / out["raw_cpu_steps_per_s"]
    out.update(_reset_costs(30, seed))
    out.update(_tracking(actions, seed))
    out.update(_physics_quality(8, seed + 500))
    probe = PandaUPush()
    out.update(
        n_steps=n_steps,
        repeats=repeats,
        substeps=probe.substeps,
        physics_dt_s=probe.physics_dt,
        solver_iterations=probe.solver_iterations,
    )
    probe.close()
    return out


if __name__ == "__main__":
    result = run(int(sys.argv[1]) if len(sys.argv) > 1 else 3000)
    for key, value in result.items():
        text = f"{value:.4g}" if isinstance(value, float) else str(value)
        print(f"{key:28s} {text}")
