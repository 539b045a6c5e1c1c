"""Catch-specific tests (the registry-wide contract is in test_contract.py)."""

from __future__ import annotations

import math
import pickle

import gymnasium as gym
import numpy as np
import pytest

import codesign  # noqa: F401  (registers the environments)
from codesign.envs.catch import (
    BASKET_Y,
    GRAVITY,
    OBJECT_SIZE,
    ROBUSTNESS_SLACK,
    WALL_THICKNESS,
    Catch,
)
from codesign.robustness.energy_bounded import energy_bounded_score

DESIGN = np.array([8.0, 7.0, 9.0, 2.0, 2.4])


def scripted_episode(env: Catch, seed: int, task: int, design=None) -> dict:
    ctrl = env.scripted_controller()
    options = {"task": task} if design is None else {"task": task, "design": design}
    env.reset(seed=seed, options=options)
    ctrl.reset(env)
    for _ in range(300):
        _, _, terminated, truncated, info = env.step(ctrl.act(env))
        if terminated or truncated:
            break
    return info


def success_rate(sigma: float, task: int, n: int = 100) -> float:
    env = Catch(disturbance_sigma=sigma)
    return sum(scripted_episode(env, seed, task)["is_success"] for seed in range(n)) / n


@pytest.mark.parametrize("task", [0, 1])
def test_scripted_controller_success_and_disturbance(task: int) -> None:
    calm = success_rate(0.0, task)
    disturbed = success_rate(0.5, task)
    assert calm >= 0.5
    assert calm >= 0.9  # measured 0.99 for both tasks
    assert disturbed < calm - 0.03  # the disturbance is real (measured ≈ 0.91)


def test_basket_geometry_equals_the_design() -> None:
    env = Catch()
    rng = np.random.default_rng(3)
    for design in [DESIGN, *Catch.design_space.sample(rng, 5)]:
        env.reset(seed=0, options={"design": design})
        l1, l2, l3, a1, a2 = design
        bx, by = env.basket.position
        assert by == BASKET_Y
        tip_l, hinge_l, hinge_r, tip_r = env.basket_polygon()
        np.testing.assert_allclose(hinge_l, (bx - l1 / 2, by), atol=1e-12)
        np.testing.assert_allclose(hinge_r, (bx + l1 / 2, by), atol=1e-12)
        np.testing.assert_allclose(
            tip_r, (bx + l1 / 2 - l2 * math.cos(a1), by + l2 * math.sin(a1)), atol=1e-12
        )
        np.testing.assert_allclose(
            tip_l, (bx - l1 / 2 + l3 * math.cos(a2), by + l3 * math.sin(a2)), atol=1e-12
        )
        # The pymunk shapes themselves: three convex pieces with the design's lengths,
        # angles and wall thickness.
        base, right, left = (np.array(v) for v in env.basket_shape_vertices())
        for piece, length in ((base, l1), (right, l2), (left, l3)):
            edges = sorted(np.linalg.norm(piece - np.roll(piece, 1, axis=0), axis=1))
            np.testing.assert_allclose(edges, [WALL_THICKNESS] * 2 + [length] * 2)
        area = sum(s.area for s in env._basket_shapes)
        assert area == pytest.approx(WALL_THICKNESS * (l1 + l2 + l3), rel=1e-9)
        base_dir = np.subtract(hinge_r, hinge_l)
        for hinge, tip, alpha in ((hinge_r, tip_r, a1), (hinge_l, tip_l, a2)):
            side = np.subtract(tip, hinge)
            inward = -base_dir if hinge is hinge_r else base_dir
            cos = side @ inward / (np.linalg.norm(side) * np.linalg.norm(inward))
            assert math.acos(np.clip(cos, -1, 1)) == pytest.approx(alpha, abs=1e-9)
    # Changing back to an earlier design rebuilds exactly that geometry.
    env.reset(seed=0, options={"design": DESIGN})
    first = env.basket_shape_vertices()
    env.reset(seed=0, options={"design": Catch.design_space.high})
    env.reset(seed=0, options={"design": DESIGN})
    np.testing.assert_array_equal(first, env.basket_shape_vertices())


@pytest.mark.slow
def test_no_blow_up_over_random_designs_and_actions() -> None:
    """2,000 episodes over random designs and tasks, default disturbance.

    Half the episodes use i.i.d. uniform actions, half mix them with the scripted
    controller so that the object hits the basket hard and often.
    """
    env = Catch()
    ctrl = env.scripted_controller()
    rng = np.random.default_rng(0)
    caught = 0
    for episode in range(2000):
        obs, _ = env.reset(seed=episode)
        assert np.isfinite(obs).all()
        mix = 0.0 if episode % 2 == 0 else float(rng.uniform(0.3, 1.0))
        noise = rng.uniform(-1, 1, (300, 1))
        for t in range(300):
            a = noise[t] if mix == 0.0 else mix * ctrl.act(env) + (1 - mix) * noise[t]
            obs, reward, terminated, truncated, info = env.step(a)
            assert "physics_error" not in info
            assert np.isfinite(obs).all() and math.isfinite(reward)
            if terminated or truncated:
                break
        caught += info["is_success"]
    assert caught > 200  # contacts with the basket really happened


def test_robustness_matches_the_pure_score_in_world_frame() -> None:
    env = Catch(disturbance_sigma=0.0)
    ctrl = env.scripted_controller()
    env.reset(seed=1, options={"design": DESIGN, "task": "circle"})
    seen = []
    for _ in range(300):
        _, _, terminated, truncated, info = env.step(ctrl.act(env))
        expected = energy_bounded_score(
            env.basket_polygon(),
            tuple(env.object.position),
            OBJECT_SIZE,
            env.object.mass,
            max_height=Catch.max_escape_height,
            gravity=GRAVITY,
            slack=ROBUSTNESS_SLACK,
        )
        assert info["robustness"] == pytest.approx(expected.score, abs=1e-9)
        assert info["escape_energy"] == pytest.approx(expected.escape_energy, abs=1e-9)
        seen.append(info["robustness"])
        if terminated or truncated:
            break
    assert info["is_success"]
    # Resting on the base of this design, p1 = the lower side's height.
    lower = min(7.0 * math.sin(2.0), 9.0 * math.sin(2.4))
    assert seen[-1] == pytest.approx(lower / Catch.max_escape_height, abs=0.02)
    assert Catch.max_escape_height == 10.0


def test_success_needs_a_consecutive_hold() -> None:
    env = Catch(hold_steps=30)
    ctrl = env.scripted_controller()
    env.reset(seed=2, options={"design": DESIGN, "task": 1})
    inside = []
    for _ in range(300):
        _, _, terminated, truncated, info = env.step(ctrl.act(env))
        inside.append(info["in_basket"])
        if terminated or truncated:
            break
    assert info["is_success"] and info["reward_suc"] == 1.0
    assert all(inside[-30:])
    assert not any(all(inside[i : i + 30]) for i in range(len(inside) - 30)), (
        "success came later than the first 30-step hold"
    )


def test_landing_outside_the_basket_fails_on_table_contact() -> None:
    env = Catch(disturbance_sigma=0.0)
    env.reset(seed=0, options={"design": DESIGN, "task": 0})
    steps = 0
    terminated = truncated = False
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(np.zeros(1, np.float32))
        steps += 1
    assert terminated and not info["is_success"]
    assert env._contact["table"]
    assert 150 < steps < 200  # the fall from y = 50 takes about 2.9 s = 176 steps
    assert env.object.position.y == pytest.approx(4.5 + OBJECT_SIZE, abs=0.2)


def test_shaping_reward_telescopes_and_is_reset() -> None:
    env = Catch(disturbance_sigma=0.5)
    ctrl = env.scripted_controller()
    for seed in (3, 4):
        env.reset(seed=seed, options={"design": DESIGN})
        d0 = abs(env.touchdown_x - env.basket.position.x)
        total = 0.0
        for _ in range(300):
            _, _, terminated, truncated, info = env.step(ctrl.act(env))
            total += info["reward_int"]
            if terminated or truncated:
                break
        d_end = abs(env.touchdown_x - env.basket.position.x)
        assert total == pytest.approx((d0 - d_end) / env.distance_scale, abs=1e-9)
        # A catch ends with the object over the base: the sum is about d0/scale,
        # O(1), and starts afresh every episode (the reference carried it over).
        assert info["is_success"] and d_end < DESIGN[0] / 2
        assert 0.0 < total < 6.0


def test_default_weights_make_finishing_pay() -> None:
    """Never completing the hold cannot out-earn success (see the Rewards docs)."""
    env = gym.make("codesign/Catch-v0", disable_env_checker=True)
    base = env.unwrapped
    t_max = env.spec.max_episode_steps
    assert base.w_suc >= base.w_rob * (t_max - base.hold_steps)


def test_observation_is_scaled_and_float32() -> None:
    env = Catch()
    ctrl = env.scripted_controller()
    states = []
    for seed in range(10):
        obs, _ = env.reset(seed=seed)
        for _ in range(300):
            obs, _, terminated, truncated, _ = env.step(ctrl.act(env))
            states.append(obs)
            if terminated or truncated:
                break
    states = np.array(states)
    assert states.dtype == np.float32
    assert np.abs(states).max() < 3.0
    assert np.all(states[:, 13] <= 1.0)


def test_episode_does_not_depend_on_history() -> None:
    """A fresh space per episode: the same seed gives the same bits after other
    episodes (the evaluator relies on this for common random numbers)."""

    def trace(env: Catch, seed: int) -> np.ndarray:
        ctrl = env.scripted_controller()
        obs, _ = env.reset(seed=seed, options={"design": DESIGN, "task": 1})
        rows = [obs]
        for _ in range(300):
            obs, reward, terminated, truncated, _ = env.step(ctrl.act(env))
            rows.append(np.append(obs, reward))
            if terminated or truncated:
                break
        return np.concatenate(rows)

    fresh = trace(Catch(), 9)
    used = Catch()
    for seed in range(4):
        used.reset(seed=seed)
        for _ in range(250):
            if used.step(used.action_space.sample())[2]:
                break
    np.testing.assert_array_equal(trace(used, 9), fresh)


def test_pickled_clone_continues_through_contacts() -> None:
    env = Catch()
    ctrl = env.scripted_controller()
    env.reset(seed=5, options={"design": DESIGN, "task": 0})
    for _ in range(170):  # just before the catch
        env.step(ctrl.act(env))
    clone = pickle.loads(pickle.dumps(env))
    assert clone.object.space is clone.space and clone.basket.space is clone.space
    for _ in range(200):
        ra, rb = env.step(ctrl.act(env)), clone.step(ctrl.act(clone))
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1:4] == rb[1:4]
        if ra[2] or ra[3]:
            break
    assert ra[4]["is_success"]
    # A clone that drops its object flags its own table contact.
    env.reset(seed=6, options={"design": DESIGN, "task": 1})
    for _ in range(100):
        env.step(np.ones(1))
    clone = pickle.loads(pickle.dumps(env))
    ends = []
    for e in (env, clone):
        for step in range(300):
            if e.step(np.ones(1))[2]:
                ends.append(step)
                break
    assert len(ends) == 2 and ends[0] == ends[1]
    assert env._contact["table"] and clone._contact["table"]
    assert env._contact is not clone._contact


def test_render_shows_the_scene() -> None:
    env = Catch(render_mode="rgb_array")
    env.reset(seed=0, options={"design": DESIGN})
    frame = env.render()
    assert frame.shape == (360, 480, 3) and frame.dtype == np.uint8
    tool = np.all(frame == (52, 101, 164), axis=-1)
    obj = np.all(frame == (204, 0, 0), axis=-1)
    assert tool.sum() > 50 and obj.sum() > 100
    # The basket is drawn at the right (x = 25 of [-40, 40]), the object top left.
    assert np.nonzero(tool)[1].mean() > 0.7 * 480
    assert np.nonzero(obj)[1].mean() < 0.2 * 480


def test_bad_arguments_raise() -> None:
    for kwargs in ({"substeps": 0}, {"hold_steps": 0}, {"distance_scale": 0.0}):
        with pytest.raises(ValueError):
            Catch(**kwargs)
