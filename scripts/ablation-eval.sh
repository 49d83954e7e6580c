#!/usr/bin/env bash
# Scores the runs of scripts/ablation.sh and the oracles with `consor eval --json`:
# the ablation rows on val and unseen-val (where choices are made) and on test and
# unseen-test (Tables I and II), the leave-one-schema-out runs on test and
# unseen-test. Usage: scripts/ablation-eval.sh DATA_DIR RUNS_DIR OUT_DIR
set -euo pipefail
data=${1:?dataset folder}
runs=${2:?runs folder}
out=${3:?output folder}
consor=${CONSOR:-target/release/consor}
mkdir -p "$out"
score() { # name, split, eval flags...
  local name=$1 split=$2
  shift 2
  [ -f "$out/$name.$split.json" ] && return
  "$consor" eval --data "$data/$split.jsonl" "$@" --json >"$out/$name.$split.json.tmp"
  mv "$out/$name.$split.json.tmp" "$out/$name.$split.json"
  echo "$name on $split"
}
for method in oracle bayes-oracle; do
  for split in val unseen-val test unseen-test; do
    score "$method" "$split" --method "$method"
  done
done
for dir in "$runs"/*/; do
  name=$(basename "$dir")
  [ -f "$dir/done" ] || { echo "$name: not finished, skipped"; continue; }
  case $name in
    loso-*) splits="test unseen-test" ;;
    *) splits="val unseen-val test unseen-test" ;;
  esac
  for split in $splits; do
    score "$name" "$split" --model "$dir/best.ckpt"
  done
done
