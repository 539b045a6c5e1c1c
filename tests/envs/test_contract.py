"""The environment contract (SPEC §2), checked over every registered environment."""

from __future__ import annotations

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import codesign  # noqa: F401  (registers the environments)
from codesign.envs import ENV_IDS, env_class
from codesign.envs.base import CodesignEnv

REWARD_KEYS = ("reward_int", "reward_suc", "reward_rob")


def make(env_id: str, **kwargs: object) -> gym.Env:
    return gym.make(env_id, disable_env_checker=True, **kwargs)


def rollout(env: gym.Env, seed: int, steps: int, options: dict | None = None) -> list:
    rng = np.random.default_rng(1234)
    actions = rng.uniform(-1, 1, size=(steps, *env.action_space.shape)).astype(
        np.float32
    )
    obs, info = env.reset(seed=seed, options=options)
    trace = [(obs.copy(), None, None)]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        trace.append((obs.copy(), reward, dict(info)))
        if terminated or truncated:
            obs, info = env.reset()
            trace.append((obs.copy(), None, None))
    return trace


def same_trace(a: list, b: list) -> bool:
    if len(a) != len(b):
        return False
    for (oa, ra, ia), (ob, rb, ib) in zip(a, b, strict=True):
        if not np.array_equal(oa, ob) or ra != rb:
            return False
        if (ia is None) != (ib is None):
            return False
        if ia is not None and set(ia) != set(ib):
            return False
        if ia is not None:
            for k in ia:
                if not np.array_equal(np.asarray(ia[k]), np.asarray(ib[k])):
                    return False
    return True


@pytest.fixture(params=ENV_IDS)
def env_id(request: pytest.FixtureRequest) -> str:
    return request.param


def test_gymnasium_check_env(env_id: str) -> None:
    env = gym.make(env_id).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=False)
    unexpected = [
        str(w.message)
        for w in caught
        # Unbounded observation boxes are deliberate (physical states).
        if "Box" not in str(w.message) or "infinit" not in str(w.message)
    ]
    assert not unexpected, unexpected
    env.close()


def test_torchrl_check_env_specs(env_id: str) -> None:
    from torchrl.envs import GymEnv
    from torchrl.envs.utils import check_env_specs

    env = GymEnv(env_id)
    check_env_specs(env, seed=0)
    env.close()


def test_spaces_and_layout(env_id: str) -> None:
    env = make(env_id)
    base = env.unwrapped
    assert isinstance(base, CodesignEnv)
    assert env.action_space == gym.spaces.Box(-1, 1, (base.action_dim,), np.float32)
    layout = base.observation_layout()
    assert layout["task"].stop == env.observation_space.shape[0]
    assert env.spec is not None and env.spec.max_episode_steps is not None
    env.close()


def test_seeded_determinism_and_pickling(env_id: str) -> None:
    a, b, c = make(env_id), make(env_id), make(env_id)
    ta, tb = rollout(a, 7, 200), rollout(b, 7, 200)
    assert same_trace(ta, tb)
    assert not same_trace(ta, rollout(c, 8, 200))
    # Pickling round-trips: a copy taken mid-episode continues identically.
    a.reset(seed=11)
    for _ in range(5):
        a.step(a.action_space.sample())
    clone = pickle.loads(pickle.dumps(a))
    acts = np.random.default_rng(0).uniform(-1, 1, (30, *a.action_space.shape))
    for act in acts.astype(np.float32):
        ra, rb = a.step(act), clone.step(act)
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1:4] == rb[1:4]
        if ra[2] or ra[3]:
            break
    for e in (a, b, c, clone):
        e.close()


def test_design_and_task_from_options(env_id: str) -> None:
    env = make(env_id)
    base = env.unwrapped
    ds, ts = base.design_space, base.task_space
    rng = np.random.default_rng(5)
    layout = base.observation_layout()
    for task in ts.grid(3):
        design = ds.sample(rng)
        obs, _ = env.reset(seed=1, options={"design": design, "task": task})
        np.testing.assert_array_equal(base.design, design)
        assert base.task == task
        np.testing.assert_allclose(obs[layout["design"]], ds.to_unit(design), atol=1e-6)
        np.testing.assert_allclose(obs[layout["task"]], ts.encode(task), atol=1e-6)
        # The conditioning part stays constant over the episode.
        obs2 = env.step(env.action_space.sample())[0]
        np.testing.assert_array_equal(obs2[layout["design"]], obs[layout["design"]])
    env.close()


def test_bad_designs_and_tasks_raise(env_id: str) -> None:
    env = make(env_id)
    ds, ts = env.unwrapped.design_space, env.unwrapped.task_space
    good = ds.sample(np.random.default_rng(0))
    p0 = ds.parameters[0]
    bads = []
    for bad_value in (np.nan, np.inf, p0.high + 1.0, p0.low - 1.0):
        d = good.copy()
        d[0] = bad_value
        bads.append(d)
    for design in bads:
        with pytest.raises(ValueError, match=p0.name):
            env.reset(options={"design": design})
    with pytest.raises(ValueError, match="values"):
        env.reset(options={"design": np.append(good, 0.0)})
    bad_tasks = (
        ["no-such-task", ts.n_tasks, -1] if ts.is_finite else [ts.high + 1, np.nan]
    )
    for task in bad_tasks:
        with pytest.raises(ValueError):
            env.reset(options={"task": task})
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"desing": good})
    env.close()


def test_reward_is_weighted_sum_of_terms(env_id: str) -> None:
    weights = {"w_int": 0.7, "w_suc": 3.0, "w_rob": 0.4}
    env = make(env_id, **weights)
    env.reset(seed=3)
    for _ in range(150):
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        for key in ("is_success", "robustness", *REWARD_KEYS):
            assert key in info
        assert 0.0 <= info["robustness"] <= 1.0
        expected = sum(weights["w_" + k.split("_")[1]] * info[k] for k in REWARD_KEYS)
        assert reward == pytest.approx(expected, rel=1e-12, abs=1e-12)
        if terminated or truncated:
            env.reset()
    env.close()


def test_w_rob_zero_removes_the_term(env_id: str) -> None:
    env = make(env_id, w_rob=0.0)
    env.reset(seed=2)
    for _ in range(100):
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert reward == pytest.approx(
            env.unwrapped.w_int * info["reward_int"]
            + env.unwrapped.w_suc * info["reward_suc"]
        )
        if terminated or truncated:
            env.reset()
    env.close()


def test_robustness_off_kwargs_keep_the_trajectory(env_id: str) -> None:
    """The q_rob switch (where an env has one) changes q_rob and reward_rob only."""
    off = dict(env_class(env_id).robustness_off_kwargs)
    a, b = make(env_id, w_rob=0.0), make(env_id, w_rob=0.0, **off)
    ta, tb = rollout(a, 5, 150), rollout(b, 5, 150)
    strip = ("robustness", "reward_rob")
    for trace in (ta, tb):
        for _, _, info in trace:
            for k in strip if info is not None else ():
                info.pop(k)
    assert same_trace(ta, tb)
    if off:
        assert all(i["robustness"] == 0.0 for *_, i in rollout(b, 6, 50) if i)
    a.close()
    b.close()


def test_rgb_array_render(env_id: str) -> None:
    env = make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[0] >= 64 and frame.shape[1] >= 64
    assert frame.std() > 0  # something is drawn
    env.close()


def test_bad_constructor_arguments(env_id: str) -> None:
    cls = gym.spec(env_id).entry_point
    module, _, name = cls.partition(":")
    env_cls = getattr(__import__(module, fromlist=[name]), name)
    for kwargs in (
        {"w_rob": -1.0},
        {"w_int": np.nan},
        {"disturbance_sigma": -0.1},
        {"render_mode": "human"},
    ):
        with pytest.raises(ValueError):
            env_cls(**kwargs)


def test_without_disturbance_motion_depends_on_actions_alone(env_id: str) -> None:
    """With σ_ε = 0 nothing random happens after reset; with σ_ε > 0 it does."""
    for sigma, expect_same in ((0.0, True), (None, False)):
        a, b = (
            make(env_id, disturbance_sigma=sigma),
            make(env_id, disturbance_sigma=sigma),
        )
        a.reset(seed=4)
        b.reset(seed=4)
        b.unwrapped.np_random = np.random.default_rng(999)  # a different stream
        acts = np.random.default_rng(1).uniform(-1, 1, (80, *a.action_space.shape))
        same = True
        for act in acts.astype(np.float32):
            oa, *_, da, ta, _ = a.step(act)
            ob, *_, db, tb, _ = b.step(act)
            same &= bool(np.array_equal(oa, ob))
            if da or ta or db or tb:
                break
        assert same == expect_same, f"sigma={sigma}"
        a.close()
        b.close()


def test_scripted_controller_runs(env_id: str) -> None:
    env = make(env_id)
    base = env.unwrapped
    ctrl = base.scripted_controller()
    env.reset(seed=0)
    ctrl.reset(base)
    for _ in range(20):
        action = ctrl.act(base)
        assert env.action_space.contains(np.asarray(action, dtype=np.float32))
        if env.step(action)[2]:
            break
    env.close()


def test_actions_are_checked_and_clipped(env_id: str) -> None:
    """Non-finite or wrong-length actions raise; out-of-range ones act as clipped."""
    big, clipped = make(env_id), make(env_id)
    dim = big.action_space.shape[0]
    big.reset(seed=5)
    clipped.reset(seed=5)
    rng = np.random.default_rng(2)
    for _ in range(15):
        a = rng.uniform(-3, 3, dim)
        a[0] = 1e308 if rng.random() < 0.5 else -1e308  # finite, sums overflow
        ra = big.step(np.full(dim, a[0]) if dim > 1 else a)
        rb = clipped.step(np.clip(np.full(dim, a[0]) if dim > 1 else a, -1, 1))
        assert np.array_equal(ra[0], rb[0]) and ra[1] == rb[1]
        ra, rb = big.step(a), clipped.step(np.clip(a, -1, 1))
        assert np.array_equal(ra[0], rb[0]) and ra[1] == rb[1]
        if ra[2] or ra[3]:
            break
    for bad in (np.full(dim, np.nan), np.full(dim, np.inf)):
        with pytest.raises(ValueError, match="action must be finite"):
            big.step(bad)
    count = f"{dim} value" + ("s" if dim > 1 else "")  # Catch's is one value
    with pytest.raises(ValueError, match=rf"action must have {count}, got {dim + 1}$"):
        big.step(np.zeros(dim + 1))
    big.close()
    clipped.close()
