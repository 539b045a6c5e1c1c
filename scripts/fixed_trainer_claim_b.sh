#!/usr/bin/env bash
# Claim (b) on the fixed trainer: per env, the VARIANTS policies (default rob1-pert1
# rob0-pert1) at SEEDS, seed by seed and one training at a time (a training keeps both
# cores busy; a sitting that stops leaves whole seeds), then their Fig. 6 sweeps, into
# ROOT (default results/normaliser of this checkout). Resumable: kill and rerun at any
# time, what is complete is skipped. CLI= names the codesign executable (default this
# checkout's); the fixed-trainer units were all made by the code of 7e886c4, so run
# with PYTHONPATH at a worktree of it, e.g.
#   PYTHONPATH=/tmp/wt_run ENVS=PandaUPush SEEDS="10 11 12" scripts/fixed_trainer_claim_b.sh
#   PYTHONPATH=/tmp/wt_run ENVS="Catch VPush" SEEDS="0 1 2 3 4" \
#     VARIANTS="rob1-pert0 rob0-pert0" scripts/fixed_trainer_claim_b.sh
set -eu
cd "$(dirname "$0")/.."
root=${ROOT:-results/normaliser}
cli=${CLI:-.venv/bin/codesign}
seeds=${SEEDS:?set SEEDS, e.g. SEEDS="10 11 12 13 14"}
variants=${VARIANTS:-rob1-pert1 rob0-pert1}
for env in ${ENVS:?set ENVS, e.g. ENVS=PandaUPush}; do
  for seed in $seeds; do
    for variant in $variants; do
      "$cli" experiment fig5 --preset paper --env "$env" --seeds "$seed" \
        --variants "$variant" --root "$root" --quiet
    done
  done
  # shellcheck disable=SC2086
  "$cli" experiment fig6 --preset paper --env "$env" --seeds $seeds \
    --variants $variants --root "$root" --workers 2 --quiet
done
