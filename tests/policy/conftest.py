from __future__ import annotations

from pathlib import Path

import pytest

from codesign.policy import PPOConfig, preset, train

ENV = "codesign/VPush-v0"


def smoke_config(**overrides: object) -> PPOConfig:
    return preset(ENV, "smoke", torch_threads=1, **overrides)


@pytest.fixture(name="smoke_config")
def smoke_config_fixture():  # type: ignore[no-untyped-def]
    """The smoke PPO config for VPush, as a factory taking overrides."""
    return smoke_config


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One smoke training shared by the tests that only read its outputs."""
    out = tmp_path_factory.mktemp("smoke")
    train(smoke_config(), out, progress=False)
    return out
