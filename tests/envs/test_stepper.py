from __future__ import annotations

import numpy as np
import pytest

from codesign.envs.stepper import LocalStepper, ShardedStepper, make_stepper

ENV = "codesign/VPush-v0"


def drive(stepper, seeds: list[int], steps: int) -> list[np.ndarray]:  # type: ignore[no-untyped-def]
    stepper.reset(list(enumerate(seeds)))
    rng = np.random.default_rng(0)
    trace = [stepper.buffers.obs.copy()]
    for _ in range(steps):
        stepper.buffers.action[:] = rng.uniform(-1, 1, stepper.buffers.action.shape)
        stepper.step()
        b = stepper.buffers
        trace += [b.obs.copy(), b.reward.copy(), b.robustness.copy(), b.success.copy()]
    return trace


def test_sharded_equals_local_and_snapshot_round_trips() -> None:
    seeds = [3, 1, 4, 1, 5]
    local = LocalStepper(ENV, 5)
    sharded = ShardedStepper(ENV, 5, 2)
    try:
        ta, tb = drive(local, seeds, 30), drive(sharded, seeds, 30)
        assert all(np.array_equal(x, y) for x, y in zip(ta, tb, strict=True))
        # A snapshot of the sharded envs restored locally continues identically.
        snap = sharded.snapshot()
        assert len(snap) == 5
        other = LocalStepper(ENV, 5)
        other.restore(snap)
        for s in (sharded, other):
            s.buffers.action[:] = 0.3
            s.step()
        np.testing.assert_array_equal(sharded.buffers.obs, other.buffers.obs)
        other.close()
    finally:
        local.close()
        sharded.close()


def test_worker_errors_surface_and_bad_arguments() -> None:
    assert isinstance(make_stepper(ENV, 2, 1), LocalStepper)
    with pytest.raises(ValueError, match="n_workers"):
        ShardedStepper(ENV, 2, 3)
    s = ShardedStepper(ENV, 2, 2)
    try:
        with pytest.raises(RuntimeError, match="env worker failed"):
            s.reset([(0, None)], options={"design": [99.0]})
    finally:
        s.close()
