from __future__ import annotations

import gc
import math
from pathlib import Path

import numpy as np
import pytest

from codesign.policy import PolicyEvaluator, UniversalPolicy

ENV = "codesign/VPush-v0"


@pytest.fixture
def policy(smoke_run: Path) -> UniversalPolicy:
    return UniversalPolicy.load(smoke_run / "policy.pt")


def pairs() -> list[tuple[list[float], object]]:
    return [([0.5], "circle"), ([2.0], "square"), ([1.2], 0)]


def test_same_seed_same_scores_and_exact_count(policy: UniversalPolicy) -> None:
    a = PolicyEvaluator(policy, n_rollouts=3, w=0.5, seed=7)
    b = PolicyEvaluator(policy, n_rollouts=3, w=0.5, seed=7, n_envs=2)
    sa, sb = a.evaluate(pairs()), b.evaluate(pairs())
    assert [s.score for s in sa] == [s.score for s in sb]
    assert a.rollouts == 9 and b.rollouts == 9
    a.evaluate(pairs()[:1])
    assert a.rollouts == 12
    rate, se = a.test_success([1.0], n=4)
    assert a.rollouts == 12 and a.test_rollouts == 4
    assert 0.0 <= rate <= 1.0 and se >= 0.0
    for s in sa:
        assert 0.0 <= s.score <= 1.0
        assert s.score == pytest.approx(0.5 * s.q_suc + 0.5 * s.q_rob)
        assert s.n_rollouts == 3 and s.score_se >= 0 and math.isfinite(s.q_rob_se)
    a.close()
    b.close()


def test_common_random_numbers_across_designs(policy: UniversalPolicy) -> None:
    ev = PolicyEvaluator(policy, n_rollouts=2, w=1.0, seed=1)
    jobs = [(np.array([d]), 0, ev._seed(0, 0, 0)) for d in (0.5, 2.5)]
    # Same task and rollout index -> same seed whatever the design.
    assert jobs[0][2] == jobs[1][2]
    assert ev._seed(0, 0, 0) != ev._seed(0, 1, 0) != ev._seed(0, 0, 1)
    ev.close()


def test_w_one_is_the_success_rate(policy: UniversalPolicy) -> None:
    ev = PolicyEvaluator(policy, n_rollouts=2, w=1.0)
    for s in ev.evaluate(pairs()):
        assert s.score == s.q_suc
    ev.close()


def test_success_only_scores_without_robustness_are_the_same() -> None:
    """w = 1 with ``robustness=False``: Scoop skips its estimates, scores unchanged."""
    scoop = UniversalPolicy.pretrained("codesign/Scoop-v0")  # it lifts the cube
    jobs = [([0.045, 20.0], 0.015), ([0.06, 5.0], 0.012)]
    on = PolicyEvaluator(scoop, n_rollouts=3, w=1.0, seed=2, n_envs=3)
    off = PolicyEvaluator(
        scoop, n_rollouts=3, w=1.0, seed=2, n_envs=3, robustness=False
    )
    assert off.env_kwargs["estimate_robustness"] is False
    a, b = on.evaluate(jobs), off.evaluate(jobs)
    assert [(s.score, s.score_se, s.q_suc) for s in a] == [
        (s.score, s.score_se, s.q_suc) for s in b
    ]
    assert max(s.q_suc for s in a) > 0 and max(s.q_rob for s in a) > 0
    assert all(math.isnan(s.q_rob) for s in b)
    assert on.test_success(jobs[0][0], n=3) == off.test_success(jobs[0][0], n=3)
    # The rollouts behind test_success: the same successes, q_rob only where computed.
    count = on.test_rollouts
    ron, roff = on.test_results(jobs[0][0], n=3), off.test_results(jobs[0][0], n=3)
    assert on.test_rollouts == count + 3
    assert [r.success for r in ron] == [r.success for r in roff]
    assert np.mean([r.success for r in ron]) == on.test_success(jobs[0][0], n=3)[0]
    assert all(math.isfinite(r.robustness) for r in ron)
    assert all(math.isnan(r.robustness) for r in roff)
    for bad in (0, 1.5, True):
        with pytest.raises(ValueError, match="n must be an integer"):
            on.test_results(jobs[0][0], n=bad)
    with pytest.raises(ValueError, match="w = 1"):
        PolicyEvaluator(scoop, w=0.5, robustness=False)
    for ev in (on, off):
        ev.close()


def test_stochastic_actions_reproducible_across_batching(
    policy: UniversalPolicy,
) -> None:
    a = PolicyEvaluator(policy, n_rollouts=3, w=0.3, deterministic=False, n_envs=1)
    b = PolicyEvaluator(policy, n_rollouts=3, w=0.3, deterministic=False, n_envs=5)
    assert [s.score for s in a.evaluate(pairs())] == [
        s.score for s in b.evaluate(pairs())
    ]


def test_worker_processes_share_a_batch_and_change_no_result(
    policy: UniversalPolicy,
) -> None:
    # Sampled actions: each rollout's generator is rebuilt from its job in the worker.
    kwargs = dict(n_rollouts=5, w=0.5, seed=3, deterministic=False, n_envs=4)
    one = PolicyEvaluator(policy, **kwargs)
    three = PolicyEvaluator(policy, **kwargs, n_workers=3)
    assert three._workers == []  # started at the first batch, not before
    a, b = one.evaluate(pairs()), three.evaluate(pairs())
    assert [(s.score, s.q_suc, s.q_rob, s.score_se) for s in a] == [
        (s.score, s.q_suc, s.q_rob, s.score_se) for s in b
    ]
    assert one.test_results([1.3], n=7) == three.test_results([1.3], n=7)
    assert (one.rollouts, one.test_rollouts) == (three.rollouts, three.test_rollouts)
    processes = [w.process for w in three._workers]
    assert len(processes) == 2 and all(p.is_alive() for p in processes)
    # A failing batch raises here, and leaves no stale answer in a pipe.
    bad = [(np.array([99.0]), 0, 1)] * 6
    with pytest.raises((ValueError, RuntimeError), match="alpha3"):
        three.run(bad)
    assert [s.score for s in three.evaluate(pairs())] == [s.score for s in a]
    three.close()
    assert not any(p.is_alive() for p in processes) and three._workers == []
    # An evaluator collected without close() stops its workers too.
    three.run([(np.array([1.0]), 0, 5)] * 3)  # after close(), workers start again
    processes = [w.process for w in three._workers]
    assert len(processes) == 2 and all(p.is_alive() for p in processes)
    del three
    gc.collect()
    assert not any(p.is_alive() for p in processes)
    one.close()


def test_bad_arguments(policy: UniversalPolicy) -> None:
    with pytest.raises(ValueError, match="n_workers must be an integer >= 1"):
        PolicyEvaluator(policy, n_workers=0)
    with pytest.raises(ValueError, match="w must"):
        PolicyEvaluator(policy, w=1.5)
    with pytest.raises(ValueError, match="n_rollouts"):
        PolicyEvaluator(policy, n_rollouts=0)
    with pytest.raises(ValueError, match="sigma"):
        PolicyEvaluator(policy, sigma=-1.0)
    for seed in (-1, 1.5, True):  # used to fail at evaluate(), or be truncated
        with pytest.raises(ValueError, match="seed must be a non-negative integer"):
            PolicyEvaluator(policy, seed=seed)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="trained on 'codesign/VPush-v0'"):
        PolicyEvaluator(policy, env_id="codesign/Catch-v0")
    with pytest.raises(ValueError, match="no environment is registered as 'Nope'"):
        PolicyEvaluator(policy, env_id="Nope")
    ev = PolicyEvaluator(policy, n_rollouts=1)
    with pytest.raises(ValueError, match=r"alpha3|bounds"):
        ev.evaluate([([5.0], 0)])
    with pytest.raises(ValueError, match="unknown task"):
        ev.evaluate([([1.0], "triangle")])
    with pytest.raises(ValueError, match="at least one"):
        ev.evaluate([])
    assert ev.rollouts == 0
    ev.close()


@pytest.mark.parametrize("deterministic", [True, False])
def test_a_recorded_rollout_is_the_one_evaluate_scores(
    deterministic: bool, tmp_path: Path
) -> None:
    # The shipped policy (it succeeds and engages, so every field is exercised).
    ev = PolicyEvaluator(
        UniversalPolicy.pretrained(ENV),
        n_rollouts=3,
        w=0.5,
        deterministic=deterministic,
    )
    rec = ev.record([1.2], "square", rollout=2, every=3)
    job = (np.array([1.2]), 1, ev._seed(0, 1, 2))  # evaluate's stream, rollout 2
    assert rec.rollout == ev.run([job])[0]
    assert rec.task == 1 and rec.env_id == ENV and ev.rollouts == 0
    # The pair's score is the mean over the rollouts record() reproduces one by one.
    rollouts = [ev.record([1.2], 1, rollout=j).rollout for j in range(3)]
    score = ev.evaluate([([1.2], 1)])[0]
    assert score.q_suc == np.mean([r.success for r in rollouts])
    assert score.q_rob == pytest.approx(np.mean([r.robustness for r in rollouts]))
    n = rec.rollout.length
    assert len(rec.frames) == 1 + n // 3 + (n % 3 != 0)
    assert rec.frames[0].shape == (480, 480, 3) and rec.frames[0].dtype == np.uint8
    files = rec.save(tmp_path / "d1.2")  # the suffix is added, not replaced
    assert files["gif"] == str(tmp_path / "d1.2.gif")
    from PIL import Image

    with Image.open(files["gif"]) as gif:
        assert gif.n_frames >= 2
    with Image.open(files["filmstrip"]) as strip:
        assert strip.size == (6 * 480, 480)
    from codesign.envs.rendering import save_animation

    with pytest.raises(ValueError, match="at least one frame"):
        save_animation([], tmp_path / "none")
    with pytest.raises(ValueError, match="rollout must be an integer >= 0"):
        ev.record([1.2], 1, rollout=-1)
    with pytest.raises(ValueError, match="every must be an integer >= 1"):
        ev.record([1.2], 1, every=0)
    with pytest.raises(ValueError, match="alpha3"):
        ev.record([9.0], 1)
    ev.close()


@pytest.mark.parametrize("deterministic", [True, False])
def test_a_recorded_test_rollout_is_the_one_test_results_runs(
    deterministic: bool,
) -> None:
    ev = PolicyEvaluator(
        UniversalPolicy.pretrained(ENV), sigma=0.5, deterministic=deterministic
    )
    results = ev.test_results([1.2], n=5)
    recs = [ev.record_test([1.2], j, n=5, every=50) for j in range(5)]
    assert [r.rollout for r in recs] == results
    # Finite H: the tasks in turn, as test_results runs them.
    assert [r.task for r in recs] == [j % ev.task_space.n_tasks for j in range(5)]
    assert ev.test_rollouts == 5 and ev.rollouts == 0
    # The test stream, not evaluate's: rollout 0 of (d, task 0) is another rollout.
    assert recs[0].rollout != ev.record([1.2], 0).rollout
    with pytest.raises(ValueError, match=r"index must be in \[0, 5\)"):
        ev.record_test([1.2], 5, n=5)
    with pytest.raises(ValueError, match="index must be an integer"):
        ev.record_test([1.2], 1.0, n=5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="n must be an integer >= 1"):
        ev.record_test([1.2], 0, n=0)
    ev.close()
