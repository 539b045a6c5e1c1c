"""The policies shipped inside the package reproduce their model cards."""

from __future__ import annotations

import json
import math
from importlib import resources
from pathlib import Path

import pytest
import torch

from codesign.envs import ENV_IDS, own_env_id
from codesign.policy import PolicyEvaluator, UniversalPolicy
from codesign.policy.model_card import random_pair_success
from codesign.policy.universal import pretrained_path

CARDS = sorted(Path(str(resources.files("codesign") / "policies")).glob("*.json"))


@pytest.mark.parametrize("card_path", CARDS, ids=[p.stem for p in CARDS])
def test_shipped_policy_reproduces_its_card(card_path: Path) -> None:
    card = json.loads(card_path.read_text())
    policy = UniversalPolicy.pretrained(card["env_id"])
    assert policy.frames == card["frames"]
    measured = card["random_pair_success"]
    n = min(60, measured["n"])
    again = random_pair_success(policy, n, seed=measured["seed"])
    assert again.sigma == measured["sigma"]
    band = 2.0 * math.sqrt(measured["se"] ** 2 + again.se**2)
    assert abs(again.rate - measured["rate"]) <= band, (again, measured)


def test_card_files_are_complete() -> None:
    assert CARDS, "no shipped policy found"
    for card_path in CARDS:
        card = json.loads(card_path.read_text())
        for key in ("command", "frames", "seed", "wall_time_s", "versions"):
            assert key in card
        assert card_path.with_suffix(".md").exists()
        assert (card_path.parent / card["file"]).exists()


def test_every_registered_env_ships_a_policy() -> None:
    for env_id in ENV_IDS:
        assert pretrained_path(env_id).is_file(), env_id


def test_missing_shipped_policy_says_what_to_do(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import codesign.policy.universal as universal

    monkeypatch.setattr(universal, "pretrained_path", lambda env_id: tmp_path / "no.pt")
    with pytest.raises(FileNotFoundError, match="codesign train codesign/VPush-v0"):
        UniversalPolicy.pretrained("codesign/VPush-v0")


def test_an_env_of_another_namespace_gets_no_shipped_policy() -> None:
    # pretrained_path maps by the short name only: my/VPush-v0 is not our VPush.
    with pytest.raises(FileNotFoundError, match=r"'my/VPush-v0'.*own envs only"):
        UniversalPolicy.pretrained("my/VPush-v0")
    assert UniversalPolicy.pretrained("codesign.envs:codesign/VPush-v0").env_id
    with pytest.raises(FileNotFoundError, match="own envs only"):
        UniversalPolicy.pretrained("my_envs:my/VPush-v0")


def test_a_shipped_policy_is_found_by_the_short_name_the_cli_takes() -> None:
    full = UniversalPolicy.pretrained("codesign/VPush-v0")
    for name in ("VPush", "vpush", "VPush-v0"):
        policy = UniversalPolicy.pretrained(name)
        assert policy.env_id == "codesign/VPush-v0"
        assert all(
            torch.equal(a, b)
            for a, b in zip(policy.head.state_dict().values(),
                            full.head.state_dict().values(), strict=True)
        )  # fmt: skip
    assert own_env_id("catch") == "codesign/Catch-v0"
    assert own_env_id("codesign/PandaUPush-v0") == "codesign/PandaUPush-v0"
    assert own_env_id("my/Catch-v0") is None and own_env_id("Reach") is None
    # a version nothing registers is not ours (it used to map to v0)
    for name in ("VPush-v1", "codesign/VPush-v7", "Catch-v0-extra"):
        assert own_env_id(name) is None, name
    assert own_env_id("vpush-V0") == "codesign/VPush-v0"
    with pytest.raises(FileNotFoundError, match="own envs only"):
        UniversalPolicy.pretrained("Reach")
    ev = PolicyEvaluator(UniversalPolicy.pretrained("VPush"), "vpush", n_rollouts=1)
    assert ev.env_id == "codesign/VPush-v0"
    ev.close()
