#!/usr/bin/env bash
# table1 as a Slurm array job, for real: starts a single-node Slurm (single_node_slurm.sh), submits the batch script
# world/tools/slurm/table1_array.sbatch as a 4-task array over a small trial set, waits, merges the shards and compares
# the outcomes with an unsharded run of the same trials; then cuts one shard's file short, resubmits the whole array
# and checks that only that shard ran again. Stops the daemons it started.
# Usage: table1_array_test.sh TABLE1. Exit 77 (skipped) when not root: the daemons run as root.
set -euo pipefail
table1="$(realpath "$1")"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
sbatch_script="$here/../../tools/slurm/table1_array.sbatch"
if [ "$(id -u)" != 0 ]; then echo "table1_array_test: skipped, the Slurm daemons run as root" >&2; exit 77; fi
start=$(date +%s)
tmp="$(mktemp -d)"
source "$here/single_node_slurm.sh"
trap 'slurm_stop; rm -rf "$tmp"' EXIT
fail() { echo "table1_array_test: $*" >&2; slurm_logs >&2; for f in "$tmp"/records/*.out; do echo "== $f"; cat "$f"; done >&2; exit 1; }
options=(--tasks MugPicking,MugInsertion,TableClear,TableClearHard --methods Ours --trials 3 --seed 1000 --deterministic --quiet)

"$table1" "${options[@]}" --records "$tmp/unsharded.jsonl" > /dev/null
slurm_start "$tmp/slurm" || fail "Slurm did not start"
mkdir -p "$tmp/records"
submit() {
  TABLE1="$table1" RECORDS_DIR="$tmp/records" sbatch --wait --array=1-4 --output="$tmp/records/%a.out" \
    "$sbatch_script" "${options[@]}" > /dev/null || fail "the array job failed"
}
submit
"$table1" --from-records "$tmp"/records/shard-*-of-4.jsonl --expect-records "$tmp/unsharded.jsonl" > "$tmp/merged.txt" ||
  fail "the merged array records differ from the unsharded run"
for k in 1 2 3 4; do grep -q "table1 shard $k/4 on" "$tmp/records/$k.out" || fail "array task $k did not run shard $k/4"; done

# Resume: shard 3's file cut in the middle, the whole array again: shards 1, 2 and 4 are skipped, 3 runs.
head -c "$(( $(head -n 2 "$tmp/records/shard-3-of-4.jsonl" | wc -c) + 30 ))" "$tmp/records/shard-3-of-4.jsonl" > "$tmp/cut" && mv "$tmp/cut" "$tmp/records/shard-3-of-4.jsonl"
"$table1" --from-records "$tmp"/records/shard-*-of-4.jsonl > /dev/null 2>&1 && fail "a cut shard was merged"
submit
for k in 1 2 4; do grep -q "is complete, skipped" "$tmp/records/$k.out" || fail "complete shard $k/4 ran again"; done
grep -q "is complete, skipped" "$tmp/records/3.out" && fail "the cut shard 3/4 was skipped"
"$table1" --from-records "$tmp"/records/shard-*-of-4.jsonl --expect-records "$tmp/unsharded.jsonl" > /dev/null ||
  fail "the resumed run differs from the unsharded run"
echo "table1_array_test: all passed in $(( $(date +%s) - start )) s"
