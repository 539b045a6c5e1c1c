#!/usr/bin/env bash
# Commit the ENV units of a results tree that are complete and not yet tracked, reading
# nothing of them but their completion flags (for a pre-registered family whose results
# may not be read before it is done): fig5 trainings (policy.pt, progress.csv,
# unit.json) and table1 runs (seedK.json, seedK.unit.json). Fig. 6 points are left to
# commit by hand once the family's sweep is complete.
#   ENV=PandaUPush ROOT=results/normaliser scripts/commit_complete_units.sh
set -eu
cd "$(dirname "$0")/.."
env=${ENV:?set ENV, e.g. ENV=PandaUPush}
root=${ROOT:-results/normaliser}
py=.venv/bin/python
complete() { "$py" -c 'import json, sys; sys.exit(0 if json.load(open(sys.argv[1])).get("complete") else 1)' "$1"; }
tracked() { git ls-files --error-unmatch "$1" >/dev/null 2>&1; }
added=()
for d in "$root"/fig5/"$env"/*/seed*; do
  [ -f "$d/unit.json" ] || continue
  tracked "$d/unit.json" && continue
  if complete "$d/unit.json"; then
    git add "$d/policy.pt" "$d/progress.csv" "$d/unit.json"
    added+=("${d#"$root"/fig5/"$env"/}")
  fi
done
for u in "$root"/table1/"$env"/*/seed*.unit.json; do
  [ -f "$u" ] || continue
  tracked "$u" && continue
  r=${u%.unit.json}.json
  if [ -f "$r" ] && complete "$u"; then
    git add "$u" "$r"
    x=${u#"$root"/table1/"$env"/}
    added+=("${x%.unit.json}")
  fi
done
if [ ${#added[@]} -gt 0 ]; then
  git commit -q -m "$root: $env, ${added[*]} (committed unread; the family resumes)"
  git log --oneline -1
else
  echo "nothing new"
fi
