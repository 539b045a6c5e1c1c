#!/usr/bin/env bash
# The Fig. 5 policies of Catch's w < 1 rows (rob1-pert1), seeds 0-4, trained again with
# the fixed observation normaliser (73929c8) into results/normaliser/ (pre-registration
# 2026-12-24_normaliser_retrain.md). One training at a time (a training keeps both
# cores busy). Resumable: kill and rerun at any time.
set -eu
cd "$(dirname "$0")/.."
for seed in ${SEEDS:-0 1 2 3 4}; do
  .venv/bin/codesign experiment fig5 --preset paper --env Catch --seeds "$seed" \
    --variants rob1-pert1 --root results/normaliser --quiet
done
