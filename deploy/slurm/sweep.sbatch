#!/bin/bash
#SBATCH --job-name=chutesim-sweep
#SBATCH --array=1-10
#SBATCH --cpus-per-task=2
#SBATCH --output=chutesim-sweep-%A_%a.out
#
# One task of a chutesim sweep run as a Slurm job array. Task I runs slice I of the case
# list (`--shard auto` reads the array from Slurm's environment: SLURM_ARRAY_TASK_ID
# relative to SLURM_ARRAY_TASK_MIN, of SLURM_ARRAY_TASK_COUNT) and writes its own table,
# OUTDIR/shard-<task id>.csv. Every task must see the same input and options.
#
#   sbatch [--array=1-N] sweep.sbatch INPUT.toml OUTDIR SWEEP-OPTIONS...
#   e.g. sbatch --array=1-50 sweep.sbatch configs/23ft-ribbon.toml out --monte-carlo 100000 --seed 7
#
# The binary is $CHUTESIM, else `chutesim` on PATH. submit.sh submits this array and the
# merge job (merge.sbatch) that runs when every task has succeeded.
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "usage: sbatch [--array=1-N] sweep.sbatch INPUT.toml OUTDIR SWEEP-OPTIONS..." >&2
  exit 2
fi
input=$1
outdir=$2
shift 2
mkdir -p "$outdir"
exec "${CHUTESIM:-chutesim}" sweep "$input" --shard auto \
  --threads "${SLURM_CPUS_PER_TASK:-1}" \
  -o "$outdir/shard-${SLURM_ARRAY_TASK_ID}.csv" "$@"
