"""PPO training throughput alone and beside a busy core, by OpenMP wait policy.

torch's CPU build runs its intra-op threads on GNU OpenMP, whose idle threads spin
(``OMP_WAIT_POLICY=ACTIVE``-like) between parallel regions by default. A training runs
two threads (``PPOConfig.torch_threads``); on a 2-core machine where anything else is
busy (a second runner, the test suite's other worker), the spinning threads take turns
with the other work and each small op waits for a descheduled thread. This measures
the VPush paper preset's training for a few batches, in a fresh process each (the
policy is read when OpenMP starts), four ways: alone and beside one busy process, with
OpenMP's default wait policy and with ``OMP_WAIT_POLICY=PASSIVE`` (idle threads
sleep), which ``import codesign`` sets where it is unset. Prints frames per second and
the ratios.

    python benchmarks/omp_wait_policy.py [--frames 65536] [--out results/omp.json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

# torch before codesign: `import codesign` sets OMP_WAIT_POLICY=PASSIVE where it is
# unset, and OpenMP reads it when torch loads, so "default" must load torch first.
CHILD = r"""
import csv, json, sys, tempfile, time
from pathlib import Path
import torch
import codesign  # registers the environments
from codesign.policy import preset, train
cfg = preset("codesign/VPush-v0", "paper", total_frames=int(sys.argv[1]),
             checkpoint_every=10**9)
with tempfile.TemporaryDirectory() as tmp:
    train(cfg, tmp, progress=False)
    rows = list(csv.DictReader((Path(tmp) / "progress.csv").open()))
w = [float(r["wall_time"]) for r in rows]
n = [int(r["frames"]) for r in rows]
print(json.dumps({"fps": (n[-1] - n[0]) / (w[-1] - w[0]), "batches": len(rows),
                  "threads": cfg.torch_threads}))
"""


def measure(frames: int, policy: str | None, busy: bool) -> dict[str, float]:
    env = dict(os.environ)
    env.pop("OMP_WAIT_POLICY", None)
    if policy is not None:
        env["OMP_WAIT_POLICY"] = policy
    hog = None
    if busy:  # one process that keeps one core busy, as a second runner would
        hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        time.sleep(0.5)
    try:
        out = subprocess.run(
            [sys.executable, "-c", CHILD, str(frames)],
            env=env,
            capture_output=True,
            text=True,
            check=True,
        )
    finally:
        if hog is not None:
            hog.kill()
            hog.wait()
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=65_536)  # 4 paper-preset batches
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    res: dict[str, dict[str, float]] = {}
    for busy in (False, True):
        for policy in (None, "PASSIVE"):
            name = f"{'busy' if busy else 'alone'}, {policy or 'default'}"
            res[name] = measure(args.frames, policy, busy)
            print(f"{name:>18}: {res[name]['fps']:8.0f} frames/s", flush=True)
    fps = {k: v["fps"] for k, v in res.items()}
    ratios = {
        "busy/alone, default": fps["busy, default"] / fps["alone, default"],
        "busy/alone, PASSIVE": fps["busy, PASSIVE"] / fps["alone, PASSIVE"],
        "PASSIVE/default, alone": fps["alone, PASSIVE"] / fps["alone, default"],
        "PASSIVE/default, busy": fps["busy, PASSIVE"] / fps["busy, default"],
    }
    for k, v in ratios.items():
        print(f"{k:>24}: {v:.2f}")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        payload = {"frames": args.frames, "runs": res, "ratios": ratios}
        args.out.write_text(json.dumps(payload, indent=2) + "\n")


if __name__ == "__main__":
    main()
