#!/usr/bin/env bash
# A cdsim sweep as a Slurm job array: each array task runs one shard (cdsim reads
# SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT), on all the cores it was
# given, into OUT/shard-<task>; a resubmitted task resumes its shard. Afterwards, join them:
#   sbatch --array=0-15 deploy/slurm/sweep.sbatch
#   sbatch --dependency=afterok:<jobid> --wrap "cdsim sweep merge out/uncertainty/shard-* --out out/uncertainty"
# Settings by environment: CDSIM (the binary), SWEEP (the sweep file), OUT (the output folder).
# tests/deploy.rs runs this script as three local "array tasks" and merges them.
#SBATCH --job-name=cdsim-sweep
#SBATCH --array=0-15
#SBATCH --cpus-per-task=4
#SBATCH --mem-per-cpu=1G
#SBATCH --time=01:00:00
#SBATCH --output=cdsim-sweep-%A_%a.log
set -euo pipefail

CDSIM="${CDSIM:-cdsim}"
SWEEP="${SWEEP:-assets/sweeps/uncertainty.toml}"
OUT="${OUT:-out/uncertainty}"
: "${SLURM_ARRAY_TASK_ID:?run as a Slurm array task (sbatch --array=...)}"

exec "$CDSIM" sweep "$SWEEP" \
  --out "$OUT/shard-$SLURM_ARRAY_TASK_ID" \
  --threads "${SLURM_CPUS_PER_TASK:-0}"
