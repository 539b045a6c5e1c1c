"""The public contract checker: a good env passes, each broken one fails its check."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from codesign.envs import ContractError, check_contract, env_class
from codesign.envs.base import CodesignEnv, SimStep
from codesign.spaces import DesignSpace, Parameter, TaskSpace


class Cart(CodesignEnv):
    """A cart pushed towards x = 1 by a motor of strength ``gain`` (the design)."""

    design_space = DesignSpace([Parameter("gain", 0.5, 2.0, unit="N")])
    task_space = TaskSpace.finite(["light", "heavy"])
    state_dim = 2
    action_dim = 1
    default_disturbance_sigma = 0.3

    def _reset_sim(self, design, task):
        self.gain, self.mass = float(design[0]), (0.5, 1.0)[task]
        self.x = self.v = 0.0
        return (self.x, self.v)

    def _push(self) -> float:
        return self.disturbance_sigma * self.np_random.normal()

    def _robustness(self) -> float:
        return max(0.0, 1.0 - abs(self.x - 1.0))

    def _step_sim(self, action):
        self.v += (self.gain * action[0] + self._push()) / self.mass * 0.05
        self.x += self.v * 0.05
        done = abs(self.x - 1.0) < 0.05
        q = self._robustness()
        return SimStep(
            (self.x, self.v),
            -abs(self.x - 1),
            5.0 * done,
            q,
            q,
            done,
            abs(self.x) > 3,
            {},
        )

    def _render_frame(self):
        return np.zeros((64, 64, 3), np.uint8)


class GlobalRandom(Cart):
    def _push(self) -> float:
        return self.disturbance_sigma * np.random.normal()  # noqa: NPY002


class BonusReward(Cart):
    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        return obs, reward + 1.0, terminated, truncated, info


class WideRobustness(Cart):
    def _robustness(self) -> float:
        return 2.0 - abs(self.x - 1.0)


class DeafToDisturbance(Cart):
    def _push(self) -> float:
        return 0.0


class Unpicklable(Cart):
    def _reset_sim(self, design, task):
        self.hook = lambda: None  # a lambda does not pickle
        return super()._reset_sim(design, task)


class NotCodesign(gym.Env):
    observation_space = gym.spaces.Box(-1, 1, (1,))
    action_space = gym.spaces.Box(-1, 1, (1,))


REGISTERED = {
    "checker/Cart-v0": Cart,
    "checker/GlobalRandom-v0": GlobalRandom,
    "checker/BonusReward-v0": BonusReward,
    "checker/WideRobustness-v0": WideRobustness,
    "checker/Deaf-v0": DeafToDisturbance,
    "checker/Unpicklable-v0": Unpicklable,
}
for _id, _cls in REGISTERED.items():
    if _id not in gym.registry:
        gym.register(_id, entry_point=_cls, max_episode_steps=40)
if "checker/NoLimit-v0" not in gym.registry:
    gym.register("checker/NoLimit-v0", entry_point=Cart)
    gym.register("checker/NotCodesign-v0", entry_point=NotCodesign)


def test_a_good_env_passes_every_check() -> None:
    check_contract("checker/Cart-v0")
    assert env_class("checker/Cart-v0") is Cart


@pytest.mark.parametrize(
    ("env_id", "failed", "fragment"),
    [
        # A global generator breaks every comparison of two seeded runs.
        (
            "checker/GlobalRandom-v0",
            {"gymnasium", "determinism", "robustness_off"},
            "self.np_random",
        ),
        ("checker/BonusReward-v0", {"reward"}, "not the weighted sum"),
        ("checker/WideRobustness-v0", {"reward"}, "outside [0, 1]"),
        ("checker/Deaf-v0", {"disturbance"}, "the disturbance changes nothing"),
        ("checker/Unpicklable-v0", {"determinism"}, "raised"),
        ("checker/NoLimit-v0", {"class"}, "max_episode_steps"),
    ],
)
def test_a_broken_env_fails_its_check_and_says_what_to_do(
    env_id: str, failed: set[str], fragment: str
) -> None:
    with pytest.raises(ContractError) as err:
        check_contract(env_id)
    assert set(err.value.failures) == failed, err.value.failures
    assert fragment in str(err.value)
    assert str(err.value).startswith(f"{env_id} fails {len(failed)} contract check")
    # Skipping the failed checks lets the rest pass.
    check_contract(env_id, skip=failed)


def test_bad_ids_and_skips_raise_value_errors() -> None:
    with pytest.raises(ValueError, match="not a CodesignEnv"):
        check_contract("checker/NotCodesign-v0")
    with pytest.raises(ValueError, match="no environment is registered as 'nope/X-v0'"):
        check_contract("nope/X-v0")
    with pytest.raises(ValueError, match=r"unknown checks \['speed'\]"):
        check_contract("checker/Cart-v0", skip=["speed"])
    with pytest.raises(ModuleNotFoundError):
        check_contract("no_such_module_here:checker/Cart-v0")


def test_the_check_command_reports_each_check_and_fails_with_status_one(
    capsys: pytest.CaptureFixture[str],
) -> None:
    import json

    from codesign.cli import main

    assert main(["check", "checker/Deaf-v0", "--skip", "gymnasium"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["env_id"] == "checker/Deaf-v0" and report["passed"] is False
    assert report["checks"]["gymnasium"] == "skipped"
    assert "the disturbance changes nothing" in report["checks"]["disturbance"]
    assert [k for k, v in report["checks"].items() if v == "ok"] == [
        "class",
        "determinism",
        "conditioning",
        "reward",
        "robustness_off",
    ]
    assert main(["check", "checker/Cart-v0"]) == 0
    assert json.loads(capsys.readouterr().out)["passed"] is True


def test_registered_envs_and_the_envs_command_list_an_env_of_ours(
    capsys: pytest.CaptureFixture[str],
) -> None:
    import json

    from codesign.cli import main
    from codesign.envs import ENV_IDS, registered_envs

    if "checker/Lazy-v0" not in gym.registry:
        # A string entry point into a module not imported: listing it would mean
        # importing the module, so it is left out.
        gym.register("checker/Lazy-v0", entry_point="no_such_module_here:Cart")
    ids = registered_envs()
    assert set(ENV_IDS) <= set(ids) and "checker/Cart-v0" in ids
    assert "checker/NotCodesign-v0" not in ids and "checker/Lazy-v0" not in ids
    assert "CartPole-v1" not in ids and list(ids) == sorted(ids)

    assert main(["envs", "--json"]) == 0
    entries = {e["env_id"]: e for e in json.loads(capsys.readouterr().out)}
    cart = entries["checker/Cart-v0"]
    assert cart["class"].endswith(":Cart") and cart["max_episode_steps"] == 40
    assert cart["design_space"]["parameters"][0]["name"] == "gain"
    assert cart["policy"] is None and cart["paper"] is False
    assert cart["settings"]["n_rollouts"] == 15 and cart["sigma"] == 0.3
    vpush = entries["codesign/VPush-v0"]
    assert vpush["paper"] is True and vpush["policy"]["success_rollouts"] == 500

    assert main(["envs"]) == 0
    text = capsys.readouterr().out
    assert "checker/Cart-v0  (" in text and "DesignSpace(gain∈[0.5, 2] N)" in text
    assert "none shipped (train one: codesign train test_checker:checker" in text
    with pytest.raises(SystemExit, match="--import no_such_module_here"):
        main(["envs", "--import", "no_such_module_here"])


def test_the_checks_raise_without_assert_statements() -> None:
    # `python -O` strips assert statements: a check written with them would pass
    # everything there. The checker raises through a function instead.
    import ast
    import inspect

    from codesign.envs import checker

    tree = ast.parse(inspect.getsource(checker))
    assert not [n.lineno for n in ast.walk(tree) if isinstance(n, ast.Assert)]
