#!/usr/bin/env bash
# Re-checks the README's design choices on validation data only (issue 11): each
# variant trained by `consor train` on the small 400-goal-scene dataset for 6 epochs
# (seed 1), then scored on its seen validation split and on unseen-val. No test split
# is read. (Its knowledge-features variant was dropped with that option, measured and
# not kept.) Usage: scripts/design-recheck.sh OUT_DIR
set -euo pipefail
out=${1:?output folder}
consor=${CONSOR:-target/release/consor}
mkdir -p "$out"
[ -f "$out/data/val.jsonl" ] || "$consor" dataset --out "$out/data" --goal-scenes-per-schema 100 >/dev/null
variants=(
  "paper|--preset paper"
  "step1-objective-size|--preset consor --relations false --word-vectors true"
  "step2-relations|--preset consor --relations true --word-vectors true"
  "step3-no-word-vectors|--preset consor"
  "four-layers|--preset consor --layers 4"
)
for v in "${variants[@]}"; do
  name=${v%%|*} flags=${v#*|}
  dir="$out/runs/$name"
  if [ ! -f "$dir/done" ]; then
    resume=""
    [ -f "$dir/state.json" ] && resume="--resume"
    # shellcheck disable=SC2086
    "$consor" train --data "$out/data" --out "$dir" --epochs 6 --seed 1 $flags $resume \
      >"$out/$name.train.txt" 2>&1
    touch "$dir/done"
  fi
  for split in val unseen-val; do
    file="$out/data/$split.jsonl"
    [ "$split" = unseen-val ] && file="$out/data/unseen-val.jsonl"
    [ -f "$out/$name.$split.json" ] || "$consor" eval --data "$file" --model "$dir/best.ckpt" --json >"$out/$name.$split.json"
  done
  echo "$name: done"
done
