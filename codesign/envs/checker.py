"""Check that an environment keeps the contract the trainer and the evaluator rely on.

Like Gymnasium's ``check_env``, for the codesign part of the contract
(:mod:`codesign.envs.base`): a new environment that passes :func:`check_contract` can
be trained with :func:`codesign.policy.train`, scored with
:class:`~codesign.policy.PolicyEvaluator` and optimised with
:func:`codesign.optimize_design`. The four shipped environments pass it (the test suite
runs every check on each).

Each check is a function of the env id that raises ``AssertionError`` with what went
wrong and what the contract asks instead; :data:`CHECKS` names them, and
:func:`check_contract` runs them all and reports every failure at once.

Example:
    >>> from codesign.envs import check_contract
    >>> check_contract("codesign/VPush-v0")  # raises ContractError on a failure
"""

from __future__ import annotations

import pickle
import warnings
from collections.abc import Callable, Iterable, Mapping
from typing import Any, cast

import gymnasium as gym
import numpy as np

from codesign.envs import env_class
from codesign.envs.base import CodesignEnv

__all__ = ["CHECKS", "ContractError", "check_contract"]

REWARD_KEYS = ("reward_int", "reward_suc", "reward_rob")
_CLASS_ATTRIBUTES = (
    "design_space",
    "task_space",
    "state_dim",
    "action_dim",
    "default_disturbance_sigma",
)

Trace = list[tuple[np.ndarray, float | None, dict[str, Any] | None]]


class ContractError(AssertionError):
    """One or more contract checks failed; ``failures`` maps each check to its
    message."""

    def __init__(self, env_id: str, failures: Mapping[str, str]) -> None:
        self.env_id = env_id
        self.failures = dict(failures)
        lines = [f"{env_id} fails {len(failures)} contract check(s):"]
        lines += [f"  [{name}] {message}" for name, message in failures.items()]
        super().__init__("\n".join(lines))


def _require(condition: object, message: str) -> None:
    """Raise ``AssertionError(message)`` unless ``condition`` holds (an ``assert``
    would vanish under ``python -O``, and the check with it)."""
    if not condition:
        raise AssertionError(message)


def _make(env_id: str, **kwargs: Any) -> gym.Env:
    return gym.make(env_id, disable_env_checker=True, **kwargs)


def _base(env: gym.Env) -> CodesignEnv:
    return cast("CodesignEnv", env.unwrapped)


def _actions(env: gym.Env, seed: int, steps: int) -> np.ndarray:
    """``steps`` uniform random actions of the env's shape, as float32."""
    shape = (steps, *(env.action_space.shape or ()))
    return np.random.default_rng(seed).uniform(-1, 1, shape).astype(np.float32)


def _rollout(env: gym.Env, seed: int, steps: int) -> Trace:
    """Observations, rewards and infos of ``steps`` fixed random actions from a
    seeded reset (the env resets itself, unseeded, when an episode ends)."""
    obs, _ = env.reset(seed=seed)
    trace: Trace = [(obs.copy(), None, None)]
    for a in _actions(env, 1234, steps):
        obs, reward, terminated, truncated, info = env.step(a)
        trace.append((obs.copy(), float(reward), dict(info)))
        if terminated or truncated:
            obs, _ = env.reset()
            trace.append((obs.copy(), None, None))
    return trace


def _first_difference(a: Trace, b: Trace, skip: Iterable[str] = ()) -> str | None:
    """Where two traces first differ (``None`` if they are identical)."""
    skip = set(skip)
    if len(a) != len(b):
        return f"the episodes end at different steps ({len(a)} and {len(b)} entries)"
    for step, ((oa, ra, ia), (ob, rb, ib)) in enumerate(zip(a, b, strict=True)):
        if not np.array_equal(oa, ob):
            return f"the observations differ at entry {step}"
        if ra != rb:
            return f"the rewards differ at entry {step} ({ra} and {rb})"
        if (ia is None) != (ib is None):
            return f"one episode resets at entry {step}, the other does not"
        if ia is not None and ib is not None:
            keys_a, keys_b = set(ia) - skip, set(ib) - skip
            if keys_a != keys_b:
                return f"the info keys differ at entry {step}: {keys_a ^ keys_b}"
            for key in keys_a:
                if not np.array_equal(np.asarray(ia[key]), np.asarray(ib[key])):
                    return f"info[{key!r}] differs at entry {step}"
    return None


def check_class(env_id: str) -> None:
    """A registered :class:`CodesignEnv` subclass with its class attributes set, a
    registered time limit and ``Box(-1, 1)`` actions."""
    cls = env_class(env_id)
    missing = [name for name in _CLASS_ATTRIBUTES if not hasattr(cls, name)]
    _require(not missing, f"{cls.__name__} does not set the class attributes {missing}")
    spec = gym.spec(env_id.rpartition(":")[2])
    _require(
        spec.max_episode_steps is not None,
        "register the env with max_episode_steps=...: the time limit comes from the "
        "registration, never from inside step",
    )
    env = _make(env_id)
    try:
        _require(
            isinstance(env.unwrapped, CodesignEnv),
            f"gymnasium.make builds a {type(env.unwrapped).__name__}, not a "
            "CodesignEnv",
        )
        want = gym.spaces.Box(-1, 1, (cls.action_dim,), np.float32)
        _require(
            env.action_space == want, f"action space {env.action_space}, not {want}"
        )
        layout = cls.observation_layout()
        _require(
            env.observation_space.shape == (layout["task"].stop,),
            f"observation space of shape {env.observation_space.shape}, not the "
            f"layout's ({layout['task'].stop},): state, design and task",
        )
    finally:
        env.close()


def check_gymnasium(env_id: str) -> None:
    """Gymnasium's own ``check_env`` (its warning about unbounded observation boxes,
    which physical states are, is ignored)."""
    from gymnasium.utils.env_checker import check_env

    env = _make(env_id).unwrapped
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env, skip_render_check=True)
    finally:
        env.close()
    unexpected = [
        str(w.message)
        for w in caught
        if "Box" not in str(w.message) or "infinit" not in str(w.message)
    ]
    _require(not unexpected, f"gymnasium's check_env warns: {unexpected}")


def check_determinism(env_id: str, steps: int = 200) -> None:
    """The same seed and actions give the same episode, another seed another one, and a
    pickled copy taken mid-episode goes on identically (training resumes from pickled
    envs)."""
    a, b, c = _make(env_id), _make(env_id), _make(env_id)
    try:
        ta = _rollout(a, 7, steps)
        where = _first_difference(ta, _rollout(b, 7, steps))
        _require(
            where is None,
            f"two runs from reset(seed=7) with the same actions differ: {where}; draw "
            "every random number from self.np_random, never from a global generator",
        )
        _require(
            _first_difference(ta, _rollout(c, 8, steps)) is not None,
            "reset(seed=7) and reset(seed=8) give the same episode: the seed reaches "
            "nothing (sample the design, task and disturbances from self.np_random)",
        )
        a.reset(seed=11)
        for _ in range(5):
            a.step(a.action_space.sample())
        clone = pickle.loads(pickle.dumps(a))
        for k, act in enumerate(_actions(a, 0, 30)):
            ra, rb = a.step(act), clone.step(act)
            _require(
                np.array_equal(ra[0], rb[0]) and ra[1:4] == rb[1:4],
                f"a pickled copy of the env differs from the original {k + 1} steps "
                "later; make the whole simulation state picklable",
            )
            if ra[2] or ra[3]:
                break
        clone.close()
    finally:
        for env in (a, b, c):
            env.close()


def check_conditioning(env_id: str) -> None:
    """``reset(options={"design": d, "task": h})`` uses that pair, and the observation
    carries it (design scaled to [0, 1], task encoded) unchanged over the episode."""
    env = _make(env_id)
    base = _base(env)
    ds, ts = base.design_space, base.task_space
    layout = base.observation_layout()
    rng = np.random.default_rng(5)
    try:
        for task in ts.grid(3):
            design = ds.sample(rng)
            obs, _ = env.reset(seed=1, options={"design": design, "task": task})
            _require(
                np.array_equal(base.design, design) and base.task == task,
                "reset did not use the design and task given in options",
            )
            _require(
                np.allclose(obs[layout["design"]], ds.to_unit(design), atol=1e-6),
                "the observation's design part is not the design scaled to [0, 1]",
            )
            _require(
                np.allclose(obs[layout["task"]], ts.encode(task), atol=1e-6),
                "the observation's task part is not the task's encoding",
            )
            later = env.step(env.action_space.sample())[0]
            _require(
                np.array_equal(later[layout["design"]], obs[layout["design"]])
                and np.array_equal(later[layout["task"]], obs[layout["task"]]),
                "the design or task part of the observation changed during a step",
            )
    finally:
        env.close()


def check_reward(env_id: str, steps: int = 150) -> None:
    """Every step's ``info`` holds ``is_success``, ``robustness`` in [0, 1] and the
    reward terms, and the reward is ``w_int·reward_int + w_suc·reward_suc +
    w_rob·reward_rob`` for any weights (w_rob = 0 included)."""
    for weights in ({"w_int": 0.7, "w_suc": 3.0, "w_rob": 0.4}, {"w_rob": 0.0}):
        env = _make(env_id, **weights)
        base = _base(env)
        try:
            env.reset(seed=3)
            for _ in range(steps):
                _, reward, terminated, truncated, info = env.step(
                    env.action_space.sample()
                )
                keys = ("is_success", "robustness", *REWARD_KEYS)
                missing = [k for k in keys if k not in info]
                _require(not missing, f"info lacks {missing}")
                q = info["robustness"]
                _require(0.0 <= q <= 1.0, f"info['robustness'] = {q} is outside [0, 1]")
                expected = (
                    base.w_int * info["reward_int"]
                    + base.w_suc * info["reward_suc"]
                    + base.w_rob * info["reward_rob"]
                )
                _require(
                    np.isclose(float(reward), expected, rtol=1e-12, atol=1e-12),
                    f"reward {reward} is not the weighted sum of its terms ({expected})"
                    f" at weights {weights}",
                )
                if terminated or truncated:
                    env.reset()
        finally:
            env.close()


def check_robustness_off(env_id: str, steps: int = 150) -> None:
    """The class's ``robustness_off_kwargs`` change ``robustness`` and ``reward_rob``
    only (they read 0): the trajectory is the same."""
    off = dict(env_class(env_id).robustness_off_kwargs)
    a, b = _make(env_id, w_rob=0.0), _make(env_id, w_rob=0.0, **off)
    try:
        where = _first_difference(
            _rollout(a, 5, steps), _rollout(b, 5, steps), ("robustness", "reward_rob")
        )
        _require(
            where is None, f"robustness_off_kwargs {off} change the episode: {where}"
        )
        if off:
            q = [i["robustness"] for *_, i in _rollout(b, 6, 50) if i]
            _require(all(x == 0.0 for x in q), "with robustness off, q_rob must read 0")
    finally:
        a.close()
        b.close()


def check_disturbance(env_id: str, steps: int = 80) -> None:
    """After reset the disturbance is the only randomness: at σ_ε = 0 two envs whose
    generators differ step alike, at the default σ_ε they do not."""
    for sigma, expect_same in ((0.0, True), (None, False)):
        a, b = (
            _make(env_id, disturbance_sigma=sigma),
            _make(env_id, disturbance_sigma=sigma),
        )
        try:
            a.reset(seed=4)
            b.reset(seed=4)
            b.unwrapped.np_random = np.random.default_rng(999)  # another stream
            same = True
            for act in _actions(a, 1, steps):
                oa, *_, da, ta, _ = a.step(act)
                ob, *_, db, tb, _ = b.step(act)
                same &= bool(np.array_equal(oa, ob))
                if da or ta or db or tb:
                    break
        finally:
            a.close()
            b.close()
        if expect_same:
            _require(
                same,
                "at disturbance_sigma=0 the episode still depends on the random "
                "generator after reset; only the disturbance may draw from it",
            )
        else:
            _require(
                not same,
                f"at the default disturbance_sigma the disturbance changes nothing "
                f"in {steps} steps; draw it from self.np_random and apply it to the "
                "object",
            )


#: The checks :func:`check_contract` runs, by name.
CHECKS: dict[str, Callable[[str], None]] = {
    "class": check_class,
    "gymnasium": check_gymnasium,
    "determinism": check_determinism,
    "conditioning": check_conditioning,
    "reward": check_reward,
    "robustness_off": check_robustness_off,
    "disturbance": check_disturbance,
}


def check_contract(env_id: str, *, skip: Iterable[str] = ()) -> None:
    """Run every check of :data:`CHECKS` on a registered env; raise on any failure.

    Args:
        env_id: A registered id, or ``"module:id"`` to import the module that
            registers it first.
        skip: Names of checks not to run.

    Raises:
        ContractError: listing every failed check with its message (an exception
            inside a check counts as its failure).
        ValueError: an unknown check name in ``skip``, or an id that is not a
            registered :class:`CodesignEnv` (from :func:`~codesign.envs.env_class`).
    """
    skip = set(skip)
    unknown = skip - set(CHECKS)
    if unknown:
        raise ValueError(
            f"unknown checks {sorted(unknown)}; choose from {list(CHECKS)}"
        )
    env_class(env_id)  # a clear error for an id that is no CodesignEnv
    failures: dict[str, str] = {}
    for name, check in CHECKS.items():
        if name in skip:
            continue
        try:
            check(env_id)
        except AssertionError as exc:
            failures[name] = str(exc) or "an assertion failed"
        except Exception as exc:
            failures[name] = f"raised {type(exc).__name__}: {exc}"
    if failures:
        raise ContractError(env_id, failures)
