#!/usr/bin/env bash
# The ablation of Tables I and II and the leave-one-schema-out runs (issue 11), all
# trained by `consor train` with the same budget (EPOCHS epochs, seed 1, full
# training split or its three-schema part), two runs at a time (one core each).
# Usage: scripts/ablation.sh DATA_DIR RUNS_DIR [EPOCHS]
# A finished run is skipped; an interrupted one resumes from its last epoch.
set -euo pipefail
data=${1:?dataset folder}
runs=${2:?runs folder}
epochs=${3:-2}
consor=${CONSOR:-target/release/consor}
mkdir -p "$runs"
jobs=(
  "rule-informed|--preset consor"
  "generic-relations|--preset consor --threshold-bits false"
  "paper-order-free|--preset paper"
)
for held in class utility ooe affordance; do
  rest=$(printf '%s\n' class utility ooe affordance | grep -vx "$held" | paste -sd,)
  jobs+=("loso-rule-informed-no-$held|--preset consor --schemas $rest")
  jobs+=("loso-generic-relations-no-$held|--preset consor --threshold-bits false --schemas $rest")
done
run_one() {
  local name=${1%%|*} flags=${1#*|}
  local dir="$runs/$name"
  if [ -f "$dir/done" ]; then echo "$name: done already"; return; fi
  local resume=""
  [ -f "$dir/state.json" ] && resume="--resume"
  # shellcheck disable=SC2086
  "$consor" train --data "$data" --out "$dir" --epochs "$epochs" --seed 1 $flags $resume \
    >"$runs/$name.out" 2>"$runs/$name.err" && touch "$dir/done" && echo "$name: finished"
}
export -f run_one
export data runs epochs consor
printf '%s\n' "${jobs[@]}" | xargs -P 2 -I{} bash -c 'run_one "$@"' _ {}
