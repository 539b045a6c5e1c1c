"""Shipping a trained policy: a small checkpoint inside the package and its model card.

:func:`ship_policy` copies a training run's final ``policy.pt`` into
``codesign/policies/<name>.pt``, measures its success rate with the evaluator over
random designs and tasks under the env's disturbance σ_ε (one rollout per random pair,
seeded), and writes ``<name>.json`` (machine-readable, read by the tests) and
``<name>.md`` (the model card a person reads): the command that trained it, frames,
seed, wall time, versions and the measured success rate with its standard error.
"""

from __future__ import annotations

import json
import math
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from codesign.policy.checkpoint import load_checkpoint, save_checkpoint
from codesign.policy.evaluator import TEST_STREAM, PolicyEvaluator, Rollout
from codesign.policy.universal import UniversalPolicy

__all__ = [
    "RandomPairSuccess",
    "random_pair_rollouts",
    "random_pair_success",
    "ship_policy",
]

CARD_STREAM = 7  # seed stream of the model-card rollouts, apart from eval and test


@dataclass(frozen=True)
class RandomPairSuccess:
    """Success over random (design, task) pairs, one rollout each.

    Attributes:
        rate: Success rate.
        se: Its standard error (binomial).
        n: Rollouts.
        seed: The seed that drew the pairs and seeded the rollouts.
        sigma: The disturbance σ_ε used.
        robustness: Mean per-rollout robustness q_rob.
    """

    rate: float
    se: float
    n: int
    seed: int
    sigma: float
    robustness: float


def random_pair_rollouts(
    policy: UniversalPolicy, n: int, *, seed: int = 0, sigma: float | None = None
) -> tuple[list[Rollout], float]:
    """One rollout on each of ``n`` random design-task pairs (deterministic actions).

    Pair ``j`` and its rollout seed depend only on ``(seed, j)``, so the first ``m``
    rollouts of a larger measurement are exactly a smaller one, and two policies (or two
    σ_ε) measured with the same seed meet the same pairs.

    Returns:
        The rollouts, in pair order, and the σ_ε they ran under.
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    ev = PolicyEvaluator(policy, n_rollouts=1, sigma=sigma, seed=seed)
    jobs = []
    for j in range(n):
        rng = np.random.default_rng(np.random.SeedSequence([seed, CARD_STREAM, j]))
        d = ev.design_space.sample(rng)
        h = ev.task_space.sample(rng)
        jobs.append((d, h, ev._seed(TEST_STREAM + CARD_STREAM, 0, j)))
    try:
        return ev.run(jobs), ev.sigma
    finally:
        ev.close()


def random_pair_success(
    policy: UniversalPolicy, n: int, *, seed: int = 0, sigma: float | None = None
) -> RandomPairSuccess:
    """Success rate of ``policy`` over ``n`` random design-task pairs
    (:func:`random_pair_rollouts`), with its binomial standard error."""
    results, used_sigma = random_pair_rollouts(policy, n, seed=seed, sigma=sigma)
    suc = np.array([r.success for r in results], dtype=float)
    rate = float(suc.mean())
    return RandomPairSuccess(
        rate=rate,
        se=math.sqrt(max(rate * (1 - rate), 1e-12) / n),
        n=n,
        seed=seed,
        sigma=used_sigma,
        robustness=float(np.mean([r.robustness for r in results])),
    )


def ship_policy(
    run_dir: str | Path,
    name: str,
    *,
    command: str,
    n_eval: int = 500,
    seed: int = 0,
    dest: str | Path | None = None,
) -> dict[str, Any]:
    """Copy a run's final policy into the package and write its model card.

    Args:
        run_dir: A finished training folder (with ``policy.pt``).
        name: File stem, e.g. ``"vpush"``.
        command: The command line that trained it (recorded verbatim).
        n_eval: Random-pair rollouts for the success rate.
        seed: Seed of those rollouts.
        dest: Target folder; defaults to ``codesign/policies`` in the package.

    Returns:
        The card's data (also written as ``<name>.json``).
    """
    run_dir = Path(run_dir)
    src = run_dir / "policy.pt"
    payload = load_checkpoint(src)
    dest = Path(dest) if dest is not None else Path(__file__).parents[1] / "policies"
    dest.mkdir(parents=True, exist_ok=True)
    target = dest / f"{name}.pt"
    shipped = {
        k: v for k, v in payload.items() if k not in ("format", "format_version")
    }
    shipped.pop("log", None)  # the learning curve goes in the card folder as CSV
    save_checkpoint(target, shipped)
    if (run_dir / "progress.csv").exists():
        shutil.copyfile(run_dir / "progress.csv", dest / f"{name}_progress.csv")
    policy = UniversalPolicy.load(target)
    measured = random_pair_success(policy, n_eval, seed=seed)
    log = payload.get("log") or []
    card = {
        "env_id": payload["env_id"],
        "command": command,
        "frames": int(payload["frames"]),
        "seed": int(payload["seed"]),
        "wall_time_s": round(float(payload["wall_time"]), 1),
        "training_success_rate_last100": (
            float(log[-1]["success_rate_100"]) if log else None
        ),
        "config": payload["config"],
        "versions": payload["versions"],
        "random_pair_success": measured.__dict__,
        "file": target.name,
    }
    (dest / f"{name}.json").write_text(json.dumps(card, indent=2))
    (dest / f"{name}.md").write_text(_card_markdown(name, card))
    return card


def _card_markdown(name: str, card: dict[str, Any]) -> str:
    m = card["random_pair_success"]
    cfg = card["config"]
    lines = [
        f"# Model card: `{name}` — universal policy for `{card['env_id']}`",
        "",
        "A design- and task-conditioned PPO policy π(s, δ) trained once over designs",
        "and tasks sampled each episode (Algorithm 1, lines 1–7 of the paper).",
        "",
        "| | |",
        "|---|---|",
        f"| Command | `{card['command']}` |",
        f"| Frames | {card['frames']:,} |",
        f"| Seed | {card['seed']} |",
        f"| Wall time | {card['wall_time_s'] / 60:.1f} min "
        "(this project's shared 2-core CPU box) |",
        f"| Variant | w_rob = {cfg.get('w_rob') or 'env default (> 0)'}, "
        f"σ_ε = {cfg.get('disturbance_sigma') or 'env default (> 0)'} |",
        f"| Training success (last 100 episodes) | "
        f"{card['training_success_rate_last100']} |",
        f"| **Success under σ_ε = {m['sigma']:g}, random designs and tasks** | "
        f"**{m['rate']:.3f} ± {m['se']:.3f}** (SE, n = {m['n']}, seed {m['seed']}) |",
        f"| Mean robustness q_rob (same rollouts) | {m['robustness']:.3f} |",
        "",
        "The success rate is measured by",
        "`codesign.policy.model_card.random_pair_success` with the deterministic",
        "(mean) action, one rollout per random (design, task) pair.",
        f"The learning curve is in `{name}_progress.csv`.",
        "",
        "Versions: "
        + ", ".join(f"{k} {v}" for k, v in card["versions"].items() if v != "missing"),
        "",
    ]
    return "\n".join(lines)
