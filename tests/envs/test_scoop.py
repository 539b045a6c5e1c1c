"""Scoop (pybullet): tip geometry, contacts, energy margin, controller, leaks."""

from __future__ import annotations

import math
import pickle
import resource

import numpy as np
import pybullet as pb
import pytest

import codesign.envs.scoop as scoop
from codesign.envs.scoop import Scoop, tip_arc
from codesign.robustness import energy_margin_score

CLOSED_SCOOP = np.array([0.04, 30.0])  # a deep cup once the tips swing in
FLAT_TIP = np.array([0.05, 0.0])


def make(**kwargs: object) -> Scoop:
    return Scoop(**{"disturbance_sigma": 0.0, "robustness_every": 10**6, **kwargs})


def place(
    env: Scoop, half_gap: float, tip: float, cube_x: float, settle_s: float = 0.75
):
    """Put the gripper in a pose, drop the cube 5 mm above the tips, let it settle."""
    scene = env._scene
    c = scene.client
    finger = scoop.FINGER_MOUNT_X - half_gap
    hand_z = 0.15
    for j, v in zip(
        scoop._JOINTS, [hand_z, 0.0, finger, tip, finger, tip], strict=True
    ):
        c.resetJointState(scene.gripper, j, v, 0.0)
    env._target = np.array([hand_z, 0.0, finger, tip])
    env._command = np.zeros(4)
    scene.set_motors(env._target, env._command)
    low = hand_z - scoop.HAND_TO_TIP_JOINT - scoop._tip_depth(scene.arc, tip)
    top = low + 2 * scoop.TIP_THICKNESS + scene.side / 2 + 0.005
    c.resetBasePositionAndOrientation(scene.cube, [cube_x, 0.0, top], [0, 0, 0, 1])
    for _ in range(round(settle_s / scoop.CONTROL_DT)):
        env._step_sim(np.zeros(4), estimate=False)


def place_in_closed_scoop(env: Scoop) -> None:
    arc = env._scene.arc
    turn = env.design[1] * (env.design[0] - scoop.CHISEL_LENGTH)
    tip = float(np.clip(1.4 - turn, 0.0, 1.5))
    place(env, scoop._tip_reach(arc, tip) + scoop.TIP_CLEARANCE / 2, tip, 0.0)


def place_on_open_flat_tip(env: Scoop) -> None:
    # Tips horizontal, fingers wide apart: the cube lies near the free end of the left
    # tip, more than 2 cm from the finger.
    half_gap = 0.085
    place(env, half_gap, math.pi / 2, -half_gap + env.design[0] - env._scene.side / 2)


def scene_state(env: Scoop) -> tuple:
    return env._scene.get_state()


# -- geometry -------------------------------------------------------------------------
@pytest.mark.parametrize("design", [[0.03, 0.0], [0.045, 12.0], [0.06, 30.0]])
def test_tip_is_built_exactly_from_the_design(design: list[float]) -> None:
    env = make()
    env.reset(seed=0, options={"design": np.array(design), "task": 0.015})
    scene = env._scene
    arc = tip_arc(*design)
    data = scene.client.getCollisionShapeData(scene.gripper, scoop.TIP_L)
    # pybullet reports child frames relative to the link's centre of mass.
    com = np.array(scene.client.getDynamicsInfo(scene.gripper, scoop.TIP_L)[3])
    np.testing.assert_allclose(com, arc.centroid, atol=1e-9)
    assert len(data) == scoop.TIP_SEGMENTS
    for (*_, dims, _, pos, orn), he, centre, pitch in zip(
        data, arc.half_extents, arc.centres, arc.pitch, strict=True
    ):
        np.testing.assert_allclose(dims, 2 * he, atol=1e-9)
        np.testing.assert_allclose(np.add(pos, com), centre, atol=1e-9)
        want = scene.client.getQuaternionFromEuler([0.0, pitch, 0.0])
        assert abs(abs(np.dot(orn, want)) - 1.0) < 1e-9
    # The arc: curvature κ over l6 - chisel, turning by κ·(l6 - chisel).
    l6, kappa = design
    s = l6 - scoop.CHISEL_LENGTH
    line_end = arc.points[-2]
    if kappa > 0:
        np.testing.assert_allclose(
            line_end, [(1 - math.cos(kappa * s)) / kappa, -math.sin(kappa * s) / kappa]
        )
    else:
        np.testing.assert_allclose(line_end, [0.0, -s])
    assert arc.pitch[-1] == pytest.approx(-kappa * s * (1 - 0.5 / scoop.TIP_SEGMENTS))
    # The chisel edge is CHISEL_LENGTH further along the end heading, on the outer face.
    assert np.hypot(*(arc.end - line_end)) == pytest.approx(
        math.hypot(scoop.CHISEL_LENGTH, scoop.TIP_THICKNESS / 2)
    )
    # The right tip mirrors the left one.
    right = scene.client.getCollisionShapeData(scene.gripper, scoop.TIP_R)
    for left_child, right_child in zip(data, right, strict=True):
        np.testing.assert_allclose(
            right_child[5], np.multiply(left_child[5], [-1, 1, 1]), atol=1e-12
        )
    env.close()


# -- contact stability ----------------------------------------------------------------
@pytest.mark.parametrize(
    ("design", "side"),
    [([0.06, 0.0], 0.01), ([0.06, 15.0], 0.02), ([0.045, 28.0], 0.01)],
)
def test_cube_dropped_into_a_closed_scoop_stays_still(
    design: list, side: float
) -> None:
    env = make()
    env.reset(seed=0, options={"design": np.array(design), "task": side})
    place_in_closed_scoop(env)
    scene = env._scene
    rel = []
    for _ in range(20):  # 1 s
        env._step_sim(np.zeros(4), estimate=False)
        rel.append(scene.cube_in_hand()[0])
        assert scene.held()
    assert np.std(rel, axis=0).max() < 1e-4  # m: below 0.1 mm
    env.close()


def test_cube_on_the_table_does_not_sink() -> None:
    env = make(disturbance_sigma=0.1)
    worst = 0.0
    for seed in range(4):
        env.reset(seed=seed)
        for _ in range(20):
            env._step_sim(np.zeros(4), estimate=False)
            worst = min(worst, env._scene.lift())
    assert worst > -1e-3  # m
    env.close()


# -- energy margin ------------------------------------------------------------------
def energy_margin(env: Scoop) -> float:
    rng = np.random.default_rng(0)
    return env.energy_margin(n_samples=16, t_max=10, rng=rng).score


def test_closed_scoop_has_a_higher_energy_margin_than_an_open_flat_tip() -> None:
    env = make()
    env.reset(seed=0, options={"design": CLOSED_SCOOP, "task": 0.015})
    place_in_closed_scoop(env)
    assert env._scene.held()
    closed = energy_margin(env)
    env.reset(seed=0, options={"design": FLAT_TIP, "task": 0.015})
    place_on_open_flat_tip(env)
    assert env._scene.held()
    flat = energy_margin(env)
    assert closed > flat + 0.3, (closed, flat)
    assert 0.0 <= flat < closed <= 1.0
    env.close()


def test_estimate_leaves_the_simulation_untouched() -> None:
    env, twin = make(), make()
    for e in (env, twin):
        e.reset(seed=0, options={"design": CLOSED_SCOOP, "task": 0.015})
        place_in_closed_scoop(e)
    assert scene_state(env) == scene_state(twin)
    before = scene_state(env)
    rng_before = env.np_random.bit_generator.state
    result = env.energy_margin(n_samples=4, sigma=20.0, t_max=10)  # violent
    assert result.escape_steps.min() < 10  # the disturbances did move the cube
    assert scene_state(env) == before  # bit for bit: poses, velocities, joints
    assert env.np_random.bit_generator.state == rng_before
    # In the shadow world, saveState/restoreState returns bit for bit to the sample
    # (which copies the main world's state up to a quaternion renormalisation).
    shadow = env._prepare_shadow()
    sampled = shadow.get_state()
    np.testing.assert_allclose(np.hstack(sampled[1]), np.hstack(before[1]), atol=1e-15)
    sim = scoop._EscapeSim(shadow, escape_distance=scoop.ESCAPE_DISTANCE)
    rng = np.random.default_rng(3)
    energy_margin_score(sim, rng, n_samples=3, sigma=20.0, t_max=10)
    assert shadow.get_state() == sampled
    # And the future is the same as without the estimate.
    actions = np.random.default_rng(1).uniform(-1, 1, (15, 4))
    for a in actions:
        np.testing.assert_array_equal(env._step_sim(a).state, twin._step_sim(a).state)
    env.close()
    twin.close()


# -- episodes ------------------------------------------------------------------------
def run_scripted(env: Scoop, seed: int) -> tuple[bool, list[dict]]:
    ctrl = env.scripted_controller()
    env.reset(seed=seed)
    ctrl.reset(env)
    infos = []
    for _ in range(200):
        *_, terminated, _, info = env.step(ctrl.act(env))
        infos.append(info)
        if terminated:
            break
    return bool(infos[-1]["is_success"]), infos


def test_scripted_controller_succeeds_and_disturbance_hurts() -> None:
    seeds = range(10)
    calm = make(robustness_samples=2)
    wins_calm = [run_scripted(calm, s)[0] for s in seeds]
    storm = make(disturbance_sigma=2.4, robustness_samples=2)
    wins_storm = [run_scripted(storm, s)[0] for s in seeds]
    assert sum(wins_calm) >= 5, wins_calm
    assert sum(wins_storm) < sum(wins_calm), (wins_calm, wins_storm)
    calm.close()
    storm.close()


def test_robustness_reward_telescopes() -> None:
    env = make(robustness_every=5, robustness_samples=2)
    for seed in range(6):
        success, infos = run_scripted(env, seed)
        if success:
            break
    assert success
    q = [i["robustness"] for i in infos]
    assert max(q) > 0.0 and all(0.0 <= x <= 1.0 for x in q)
    held = [i["held"] for i in infos]
    assert all(x == 0.0 for x, h in zip(q, held, strict=True) if not h)
    # Σ R_rob is the last estimate times the full hold: at most 1, never farmed.
    assert sum(i["reward_rob"] for i in infos) == pytest.approx(q[-1], abs=1e-9)
    assert infos[-1]["reward_suc"] == 1.0
    env.close()


def test_switching_estimates_off_changes_nothing_but_q_rob() -> None:
    # Disturbed, estimating often: the episodes with and without estimates must still
    # be step for step the same (the switch that w_rob = 0 trainings use).
    kwargs = {"disturbance_sigma": 0.1, "robustness_every": 3, "robustness_samples": 2}
    on, off = make(**kwargs), make(**kwargs, **Scoop.robustness_off_kwargs)
    assert off.estimate_robustness is False
    for seed in range(3):
        obs = [e.reset(seed=seed)[0] for e in (on, off)]
        np.testing.assert_array_equal(*obs)
        ctrl_on, ctrl_off = on.scripted_controller(), off.scripted_controller()
        ctrl_on.reset(on)
        ctrl_off.reset(off)
        q_on = []
        for _ in range(200):
            a_on, a_off = ctrl_on.act(on), ctrl_off.act(off)
            np.testing.assert_array_equal(a_on, a_off)
            o1, r1, t1, tr1, i1 = on.step(a_on)
            o2, r2, t2, tr2, i2 = off.step(a_off)
            np.testing.assert_array_equal(o1, o2)
            assert (t1, tr1, i1["is_success"]) == (t2, tr2, i2["is_success"])
            assert r1 - on.w_rob * i1["reward_rob"] == pytest.approx(r2, abs=1e-12)
            assert i2["robustness"] == 0.0 and i2["reward_rob"] == 0.0
            q_on.append(i1["robustness"])
            if t1:
                break
        assert on.np_random.bit_generator.state == off.np_random.bit_generator.state
    assert max(q_on) > 0.0  # the first env did estimate while holding
    # At w_rob = 0 the rewards are equal bit for bit.
    on0, off0 = make(w_rob=0.0), make(w_rob=0.0, estimate_robustness=False)
    for e in (on0, off0):
        e.reset(seed=4)
    ctrl = on0.scripted_controller()
    ctrl.reset(on0)
    for _ in range(60):
        a = ctrl.act(on0)
        assert on0.step(a)[1] == off0.step(a)[1]
    for e in (on, off, on0, off0):
        e.close()


def test_pickled_copy_continues_identically_while_holding() -> None:
    env = make(robustness_every=3, robustness_samples=2)
    ctrl = env.scripted_controller()
    env.reset(seed=2)
    ctrl.reset(env)
    for _ in range(200):
        env.step(ctrl.act(env))
        if ctrl.phase == "lift" and env._held_now:
            break
    assert env._held_now
    clone = pickle.loads(pickle.dumps(env))
    clone_ctrl = pickle.loads(pickle.dumps(ctrl))
    for _ in range(30):
        ra = env.step(ctrl.act(env))
        rb = clone.step(clone_ctrl.act(clone))
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1:4] == rb[1:4]
        assert ra[4] == rb[4]
        if ra[2]:
            break
    env.close()
    clone.close()


def test_no_nan_over_random_episodes() -> None:
    env = Scoop(robustness_samples=1)  # default disturbance
    rng = np.random.default_rng(0)
    for episode in range(500):
        obs, _ = env.reset(seed=episode)
        assert np.isfinite(obs).all()
        for _ in range(8):
            obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 4))
            assert np.isfinite(obs).all() and math.isfinite(reward)
            assert "physics_error" not in info
            if terminated or truncated:
                break
    env.close()


def connected_clients() -> int:
    return sum(
        pb.getConnectionInfo(physicsClientId=i)["isConnected"] for i in range(64)
    )


def rss_mib() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def test_no_leak_over_resets_and_close() -> None:
    clients = connected_clients()
    env = make()
    env.reset(seed=0)
    env.energy_margin(n_samples=1, t_max=1)  # create the shadow world too
    rss0, n_bodies = rss_mib(), env._scene.client.getNumBodies()
    assert n_bodies == 3  # table, gripper, cube
    rng = np.random.default_rng(0)
    for i in range(300):
        env.reset(options={"design": env.design_space.sample(rng)})
        assert env._scene.client.getNumBodies() == n_bodies
        if i % 10 == 0:
            env.energy_margin(n_samples=1, t_max=1)
            assert env._shadow.client.getNumBodies() == n_bodies
    grown = rss_mib() - rss0
    assert grown < 20.0, f"RSS grew by {grown:.1f} MiB over 300 resets"
    ids = (env._scene.client._client, env._shadow.client._client)
    env.close()
    assert connected_clients() == clients
    assert not any(pb.getConnectionInfo(physicsClientId=i)["isConnected"] for i in ids)


def test_render_shows_tips_and_cube() -> None:
    env = Scoop(render_mode="rgb_array")
    env.reset(seed=0, options={"design": CLOSED_SCOOP, "task": 0.02})
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    r, g, b = (frame[..., i].astype(int) for i in range(3))
    assert ((r > 150) & (g < 80) & (b < 80)).sum() > 20  # the red cube
    assert ((b > 150) & (r < 100)).sum() > 20  # the blue tips
    env.close()


def test_bad_robustness_arguments() -> None:
    for kwargs in (
        {"robustness_samples": 0},
        {"robustness_sigma": -1.0},
        {"robustness_horizon": 0},
        {"robustness_every": 0},
        {"estimate_robustness": "no"},
    ):
        with pytest.raises(ValueError):
            Scoop(**kwargs)
