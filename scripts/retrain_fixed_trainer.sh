#!/usr/bin/env bash
# Table I on policies trained with the fixed observation normaliser (73929c8), env by
# env, into results/normaliser/ (pre-registration 2026-12-24_fixed_trainer_table1.md):
# first both Table I policies (rob1-pert1 for the w < 1 rows, rob0-pert1 for the
# w = 1 rows), seeds 0-4, one training at a time (a training keeps both cores busy),
# then the env's seven rows, two units at a time. What is already complete is skipped
# (Catch's rob1-pert1 policies and w < 1 rows are from 2026-12-24_normaliser_*.md).
# Resumable: kill and rerun at any time. ROOT= writes elsewhere (default
# results/normaliser of this checkout).
set -eu
cd "$(dirname "$0")/.."
root=${ROOT:-results/normaliser}
for env in ${ENVS:-Catch VPush PandaUPush Scoop}; do
  for variant in rob1-pert1 rob0-pert1; do
    for seed in ${SEEDS:-0 1 2 3 4}; do
      .venv/bin/codesign experiment fig5 --preset paper --env "$env" --seeds "$seed" \
        --variants "$variant" --root "$root" --quiet
    done
  done
  # shellcheck disable=SC2086
  .venv/bin/codesign experiment table1 --preset paper --env "$env" \
    --seeds ${SEEDS:-0 1 2 3 4} --root "$root" --workers 2 --quiet
done
