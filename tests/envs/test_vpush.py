"""VPush tests: geometry, robustness, friction, disturbance, controller, pickling."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

from codesign.envs.vpush import (
    ALIGN_GAIN,
    ALPHA_MAX,
    ALPHA_MIN,
    APPROACH_GAIN,
    CAGE_RADIUS,
    FINGER_LENGTH,
    FINGER_THICKNESS,
    GROUND_FRICTION,
    MAX_MOUTH_WIDTH,
    PUSH_GAIN,
    VPush,
    finger_polygons,
)
from codesign.robustness.partial_caging import partial_caging_score

ZERO = np.zeros(3, dtype=np.float32)


def rotate(theta: float, x: float, y: float) -> tuple[float, float]:
    c, s = math.cos(theta), math.sin(theta)
    return c * x - s * y, s * x + c * y


def make(sigma: float = 0.0, **kwargs: float) -> VPush:
    return VPush(disturbance_sigma=sigma, **kwargs)


@pytest.mark.parametrize("alpha", [math.pi / 3, math.pi / 2, 2 * math.pi / 3])
@pytest.mark.parametrize("task", [0, 1])
def test_robustness_is_partial_caging_of_a_disk_at_known_depth(
    alpha: float, task: int
) -> None:
    env = make()
    env.reset(seed=0, options={"design": [alpha], "task": task})
    tool = (2.0, 2.2, 0.4)  # a rotated, translated V
    half = alpha / 2
    depth_total = FINGER_LENGTH * math.cos(half)
    mouth = 2 * FINGER_LENGTH * math.sin(half)
    clearance = min(1.0, max(0.0, 1 - (mouth - 2 * CAGE_RADIUS) / MAX_MOUTH_WIDTH))
    # Centres on the V axis that clear both inner edges by 2 cm (the square's corners
    # too), up to just inside the mouth.
    reach = CAGE_RADIUS * (1.0 if task == 0 else math.sqrt(2.0)) + 0.02
    for x0 in np.linspace(reach / math.sin(half), depth_total - 0.01, 4):
        dx, dy = rotate(tool[2], float(x0), 0.0)
        env.place(tool_pose=tool, object_pose=(tool[0] + dx, tool[1] + dy, tool[2]))
        expected = 0.5 * (depth_total - x0) / depth_total + 0.5 * clearance
        direct = partial_caging_score(
            env.tool_polyline(), env.object_pose[:2], CAGE_RADIUS, MAX_MOUTH_WIDTH
        )
        assert env.robustness() == pytest.approx(expected, rel=1e-9)
        assert env.robustness() == direct
        # A step without disturbance or motion keeps the object there.
        _, _, _, _, info = env.step(ZERO)
        assert info["robustness"] == pytest.approx(expected, rel=1e-9)
        assert info["reward_rob"] == info["robustness"]


def test_robustness_matches_partial_caging_everywhere() -> None:
    """Random placements, including the far-away shortcut (exactly 0)."""
    env = make()
    rng = np.random.default_rng(3)
    nonzero = 0
    for _ in range(300):
        env.reset(options={"design": [rng.uniform(ALPHA_MIN, ALPHA_MAX)]})
        tool = (2.5, 2.5, float(rng.uniform(-math.pi, math.pi)))
        rho, phi = rng.uniform(0, 1.6), rng.uniform(-math.pi, math.pi)
        obj = (2.5 + rho * math.cos(phi), 2.5 + rho * math.sin(phi), 0.0)
        env.place(tool_pose=tool, object_pose=obj)
        expected = partial_caging_score(
            env.tool_polyline(), obj[:2], CAGE_RADIUS, MAX_MOUTH_WIDTH
        )
        assert env.robustness() == expected
        nonzero += expected > 0
    assert 30 < nonzero < 270


def test_depth_weight_is_passed_on() -> None:
    env = make(depth_weight=1.0)
    env.reset(seed=0, options={"design": [math.pi / 2], "task": 0})
    env.place(tool_pose=(2.0, 2.5, 0.0), object_pose=(2.5, 2.5, 0.0))
    depth_total = math.cos(math.pi / 4)
    assert env.robustness() == pytest.approx((depth_total - 0.5) / depth_total)


def test_design_change_rebuilds_the_v_exactly() -> None:
    env = make()
    for alpha in (ALPHA_MIN, 1.0, ALPHA_MAX, 1.0):
        env.reset(seed=1, options={"design": [alpha]})
        expected = finger_polygons(alpha)
        got = env.finger_vertices()
        assert len(got) == 2
        for verts, want in zip(got, expected, strict=True):
            np.testing.assert_allclose(sorted(verts), sorted(want), atol=1e-12)
        # The thickness lies outside the V: every vertex is on or outside the wedge.
        for verts in got:
            for x, y in verts:
                assert abs(math.atan2(y, x)) >= alpha / 2 - 1e-9 or (x, y) == (0, 0)
        left, apex, right = env.tool_polyline()
        assert math.dist(left, right) == pytest.approx(
            2 * FINGER_LENGTH * math.sin(alpha / 2)
        )
        assert math.dist(left, apex) == pytest.approx(FINGER_LENGTH)
        for want in expected:  # inner edge L long, thickness t
            sides = sorted(math.dist(want[i], want[i - 1]) for i in range(4))
            assert sides == pytest.approx([FINGER_THICKNESS] * 2 + [FINGER_LENGTH] * 2)
        assert len(env._space.shapes) == 3  # two fingers and the object, nothing stale


def test_episodes_do_not_depend_on_history() -> None:
    """reset(seed, design) gives the same episode on a fresh and on a used env."""
    fresh, used = make(0.5), make(0.5)
    used.reset(seed=9, options={"design": [2.5], "task": 1})
    ctrl = used.scripted_controller()
    ctrl.reset(used)
    for _ in range(200):
        used.step(ctrl.act(used))
    traces = []
    for env in (fresh, used):
        env.reset(seed=4, options={"design": [1.2], "task": 0})
        ctrl = env.scripted_controller()
        ctrl.reset(env)
        traces.append([env.step(ctrl.act(env))[0] for _ in range(150)])
    np.testing.assert_array_equal(np.array(traces[0]), np.array(traces[1]))


def test_friction_stops_the_object_and_nothing_moves_unpushed() -> None:
    env = make(0.0)
    env.reset(seed=2, options={"task": 0})
    start = env.object_pose
    for _ in range(240):
        env.step(ZERO)
    assert env.object_pose == start  # at rest, not pushed, no disturbance: no motion
    # A sliding object decelerates at μ·g and stops after v²/(2μg).
    v0 = 0.5
    env.place(
        tool_pose=(0.5, 0.5, 0.0), object_pose=(2.5, 2.5, 0.0), object_velocity=(v0, 0)
    )
    for _ in range(96):  # 2 s
        env.step(ZERO)
    assert env.object_velocity == pytest.approx((0.0, 0.0), abs=1e-9)
    travelled = env.object_pose[0] - 2.5
    assert travelled == pytest.approx(v0**2 / (2 * GROUND_FRICTION * 9.81), rel=0.1)


def test_disturbance_moves_the_object() -> None:
    drifts = []
    for seed in range(6):
        env = make(0.5)
        env.reset(seed=seed)
        x0, y0, _ = env.object_pose
        for _ in range(240):  # 5 s, tool at rest and clear of the object
            env.step(ZERO)
        drifts.append(math.dist((x0, y0), env.object_pose[:2]))
    assert np.median(drifts) > 0.05


def test_tool_stays_in_the_workspace() -> None:
    env = make()
    env.reset(seed=0)
    env.place(tool_pose=(1.0, 2.5, 0.0))
    for _ in range(150):  # backwards (tool frame -x = world -x) for 3 s
        env.step(np.array([-1.0, 0.0, 0.0], dtype=np.float32))
        assert env.tool_pose[0] >= 0.0
    assert env.tool_pose[:2] == pytest.approx((0.0, 2.5), abs=1e-9)
    for _ in range(200):  # to the left (world +y) for 4 s
        env.step(np.array([0.0, 1.0, 0.0], dtype=np.float32))
        assert env.tool_pose[1] <= 5.0
    assert env.tool_pose[:2] == pytest.approx((0.0, 5.0), abs=1e-9)


def test_success_and_failure_terminate() -> None:
    env = make()
    env.reset(seed=0)
    gx, gy = env.goal
    env.place(object_pose=(gx + 0.3, gy, 0.0))
    _, _, terminated, _, info = env.step(ZERO)
    assert terminated and info["is_success"] and info["reward_suc"] == 1.0
    env.reset(seed=0)
    env.place(object_pose=(2.5, 4.97, 0.0), object_velocity=(0.0, 2.0))
    _, _, terminated, _, info = env.step(ZERO)
    assert terminated and not info["is_success"] and info["reward_suc"] == 0.0


def test_alignment_shaping_is_wrapped() -> None:
    """A V pointing at yaw π − ε towards a goal at −π + ε is 2ε off, not 2π − 2ε."""
    env = make()
    env.reset(seed=0, options={"design": [1.0]})
    eps = 0.01
    obj = (2.5, 2.5, 0.0)
    goal = (obj[0] + math.cos(-math.pi + eps), obj[1] + math.sin(-math.pi + eps))
    tool = (4.0, 2.5, math.pi - eps)
    env.place(tool_pose=tool, object_pose=obj, goal=goal)
    lx, ly = rotate(-tool[2], obj[0] - tool[0], obj[1] - tool[1])
    expected = -(
        APPROACH_GAIN * math.hypot(lx - env.seat, ly)
        + PUSH_GAIN * 1.0
        + ALIGN_GAIN * 2 * eps / math.pi
    )
    assert env.potential() == pytest.approx(expected, abs=1e-9)
    env.place(tool_pose=(tool[0], tool[1], tool[2] + 2 * math.pi))
    assert env.potential() == pytest.approx(expected, abs=1e-9)


def _success_count(sigma: float, task: int, n: int = 100) -> int:
    env = make(sigma)
    ctrl = env.scripted_controller()
    wins = 0
    for seed in range(n):
        env.reset(seed=seed, options={"task": task})
        ctrl.reset(env)
        for _ in range(480):  # the registered time limit
            _, _, terminated, _, info = env.step(ctrl.act(env))
            if terminated:
                break
        wins += info["is_success"]
    return wins


@pytest.mark.parametrize("task", [0, 1])
def test_scripted_controller_success_and_disturbance(task: int) -> None:
    calm = _success_count(0.0, task)
    paper = _success_count(0.5, task)
    strong = _success_count(0.9, task)  # the top of the paper's Fig. 6 sweep
    assert calm >= 90
    assert paper <= calm
    assert strong <= calm - 4


def test_no_blow_up_over_random_designs_and_actions() -> None:
    """2,000 short random-action episodes, half of them started with contact."""
    rng = np.random.default_rng(0)
    sigmas = (0.0, 0.5, 2.0)
    envs = [make(s) for s in sigmas]
    for episode in range(2000):
        env = envs[episode % len(sigmas)]
        obs, _ = env.reset(seed=episode)
        if episode % 2:
            # Start with the object seated in the V (or on its tips) and shove.
            tx, ty, th = env.tool_pose
            dx, dy = rotate(th, env.seat, 0.0)
            env.place(object_pose=(tx + dx, ty + dy, 0.3))
        # Bang-bang and uniform actions.
        actions = rng.uniform(-1, 1, (60, 3)).astype(np.float32)
        actions[::2] = np.sign(actions[::2])
        for action in actions:
            obs, reward, terminated, truncated, info = env.step(action)
            assert "physics_error" not in info
            assert np.isfinite(obs).all() and math.isfinite(reward)
            assert math.hypot(*env.object_velocity) < 10.0
            if terminated or truncated:
                break


def test_pickle_mid_contact_continues_identically() -> None:
    env = make(0.5)
    env.reset(seed=5, options={"design": [1.5], "task": 1})
    ctrl = env.scripted_controller()
    ctrl.reset(env)
    for _ in range(150):
        _, _, terminated, _, info = env.step(ctrl.act(env))
    assert not terminated and info["robustness"] > 0  # pushing, in contact
    clone, ctrl2 = pickle.loads(pickle.dumps((env, ctrl)))
    for _ in range(100):
        a, b = env.step(ctrl.act(env)), clone.step(ctrl2.act(clone))
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1:4] == b[1:4]
        if a[2]:
            break


def test_render_shows_tool_object_and_goal() -> None:
    env = VPush(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame is not None and frame.shape == (480, 480, 3)
    colors = {tuple(c) for c in frame.reshape(-1, 3)[::7].tolist()}
    assert (52, 101, 164) in colors  # tool
    assert (204, 0, 0) in colors  # object
