"""The command line, run as a user would type it."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from codesign.cli import build_parser, resolve_env_id


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    return subprocess.run(
        [sys.executable, "-m", "codesign.cli", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=600,
    )


def interrupt(args: tuple[str, ...], ready: Path) -> str:
    """Run the CLI, press Ctrl-C once ``ready`` exists; exit 130, no traceback."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "codesign.cli", *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=dict(os.environ, PYTHONWARNINGS="ignore"),
        # A shell's background job (CI's, say) inherits SIGINT ignored, and Python
        # then keeps it ignored: the child gets the default back, as at a terminal.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 300
        while not ready.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert ready.exists()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err[-2000:]
    assert "Traceback" not in err
    return err


def test_resolve_env_id() -> None:
    assert resolve_env_id("VPush") == "codesign/VPush-v0"
    assert resolve_env_id("catch") == "codesign/Catch-v0"
    assert resolve_env_id("codesign/Scoop-v0") == "codesign/Scoop-v0"
    with pytest.raises(SystemExit, match=r"unknown environment 'Pong'.*VPush"):
        resolve_env_id("Pong")


def test_resolve_env_id_takes_a_registered_codesign_env_only() -> None:
    # Any registered CodesignEnv is taken as given (docs/extending.md runs one through
    # the CLI); another kind of env, or a module that does not import, is refused.
    assert resolve_env_id("codesign.envs:codesign/VPush-v0") == (
        "codesign.envs:codesign/VPush-v0"
    )
    with pytest.raises(SystemExit, match=r"'CartPole-v1'.*not a CodesignEnv"):
        resolve_env_id("gymnasium.envs.classic_control:CartPole-v1")
    with pytest.raises(SystemExit, match="No module named 'no_such_env_module'"):
        resolve_env_id("no_such_env_module:my/Env-v0")
    # The experiment runner's presets are the paper's envs': there it is refused.
    # An unregistered id in another namespace is not taken for one of ours.
    with pytest.raises(SystemExit, match=r"'my/VPush-v0'.*'module:my/VPush-v0'"):
        resolve_env_id("my/VPush-v0")
    assert resolve_env_id("codesign/vpush-v0") == "codesign/VPush-v0"
    assert resolve_env_id("codesign/VPush-v0", registered=False) == "codesign/VPush-v0"
    with pytest.raises(SystemExit, match=r"unknown environment 'my_envs:my/Reach-v0'"):
        resolve_env_id("my_envs:my/Reach-v0", registered=False)


def test_train_help_is_generated_from_the_config() -> None:
    text = build_parser().parse_args(["train", "VPush"])  # parses
    assert text.env == "VPush"
    out = run("train", "--help")
    assert out.returncode == 0
    for flag in (
        "--steps",
        "--sigma",
        "--w-rob",
        "--seed",
        "--resume",
        "--minibatch-size",
        "--n-workers",
    ):
        assert flag in out.stdout
    assert "Frames per gradient step" in out.stdout
    # Without a flag the preset decides, and the help says so (it used to print
    # PPOConfig's defaults, which the paper preset overrides per env).
    assert "(default: the preset's, else 5000000)" in " ".join(out.stdout.split())
    assert "(default: None)" not in out.stdout
    # A bool field is a flag pair (it used to be parsed as a float: no value worked).
    parse = build_parser().parse_args
    assert parse(["train", "VPush", "--no-log-robustness"]).log_robustness is False
    assert parse(["train", "VPush", "--log-robustness"]).log_robustness is True
    assert parse(["train", "VPush"]).log_robustness is None


def test_train_smoke_then_evaluate(tmp_path: Path) -> None:
    out = tmp_path / "run"
    res = run(
        "train",
        "VPush",
        "--preset",
        "smoke",
        "--out",
        str(out),
        "--quiet",
        "--seed",
        "3",
        "--torch-threads",
        "1",
    )
    assert res.returncode == 0, res.stderr[-2000:]
    summary = json.loads(res.stdout[res.stdout.index("{") :])
    assert summary["frames"] >= 2048
    assert (out / "policy.pt").exists() and (out / "progress.csv").exists()
    command = (out / "command.txt").read_text()
    assert "--seed 3" in command
    again = run("train", "VPush", "--preset", "smoke", "--out", str(out), "--quiet")
    assert again.returncode == 2 and "--resume" in again.stderr
    assert "Traceback" not in again.stderr
    # refused before anything is written: the model card's command stays the seed-3
    # one (it used to be overwritten with the refused command's)
    assert (out / "command.txt").read_text() == command
    ev = run(
        "evaluate",
        str(out / "policy.pt"),
        "--design",
        "1.0",
        "--task",
        "square",
        "--n",
        "3",
        "--w",
        "0.5",
    )
    assert ev.returncode == 0, ev.stderr[-2000:]
    score = json.loads(ev.stdout[ev.stdout.index("{") :])
    assert score["n_rollouts"] == 3 and 0.0 <= score["score"] <= 1.0
    assert score["env_id"] == "codesign/VPush-v0"
    # the training folder stands for its policy.pt
    args = ("--design", "1.0", "--task", "square", "--n", "3", "--w", "0.5")
    folder = run("evaluate", str(out), *args)
    assert folder.returncode == 0, folder.stderr[-2000:]
    again = json.loads(folder.stdout[folder.stdout.index("{") :])
    assert again["score"] == score["score"]
    # Two processes share the rollouts and give the same score, sampled actions too.
    args = ("--design", "1.0", "--task", "square", "--n", "6", "--stochastic")
    one = run("evaluate", str(out / "policy.pt"), *args)
    two = run("evaluate", str(out / "policy.pt"), *args, "--workers", "2")
    assert one.returncode == 0 and two.returncode == 0, two.stderr[-2000:]
    assert json.loads(one.stdout[one.stdout.index("{") :]) == json.loads(
        two.stdout[two.stdout.index("{") :]
    )
    # Without --task: every task of H, with the mean and the worst over them.
    every = run(
        "evaluate", str(out / "policy.pt"), "--design", "1.0", "--n", "3", "--w", "0.5"
    )
    assert every.returncode == 0, every.stderr[-2000:]
    summary = json.loads(every.stdout[every.stdout.index("{") :])
    tasks = summary["tasks"]
    assert [t["task_name"] for t in tasks] == ["circle", "square"]
    assert tasks[1]["score"] == score["score"]  # the same rollouts as --task square
    assert summary["mean_score"] == (tasks[0]["score"] + tasks[1]["score"]) / 2
    worst = min(tasks, key=lambda t: t["score"])
    assert summary["worst_score"] == worst["score"]
    assert summary["worst_task"] == worst["task_name"]
    bad = run("evaluate", str(out / "policy.pt"), "--design", "9.0", "--task", "0")
    assert bad.returncode == 2 and "alpha3" in bad.stderr


def test_bad_config_is_reported(tmp_path: Path) -> None:
    res = run(
        "train",
        "VPush",
        "--preset",
        "smoke",
        "--minibatch-size",
        "100000",
        "--out",
        str(tmp_path / "x"),
    )
    assert res.returncode != 0 and "minibatch_size" in res.stderr


def test_demo_writes_frames(tmp_path: Path) -> None:
    res = run("demo", "--episodes", "2", "--env", "VPush", "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr[-2000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    entry = summary["codesign/VPush-v0"]
    assert set(entry["success_rate"]) == {"circle", "square"}
    assert Path(entry["gif"]).stat().st_size > 1000
    assert Path(entry["filmstrip"]).stat().st_size > 1000
    # no episodes is an error, not a ZeroDivisionError traceback (0) or rates of -0.0
    for n in ("0", "-1"):
        bad = run("demo", "--episodes", n, "--env", "VPush", "--out", str(tmp_path))
        assert bad.returncode == 2 and "episodes must be an integer >= 1" in bad.stderr
        assert "Traceback" not in bad.stderr


def test_printed_json_is_strict_json() -> None:
    """NaN (a success rate over no episodes) is printed as null: JSON has no NaN."""
    import contextlib
    import io

    from codesign.cli import _print_json

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        _print_json({"a": float("nan"), "b": [1.0, float("inf")], "c": (2, "x")})

    def refuse(name: str) -> None:
        raise AssertionError(name)

    parsed = json.loads(buf.getvalue(), parse_constant=refuse)
    assert parsed == {"a": None, "b": [1.0, None], "c": [2, "x"]}


def test_evaluate_names_a_missing_checkpoint_or_policy(tmp_path: Path) -> None:
    res = run("evaluate", str(tmp_path / "policy.pt"), "--design", "1.0")
    assert res.returncode != 0 and "no checkpoint file" in res.stderr
    res = run("evaluate", "my/VPush-v0", "--design", "1.0")
    assert res.returncode != 0 and "no environment is registered" in res.stderr
    # a path is not taken for an env id, and a folder needs its policy.pt
    res = run("evaluate", "/no/such/folder", "--design", "1.0")
    assert "no checkpoint file '/no/such/folder'" in res.stderr
    res = run("evaluate", str(tmp_path), "--design", "1.0")
    assert res.returncode != 0 and "no policy.pt in the folder" in res.stderr


def test_record_renders_the_rollout_evaluate_scores(tmp_path: Path) -> None:
    args = ("VPush", "--design", "1.2", "--task", "square")
    res = run("record", *args, "--out", str(tmp_path / "v"))
    assert res.returncode == 0, res.stderr[-2000:]
    rec = json.loads(res.stdout[res.stdout.index("{") :])
    assert rec["design"] == {"alpha3": 1.2} and rec["task"] == "square"
    assert Path(rec["gif"]).stat().st_size > 1000 and Path(rec["filmstrip"]).is_file()
    ev = run("evaluate", *args, "--n", "1")
    score = json.loads(ev.stdout[ev.stdout.index("{") :])
    assert score["q_suc"] == float(rec["success"])
    assert score["q_rob"] == rec["robustness"]


def test_record_renders_a_test_rollout(tmp_path: Path) -> None:
    args = ("VPush", "--design", "1.2", "--test", "3", "--test-rollouts", "4")
    res = run("record", *args, "--every", "40", "--out", str(tmp_path / "t"))
    assert res.returncode == 0, res.stderr[-2000:]
    rec = json.loads(res.stdout[res.stdout.index("{") :])
    # Test rollout 3 of 4 on VPush's two tasks is the second square one.
    assert rec["task"] == "square" and rec["test"] == 3 and "rollout" not in rec
    from codesign.policy import PolicyEvaluator, UniversalPolicy

    with PolicyEvaluator(UniversalPolicy.pretrained("codesign/VPush-v0")) as ev:
        assert ev.test_results([1.2], 4)[3].success == rec["success"]
    both = run("record", *args, "--task", "square")
    assert both.returncode == 2 and "not allowed with argument" in both.stderr
    neither = run("record", "VPush", "--design", "1.2")
    assert neither.returncode == 2 and "--task --test" in neither.stderr


def test_info_names_the_stack_the_machine_and_the_kernels() -> None:
    res = run("info", "--json")
    assert res.returncode == 0, res.stderr[-2000:]
    info = json.loads(res.stdout)
    assert info["versions"]["torch"] == "2.13.0+cpu" and info["git"]
    plat = info["platform"]
    assert plat["cpu_count"] == os.cpu_count() and plat["torch_cpu_capability"]
    assert plat["blas"] and all("(" in b for b in plat["blas"])  # with its kernels
    text = run("info")
    assert text.returncode == 0 and "blas      openblas" in text.stdout
    assert "kernels   " in text.stdout


def test_info_against_a_record_says_whether_it_ran_on_these_kernels(
    tmp_path: Path,
) -> None:
    here = json.loads(run("info", "--json").stdout)["platform"]
    record = tmp_path / "seed0.unit.json"
    record.write_text(json.dumps({"unit": {}, "platform": here}))
    same = run("info", "--against", str(record))
    assert same.returncode == 0 and "the same kernels" in same.stdout
    lib = here["blas"][0].split(" (")[0]
    record.write_text(json.dumps({"platform": {**here, "blas": [f"{lib} (Other)"]}}))
    other = run("info", "--against", str(record), "--json")
    assert other.returncode == 1
    assert json.loads(other.stdout)["against"]["differ"] == ["blas"]
    record.write_text(json.dumps({"unit": {}}))  # made before platforms were recorded
    unknown = run("info", "--against", str(record))
    assert unknown.returncode == 1 and "records no platform" in unknown.stdout
    missing = run("info", "--against", str(tmp_path / "none.json"))
    assert missing.returncode != 0 and "no file" in missing.stderr


def test_optimize_refuses_a_saved_run_unless_told_and_says_so_on_ctrl_c(
    tmp_path: Path,
) -> None:
    args = ("optimize", "VPush", "--out", str(tmp_path), "--quiet")
    small = (*args, "--budget", "2", "--n-rollouts", "2", "--test-rollouts", "2")
    first = run(*small)
    assert first.returncode == 0, first.stderr[-2000:]
    summary = json.loads(first.stdout[first.stdout.index("{") :])
    again = run(*small)
    assert again.returncode == 2
    assert "a complete run (2 of 2 iterations)" in again.stderr
    assert "--resume" in again.stderr and "--overwrite" in again.stderr
    reloaded = run(*small, "--resume")  # a complete run is only reloaded
    assert reloaded.returncode == 0
    assert json.loads(reloaded.stdout[reloaded.stdout.index("{") :]) == summary
    assert run(*small, "--overwrite").returncode == 0
    both = run(*small, "--resume", "--overwrite")
    assert both.returncode == 2 and "exclude each other" in both.stderr
    # with a smaller budget the saved run is not cut short (it used to be returned
    # and plotted with 1 iteration while the file kept 2)
    fewer = run(
        *args, "--budget", "1", "--n-rollouts", "2", "--test-rollouts", "2", "--resume"
    )
    assert fewer.returncode == 2 and "it holds 2 iterations" in fewer.stderr
    # a file that is no run cannot be resumed: the advice is --overwrite
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "mtbo-seed0.json").write_text("{not json")
    refused = run("optimize", "VPush", "--out", str(junk), "--quiet", "--budget", "1")
    assert refused.returncode == 2 and "not an optimiser run" in refused.stderr
    assert "--overwrite" in refused.stderr and "--resume" not in refused.stderr
    # Ctrl-C after the first iterations are saved: no traceback, what was kept, how
    # to go on.
    saved = tmp_path / "mtbo-seed0.json"
    saved.unlink()
    err = interrupt((*args, "--budget", "200"), saved)
    assert "holds a partial run (" in err and "of 200 iterations)" in err
    assert "rerun with --resume" in err


def test_experiment_and_train_say_how_to_go_on_after_ctrl_c(tmp_path: Path) -> None:
    root = tmp_path / "results"
    err = interrupt(
        ("experiment", "fig5", "--preset", "smoke", "--root", str(root),
         "--backend", "inline", "--quiet"),
        root / "fig5" / "VPush",
    )  # fmt: skip
    assert "rerun the same command to go on" in err
    out = tmp_path / "train"
    err = interrupt(
        ("train", "VPush", "--out", str(out), "--steps", "2000000", "--quiet",
         "--checkpoint-every", "1"),
        out / "checkpoint.pt",
    )  # fmt: skip
    assert "holds the last checkpoint" in err and "--resume" in err
