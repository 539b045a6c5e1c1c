#!/usr/bin/env bash
# The paper-scale evaluation (issue 6), env by env, cheapest first. Every command skips
# complete units and resumes partial ones, so this script can be killed and rerun at
# any time; results land in results/ (small files committed, checkpoints ignored).
set -u
cd "$(dirname "$0")/.."
. .venv/bin/activate
mkdir -p results/logs
# The MTBO runs in results/ were made before the correlation surrogate became MTBO's
# default (48a846a), with BoTorch's MultiTaskGP; the runner checks every run against
# its config, so the kinds with optimiser runs name that surrogate (remove it to make
# runs with today's default, into another --root).
OLD_MTBO=(--method-config mtbo.task_model=botorch)
for env in VPush Catch PandaUPush Scoop; do
  for kind in fig5 fig6 table1; do
    extra=()
    [ "$kind" = table1 ] && extra=("${OLD_MTBO[@]}")
    echo "$(date '+%F %T') start $kind $env"
    codesign experiment "$kind" --preset paper --env "$env" "${extra[@]}" --quiet \
      >> "results/logs/$kind-$env.json" 2>> "results/logs/$kind-$env.log"
    rc=$?  # 1 when a unit failed (the log says which); the others still ran
    echo "$(date '+%F %T') end $kind $env rc=$rc"
  done
done
# The low-noise retest of the Table I designs, on the envs where it is cheap (a Panda
# UPush test rollout took 0.14 s against 0.015-0.019 s for Catch and VPush on one
# sitting; add PandaUPush and Scoop here to retest them too).
for env in VPush Catch; do
  echo "$(date '+%F %T') start retest $env"
  codesign experiment retest --preset paper --env "$env" "${OLD_MTBO[@]}" --quiet \
    >> "results/logs/retest-$env.json" 2>> "results/logs/retest-$env.log"
  echo "$(date '+%F %T') end retest $env rc=$?"
done
# Claim (a) as w x policy (the factorial's off-paper rows and their retests): GA (the
# cheapest), then MTBO (the paper's method), then BO; whole 2 x 2 sets finish in turn.
for m in ga mtbo bo; do
  echo "$(date '+%F %T') start factorial $m"
  codesign experiment factorial --preset paper --env Catch VPush \
    --rows "${m}_wlt1_b1" "${m}_w1_b1" "${m}_wlt1_b1_rob0" "${m}_w1_b1_rob1" \
    "${OLD_MTBO[@]}" --quiet \
    >> "results/logs/factorial-$m.json" 2>> "results/logs/factorial-$m.log"
  echo "$(date '+%F %T') end factorial $m rc=$?"
done
# The factorial's runs tested again at other disturbances (sigma 0.9, the top of
# Fig. 6's sweep, first: the pre-registered primary; then sigma 0), 400 rollouts a
# design on the retest's seed stream.
for sigma in 0.9 0.0; do
  echo "$(date '+%F %T') start stress sigma=$sigma"
  codesign experiment stress --preset paper --env Catch VPush --sigmas "$sigma" \
    --workers 2 "${OLD_MTBO[@]}" --quiet \
    >> "results/logs/stress-$sigma.json" 2>> "results/logs/stress-$sigma.log"
  echo "$(date '+%F %T') end stress sigma=$sigma rc=$?"
done
