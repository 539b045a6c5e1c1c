"""The environment contract (SPEC §2), checked over every registered environment."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import codesign  # noqa: F401  (registers the environments)
from codesign.envs import ENV_IDS
from codesign.envs.checker import CHECKS


def make(env_id: str, **kwargs: object) -> gym.Env:
    return gym.make(env_id, disable_env_checker=True, **kwargs)


@pytest.fixture(params=ENV_IDS)
def env_id(request: pytest.FixtureRequest) -> str:
    return request.param


@pytest.mark.parametrize("check", list(CHECKS))
def test_contract_check(env_id: str, check: str) -> None:
    """Each check of the public checker (codesign.envs.check_contract) on every
    shipped env: spaces and layout, Gymnasium's check_env, seeded determinism and
    pickling, the design-task conditioning, the reward as the weighted sum of its
    terms, the q_rob switch, the disturbance as the only randomness after reset."""
    CHECKS[check](env_id)


def test_torchrl_check_env_specs(env_id: str) -> None:
    from torchrl.envs import GymEnv
    from torchrl.envs.utils import check_env_specs

    env = GymEnv(env_id)
    check_env_specs(env, seed=0)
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
    with pytest.raises(ValueError, match=r"design must have \d+ values?"):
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


def test_failed_reset_leaves_the_env_as_it_was(env_id: str) -> None:
    """A reset with a bad task raises before the design changes: env.design, the
    scene and the observation keep agreeing (q_rob and rendering read env.design)."""
    env = make(env_id)
    base = env.unwrapped
    ds, ts = base.design_space, base.task_space
    env.reset(seed=0)
    design, task = base.design.copy(), base.task
    other = ds.sample(np.random.default_rng(1))
    bad_task = "no-such-task" if ts.is_finite else ts.high + 1
    with pytest.raises(ValueError):
        env.reset(options={"design": other, "task": bad_task})
    np.testing.assert_array_equal(base.design, design)
    assert base.task == task
    env.close()


def test_step_needs_a_running_episode(env_id: str) -> None:
    """step() before the first reset, after a terminating step and after a blow-up
    truncation raises ResetNeeded (the scene has nothing to continue); a reset
    starts a new episode that steps again."""
    base = make(env_id).unwrapped
    action = np.zeros(base.action_dim, dtype=np.float32)
    with pytest.raises(gym.error.ResetNeeded, match="before the first reset"):
        base.step(action)
    real_step = base._step_sim
    for change, outcome, match in (
        ({"success": True}, 2, "terminated"),
        ({"reward_int": float("nan")}, 3, "blow-up"),
    ):
        base.reset(seed=0)
        base.step(action)  # a running episode steps
        base._step_sim = lambda a, change=change: real_step(a)._replace(**change)
        assert base.step(action)[outcome] is True
        base._step_sim = real_step
        with pytest.raises(gym.error.ResetNeeded, match=match):
            base.step(action)
    base.reset(seed=1)
    assert base.step(action)[0].shape == base.observation_space.shape
    base.close()


#: Control period of each env, s (the module constants the envs step with).
CONTROL_PERIODS = {
    "codesign/Catch-v0": "codesign.envs.catch:DT",
    "codesign/VPush-v0": "codesign.envs.vpush:CONTROL_DT",
    "codesign/Scoop-v0": "codesign.envs.scoop:CONTROL_DT",
    "codesign/PandaUPush-v0": "codesign.envs.panda_upush:CONTROL_PERIOD",
}


def test_render_fps_is_the_control_rate(env_id: str) -> None:
    """Gymnasium's video recorders play frames at metadata["render_fps"]; one frame
    is rendered per step, so it must be the control rate (Catch is 60 Hz, Panda
    UPush 10 Hz, not the base class's 30)."""
    import importlib

    module, _, name = CONTROL_PERIODS[env_id].partition(":")
    period = getattr(importlib.import_module(module), name)
    env = make(env_id)
    fps = env.unwrapped.metadata["render_fps"]
    env.close()
    assert fps == round(1.0 / period)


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
    # numpy scalars are numbers too, as for disturbance_sigma; a bool is not
    env = env_cls(w_rob=np.float32(0.5), w_int=np.int64(1), disturbance_sigma=0.0)
    assert (env.w_rob, env.w_int) == (0.5, 1.0) and type(env.w_rob) is float
    env.close()
    with pytest.raises(ValueError):
        env_cls(w_suc=True)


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
