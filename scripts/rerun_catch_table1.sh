#!/usr/bin/env bash
# Catch's Table I recomputed on the machine at hand, beside the committed results
# (results/rerun_vm/, pre-registration 2026-12-24_catch_table1_rerun.md): the seven
# paper rows, seeds 0-4, with the committed policies. It measures how far the
# floating-point kernels of another CPU move the optimisers' results; the committed
# Table I stays the result of record. Resumable: kill and rerun at any time.
set -eu
cd "$(dirname "$0")/.."
root=results/rerun_vm
for variant in rob1-pert1 rob0-pert1; do
  for seed in 0 1 2 3 4; do
    # The policies are the committed ones (copied, not committed twice).
    src=results/fig5/Catch/$variant/seed$seed
    dst=$root/fig5/Catch/$variant/seed$seed
    mkdir -p "$dst"
    cp "$src/policy.pt" "$src/unit.json" "$src/progress.csv" "$dst/"
  done
done
# With the surrogate of the runs it reruns (results/'s, made before 48a846a).
.venv/bin/codesign experiment table1 --preset paper --env Catch --seeds 0 1 2 3 4 \
  --method-config mtbo.task_model=botorch --root "$root" --workers "${WORKERS:-2}" --quiet
.venv/bin/python scripts/compare_rerun.py
