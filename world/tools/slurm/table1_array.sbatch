#!/usr/bin/env bash
# One shard of a table1 run per task of a Slurm array job (docs/evaluation.md).
#
#   TABLE1=/path/to/build/benchmarks/table1 RECORDS_DIR=runs/sweep \
#     sbatch --array=1-N world/tools/slurm/table1_array.sbatch [table1 options: --trials, --methods, --deterministic ...]
#
# Array task K writes RECORDS_DIR/shard-K-of-N.jsonl (N: SHARDS, else the array's highest index). A shard whose
# record file is already complete for the same options is skipped, so resubmitting the same array resumes a run
# that was cut short. Merge when all are done (table1 names missing or incomplete shards and merges nothing then):
#
#   $TABLE1 --from-records RECORDS_DIR/shard-*-of-N.jsonl --records RECORDS_DIR/merged.jsonl --csv RECORDS_DIR/table.csv
#
# Each task runs its trials on the CPUs Slurm gave it (--cpus-per-task, table1 --jobs); the records do not depend on
# that. Add --deterministic for records that are the same on every machine and load (iteration limits only).
#SBATCH --job-name=nodtamp-table1
#SBATCH --cpus-per-task=1
#SBATCH --output=nodtamp-table1-%A_%a.out
set -euo pipefail
: "${TABLE1:?set TABLE1 to the table1 executable}"
: "${SLURM_ARRAY_TASK_ID:?submit as an array job: sbatch --array=1-N}"
shards="${SHARDS:-${SLURM_ARRAY_TASK_MAX:?submit as an array job: sbatch --array=1-N}}"
dir="${RECORDS_DIR:-records}"
mkdir -p "$dir"
shard="$SLURM_ARRAY_TASK_ID/$shards"
echo "table1 shard $shard on $(hostname) with ${SLURM_CPUS_PER_TASK:-1} CPU(s): $*"
exec "$TABLE1" "$@" --shard "$shard" --jobs "${SLURM_CPUS_PER_TASK:-1}" \
  --records "$dir/shard-$SLURM_ARRAY_TASK_ID-of-$shards.jsonl" --skip-complete
