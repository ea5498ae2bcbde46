#!/bin/bash
# A study's recordings as one MPI job: the ranks share out the manifest's recordings and rank 0
# alone writes STUDY/study.sqlite, so no merge is needed and STUDY need only be where rank 0 runs
# (the recordings are read by the rank that processes them: every node must see them).
#
#   sbatch --export=ALL,MANIFEST=cohort/manifest.csv,STUDY=cohort/study batch_mpi.sbatch
#
# BCG names the program (default: bcg on PATH); it must be built with MPI (bcg-mpi.so beside it).
# For the job array and merge instead (no MPI needed), see batch_array.sbatch.
#SBATCH --job-name=bcg-batch-mpi
#SBATCH --ntasks=4
#SBATCH --cpus-per-task=4
#SBATCH --mem-per-cpu=2G
#SBATCH --time=04:00:00
#SBATCH --output=bcg-batch-mpi-%j.out
set -euo pipefail

: "${MANIFEST:?set MANIFEST to the manifest CSV of the study (sbatch --export=ALL,MANIFEST=...,STUDY=...)}"
: "${STUDY:?set STUDY to the study folder to write (sbatch --export=ALL,MANIFEST=...,STUDY=...)}"
BCG=${BCG:-bcg}
if ! command -v "$BCG" >/dev/null 2>&1; then
  echo "batch_mpi: '$BCG' is not a program on this node; set BCG to the path of bcg" >&2
  exit 1
fi

# One rank per task, each on its task's cores; or: mpirun "$BCG" batch ... (OpenMPI reads the allocation).
srun --mpi=pmix "$BCG" batch "$MANIFEST" --out "$STUDY" --resume --threads "${SLURM_CPUS_PER_TASK:-1}"
