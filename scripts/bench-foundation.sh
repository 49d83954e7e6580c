#!/usr/bin/env bash
# Benchmark of the foundation (issue 2): the full default dataset, and
# `consor schemas --jsonl` over 10,000 random object multisets. Wall-clock seconds
# of the release binary on this machine; prints one line per measurement.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p consor-cli
bin=target/release/consor
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

t0=$(date +%s.%N)
"$bin" dataset --out "$work/dataset" >/dev/null
t1=$(date +%s.%N)
echo "full default dataset (4 x 2200 seen + 4 x 174 unseen goal scenes): $(echo "$t1 - $t0" | bc) s"

python3 - "$work/multisets.jsonl" <<'PY'
import json, random, sys
seen = ["AluminumFoil", "BasketBall", "Book", "Bottle", "Bowl", "Bread", "Candle", "Cloth",
        "Cup", "DishSponge", "Dumbbell", "Egg", "HandTowel", "Kettle", "Laptop", "Lettuce",
        "Newspaper", "Pen", "Plate", "Pot", "Potato", "ScrubBrush", "SoapBottle", "Spoon",
        "ToiletPaper", "Tomato", "Towel", "WineBottle"]
rng = random.Random(1)
with open(sys.argv[1], "w") as f:
    for _ in range(10000):
        objs = [c for c in rng.sample(seen, rng.randint(4, 6)) for _ in range(rng.randint(1, 4))]
        rng.shuffle(objs)
        f.write(json.dumps(objs) + "\n")
PY
t0=$(date +%s.%N)
"$bin" schemas --jsonl <"$work/multisets.jsonl" >"$work/goals.jsonl"
t1=$(date +%s.%N)
echo "schemas --jsonl, $(wc -l <"$work/goals.jsonl") multisets: $(echo "$t1 - $t0" | bc) s"
