#!/usr/bin/env bash
# Evaluates a finished training run and writes the shipped artefacts into models/:
# the checkpoint with its log and settings, `consor eval --json` on both test sets,
# the fitted Abdo-CF model, the Table I/II comparison, the token-order leak table and
# `consor bench --json`. Usage: scripts/finalize-models.sh RUN_DIR [DATASET_DIR]
# (the published-order model is expected at models/published-order.ckpt).
set -euo pipefail
cd "$(dirname "$0")/.."
run=$1
data=${2:-out/dataset}
cargo build --release -q -p consor-cli
bin=target/release/consor
cp "$run/best.ckpt" models/consor.ckpt
cp "$run/log.csv" models/consor-train-log.csv
cp "$run/config.json" models/consor-train-config.json
# Rebuild so that the binary embeds the new shipped checkpoint.
cargo build --release -q -p consor-cli
for split in test unseen-test; do
  "$bin" eval --data "$data/$split.jsonl" --model models/consor.ckpt --json > "models/consor-eval-$split.json"
done
"$bin" train-baseline abdo-cf --data "$data" --out models/abdo-cf.json
"$bin" compare --data-dir "$data" --model models/consor.ckpt --abdo-cf models/abdo-cf.json \
  --llm-log-dir models/llm --json > models/compare.json
"$bin" compare --data-dir "$data" --model models/consor.ckpt --abdo-cf models/abdo-cf.json \
  --llm-log-dir models/llm > models/compare.txt
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for split in test unseen-test; do
  for order in published shuffled; do
    "$bin" eval --data "$data/$split.jsonl" --model models/published-order.ckpt \
      --token-order "$order" --sequential false --json > "$work/published-$split-$order.json"
    "$bin" eval --data "$data/$split.jsonl" --model models/consor.ckpt \
      --token-order "$order" --json > "$work/consor-$split-$order.json"
  done
done
python3 - "$work" <<'PY'
import json, sys
work = sys.argv[1]
rows = []
for model in ["published", "consor"]:
    for split in ["test", "unseen-test"]:
        for order in ["published", "shuffled"]:
            d = json.load(open(f"{work}/{model}-{split}-{order}.json"))
            rows.append(dict(model=model, split=split, order=order,
                             success_rate=d["overall"]["success_rate"]))
with open("models/token-order-leak.json", "w") as f:
    json.dump(rows, f, indent=2)
    f.write("\n")
for r in rows:
    print(r)
PY
"$bin" bench --json > models/bench.json
cat models/bench.json
