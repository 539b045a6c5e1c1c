"""The ``codesign`` command line.

Subcommands (``codesign <cmd> --help`` for each):

* ``demo``: the scripted controllers on the environments, with rendered frames;
* ``train ENV``: train a universal PPO policy (options generated from ``PPOConfig``);
* ``envs``: the registered environments, their design and task spaces and policies;
* ``record CHECKPOINT --design ... --task ...``: one rollout rendered as a GIF;
* ``evaluate CHECKPOINT --design ... [--task ...]``: score a design on a task, or on
  every task;
* ``optimize ENV --method mtbo|bo|ga``: optimise a tool design (progress bar, plot);
* ``ship RUN --name NAME``: copy a trained policy into the package with a model card;
* ``experiment fig5|fig6|table1|fig7|retest|factorial|stress``: run (or resume) the
  paper's evaluation into a results tree, on a local process pool or on Ray.

The CLI holds no logic of its own: it parses, calls the library, and prints.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import shlex
import sys
import typing
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["main", "resolve_env_id"]

log = logging.getLogger("codesign")


def resolve_env_id(name: str, *, registered: bool = True) -> str:
    """``"VPush"``, ``"vpush"`` or ``"codesign/VPush-v0"`` -> ``"codesign/VPush-v0"``.

    With ``registered`` (the default), a full id of any other registered
    :class:`~codesign.envs.base.CodesignEnv` is returned as given, including the
    ``"module:my/Env-v0"`` form that imports the module which registers it
    (docs/extending.md).

    Raises:
        SystemExit: with the list of known environments, for an unknown name, or
            with the reason a registered id cannot be used.
    """
    from codesign.envs import ENV_IDS, env_class, own_env_id

    if name in ENV_IDS:
        return name
    if registered and ("/" in name or ":" in name):
        from gymnasium.envs.registration import registry

        if ":" in name or name in registry:
            try:
                env_class(name)
            except (ImportError, ValueError) as exc:
                raise SystemExit(f"environment {name!r}: {exc}") from None
            return name
    ours = own_env_id(name)  # another namespace is another env, even with our name
    if ours is not None:
        return ours
    if registered and "/" in name and name.split("/")[0].lower() != "codesign":
        raise SystemExit(
            f"no environment is registered as {name!r}; import the module that "
            f"registers it first, or pass 'module:{name}' to import it"
        )
    extra = (
        ", or the id of a registered CodesignEnv ('module:my/Env-v0' imports "
        "the module that registers it)"
        if registered
        else ""
    )
    raise SystemExit(
        f"unknown environment {name!r}; choose one of "
        + ", ".join(i.split("/")[-1].split("-v")[0] for i in ENV_IDS)
        + extra
    )


_ENV_HELP = (
    "environment, e.g. VPush or codesign/VPush-v0, or the id of your own registered "
    "CodesignEnv as module:my/Env-v0 (docs/extending.md)"
)


def _json_ready(value: Any) -> Any:
    """``value`` with NaN and infinities as ``None``: JSON has no NaN, and strict
    parsers (JavaScript's, Python's with ``parse_constant``) refuse it."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(v) for v in value]
    return value


def _print_json(value: Any) -> None:
    print(json.dumps(_json_ready(value), indent=2, allow_nan=False))


# -- demo ------------------------------------------------------------------------
def _cmd_demo(args: argparse.Namespace) -> int:
    from codesign.demo import run_demo

    summary = run_demo(
        Path(args.out),
        episodes=args.episodes,
        seed=args.seed,
        env_ids=(
            [resolve_env_id(e, registered=False) for e in args.env]
            if args.env
            else None
        ),
    )
    _print_json(summary)
    return 0


# -- train -----------------------------------------------------------------------
_TRAIN_ALIASES = {"total_frames": "steps", "disturbance_sigma": "sigma"}
_TRAIN_SKIP = {"env_id", "env_kwargs"}


def _add_config_options(parser: argparse.ArgumentParser) -> None:
    from codesign.policy.config import PPOConfig, field_docs

    docs = field_docs()
    hints = typing.get_type_hints(PPOConfig)
    for f in dataclasses.fields(PPOConfig):
        if f.name in _TRAIN_SKIP:
            continue
        flag = "--" + _TRAIN_ALIASES.get(f.name, f.name).replace("_", "-")
        hint = hints[f.name]
        kwargs: dict[str, Any] = {
            "dest": f.name,
            "default": None,
            "help": docs.get(f.name, ""),
        }
        if f.name == "hidden_sizes":
            kwargs.update(type=int, nargs="+", metavar="WIDTH")
        elif hint is bool:
            kwargs.update(action=argparse.BooleanOptionalAction)
        elif hint in (int,):
            kwargs.update(type=int)
        else:
            kwargs.update(type=float)
        default = f.default if f.default is not dataclasses.MISSING else None
        if f.name == "hidden_sizes" and f.default_factory is not dataclasses.MISSING:
            default = " ".join(str(w) for w in f.default_factory())
        # Without the flag the --preset decides (the paper preset is per env), and a
        # field the preset leaves alone keeps PPOConfig's default.
        if default is not None:
            kwargs["help"] += f" (default: the preset's, else {default})"
        else:
            kwargs["help"] += " (default: the preset's, else the env's)"
        parser.add_argument(flag, **kwargs)


def _cmd_train(args: argparse.Namespace) -> int:
    from codesign.policy import preset, train
    from codesign.policy.config import PPOConfig

    env_id = resolve_env_id(args.env)
    overrides = {
        f.name: getattr(args, f.name)
        for f in dataclasses.fields(PPOConfig)
        if f.name not in _TRAIN_SKIP and getattr(args, f.name, None) is not None
    }
    if "hidden_sizes" in overrides:
        overrides["hidden_sizes"] = tuple(overrides["hidden_sizes"])
    try:
        config = preset(env_id, args.preset, **overrides)
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from exc
    from codesign.policy.trainer import CHECKPOINT_NAME

    out = Path(args.out or f"runs/{env_id.split('/')[-1]}-seed{config.seed}")
    ckpt = out / CHECKPOINT_NAME
    if ckpt.exists() and not args.resume:  # refused before anything is written
        raise ValueError(
            f"{ckpt} exists: pass --resume to continue that training, or choose "
            "another --out"
        )
    log.info("training %s into %s", env_id, out)
    out.mkdir(parents=True, exist_ok=True)
    # The command that started the training (`codesign ship` puts it in the model
    # card); a resumed training must have the same config, so its command is kept.
    command_file = out / "command.txt"
    if not (ckpt.exists() and command_file.exists()):
        command = "codesign " + " ".join(shlex.quote(a) for a in sys.argv[1:])
        command_file.write_text(command + "\n")
    try:
        result = train(config, out, resume=args.resume, progress=not args.quiet)
    except KeyboardInterrupt:
        if ckpt.exists():
            print(
                f"\ninterrupted: {ckpt} holds the last checkpoint (one every "
                f"{config.checkpoint_every} batches); rerun with --resume to continue",
                file=sys.stderr,
            )
        else:
            print("\ninterrupted before the first checkpoint", file=sys.stderr)
        return 130
    _print_json(
        {
            k: str(v) if isinstance(v, Path) else v
            for k, v in dataclasses.asdict(result).items()
        }
    )
    return 0


# -- evaluate --------------------------------------------------------------------
def _load_policy(checkpoint: str) -> Any:
    """A checkpoint file, or an env name for its shipped policy."""
    from codesign.policy import UniversalPolicy

    source = Path(checkpoint).expanduser()
    if source.is_dir():  # a training folder: its final policy
        if not (source / "policy.pt").is_file():
            raise SystemExit(f"no policy.pt in the folder {str(source)!r}")
        source = source / "policy.pt"
    if source.exists():
        try:
            return UniversalPolicy.load(source)
        except ImportError as exc:  # a custom env's module (docs/extending.md)
            raise SystemExit(
                f"{source}: its environment's module cannot be imported ({exc}); run "
                "from the folder that holds it, or put it on PYTHONPATH"
            ) from None
    if source.suffix in (".pt", ".pth") or checkpoint.startswith(
        ("/", "./", "../", "~")
    ):
        raise SystemExit(f"no checkpoint file {str(source)!r}")
    return UniversalPolicy.pretrained(resolve_env_id(checkpoint))


def _parse_task(text: str) -> Any:
    """A task index, value or name, as typed."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from codesign.envs import env_class
    from codesign.policy import PolicyEvaluator

    policy = _load_policy(args.checkpoint)
    task_space = env_class(policy.env_id).task_space
    tasks: list[Any]
    if args.task is None:
        tasks = list(task_space.grid(args.task_points))
    else:
        tasks = [_parse_task(args.task)]
    with PolicyEvaluator(
        policy,
        n_rollouts=args.n,
        w=args.w,
        sigma=args.sigma,
        seed=args.seed,
        deterministic=not args.stochastic,
        n_workers=args.workers,
    ) as ev:
        scores = ev.evaluate([(args.design, h) for h in tasks])
    rows = []
    for score in scores:
        row = dataclasses.asdict(score)
        row["design"] = [float(x) for x in score.design]
        if task_space.is_finite:
            row["task_name"] = task_space.names[int(score.task)]
        row["env_id"] = policy.env_id
        rows.append(row)
    if args.task is not None:
        _print_json(rows[0])
        return 0
    values = [r["score"] for r in rows]
    out = {
        "env_id": policy.env_id,
        "design": rows[0]["design"],
        "w": args.w,
        # The empirical ρ_β at β = 1 and β = 0: the mean and the worst over tasks.
        "mean_score": float(sum(values) / len(values)),
        "worst_score": float(min(values)),
        "worst_task": rows[values.index(min(values))].get(
            "task_name", rows[values.index(min(values))]["task"]
        ),
        "tasks": [
            {k: v for k, v in r.items() if k not in ("design", "env_id")} for r in rows
        ],
    }
    _print_json(out)
    return 0


# -- record ----------------------------------------------------------------------
def _cmd_record(args: argparse.Namespace) -> int:
    from codesign.policy import PolicyEvaluator

    policy = _load_policy(args.checkpoint)
    with PolicyEvaluator(
        policy,
        n_rollouts=max(1, args.rollout + 1),
        sigma=args.sigma,
        seed=args.seed,
        deterministic=not args.stochastic,
    ) as ev:
        if args.test is not None:
            rec = ev.record_test(
                args.design, args.test, n=args.test_rollouts, every=args.every
            )
        else:
            task = _parse_task(args.task)
            rec = ev.record(args.design, task, rollout=args.rollout, every=args.every)
        names = ev.design_space.names
        label = ev.task_space.label(rec.task)
        sigma = ev.sigma
    out = Path(args.out or f"out/record/{policy.env_id.split('/')[-1]}")
    files = rec.save(out)
    summary = {
        "env_id": policy.env_id,
        "design": dict(zip(names, (float(x) for x in rec.design), strict=True)),
        "task": label,
        "sigma": sigma,
        **(
            {"test": args.test, "test_rollouts": args.test_rollouts}
            if args.test is not None
            else {"rollout": args.rollout}
        ),
        **dataclasses.asdict(rec.rollout),
        "frames": len(rec.frames),
        **files,
    }
    _print_json(summary)
    return 0


# -- optimize --------------------------------------------------------------------
def _saved_run(path: Path) -> str | None:
    """What a saved optimiser run holds, for a message; ``None`` for a file that is no
    run."""
    from codesign.bo.result import OptimizationResult

    try:
        run = OptimizationResult.load(path)
    except (ValueError, KeyError, TypeError, OSError):
        return None
    state = "complete" if len(run.iterations) >= run.budget else "partial"
    return f"a {state} run ({len(run.iterations)} of {run.budget} iterations)"


def _cmd_optimize(args: argparse.Namespace) -> int:
    from codesign.experiments.design import optimize_design

    env_id = resolve_env_id(args.env)
    out = Path(args.out or f"runs/optimize/{env_id.split('/')[-1]}")
    saved = out / f"{args.method}-seed{args.seed}.json"
    if args.resume and args.overwrite:
        raise ValueError("--resume and --overwrite exclude each other")
    if saved.exists() and not (args.resume or args.overwrite):
        holds = _saved_run(saved)
        if holds is None:  # nothing to resume
            raise ValueError(
                f"{saved} already holds a file that is not an optimiser run; pass "
                "--overwrite to replace it, or another --out"
            )
        raise ValueError(
            f"{saved} already holds {holds}; pass --resume to continue it (a "
            "complete run is only reloaded), or --overwrite to start again"
        )
    try:
        result = optimize_design(
            env_id,
            args.method,
            policy=args.policy,
            budget=args.budget,
            w=args.w,
            beta=args.beta,
            sigma=args.sigma,
            seed=args.seed,
            n_rollouts=args.n_rollouts,
            test_rollouts=args.test_rollouts,
            out_dir=out,
            resume=args.resume,
            progress=not args.quiet,
            n_workers=args.workers,
        )
    except KeyboardInterrupt:
        if saved.exists():
            print(
                f"\ninterrupted: {saved} holds "
                f"{_saved_run(saved) or 'a file that is not an optimiser run'}; rerun "
                "with --resume to continue",
                file=sys.stderr,
            )
        else:
            print("\ninterrupted before the first iteration was saved", file=sys.stderr)
        return 130
    last = result.iterations[-1]
    names = result.problem["design_space"]["parameters"]
    summary = {
        "env_id": env_id,
        "method": result.method,
        "best_design": {
            p["name"]: v for p, v in zip(names, last.best_design, strict=True)
        },
        "rho_beta": last.best_value,
        "test_success": last.test_success,
        "rollouts": last.rollouts_total,
        "iterations": len(result.iterations),
        "result": str(saved),
        "plot": str(saved.with_suffix(".png")),
    }
    if args.record:
        from codesign.experiments.design import record_final_design

        summary["recorded"] = record_final_design(
            result, saved.with_suffix(""), policy=args.policy
        )
    _print_json(summary)
    return 0


# -- envs ------------------------------------------------------------------------
def _env_entry(env_id: str) -> dict[str, Any]:
    from gymnasium.envs.registration import registry

    from codesign.envs import env_class
    from codesign.experiments.design import DEFAULT_SETTINGS, PAPER_SETTINGS
    from codesign.policy.universal import pretrained_path

    cls = env_class(env_id)
    card_path = pretrained_path(env_id).with_suffix(".json")
    policy: dict[str, Any] | None = None
    if env_id in PAPER_SETTINGS and card_path.is_file():
        card = json.loads(card_path.read_text())
        rate = card["random_pair_success"]
        policy = {
            "file": str(card_path.with_suffix(".pt")),
            "frames": card["frames"],
            "success": rate["rate"],
            "success_rollouts": rate["n"],
        }
    ours = cls.__module__.startswith("codesign.")
    return {
        "env_id": env_id,
        # With the module that defines it, the id imports it in a new process.
        "full_id": env_id if ours or ":" in env_id else f"{cls.__module__}:{env_id}",
        "class": f"{cls.__module__}:{cls.__qualname__}",
        "max_episode_steps": registry[env_id].max_episode_steps,
        "sigma": cls.default_disturbance_sigma,
        "design_space": cls.design_space.to_dict(),
        "task_space": cls.task_space.to_dict(),
        "policy": policy,
        "settings": dataclasses.asdict(PAPER_SETTINGS.get(env_id, DEFAULT_SETTINGS)),
        "paper": env_id in PAPER_SETTINGS,
    }


def _cmd_envs(args: argparse.Namespace) -> int:
    import importlib

    from codesign.envs import registered_envs

    for module in args.imports or ():
        try:
            importlib.import_module(module)
        except ImportError as exc:
            raise SystemExit(f"--import {module}: {exc}") from None
    entries = [_env_entry(env_id) for env_id in registered_envs()]
    if args.json:
        _print_json(entries)
        return 0
    from codesign.envs import env_class

    for e in entries:
        cls = env_class(e["env_id"])
        s = e["settings"]
        origin = "the paper's" if e["paper"] else "codesign's defaults"
        p = e["policy"]
        policy = (
            f"shipped, {p['frames']:,} frames, success {p['success']:.2f} on "
            f"{p['success_rollouts']} random pairs"
            if p
            else f"none shipped (train one: codesign train {e['full_id']})"
        )
        print(f"{e['env_id']}  ({e['class']}, {e['max_episode_steps']} steps)")
        print(f"  design    {cls.design_space!r}")
        print(f"  tasks     {cls.task_space!r}")
        print(f"  σ_ε       {e['sigma']:g} (training and optimisation default)")
        print(f"  policy    {policy}")
        print(
            f"  optimise  {s['n_rollouts']} rollouts a pair, {s['test_rollouts']} "
            f"test rollouts, {s['iterations']} iterations, w = {s['w']:g} ({origin})"
        )
    return 0


# -- info ------------------------------------------------------------------------
def _cmd_info(args: argparse.Namespace) -> int:
    # Load what a run loads, so the BLAS libraries and torch's kernels are all seen.
    import textwrap

    import numpy as np
    import scipy.linalg
    import torch

    from codesign._io import git_revision, package_versions, platform_info

    np.ones(2) @ np.ones(2)
    scipy.linalg.cho_factor(np.eye(2))
    torch.ones(2) @ torch.ones(2)
    versions, git, plat = package_versions(), git_revision(), platform_info()
    against = _kernels_against(args.against, plat) if args.against else None
    if args.json:
        out = {"versions": versions, "git": git, "platform": plat}
        if against is not None:
            out["against"] = against
        _print_json(out)
        return 0 if against is None or against["same_kernels"] else 1
    print(f"codesign {versions['codesign']} (git {git[:12]})")
    # One package and its version never split over two lines.
    stack = [f"{k}\0{v}" for k, v in versions.items() if k != "codesign"]
    for line in textwrap.wrap(", ".join(stack), 86):
        print("  " + line.replace("\0", " "))
    cpu = plat["cpu"] + (f" ({plat['cpu_id']})" if "cpu_id" in plat else "")
    print(f"cpu       {cpu}, {plat['cpu_count']} cores, {plat['system']}")
    print(
        f"torch     {plat.get('torch_cpu_capability')} kernels, "
        f"BLAS {plat.get('torch_blas')}"
    )
    print("blas      " + "; ".join(plat.get("blas", [])))
    env = plat.get("kernel_env", {})
    print(
        "kernels   "
        + (", ".join(f"{k}={v}" for k, v in env.items()) or "nothing set")
        + "  (what moves a GP-based run: docs/reproduction.md)"
    )
    if against is None:
        return 0
    rec = against["recorded"]
    print(f"against   {against['file']}")
    if not rec:
        print("          records no platform (made before 2026-12-24): whether it ran")
        print("          on these kernels is unknown")
    elif against["same_kernels"]:
        print(
            "          the same kernels: a rerun here should reproduce it bit for bit"
        )
    else:
        print("          other kernels: a GP-based rerun here can part from it in its")
        print("          later digits, and its search with them")
        for key in against["differ"]:
            was, now = rec.get(key), plat.get(key)
            print(f"            {key}: recorded {was!r}, here {now!r}")
    return 0 if against["same_kernels"] else 1


def _kernels_against(path: str, here: dict[str, Any]) -> dict[str, Any]:
    """A record's platform (a unit record, an optimiser run's JSON or a training
    checkpoint) compared with this machine's kernels."""
    from codesign._io import kernel_mismatch

    source = Path(path)
    if not source.is_file():
        raise SystemExit(f"--against: no file {path!r}")
    if source.suffix in (".pt", ".pth"):
        from codesign.policy import load_checkpoint

        recorded = load_checkpoint(source).get("platform", {})
    else:
        try:
            recorded = json.loads(source.read_text()).get("platform", {})
        except (ValueError, AttributeError):
            raise SystemExit(f"--against: {path!r} is not a JSON record") from None
    differ = kernel_mismatch(recorded, here)
    return {
        "file": str(source),
        "recorded": recorded,
        "differ": differ,
        "same_kernels": bool(recorded) and not differ,
    }


# -- check -----------------------------------------------------------------------
def _cmd_check(args: argparse.Namespace) -> int:
    from codesign.envs import CHECKS, ContractError, check_contract

    env_id = resolve_env_id(args.env)
    skip = list(args.skip or ())
    failures: dict[str, str] = {}
    try:
        check_contract(env_id, skip=skip)
    except ContractError as exc:
        failures = exc.failures
    checks = {
        name: "skipped" if name in skip else failures.get(name, "ok") for name in CHECKS
    }
    _print_json({"env_id": env_id, "passed": not failures, "checks": checks})
    return 1 if failures else 0


# -- ship ------------------------------------------------------------------------
def _cmd_ship(args: argparse.Namespace) -> int:
    from codesign.policy.model_card import ship_policy

    run = Path(args.run)
    command = args.command
    if command is None and (run / "command.txt").exists():
        command = (run / "command.txt").read_text().strip()
    if not command:
        raise SystemExit("error: pass --command (the run folder has no command.txt)")
    card = ship_policy(
        run, args.name, command=command, n_eval=args.n, seed=args.seed, dest=args.dest
    )
    _print_json(card["random_pair_success"])
    return 0


# -- experiment ------------------------------------------------------------------
def _parse_box(
    specs: list[str] | None,
) -> dict[str, float | tuple[float, float]] | None:
    """``--box NAME=VALUE NAME=LOW:HIGH ...`` as the ``box`` mapping."""
    if specs is None:
        return None
    box: dict[str, float | tuple[float, float]] = {}
    for spec in specs:
        name, eq, value = spec.partition("=")
        try:
            if not (eq and name):
                raise ValueError
            parts = [float(v) for v in value.split(":")]
            if len(parts) not in (1, 2):
                raise ValueError
        except ValueError:
            raise ValueError(
                f"--box {spec!r}: write NAME=VALUE or NAME=LOW:HIGH "
                "(e.g. --box l6=0.06 kappa=15:30)"
            ) from None
        if name in box:
            raise ValueError(f"--box gives {name!r} twice")
        box[name] = parts[0] if len(parts) == 1 else (parts[0], parts[1])
    return box


def _parse_windows(specs: list[str] | None) -> list[tuple[int, int]] | None:
    """``--windows START:STOP ...`` as ``(start, stop)`` pairs."""
    if specs is None:
        return None
    out = []
    for spec in specs:
        try:
            start, stop = (int(x) for x in spec.split(":"))
        except ValueError:
            raise ValueError(
                f"--windows {spec!r}: write START:STOP, iterations START to STOP - 1 "
                "(e.g. --windows 5:15)"
            ) from None
        out.append((start, stop))
    return out


def _parse_method_configs(
    specs: list[str] | None,
) -> dict[str, dict[str, Any]] | None:
    """``--method-config METHOD.FIELD=VALUE ...`` as ``{method: {field: value}}``;
    a value is read as JSON (``2.0``, ``true``, ``null``, ``[1,3]``), else as text
    (``botorch``); a value of another type than its field's is refused later."""
    if specs is None:
        return None
    out: dict[str, dict[str, Any]] = {}
    for spec in specs:
        lhs, eq, text = spec.partition("=")
        method, dot, name = lhs.partition(".")
        if not (eq and dot and method and name):
            raise ValueError(
                f"--method-config {spec!r}: write METHOD.FIELD=VALUE, the value as "
                "JSON (e.g. --method-config mtbo.task_model=botorch mtbo.lambdas=1.0 "
                "ga.elitism=true)"
            )
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            value = text
        if isinstance(value, list):
            value = tuple(value)
        if name in out.setdefault(method, {}):
            raise ValueError(f"--method-config gives {lhs!r} twice")
        out[method][name] = value
    return out


def _cmd_experiment(args: argparse.Namespace) -> int:
    from codesign.experiments.backends import check_backend
    from codesign.experiments.runner import (
        ExperimentError,
        plan_experiment,
        run_experiment,
    )

    # A dry run refuses what the run would (say, --backend inline --workers 2).
    check_backend(args.backend, args.workers, args.ray_address)

    selection = {
        "envs": args.env,
        "seeds": args.seeds,
        "variants": args.variants,
        "rows": args.rows,
        "sigmas": args.sigmas,
        "rollouts": args.rollouts,
        "stream": args.stream,
        "grid": args.grid,
        "box": _parse_box(args.box),
        "windows": _parse_windows(args.windows),
        "method_configs": _parse_method_configs(args.method_config),
    }
    if args.dry_run:
        plan = plan_experiment(args.kind, args.preset, **selection)
        _print_json(plan.to_dict(Path(args.root)))
        return 0
    try:
        report = run_experiment(
            args.kind,
            args.preset,
            **selection,
            root=args.root,
            backend=args.backend,
            max_workers=args.workers,
            ray_address=args.ray_address,
            progress=not args.quiet,
        )
    except ExperimentError as exc:
        _print_json(exc.report.to_dict())
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(
            f"\ninterrupted: the complete units under {args.root} are kept, and a "
            "partial one resumes where it stopped; rerun the same command to go on",
            file=sys.stderr,
        )
        return 130
    _print_json(report.to_dict())
    return 0


def _add_pair_options(p: argparse.ArgumentParser) -> None:
    """The policy, the design and the rollouts' settings, as ``evaluate`` and
    ``record`` take them."""
    p.add_argument(
        "checkpoint", help="a checkpoint file, or an env name for its shipped policy"
    )
    p.add_argument(
        "--design",
        type=float,
        nargs="+",
        required=True,
        help="design values in the design space's order and units",
    )
    p.add_argument(
        "--sigma", type=float, default=None, help="disturbance σ_ε (default: the env's)"
    )
    p.add_argument(
        "--seed", type=int, default=0, help="the evaluator's seed (default 0)"
    )
    p.add_argument("--stochastic", action="store_true", help="sample actions")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="codesign",
        description="Co-design manipulation tools and their control policies.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("demo", help="run the scripted controllers and render frames")
    p.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    p.add_argument("--episodes", type=int, default=20, help="episodes per env and task")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--env", nargs="*", help="environments (default: all)")
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser(
        "train",
        help="train a universal PPO policy",
    )
    p.add_argument("env", help=_ENV_HELP)
    p.add_argument(
        "--preset",
        default="paper",
        choices=["smoke", "paper"],
        help="the budgets and settings to start from; the flags below change them "
        "(default paper: the paper's, per env)",
    )
    p.add_argument("--out", help="output folder (default runs/<Env>-seed<seed>)")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue from OUT/checkpoint.pt if it exists",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_config_options(p)
    p.set_defaults(func=_cmd_train)

    p = sub.add_parser("evaluate", help="score a design-task pair with a policy")
    _add_pair_options(p)
    p.add_argument(
        "--task",
        help="task name, index or value (default: every task of a finite H, or "
        "--task-points values across an interval, with their mean and worst score)",
    )
    p.add_argument(
        "--task-points",
        type=int,
        default=11,
        help="task values across an interval H when --task is not given (default 11)",
    )
    p.add_argument("--n", type=int, default=50, help="rollouts (default 50)")
    p.add_argument("--w", type=float, default=1.0, help="weight of success in S_w")
    p.add_argument(
        "--workers",
        type=int,
        default=1,
        help="processes that share the rollouts (same result for any number; "
        "default 1)",
    )
    p.set_defaults(func=_cmd_evaluate)

    p = sub.add_parser(
        "record",
        help="render one rollout of a design-task pair as a GIF and a filmstrip",
        description="Roll out a policy on one design-task pair and write the frames "
        "as an animated GIF and a filmstrip PNG. It is rollout --rollout of those "
        "`codesign evaluate` scores with the same --seed and --sigma (same initial "
        "state, disturbances and actions), or with --test J the J-th of the "
        "design's test rollouts (those behind an optimiser's test success).",
    )
    _add_pair_options(p)
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--task", help="task name, index or value")
    which.add_argument(
        "--test",
        type=int,
        metavar="J",
        help="instead of --task: test rollout J of the design (its task follows)",
    )
    p.add_argument("--rollout", type=int, default=0, help="which rollout (default 0)")
    p.add_argument(
        "--test-rollouts",
        type=int,
        default=25,
        help="the number of test rollouts J is one of (default 25)",
    )
    p.add_argument("--every", type=int, default=2, help="keep every N-th frame")
    p.add_argument(
        "--out", help="the GIF's path (default out/record/<Env>.gif; PNG beside it)"
    )
    p.set_defaults(func=_cmd_record)

    p = sub.add_parser(
        "info",
        help="the versions, the machine and the numerical kernels a run here uses",
        description="Print the stack's versions, the git revision, the CPU, torch's "
        "kernels, the BLAS libraries with the kernels each chose, and the set "
        "environment variables that steer them: what every result records as its "
        "provenance, to compare with a record made elsewhere.",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.add_argument(
        "--against",
        metavar="RECORD",
        help="a unit record, optimiser run (.json) or training checkpoint (.pt): say "
        "whether it ran on this machine's kernels (exit status 1 if not, or unknown)",
    )
    p.set_defaults(func=_cmd_info)

    p = sub.add_parser(
        "envs",
        help="list the registered environments",
        description="List every registered CodesignEnv with its design and task "
        "spaces, episode length, default disturbance, shipped policy and "
        "optimisation defaults. An env of your own is listed once the module that "
        "registers it is imported (--import).",
    )
    p.add_argument(
        "--import",
        dest="imports",
        nargs="+",
        metavar="MODULE",
        help="modules to import first, e.g. the one that registers your env",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=_cmd_envs)

    p = sub.add_parser("optimize", help="optimise a tool design with a frozen policy")
    p.add_argument("env", help=_ENV_HELP)
    p.add_argument("--method", default="mtbo", choices=["mtbo", "bo", "ga", "random"])
    p.add_argument("--budget", type=int, help="iterations (default: the paper's)")
    p.add_argument("--w", type=float, help="weight of success in S_w (default: env's)")
    p.add_argument("--beta", type=float, default=1.0, help="design-score weight β")
    p.add_argument("--sigma", type=float, help="disturbance σ_ε (default: the paper's)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--policy", help="checkpoint (default: the shipped policy)")
    p.add_argument("--n-rollouts", type=int, help="rollouts per evaluated pair")
    p.add_argument("--test-rollouts", type=int, help="rollouts per test of d_i*")
    p.add_argument("--out", help="output folder (default runs/optimize/<Env>)")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the run saved in --out (a complete one is only reloaded)",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="start again over a run saved in --out (without --resume or this, a "
        "saved run is refused)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument(
        "--workers",
        type=int,
        default=1,
        help="processes that share each batch of rollouts (same result for any "
        "number; default 1)",
    )
    p.add_argument(
        "--record",
        action="store_true",
        help="render d*'s first successful and first failed test rollout as GIFs "
        "and filmstrips beside the result",
    )
    p.set_defaults(func=_cmd_optimize)

    p = sub.add_parser(
        "check",
        help="check that an env keeps the contract the trainer and evaluator rely on",
        description="Run codesign.envs.check_contract on an env and print each "
        "check's outcome as JSON; the exit status is 1 if any check fails.",
    )
    p.add_argument("env", help=_ENV_HELP)
    p.add_argument(
        "--skip", nargs="+", metavar="CHECK", help="checks to leave out, by name"
    )
    p.set_defaults(func=_cmd_check)

    p = sub.add_parser(
        "ship",
        help="copy a trained policy into the package with a "
        "model card (for maintainers)",
    )
    p.add_argument("run", help="a finished training folder")
    p.add_argument("--name", required=True, help="file stem, e.g. vpush")
    p.add_argument("--n", type=int, default=500, help="rollouts for the success rate")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--command", help="the training command (default: command.txt)")
    p.add_argument("--dest", help="target folder (default: codesign/policies)")
    p.set_defaults(func=_cmd_ship)

    # Choices spelled out here: importing codesign.experiments would pull torch into
    # every CLI start. The config validates variants and rows (and lists them).
    p = sub.add_parser(
        "experiment",
        help="run or resume the paper's evaluation (Fig. 5/6/7, Table I)",
        description="Plan an experiment's units (training, Fig. 6 points, optimiser "
        "runs), skip the complete ones, resume the partial ones, and print a JSON "
        "report. fig7 runs the Table I MTBO (w < 1, beta = 1) units; retest runs "
        "the Table I units and tests their first and last five d_i* with 400 "
        "rollouts each (smoke: 4) instead of 25; factorial runs and retests, per "
        "method at beta = 1, the paper's w < 1 and w = 1 rows and two off-paper rows "
        "that pair each w with the other policy (claim (a) as w x policy); stress "
        "adds to the factorial the Q_e5 of every run at other disturbances (sigma "
        "0 and the top of the env's Fig. 6 sweep), with the retest's rollouts; "
        "landscape tests each policy (per variant and seed) on every design of a grid "
        "over the design box, success and q_rob per rollout.",
    )
    p.add_argument(
        "kind",
        choices=[
            "fig5",
            "fig6",
            "table1",
            "fig7",
            "retest",
            "factorial",
            "stress",
            "landscape",
        ],
    )
    p.add_argument("--preset", default="paper", choices=["smoke", "paper"])
    p.add_argument("--env", nargs="+", help="environments (default: the preset's)")
    p.add_argument("--seeds", type=int, nargs="+", help="seeds (default: the preset's)")
    p.add_argument(
        "--variants",
        nargs="+",
        help="fig5/fig6/landscape variants: rob1-pert1 rob0-pert1 rob1-pert0 "
        "rob0-pert0 (default: all)",
    )
    p.add_argument(
        "--rows",
        nargs="+",
        help="table1/retest/factorial/stress rows: mtbo_wlt1_b0 mtbo_wlt1_b1 "
        "mtbo_w1_b1 bo_wlt1_b1 bo_w1_b1 ga_wlt1_b1 ga_w1_b1, and the factorial's "
        "off-paper "
        "<method>_wlt1_b1_rob0 <method>_w1_b1_rob1, and the strong-disturbance "
        "<method>_wlt1_b1_strong <method>_w1_b1_strong and "
        "<method>_wlt1_b1_rob0_strong <method>_w1_b1_rob1_strong (optimised and "
        "tested at the top of the env's Fig. 6 sweep) (default: the kind's)",
    )
    p.add_argument(
        "--sigmas",
        type=float,
        nargs="+",
        help="fig6/stress/landscape: the test disturbances sigma_eps for every env "
        "(default: the preset's; fig6 the paper's sweep, stress 0 and the sweep's "
        "top, landscape the env's training sigma_eps)",
    )
    p.add_argument(
        "--rollouts",
        type=int,
        help="landscape: test rollouts per design (default: the preset's, paper 32)",
    )
    p.add_argument(
        "--stream",
        type=int,
        help="landscape: the rollouts' seed stream (default 0); another stream "
        "measures the same grid on independent rollouts",
    )
    p.add_argument(
        "--grid",
        type=int,
        help="landscape: points per design coordinate, both bounds included "
        "(default: the preset's, paper VPush 13, Scoop 7, Catch and Panda UPush 3)",
    )
    p.add_argument(
        "--box",
        nargs="+",
        metavar="NAME=VALUE|NAME=LOW:HIGH",
        help="landscape: a sub-box of the design box; each coordinate named is held "
        "at VALUE or spans LOW:HIGH with --grid points (its files end in "
        "-box-<label>)",
    )
    p.add_argument(
        "--windows",
        nargs="+",
        metavar="START:STOP",
        help="retest: also retest the d_i* of iterations START to STOP - 1 of every "
        "run, with the retest's rollouts (files under window/)",
    )
    p.add_argument(
        "--method-config",
        nargs="+",
        metavar="METHOD.FIELD=VALUE",
        help="kinds with optimiser runs: a field of a method's config (MTBOConfig, "
        "BOConfig, GAConfig) for every run of it, e.g. mtbo.task_model=botorch "
        "(default: the method's defaults); a run in --root made with another config "
        "is a conflict",
    )
    p.add_argument(
        "--backend",
        default="local",
        choices=["local", "inline", "ray"],
        help="local: a pool of --workers processes (default); inline: this process, "
        "one unit after another (no worker start-up); ray: Ray tasks",
    )
    p.add_argument("--ray-address", help="an existing Ray cluster (default: local Ray)")
    p.add_argument("--workers", type=int, default=1, help="units run at once")
    p.add_argument("--root", default="results", help="results tree (default results)")
    p.add_argument(
        "--dry-run", action="store_true", help="print the plan and unit states only"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_experiment)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``codesign`` console script."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(levelname)s %(name)s: %(message)s",
    )
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError, FileExistsError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
