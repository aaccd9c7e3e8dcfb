#!/usr/bin/env bash
# table1's records on a small trial set of real trials: the unsharded run, its four shards merged, and --jobs 2 give
# the same outcomes, record for record; the table from the records is the run's own table; bad shard specs, a file
# cut in the middle and records of two different settings are refused with a message naming the problem.
# Usage: table1_records_test.sh TABLE1
set -euo pipefail
table1="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
fail() { echo "table1_records_test: $*" >&2; exit 1; }
# Iteration limits only: the outcomes depend on the seeds, not on how busy the machine is (ctest runs tests side by side).
run=("$table1" --tasks MugPicking,MugInsertion,TableClear,TableClearHard --methods Ours,NSC --trials 2 --seed 1000 --deterministic --quiet)

"${run[@]}" --records "$tmp/unsharded.jsonl" > "$tmp/unsharded.txt"
for k in 1 2 3 4; do "${run[@]}" --shard "$k/4" --records "$tmp/shard-$k-of-4.jsonl" > /dev/null; done
"${run[@]}" --jobs 2 --records "$tmp/jobs2.jsonl" > /dev/null
[ "$(wc -l < "$tmp/unsharded.jsonl")" -eq 18 ] || fail "the unsharded file has $(wc -l < "$tmp/unsharded.jsonl") lines, not header + 16 + end"

# Shards merged (given in any order) and --jobs 2: the unsharded outcomes, and the unsharded run's table.
"$table1" --from-records "$tmp"/shard-4-of-4.jsonl "$tmp"/shard-{1,2,3}-of-4.jsonl --expect-records "$tmp/unsharded.jsonl" \
  --records "$tmp/merged.jsonl" --quiet > "$tmp/merged.txt" || fail "the merged shards differ from the unsharded run"
"$table1" --from-records "$tmp/jobs2.jsonl" --expect-records "$tmp/unsharded.jsonl" > /dev/null ||
  fail "--jobs 2 differs from --jobs 1"
"$table1" --from-records "$tmp/unsharded.jsonl" > "$tmp/from_records.txt"
diff "$tmp/unsharded.txt" "$tmp/from_records.txt" || fail "the table from the records is not the run's table"
# The merged file is a complete record file of the whole run (timings of the shards kept).
"$table1" --from-records "$tmp/merged.jsonl" --expect-records "$tmp/unsharded.jsonl" > /dev/null || fail "merged.jsonl"

expect_error() {  # expect_error STATUS TEXT COMMAND...: the command exits with STATUS and prints TEXT on stderr
  local status=$1 text=$2
  shift 2
  set +e
  "$@" > /dev/null 2> "$tmp/err.txt"
  local got=$?
  set -e
  [ "$got" -eq "$status" ] || fail "'$*' exited with $got, not $status: $(cat "$tmp/err.txt")"
  grep -qF -- "$text" "$tmp/err.txt" || fail "'$*' did not say '$text': $(cat "$tmp/err.txt")"
}
expect_error 2 "K must lie in 1..4" "${run[@]}" --shard 5/4
expect_error 2 "N must be at least 1" "${run[@]}" --shard 0/0
expect_error 2 "--jobs must be >= 1" "${run[@]}" --jobs 0
expect_error 2 "cannot be given with it" "$table1" --from-records "$tmp/unsharded.jsonl" --trials 3
# Cut in the middle of its second record (line 3): incomplete, and named.
head -c "$(( $(head -n 2 "$tmp/shard-2-of-4.jsonl" | wc -c) + 30 ))" "$tmp/shard-2-of-4.jsonl" > "$tmp/cut.jsonl"
mv "$tmp/cut.jsonl" "$tmp/shard-2-of-4.jsonl"
expect_error 1 "shard 2/4 is incomplete" "$table1" --from-records "$tmp"/shard-{1,2,3,4}-of-4.jsonl
expect_error 1 "line 3 is cut in the middle" "$table1" --from-records "$tmp"/shard-{1,2,3,4}-of-4.jsonl
expect_error 1 "shard 3/4 is missing" "$table1" --from-records "$tmp"/shard-{1,4}-of-4.jsonl
# --skip-complete reruns the cut shard and skips a complete one.
"${run[@]}" --shard 2/4 --records "$tmp/shard-2-of-4.jsonl" --skip-complete > /dev/null
expect_error 0 "is complete, skipped" "${run[@]}" --shard 2/4 --records "$tmp/shard-2-of-4.jsonl" --skip-complete
"$table1" --from-records "$tmp"/shard-{1,2,3,4}-of-4.jsonl --expect-records "$tmp/unsharded.jsonl" > /dev/null ||
  fail "the rerun shard differs"
# A resumed run does not overwrite the records of other options.
expect_error 1 "holds the records of another run" "${run[@]}" --noise 0.003 --shard 2/4 --records "$tmp/shard-2-of-4.jsonl" --skip-complete
"$table1" --from-records "$tmp"/shard-{1,2,3,4}-of-4.jsonl --expect-records "$tmp/unsharded.jsonl" > /dev/null ||
  fail "the refused resume changed shard 2"
# Records of another setting (noise) and of the timed limits are not merged with these.
"${run[@]}" --noise 0.002 --shard 3/4 --records "$tmp/noisier.jsonl" > /dev/null
expect_error 1 "setting 'noise' differs" "$table1" --from-records "$tmp"/shard-{1,2,4}-of-4.jsonl "$tmp/noisier.jsonl"
expect_error 4 "another run" "$table1" --from-records "$tmp/merged.jsonl" --expect-records "$tmp/noisier.jsonl"
echo "table1_records_test: all passed"
