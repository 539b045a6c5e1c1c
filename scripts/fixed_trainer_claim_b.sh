#!/usr/bin/env bash
# Claim (b) on the fixed trainer at fresh seeds: per env, the rob1-pert1 and rob0-pert1
# policies at SEEDS, seed by seed and one training at a time (a training keeps both
# cores busy; a sitting that stops leaves whole pairs), then their Fig. 6 sweeps, into
# ROOT (default results/normaliser of this checkout). Resumable: kill and rerun at any
# time, what is complete is skipped. CLI= names the codesign executable (default this
# checkout's); the fixed-trainer units were all made by the code of 7e886c4, so run
# with PYTHONPATH at a worktree of it, e.g.
#   PYTHONPATH=/tmp/wt_run ENVS=PandaUPush SEEDS="10 11 12" scripts/fixed_trainer_claim_b.sh
set -eu
cd "$(dirname "$0")/.."
root=${ROOT:-results/normaliser}
cli=${CLI:-.venv/bin/codesign}
seeds=${SEEDS:?set SEEDS, e.g. SEEDS="10 11 12 13 14"}
for env in ${ENVS:?set ENVS, e.g. ENVS=PandaUPush}; do
  for seed in $seeds; do
    for variant in rob1-pert1 rob0-pert1; do
      "$cli" experiment fig5 --preset paper --env "$env" --seeds "$seed" \
        --variants "$variant" --root "$root" --quiet
    done
  done
  # shellcheck disable=SC2086
  "$cli" experiment fig6 --preset paper --env "$env" --seeds $seeds \
    --variants rob1-pert1 rob0-pert1 --root "$root" --workers 2 --quiet
done
