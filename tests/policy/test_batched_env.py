from __future__ import annotations

import numpy as np
import torch
from torchrl.envs.utils import check_env_specs

from codesign.policy.batched_env import BatchedEnv

ENV = "codesign/VPush-v0"


def test_specs() -> None:
    env = BatchedEnv(ENV, 4, seed=0)
    check_env_specs(env, seed=0)
    env.close()


def test_partial_reset_only_resets_masked_envs() -> None:
    env = BatchedEnv(ENV, 3, seed=1)
    td = env.reset()
    td = env.rand_step(td)
    before = td["next", "observation"].clone()
    mask = torch.tensor([[True], [False], [False]])
    out = env.reset(td["next"].clone().set("_reset", mask))
    assert not torch.equal(out["observation"][0], before[0])
    assert torch.equal(out["observation"][1:], before[1:])
    env.close()


def drive(env: BatchedEnv, actions: torch.Tensor, td=None):  # type: ignore[no-untyped-def]
    td = env.reset() if td is None else td
    obs = []
    for a in actions:
        td = env.step(td.set("action", a))
        obs.append(td["next", "observation"].clone())
        td = td["next"].clone()
    return obs, td


def test_seeded_and_snapshot_restore_continue_identically() -> None:
    g = torch.Generator().manual_seed(0)
    actions = torch.rand(40, 3, 3, generator=g) * 2 - 1
    more = torch.rand(20, 3, 3, generator=g) * 2 - 1
    a, b = BatchedEnv(ENV, 3, seed=5), BatchedEnv(ENV, 3, seed=5)
    oa, ta = drive(a, actions)
    ob, _ = drive(b, actions)
    assert all(torch.equal(x, y) for x, y in zip(oa, ob, strict=True))
    other, _ = drive(BatchedEnv(ENV, 3, seed=6), actions[:1])
    assert not torch.equal(other[0], oa[0])
    # Snapshot mid-run; a restored copy continues exactly like the original.
    c = BatchedEnv(ENV, 3, seed=123)
    c.restore(a.snapshot())
    tc = c.reset()
    assert torch.equal(tc["observation"], ta["observation"])
    oa2, _ = drive(a, more, ta)
    oc2, _ = drive(c, more, tc)
    assert all(torch.equal(x, y) for x, y in zip(oa2, oc2, strict=True))
    for e in (a, b, c):
        e.close()


def test_episode_log_records_finished_episodes() -> None:
    env = BatchedEnv(ENV, 2, seed=0)
    td = env.reset()
    steps = 0
    while not env.episode_log and steps < 5000:
        td = env.rand_step(td)
        done = td["next", "done"]
        td = td["next"].clone()
        if done.any():
            td.set("_reset", done)
            td = env.reset(td)
        steps += 1
    log = env.pop_episode_log()
    assert log and env.episode_log == []
    assert log[0].length >= 1 and 0.0 <= log[0].robustness <= 1.0
    np.testing.assert_equal(isinstance(log[0].success, bool), True)
    env.close()
