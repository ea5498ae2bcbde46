#!/bin/bash
# A study's recordings as a Slurm job array: task I of N processes the manifest's rows whose
# index % N == I into STUDY/shards/I.sqlite; a second job merges the shards into STUDY/study.sqlite.
#
#   sbatch --export=ALL,MANIFEST=cohort/manifest.csv,STUDY=cohort/study batch_array.sbatch
#   # prints "Submitted batch job JOBID"; then, once every task has succeeded:
#   # sbatch --dependency=afterok:JOBID --wrap "bcg batch merge cohort/study"
#
# STUDY must be on a file system every node sees (the shards are written there).
# BCG names the program (default: bcg on PATH), e.g. BCG=$HOME/bcg/build/bin/bcg.
# Array task IDs must run from 0 to N-1; change N with --array on the sbatch line.
# --resume makes a rerun finish what a task started: a task that ran out of time is submitted
# again alone (sbatch --array=I ...) and processes only the recordings its shard lacks.
#SBATCH --job-name=bcg-batch
#SBATCH --array=0-3
#SBATCH --cpus-per-task=4
#SBATCH --mem-per-cpu=2G
#SBATCH --time=04:00:00
#SBATCH --output=bcg-batch-%A_%a.out
set -euo pipefail

: "${MANIFEST:?set MANIFEST to the manifest CSV of the study (sbatch --export=ALL,MANIFEST=...,STUDY=...)}"
: "${STUDY:?set STUDY to the study folder to write (sbatch --export=ALL,MANIFEST=...,STUDY=...)}"
BCG=${BCG:-bcg}
if ! command -v "$BCG" >/dev/null 2>&1; then
  echo "batch_array: '$BCG' is not a program on this node; set BCG to the path of bcg" >&2
  exit 1
fi
if [ "$SLURM_ARRAY_TASK_ID" -ge "$SLURM_ARRAY_TASK_COUNT" ]; then
  echo "batch_array: task $SLURM_ARRAY_TASK_ID of $SLURM_ARRAY_TASK_COUNT: use --array=0-$((SLURM_ARRAY_TASK_COUNT - 1))" >&2
  exit 1
fi

"$BCG" batch "$MANIFEST" --out "$STUDY" --resume \
  --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" --threads "${SLURM_CPUS_PER_TASK:-1}"
