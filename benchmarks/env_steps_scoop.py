"""Throughput of the Scoop environment against its own pybullet scene stepped raw.

Measures, each as the median of ``repeats`` runs, with random actions drawn up front
and a random design and task per episode (episodes end on termination or at the
registered 200 steps; resets are timed separately, not inside the step rates):

* ``raw``: the env's physics core alone, ``Scoop._advance``: the same table, gripper
  and cube, joint-target update, motors and 36 substeps of 1/720 s, and nothing else
  (no observation, reward, contact queries, energy margin, disturbance draw, action
  log or base-class bookkeeping);
* ``direct``: ``Scoop.step`` called directly (default disturbance σ_ε = 0.1);
* ``make``: through ``gymnasium.make("codesign/Scoop-v0", disable_env_checker=True)``
  (adds the TimeLimit and OrderEnforcing wrappers);
* ``scripted`` and ``scripted_no_em``: the scripted controller's episodes (the cube is
  held for a good part of them, so energy-margin estimates run at their default rate),
  and the same with estimates switched off (``robustness_every`` beyond the episode);
* ``reset_same_design_ms`` / ``reset_new_design_ms``: a reset (``resetSimulation`` and
  the scene rebuilt) with a cached / a new tip shape;
* ``policy_ms_per_step`` / ``policy_no_em_ms_per_step``: rollouts of the shipped Scoop
  policy (which lifts the cube, so estimates run at their default rate) through
  :class:`~codesign.policy.PolicyEvaluator`, with q_rob and with ``robustness=False``
  (the env's ``robustness_off_kwargs``, as w_rob = 0 trainings and w = 1 scoring use);
  policy calls included, same rollouts (asserted);
* ``energy_margin_K*_ms``: one estimate from a cube held in a closed scoop, for
  K = 1, 4, 16 (default σ_em and T_max; the shadow world's rebuild is included), and
  the mean escape time it saw (samples that escape early are cheaper).

All times are process CPU time (``time.process_time``): the machine is shared, and
wall-clock rates moved by 2x between runs. Random actions rarely lift the cube, so
``direct`` and ``make`` contain almost no estimates; ``scripted`` shows their cost.
Run ``python benchmarks/env_steps_scoop.py``.
"""

from __future__ import annotations

import statistics
import sys
import time
from typing import Any

import gymnasium as gym
import numpy as np

import codesign  # noqa: F401  (registers the environments)
from codesign.envs import scoop
from codesign.envs.scoop import Scoop

ENV_ID = "codesign/Scoop-v0"
EPISODE_STEPS = 200


def _actions(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, (n, 4)).astype(np.float32)


def _step_loop(env: gym.Env, actions: np.ndarray, seed: int) -> float:
    """Control steps/s of ``env.step`` over ``actions`` (resets not timed)."""
    env.reset(seed=seed)
    elapsed, length = 0.0, 0
    for a in actions:
        t0 = time.process_time()
        _, _, terminated, truncated, _ = env.step(a)
        elapsed += time.process_time() - t0
        length += 1
        if terminated or truncated or length >= EPISODE_STEPS:
            env.reset()
            length = 0
    return len(actions) / elapsed


def _raw_loop(actions: np.ndarray, seed: int) -> float:
    """Control steps/s of the physics core alone, episodes as long as the limit."""
    env = Scoop(disturbance_sigma=0.0)
    env.reset(seed=seed)
    advance = env._advance
    elapsed = 0.0
    for i in range(0, len(actions), EPISODE_STEPS):
        chunk = actions[i : i + EPISODE_STEPS].astype(np.float64)
        t0 = time.process_time()
        for a in chunk:
            advance(a)
        elapsed += time.process_time() - t0
        env.reset()
    env.close()
    return len(actions) / elapsed


def _scripted_loop(n_episodes: int, seed: int, **kwargs: Any) -> tuple[float, float]:
    """Control steps/s and success rate of the scripted controller's episodes."""
    env = Scoop(**kwargs)
    ctrl = env.scripted_controller()
    steps, wins, elapsed = 0, 0, 0.0
    for episode in range(n_episodes):
        env.reset(seed=seed + episode)
        ctrl.reset(env)
        for _ in range(EPISODE_STEPS):
            t0 = time.process_time()
            *_, terminated, _, info = env.step(ctrl.act(env))
            elapsed += time.process_time() - t0
            steps += 1
            if terminated:
                break
        wins += bool(info["is_success"])
    env.close()
    return steps / elapsed, wins / n_episodes


def _reset_costs(n: int, seed: int) -> dict[str, float]:
    """Median ms of a reset with a cached tip shape and with a new one."""
    env = Scoop()
    rng = np.random.default_rng(seed)
    design = env.design_space.sample(rng)
    env.reset(seed=seed, options={"design": design})
    same, new = [], []
    for _ in range(n):
        t0 = time.process_time()
        env.reset(options={"design": design})
        same.append(time.process_time() - t0)
    for _ in range(n):
        d = env.design_space.sample(rng)
        t0 = time.process_time()
        env.reset(options={"design": d})
        new.append(time.process_time() - t0)
    env.close()
    return {
        "reset_same_design_ms": statistics.median(same) * 1e3,
        "reset_new_design_ms": statistics.median(new) * 1e3,
    }


def _policy_costs(n_rollouts: int, seed: int) -> dict[str, float]:
    """CPU ms per step of a trained policy's rollouts, with and without q_rob."""
    import torch

    from codesign.policy import PolicyEvaluator, UniversalPolicy

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    policy = UniversalPolicy.pretrained(ENV_ID)
    rng = np.random.default_rng(seed)
    jobs = [
        (Scoop.design_space.sample(rng), float(rng.uniform(0.01, 0.02)), i)
        for i in range(n_rollouts)
    ]
    out: dict[str, float] = {}
    lengths = {}
    for name, robustness in (("policy", True), ("policy_no_em", False)):
        ev = PolicyEvaluator(policy, n_envs=8, robustness=robustness)
        ev.run(jobs[:8])  # warm-up: envs built, torch initialised
        t0 = time.process_time()
        rollouts = ev.run(jobs)
        elapsed = time.process_time() - t0
        ev.close()
        lengths[name] = [(r.length, r.success) for r in rollouts]
        steps = sum(r.length for r in rollouts)
        out[f"{name}_ms_per_step"] = elapsed / steps * 1e3
        out[f"{name}_success"] = float(np.mean([r.success for r in rollouts]))
    torch.set_num_threads(threads)
    if lengths["policy"] != lengths["policy_no_em"]:
        raise RuntimeError("the rollouts without q_rob differ from those with it")
    out["policy_over_no_em"] = (
        out["policy_ms_per_step"] / out["policy_no_em_ms_per_step"]
    )
    return out


def held_in_closed_scoop(design: tuple[float, float] = (0.04, 30.0)) -> Scoop:
    """A Scoop whose cube (1.5 cm) rests in a closed scoop, the hand 15 cm up."""
    env = Scoop(disturbance_sigma=0.0)
    env.reset(seed=0, options={"design": np.array(design), "task": 0.015})
    scene = env._scene
    c = scene.client
    turn = design[1] * (design[0] - scoop.CHISEL_LENGTH)
    tip = float(np.clip(1.4 - turn, 0.0, 1.5))
    finger = scoop.FINGER_MOUNT_X - scoop._tip_reach(scene.arc, tip)
    finger -= scoop.TIP_CLEARANCE / 2
    q = [0.15, 0.0, finger, tip, finger, tip]
    for j, v in zip(scoop._JOINTS, q, strict=True):
        c.resetJointState(scene.gripper, j, v, 0.0)
    env._target = np.array([0.15, 0.0, finger, tip])
    scene.set_motors(env._target, np.zeros(4))
    low = 0.15 - scoop.HAND_TO_TIP_JOINT - scoop._tip_depth(scene.arc, tip)
    c.resetBasePositionAndOrientation(scene.cube, [0, 0, low + 0.02], [0, 0, 0, 1])
    for _ in range(15):
        env._step_sim(np.zeros(4), estimate=False)
    if not scene.held():
        raise RuntimeError("the benchmark's cube is not held")
    return env


def _energy_margin_costs(ks: tuple[int, ...], n: int) -> dict[str, float]:
    env = held_in_closed_scoop()
    out: dict[str, float] = {}
    for k in ks:
        times, taus = [], []
        for i in range(n):
            t0 = time.process_time()
            result = env.energy_margin(n_samples=k, rng=np.random.default_rng(i))
            times.append(time.process_time() - t0)
            taus.append(float(result.escape_steps.mean()))
        out[f"energy_margin_K{k}_ms"] = statistics.median(times) * 1e3
        out[f"energy_margin_K{k}_mean_tau_steps"] = float(np.mean(taus))
    t0 = time.process_time()
    for _ in range(n):
        env._prepare_shadow()
    out["shadow_rebuild_ms"] = (time.process_time() - t0) / n * 1e3
    env.close()
    return out


def run(
    n_steps: int = 2000, repeats: int = 3, seed: int = 0, n_episodes: int = 6
) -> dict[str, Any]:
    """Run the benchmark and return the medians (see the module docstring).

    Args:
        n_steps: Random-action control steps per loop and repeat.
        repeats: Repetitions; every figure is their median.
        seed: Seed of the actions and of the episodes.
        n_episodes: Scripted episodes per repeat.

    Returns:
        Rates in control steps/s, the ratios to ``raw``, reset and energy-margin
        costs in ms, and the physics settings.
    """
    actions = _actions(n_steps, seed)
    rows: dict[str, list[float]] = {}
    for r in range(repeats):
        rows.setdefault("raw_steps_per_s", []).append(_raw_loop(actions, seed + r))
        env = Scoop()
        rows.setdefault("direct_steps_per_s", []).append(
            _step_loop(env, actions, seed + r)
        )
        env.close()
        genv = gym.make(ENV_ID, disable_env_checker=True)
        rows.setdefault("make_steps_per_s", []).append(
            _step_loop(genv, actions, seed + r)
        )
        genv.close()
        rate, wins = _scripted_loop(n_episodes, seed + 100 * r, disturbance_sigma=0.0)
        rows.setdefault("scripted_steps_per_s", []).append(rate)
        rows.setdefault("scripted_success", []).append(wins)
        rate, _ = _scripted_loop(
            n_episodes, seed + 100 * r, disturbance_sigma=0.0, robustness_every=10**6
        )
        rows.setdefault("scripted_no_em_steps_per_s", []).append(rate)
    out: dict[str, Any] = {k: statistics.median(v) for k, v in rows.items()}
    out["direct_over_raw"] = out["direct_steps_per_s"] / out["raw_steps_per_s"]
    out["make_over_raw"] = out["make_steps_per_s"] / out["raw_steps_per_s"]
    out["scripted_over_no_em"] = (
        out["scripted_steps_per_s"] / out["scripted_no_em_steps_per_s"]
    )
    out.update(_reset_costs(20, seed))
    out.update(_energy_margin_costs((1, 4, 16), repeats))
    out.update(_policy_costs(32, seed))
    probe = Scoop()
    out.update(
        n_steps=n_steps,
        repeats=repeats,
        substeps=scoop.SUBSTEPS,
        physics_dt_s=scoop.TIME_STEP,
        solver_iterations=scoop.SOLVER_ITERATIONS,
        robustness_horizon=probe.robustness_horizon,
        robustness_sigma=probe.robustness_sigma,
    )
    probe.close()
    return out


if __name__ == "__main__":
    result = run(int(sys.argv[1]) if len(sys.argv) > 1 else 2000)
    for key, value in result.items():
        text = f"{value:.4g}" if isinstance(value, float) else str(value)
        print(f"{key:34s} {text}")
