#!/bin/bash
#SBATCH --job-name=chutesim-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=chutesim-merge-%j.out
#
# Joins the shard tables of a sweep array job into OUTDIR/results.csv, in case order.
# Submit it to run after the array: sbatch --dependency=afterok:<array job id> merge.sbatch OUTDIR
# (`chutesim sweep-merge` refuses shards of different sweeps and warns about missing cases.)
set -euo pipefail
if [ $# -ne 1 ]; then
  echo "usage: sbatch --dependency=afterok:JOBID merge.sbatch OUTDIR" >&2
  exit 2
fi
outdir=$1
shopt -s nullglob
shards=("$outdir"/shard-*.csv)
if [ ${#shards[@]} -eq 0 ]; then
  echo "merge.sbatch: no shard tables (shard-*.csv) in $outdir" >&2
  exit 1
fi
exec "${CHUTESIM:-chutesim}" sweep-merge "${shards[@]}" -o "$outdir/results.csv"
