"""Env steps per second for every environment, beside its raw simulator scene.

Runs ``benchmarks/env_steps_<env>.py`` for each env (each measures the env directly,
through ``gymnasium.make``, and the same scene stepped raw in the same run, and prints
the ratio) and writes all results to one JSON file.

    python benchmarks/env_steps.py [--out benchmarks/results/env_steps.json] [--env ...]
"""

from __future__ import annotations

import argparse
import json
import runpy
import time
from pathlib import Path

HERE = Path(__file__).parent
ENVS = ("catch", "vpush", "panda_upush", "scoop")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", nargs="*", choices=ENVS, default=list(ENVS))
    parser.add_argument("--out", default=str(HERE / "results" / "env_steps.json"))
    args = parser.parse_args()
    results = {"date": time.strftime("%Y-%m-%d %H:%M")}
    for name in args.env:
        module = runpy.run_path(str(HERE / f"env_steps_{name}.py"))
        t0 = time.perf_counter()
        res = module["run"]()
        res = {k: v for k, v in res.items() if k != "runs"}
        res["benchmark_wall_s"] = round(time.perf_counter() - t0, 1)
        results[name] = res
        print(name, json.dumps(res, indent=2, default=float))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2, default=float))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
