#!/usr/bin/env bash
# Table I's MTBO rows on Catch and VPush run again with the surrogate MTBO now uses by
# default (task_model="correlation"), beside the committed runs, which used BoTorch's
# MultiTaskGP default (pre-registration 2026-12-24_mtbo_task_model.md): seeds 0-4,
# the committed policies. Resumable: kill and rerun at any time.
set -eu
cd "$(dirname "$0")/.."
root=results/task_model
# SEEDS="5 6 7 8 9" runs the ten-seed extension (pre-registration
# 2026-12-24_mtbo_task_model_ten_seeds.md), with the policies of results/more_seeds.
seeds=${SEEDS:-0 1 2 3 4}
# ENVS=PandaUPush runs Panda UPush's MTBO rows (pre-registration
# 2026-12-24_mtbo_task_model_panda.md).
envs=${ENVS:-Catch VPush}
# ROWS=mtbo_wlt1_b1 VARIANTS=rob1-pert1 SEEDS="10 11 12 13 14": claim (c)'s extra seeds
# (pre-registration 2026-12-24_mtbo_task_model_claim_c.md).
rows=${ROWS:-mtbo_wlt1_b0 mtbo_wlt1_b1 mtbo_w1_b1}
variants=${VARIANTS:-rob1-pert1 rob0-pert1}
for env in $envs; do
  for variant in $variants; do
    for seed in $seeds; do
      # The policies are the committed ones (copied, not committed twice).
      src=results/fig5/$env/$variant/seed$seed
      [ -d "$src" ] || src=results/more_seeds/fig5/$env/$variant/seed$seed
      dst=$root/fig5/$env/$variant/seed$seed
      mkdir -p "$dst"
      cp "$src/policy.pt" "$src/unit.json" "$src/progress.csv" "$dst/"
    done
  done
done
for env in $envs; do
  # shellcheck disable=SC2086  # the seeds are words
  .venv/bin/codesign experiment table1 --preset paper --env "$env" \
    --seeds $seeds --rows $rows \
    --root "$root" --workers "${WORKERS:-2}" --quiet
done
