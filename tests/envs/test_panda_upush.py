"""Panda UPush: tool geometry, caging score, scripted pushing, robustness of the sim."""

from __future__ import annotations

import itertools
import math
import os
import pickle

import gymnasium as gym
import numpy as np
import pytest

from codesign.envs import panda_upush
from codesign.envs._bullet import is_connected
from codesign.envs._bullet import pybullet as pb
from codesign.envs.panda_upush import (
    MAX_MOUTH_WIDTH,
    OBJECTS,
    PandaUPush,
    tip_half_width,
    u_tool_boxes,
    u_tool_depth,
    u_tool_polyline,
)
from codesign.envs.rendering import COLORS

# A U with proximal segments at ±45° (l4 = 0.1) and distal segments along the axis.
U_DESIGN = np.array([math.pi / 2, 0.0, 0.10, 0.05])


@pytest.fixture
def env() -> PandaUPush:
    e = PandaUPush(disturbance_sigma=0.0)
    yield e
    e.close()


def _place_object(env: PandaUPush, x: float, y: float, yaw: float = 0.0) -> None:
    """Put the object at a world pose (test helper: writes the planar joints)."""
    for joint, value in enumerate((x, y, yaw)):
        pb.resetJointState(
            env._object_body, joint, value, 0.0, physicsClientId=env._client
        )
    env._read_state()


def _to_world(env: PandaUPush, points: np.ndarray) -> np.ndarray:
    x, y, h = env.tool_pose
    c, s = math.cos(h), math.sin(h)
    return np.column_stack(
        (
            x + c * points[:, 0] - s * points[:, 1],
            y + s * points[:, 0] + c * points[:, 1],
        )
    )


# -- geometry and caging -------------------------------------------------------------
def test_u_polyline_closed_form() -> None:
    a = math.pi / 4
    poly = u_tool_polyline(U_DESIGN)
    jx, jy = 0.1 * math.cos(a), 0.1 * math.sin(a)
    expected = [(jx + 0.05, jy), (jx, jy), (0, 0), (jx, -jy), (jx + 0.05, -jy)]
    np.testing.assert_allclose(poly, expected, atol=1e-15)
    assert u_tool_depth(U_DESIGN) == pytest.approx(jx + 0.05)
    assert tip_half_width(U_DESIGN) == pytest.approx(jy)
    # The widest mouth of the design box: both terms at their upper bounds.
    assert MAX_MOUTH_WIDTH == pytest.approx(
        2 * (0.12 * math.sin(5 * math.pi / 12) + 0.08 * math.sin(math.pi / 3))
    )


def test_env_caging_score_matches_closed_form(env: PandaUPush) -> None:
    """Disk on the axis at known depth: q = ½·depth/D + ½·(1 − (W − 2r)/W_max)."""
    env.reset(seed=0, options={"design": U_DESIGN, "task": "circle"})
    a, r = math.pi / 4, OBJECTS[0].caging_radius
    depth_total = 0.1 * math.cos(a) + 0.05
    mouth = 2 * 0.1 * math.sin(a)
    np.testing.assert_allclose(
        env.tool_polyline_world(), _to_world(env, u_tool_polyline(U_DESIGN)), atol=1e-12
    )
    for x in (0.06, 0.09, 0.11):  # centre positions along the tool axis, inside the U
        ((wx, wy),) = _to_world(env, np.array([[x, 0.0]]))
        _place_object(env, wx, wy)
        expected = 0.5 * (depth_total - x) / depth_total + 0.5 * (
            1 - (mouth - 2 * r) / MAX_MOUTH_WIDTH
        )
        assert env._robustness() == pytest.approx(expected, rel=1e-9)
    # Beside the tool, outside the mouth: not caged at all.
    ((wx, wy),) = _to_world(env, np.array([[0.05, 0.15]]))
    _place_object(env, wx, wy)
    assert env._robustness() == 0.0


def test_depth_is_measured_along_the_pushing_axis(env: PandaUPush) -> None:
    """The reference measured depth across the tool; here depth grows along its axis."""
    env.reset(seed=0, options={"design": U_DESIGN, "task": "square"})
    scores = []
    for x in (0.11, 0.09, 0.07, 0.05):  # deeper and deeper along the axis
        ((wx, wy),) = _to_world(env, np.array([[x, 0.0]]))
        _place_object(env, wx, wy)
        scores.append(env._robustness())
    assert all(b > a for a, b in itertools.pairwise(scores))
    # A lateral offset at the same depth does not change the depth term.
    ((wx, wy),) = _to_world(env, np.array([[0.09, 0.01]]))
    _place_object(env, wx, wy)
    assert env._robustness() == pytest.approx(scores[1], rel=1e-9)


def test_tool_collision_geometry_matches_the_polyline(env: PandaUPush) -> None:
    """Rays cast sideways from the tool axis hit the inner edges where they should."""
    env.reset(seed=0, options={"design": U_DESIGN, "task": "circle"})
    _place_object(env, 5.0, 5.0)  # out of the way of the rays
    cid = env.client_id
    # Rays belong to collision group 1, which the tool normally ignores.
    pb.setCollisionFilterGroupMask(env._tool_body, -1, 1, 1, physicsClientId=cid)
    for x in (0.03, 0.06, 0.09, 0.12):
        # Inner edge at this depth: proximal up to the joint (45°), then distal.
        half = x if x <= 0.1 * math.cos(math.pi / 4) else 0.1 * math.sin(math.pi / 4)
        for side in (1.0, -1.0):
            start = _to_world(env, np.array([[x, 0.0]]))[0]
            end = _to_world(env, np.array([[x, side * 0.2]]))[0]
            hit = pb.rayTest(
                (*start, panda_upush.TOOL_Z),
                (*end, panda_upush.TOOL_Z),
                physicsClientId=cid,
            )[0]
            assert hit[0] == env._tool_body
            hit_y = np.hypot(*(np.array(hit[3][:2]) - start))
            assert hit_y == pytest.approx(half, abs=2e-4)


def test_crossing_designs_raise_and_are_never_sampled(env: PandaUPush) -> None:
    crossing = [math.pi / 6, -math.pi / 3, 0.05, 0.08]  # tips at y = -0.056 m
    assert tip_half_width(crossing) < 0
    with pytest.raises(ValueError, match="segments_do_not_cross") as err:
        env.reset(options={"design": crossing})
    assert "alpha4∈[0.523599, 2.61799] rad" in str(err.value)
    narrow = [math.pi / 6, 0.0, 0.06, 0.0]  # tips 0.0155 m off the axis: too narrow
    with pytest.raises(ValueError, match="segments_do_not_cross"):
        env.reset(options={"design": narrow})
    designs = env.design_space.sample(np.random.default_rng(0), 2000)
    assert min(tip_half_width(d) for d in designs) >= panda_upush.MIN_TIP_HALF_WIDTH


def test_design_via_options_rebuilds_the_tool_exactly(env: PandaUPush) -> None:
    rng = np.random.default_rng(3)
    d1, d2 = env.design_space.sample(rng), env.design_space.sample(rng)
    d2[3] = 0.0  # no distal segments: two boxes only
    for design in (d1, d2, d1):
        env.reset(seed=1, options={"design": design})
        np.testing.assert_array_equal(env.design, design)
        data = pb.getCollisionShapeData(
            env._tool_body, -1, physicsClientId=env.client_id
        )
        boxes = u_tool_boxes(design)
        assert len(data) == len(boxes) == (4 if design[3] > 0 else 2)
        for row, (half, (cx, cy), yaw) in zip(data, boxes, strict=True):
            assert row[2] == pb.GEOM_BOX
            np.testing.assert_allclose(row[3], 2 * np.array(half), atol=1e-9)
            np.testing.assert_allclose(row[5][:2], (cx, cy), atol=1e-9)
            np.testing.assert_allclose(
                row[6], (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)), atol=1e-9
            )


# -- behaviour ------------------------------------------------------------------------
def _scripted_success(sigma: float, task: int, episodes: int) -> float:
    env = PandaUPush(disturbance_sigma=sigma)
    ctrl = env.scripted_controller()
    wins = 0
    for ep in range(episodes):
        env.reset(seed=1000 + ep, options={"task": task})
        ctrl.reset(env)
        for _ in range(300):
            _, _, terminated, _, info = env.step(ctrl.act(env))
            if terminated:
                break
        wins += info["is_success"]
    env.close()
    return wins / episodes


def test_scripted_controller_pushes_every_object_to_its_goal() -> None:
    """≥ half of 20 seeded episodes per task succeed (random designs)."""
    clean = [_scripted_success(0.0, task, 20) for task in range(len(OBJECTS))]
    assert min(clean) >= 0.5, clean
    # The paper's σ = 1.8 N acts for 2 ms per step (an impulse of at most a few
    # mN·s), which the table friction mostly absorbs: it barely changes these pushes.
    # Ten times that knocks the object off the tool and out of the workspace.
    noisy = [_scripted_success(18.0, task, 20) for task in range(len(OBJECTS))]
    assert sum(noisy) < 0.8 * sum(clean), (clean, noisy)


def test_no_nan_over_500_random_action_episodes() -> None:
    env = gym.wrappers.TimeLimit(PandaUPush(), max_episode_steps=20)
    rng = np.random.default_rng(0)
    worst = 0.0
    for ep in range(500):
        obs, _ = env.reset(seed=ep)
        while True:
            obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 3))
            assert np.isfinite(obs).all() and math.isfinite(reward)
            assert "physics_error" not in info
            assert 0.0 <= info["robustness"] <= 1.0
            worst = max(worst, float(np.abs(obs).max()))
            if terminated or truncated:
                break
    assert worst < 20.0  # O(1) observation scales
    env.close()


def _rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="needs Linux /proc")
def test_no_leak_over_300_random_designs(monkeypatch: pytest.MonkeyPatch) -> None:
    # A small shape budget exercises the periodic resetSimulation as well.
    monkeypatch.setattr(panda_upush, "SHAPE_BUDGET", 100)
    env = PandaUPush()
    rng = np.random.default_rng(0)
    for _ in range(30):  # warm-up: allocator pools, caches
        env.reset(options={"design": env.design_space.sample(rng)})
    cid = env.client_id
    bodies, rss = pb.getNumBodies(physicsClientId=cid), _rss_bytes()
    for i in range(300):
        env.reset(seed=i, options={"design": env.design_space.sample(rng)})
        env.step(env.action_space.sample())
    assert env._world_resets >= 2
    assert pb.getNumBodies(physicsClientId=cid) == bodies
    grown = _rss_bytes() - rss
    assert grown < 16 * 2**20, f"RSS grew by {grown / 2**20:.1f} MiB"
    env.close()
    assert not is_connected(cid)
    env.close()  # idempotent


def test_closed_envs_leave_no_connections() -> None:
    envs = [PandaUPush() for _ in range(4)]
    ids = [e.client_id for e in envs]
    assert len(set(ids)) == 4 and all(is_connected(c) for c in ids)
    for e in envs:
        e.close()
    assert not any(is_connected(c) for c in ids)
    with pytest.raises(RuntimeError, match="closed"):
        envs[0].reset()


def test_world_reset_and_history_do_not_change_an_episode(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """An episode is the same in a fresh env and after resetSimulation and history."""
    monkeypatch.setattr(panda_upush, "SHAPE_BUDGET", 3)
    fresh, used = PandaUPush(), PandaUPush()
    rng = np.random.default_rng(1)
    for i in range(6):  # forces two world resets in `used`
        used.reset(seed=i, options={"design": used.design_space.sample(rng)})
        for _ in range(10):
            used.step(used.action_space.sample())
    assert used._world_resets >= 1
    traces = []
    for e in (fresh, used):
        e.reset(seed=42)
        ctrl = e.scripted_controller()
        trace = []
        for _ in range(60):
            obs, _, terminated, truncated, _ = e.step(ctrl.act(e))
            trace.append(obs)
            if terminated or truncated:
                break
        traces.append(trace)
    assert len(traces[0]) >= 10
    for a, b in zip(*traces, strict=True):
        np.testing.assert_array_equal(a, b)
    fresh.close()
    used.close()


def test_pickled_clone_continues_identically_after_contact() -> None:
    env = PandaUPush()  # with the default disturbance
    env.reset(seed=5)
    ctrl = env.scripted_controller()
    for _ in range(12):
        env.step(ctrl.act(env))
    clone = pickle.loads(pickle.dumps(env))
    caged = 0
    for _ in range(40):
        a = ctrl.act(env)
        ra, rb = env.step(a), clone.step(a)
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1:4] == rb[1:4]
        caged += ra[4]["robustness"] > 0
        if ra[2]:
            break
    assert caged > 0  # the copy was taken while pushing, with contacts to reproduce
    env.close()
    clone.close()


def _tool_object_gap(env: PandaUPush) -> float:
    points = pb.getClosestPoints(
        env._tool_body,
        env._object_body,
        0.05,
        linkIndexB=2,
        physicsClientId=env._client,
    )
    return min((p[8] for p in points), default=0.05)


def test_the_object_never_starts_inside_the_tool() -> None:
    """A turned rectangle's reach exceeds its caging radius (half its narrow width),
    so about 1 % of draws put it into the mouth, up to 10 mm deep (seeds 679 and 848
    among them); reset moves such an object ahead until it clears the tool by
    START_CLEARANCE, and a pickled copy replays the moved start."""
    env = PandaUPush()
    gaps = []
    for seed in (679, 848, *range(100)):
        env.reset(seed=seed)
        gaps.append(_tool_object_gap(env))
    assert min(gaps) >= panda_upush.START_CLEARANCE - 1e-5
    env.reset(seed=679)
    pose = env.object_pose.copy()
    clone = pickle.loads(pickle.dumps(env))
    np.testing.assert_array_equal(clone.object_pose, pose)
    assert _tool_object_gap(clone) >= panda_upush.START_CLEARANCE - 1e-5
    env.close()
    clone.close()


def test_disturbance_impulse_does_not_depend_on_the_substep() -> None:
    """ε acts for 2 ms whatever the physics step: one kick moves the object alike."""
    moved = []
    for substeps in (5, 10, 20):
        env = PandaUPush(disturbance_sigma=0.0, substeps=substeps)
        env.reset(seed=2, options={"task": "square"})
        start, h = env.object_pose[:2], env.tool_pose[2]
        # 60 N for 2 ms = 0.12 N·s, along the tool axis (away from the tool).
        env._advance(np.zeros(3), 60.0 * np.array([math.cos(h), math.sin(h)]))
        for _ in range(5):
            env._advance(np.zeros(3), None)
        moved.append(float(np.hypot(*(env.object_pose[:2] - start))))
        env.close()
    # Impulse 0.12 N·s on 0.104 kg: 1.15 m/s, sliding μg ≈ 2.65 m/s²: about 0.25 m.
    assert moved[1] == pytest.approx(0.25, rel=0.1)
    # Only the friction during the kick's substep differs (up to 5 % in distance).
    assert max(moved) / min(moved) < 1.1, moved


# -- rewards -------------------------------------------------------------------------
def test_intermediate_reward_is_a_potential_difference(env: PandaUPush) -> None:
    env.reset(seed=3)
    ctrl = env.scripted_controller()
    start, total, steps = env._potential, 0.0, 0
    for _ in range(300):
        _, _, terminated, _, info = env.step(ctrl.act(env))
        total += info["reward_int"]
        steps += 1
        if terminated:
            break
    assert total == pytest.approx(env._potential - start - steps * env.time_penalty)


def test_holding_the_object_caged_does_not_pay(env: PandaUPush) -> None:
    """Idling with the object in the tool earns at most nothing per step."""
    assert env.w_rob <= env.w_int * env.time_penalty
    env.reset(seed=4, options={"design": U_DESIGN, "task": "circle"})
    ((wx, wy),) = _to_world(env, np.array([[0.06, 0.0]]))
    _place_object(env, wx, wy)
    env._potential = env._potential_of()
    for _ in range(20):
        _, reward, _, _, info = env.step(np.zeros(3))
        assert info["robustness"] > 0.5
        assert reward <= 1e-12


def test_render_shows_tool_object_and_goal() -> None:
    env = PandaUPush(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3
    for name in ("tool", "object", "goal"):
        assert (frame == np.array(COLORS[name], np.uint8)).all(-1).sum() > 20, name
    env.close()
