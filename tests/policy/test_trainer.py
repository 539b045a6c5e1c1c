from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from codesign.envs import env_class
from codesign.policy import (
    CheckpointError,
    UniversalPolicy,
    load_checkpoint,
    preset,
    train,
)
from codesign.policy.checkpoint import save_checkpoint
from codesign.policy.networks import GaussianHead, make_actor, make_critic


def test_gradient_routing() -> None:
    head = GaussianHead(6, 2, (16, 16), -0.5)
    actor, critic = make_actor(head, 2), make_critic(6, (16, 16))
    loss = ClipPPOLoss(actor, critic, entropy_bonus=False, normalize_advantage=True)
    n = 64
    td = TensorDict(
        {
            "observation": torch.randn(n, 6),
            "action": torch.rand(n, 2) * 2 - 1,
            "action_log_prob": torch.randn(n),
            "advantage": torch.randn(n, 1),
            "value_target": torch.randn(n, 1),
        },
        [n],
    )
    out = loss(td)
    actor_params = list(head.parameters())
    critic_params = list(critic.parameters())
    g_obj = torch.autograd.grad(
        out["loss_objective"], actor_params + critic_params, allow_unused=True
    )
    g_crit = torch.autograd.grad(
        loss(td)["loss_critic"], actor_params + critic_params, allow_unused=True
    )
    na = len(actor_params)
    assert all(g is not None and g.abs().sum() > 0 for g in g_obj[:na])
    assert all(g is None or g.abs().sum() == 0 for g in g_obj[na:])
    assert all(g is None or g.abs().sum() == 0 for g in g_crit[:na])
    assert all(g is not None and g.abs().sum() > 0 for g in g_crit[na:])


def test_gae_matches_reference_loop() -> None:
    torch.manual_seed(0)
    n, t, gamma, lam = 3, 12, 0.97, 0.9
    critic = make_critic(4, (8,))
    obs = torch.randn(n, t, 4)
    nxt = torch.randn(n, t, 4)
    reward = torch.randn(n, t, 1)
    term = torch.rand(n, t, 1) < 0.15
    trunc = (torch.rand(n, t, 1) < 0.1) & ~term
    done = term | trunc
    td = TensorDict(
        {
            "observation": obs,
            "next": {
                "observation": nxt,
                "reward": reward,
                "done": done,
                "terminated": term,
                "truncated": trunc,
            },
        },
        [n, t],
    )
    GAE(gamma=gamma, lmbda=lam, value_network=critic)(td)
    with torch.no_grad():
        v, v_next = critic.module(obs), critic.module(nxt)
    adv = torch.zeros(n, t, 1)
    for i in range(n):
        running = torch.zeros(1)
        for k in reversed(range(t)):
            not_term = (~term[i, k]).float()
            not_done = (~done[i, k]).float()
            delta = reward[i, k] + gamma * v_next[i, k] * not_term - v[i, k]
            running = delta + gamma * lam * not_done * running
            adv[i, k] = running
    torch.testing.assert_close(td["advantage"], adv, rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(td["value_target"], adv + v, rtol=1e-5, atol=1e-5)


def _params(path: Path) -> dict[str, torch.Tensor]:
    ck = load_checkpoint(path)
    return {
        **{f"a.{k}": v for k, v in ck["actor"].items()},
        **{f"c.{k}": v for k, v in ck["critic"].items()},
    }


def _returns(out: Path) -> list[str]:
    with (out / "progress.csv").open() as f:
        return [row["episode_return"] for row in csv.DictReader(f)]


def test_smoke_training_outputs(smoke_run: Path, smoke_config) -> None:  # type: ignore[no-untyped-def]
    ck = load_checkpoint(smoke_run / "checkpoint.pt", env_id="codesign/VPush-v0")
    for key in (
        "optimizer",
        "rng_torch",
        "env_state",
        "versions",
        "platform",
        "seed",
        "obs_norm",
        "design_space",
        "task_space",
    ):
        assert key in ck
    final = load_checkpoint(smoke_run / "policy.pt")
    assert "env_state" not in final and final["frames"] == ck["frames"]
    assert ck["frames"] >= smoke_config().total_frames
    rows = list(csv.DictReader((smoke_run / "progress.csv").open()))
    assert len(rows) == ck["batches"]
    assert any((smoke_run / "tb").iterdir())
    policy = UniversalPolicy.load(smoke_run / "policy.pt", env_id="codesign/VPush-v0")
    act = policy.act(torch.zeros(policy.obs_dim).numpy())
    assert act.shape == (policy.action_dim,) and abs(act).max() <= 1


def test_same_seed_same_result(smoke_run: Path, tmp_path: Path, smoke_config) -> None:  # type: ignore[no-untyped-def]
    torch.manual_seed(123)
    before = torch.get_rng_state()
    train(smoke_config(), tmp_path / "b", progress=False)
    # The caller's generator is left as it was (the training seeds its own).
    assert torch.equal(torch.get_rng_state(), before)
    pa, pb = _params(smoke_run / "policy.pt"), _params(tmp_path / "b" / "policy.pt")
    assert all(torch.equal(pa[k], pb[k]) for k in pa)
    assert _returns(smoke_run) == _returns(tmp_path / "b")
    train(smoke_config(seed=1), tmp_path / "c", progress=False)
    pc = _params(tmp_path / "c" / "policy.pt")
    assert not all(torch.equal(pa[k], pc[k]) for k in pa)


def test_existing_run_needs_resume_flag(smoke_run: Path, smoke_config) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(FileExistsError, match="resume"):
        train(smoke_config(), smoke_run, progress=False)
    with pytest.raises(CheckpointError, match="differs"):
        train(smoke_config(lr=1e-3), smoke_run, resume=True, progress=False)
    # The number of env workers changes speed, not results: resuming with another
    # number is allowed (here the run is finished: nothing more is trained).
    before = _params(smoke_run / "policy.pt")
    train(smoke_config(n_workers=2), smoke_run, resume=True, progress=False)
    after = _params(smoke_run / "policy.pt")
    assert all(torch.equal(before[k], after[k]) for k in before)


def test_kill_and_resume_reaches_the_uninterrupted_result(
    tmp_path: Path,
    smoke_config,  # type: ignore[no-untyped-def]
) -> None:
    """Kill a training process after its first checkpoint, resume, compare."""
    out = tmp_path / "killed"
    cfg = smoke_config(
        total_frames=smoke_config().frames_per_batch * 6, checkpoint_every=2
    )
    ref = tmp_path / "ref"
    train(cfg, ref, progress=False)
    script = (
        "import sys, time\n"
        "from codesign.policy import preset, train\n"
        "from codesign.policy import trainer\n"
        "orig = trainer.save_checkpoint\n"
        "def slow(path, payload):\n"
        "    orig(path, payload); time.sleep(0.5)\n"
        "trainer.save_checkpoint = slow\n"
        f"cfg = preset('codesign/VPush-v0', 'smoke', torch_threads=1, "
        f"total_frames={cfg.total_frames}, checkpoint_every=2)\n"
        f"train(cfg, {str(out)!r}, progress=False)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script])
    ckpt = out / "checkpoint.pt"
    deadline = time.monotonic() + 120
    while not ckpt.exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert ckpt.exists(), "the training never wrote a checkpoint"
    assert not (out / "policy.pt").exists(), "killed too late: it had finished"
    assert load_checkpoint(ckpt)["batches"] < 6
    train(cfg, out, resume=True, progress=False)
    pa, pb = _params(ref / "policy.pt"), _params(out / "policy.pt")
    assert all(torch.equal(pa[k], pb[k]) for k in pa)
    assert _returns(ref) == _returns(out)


def test_short_env_names_and_unknown_envs(tmp_path: Path) -> None:
    """preset and PPOConfig take "Scoop" for codesign/Scoop-v0 (the paper preset used
    to fall back to the generic defaults); an unknown env fails before out_dir is
    made."""
    from codesign.policy import PPOConfig, preset

    assert preset("Scoop", "paper") == preset("codesign/Scoop-v0", "paper")
    assert PPOConfig(env_id="catch").env_id == "codesign/Catch-v0"
    assert PPOConfig(env_id="my/Env-v0").env_id == "my/Env-v0"  # not ours: as given
    with pytest.raises(ValueError, match="no environment is registered as 'Nope'"):
        train(PPOConfig(env_id="Nope"), tmp_path / "run", progress=False)
    assert not (tmp_path / "run").exists()


def test_normaliser_sees_every_frame_it_is_given(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The statistics come from norm_init_frames random-action frames, finished
    episodes reset and continued. TorchRL's init_stats stopped at the first episode end
    (Catch: 2416 of 8192 frames, before any catch), leaving the basket-contact features
    at std 0, which the 0.01 floor then multiplied by 100."""
    from codesign.policy import trainer as trainer_module
    from codesign.policy.batched_env import BatchedEnv

    steps = []
    real_step = BatchedEnv._step

    def counting(self, td):  # type: ignore[no-untyped-def]
        steps.append(1)
        return real_step(self, td)

    monkeypatch.setattr(BatchedEnv, "_step", counting)
    config = preset("codesign/Catch-v0", "paper")
    loc, scale = trainer_module._normaliser_stats(config, seed=123)
    assert len(steps) * min(config.n_envs, 16) >= config.norm_init_frames
    assert loc.shape == scale.shape == (env_class(config.env_id).obs_dim(),)
    assert bool((scale > trainer_module._MIN_OBS_SCALE).all()), scale


def test_refuses_other_env_and_damaged_files(smoke_run: Path, tmp_path: Path) -> None:
    src = smoke_run / "policy.pt"
    with pytest.raises(CheckpointError, match="VPush"):
        load_checkpoint(src, env_id="codesign/Catch-v0")
    data = src.read_bytes()
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="truncated or corrupt"):
        load_checkpoint(truncated)
    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(bytes(reversed(data)))
    with pytest.raises(CheckpointError, match="truncated or corrupt"):
        load_checkpoint(corrupt)
    other = tmp_path / "other.pt"
    torch.save({"hello": 1}, other)
    with pytest.raises(CheckpointError, match="not a codesign"):
        load_checkpoint(other)
    with pytest.raises(FileNotFoundError):
        load_checkpoint(tmp_path / "missing.pt")


def test_atomic_write_keeps_old_file_on_failure(tmp_path: Path) -> None:
    path = tmp_path / "ck.pt"
    save_checkpoint(path, {"x": 1})
    before = path.read_bytes()

    class Boom:
        def __reduce__(self):  # type: ignore[no-untyped-def]
            raise RuntimeError("boom")

    with pytest.raises(RuntimeError):
        save_checkpoint(path, {"x": Boom()})
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["ck.pt"]
    assert os.path.getsize(path) > 0


def test_two_env_workers_train_identically(
    smoke_run: Path, tmp_path: Path, smoke_config
) -> None:  # type: ignore[no-untyped-def]
    """Sharding the sub-envs over worker processes changes nothing but speed."""
    train(smoke_config(n_workers=2), tmp_path / "w2", progress=False)
    pa, pb = _params(smoke_run / "policy.pt"), _params(tmp_path / "w2" / "policy.pt")
    assert all(torch.equal(pa[k], pb[k]) for k in pa)


def test_skipping_unused_robustness_trains_identically(tmp_path: Path) -> None:
    """At w_rob = 0, ``log_robustness=False`` skips q_rob: same policy, NaN column."""
    from codesign.policy import preset

    # 256 steps per env: each finishes an episode (200 steps at the latest).
    small = {"n_envs": 2, "frames_per_env": 64, "total_frames": 512}
    small |= {"norm_init_frames": 64, "minibatch_size": 32, "torch_threads": 1}
    on = preset("codesign/Scoop-v0", "smoke", w_rob=0.0, **small)
    off = on.replace(log_robustness=False)
    assert off.skips_robustness and not on.skips_robustness
    assert off.env_constructor_kwargs["estimate_robustness"] is False
    assert "estimate_robustness" not in on.env_constructor_kwargs
    # With the reward using q_rob, the switch does nothing.
    rewarded = preset("codesign/Scoop-v0", "smoke", log_robustness=False, **small)
    assert not rewarded.skips_robustness
    assert "estimate_robustness" not in rewarded.env_constructor_kwargs
    # Envs without a costly q_rob have no switch: nothing is passed.
    vpush = preset("codesign/VPush-v0", "smoke", w_rob=0.0, log_robustness=False)
    assert vpush.env_constructor_kwargs == {"w_rob": 0.0}
    assert on.result_fields() == off.result_fields()  # a run resumes across it
    with pytest.raises(ValueError, match="log_robustness"):
        on.replace(log_robustness=0)
    train(on, tmp_path / "on", progress=False)
    train(off, tmp_path / "off", progress=False)
    pa, pb = (
        _params(tmp_path / "on" / "policy.pt"),
        _params(tmp_path / "off" / "policy.pt"),
    )
    assert all(torch.equal(pa[k], pb[k]) for k in pa)
    with (tmp_path / "off" / "progress.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    with (tmp_path / "on" / "progress.csv").open() as fh:
        rows_on = list(csv.DictReader(fh))
    assert [r["episodes"] for r in rows] == [r["episodes"] for r in rows_on]
    logged = [r["robustness"] for r in rows if int(r["episodes"]) > 0]
    assert logged and all(x == "nan" for x in logged)
    assert all(r["robustness"] != "nan" for r in rows_on if int(r["episodes"]) > 0)


def test_resuming_on_other_kernels_warns(
    smoke_run: Path,
    tmp_path: Path,
    smoke_config,  # type: ignore[no-untyped-def]
    caplog: pytest.LogCaptureFixture,
) -> None:
    import shutil

    out = tmp_path / "moved"
    shutil.copytree(smoke_run, out)
    ckpt = load_checkpoint(out / "checkpoint.pt")
    more = smoke_config(total_frames=ckpt["frames"] + smoke_config().frames_per_batch)
    save_checkpoint(out / "checkpoint.pt", {**ckpt, "platform": {"cpu": "elsewhere"}})
    with caplog.at_level("WARNING", logger="codesign.policy.trainer"):
        train(more, out, resume=True, progress=False)
    assert "other numerical kernels" in caplog.text and "cpu" in caplog.text
    caplog.clear()
    with caplog.at_level("WARNING", logger="codesign.policy.trainer"):  # same machine
        train(more, out, resume=True, progress=False)
    assert "other numerical kernels" not in caplog.text


def test_training_keeps_torchrl_info_out_of_stdout_and_restores_its_level(
    tmp_path: Path,
) -> None:
    import logging

    class Records(logging.Handler):
        def __init__(self) -> None:
            super().__init__(logging.NOTSET)
            self.seen: list[logging.LogRecord] = []

        def emit(self, record: logging.LogRecord) -> None:
            self.seen.append(record)

    log = logging.getLogger("torchrl")
    before, records = log.level, Records()
    log.addHandler(records)  # torchrl's own handler writes to stdout
    try:
        config = preset("codesign/VPush-v0", "smoke", torch_threads=1)
        train(config, tmp_path / "a", progress=False)
        assert not [r for r in records.seen if r.levelno < logging.WARNING]
        assert log.level == before
        log.setLevel(logging.DEBUG)  # a level the user chose is left alone
        train(config, tmp_path / "b", progress=False)
        assert log.level == logging.DEBUG
        assert any("Storage" in r.getMessage() for r in records.seen)
    finally:
        log.removeHandler(records)
        log.setLevel(before)
