#!/usr/bin/env bash
# Submits a chutesim sweep to Slurm: an array job of TASKS tasks (sweep.sbatch, one table
# per task) and a merge job (merge.sbatch) that runs once every task has succeeded.
#
#   deploy/slurm/submit.sh TASKS INPUT.toml OUTDIR SWEEP-OPTIONS...
#   e.g. deploy/slurm/submit.sh 50 configs/23ft-ribbon.toml runs/mc1 --monte-carlo 100000 --seed 7
#
# Prints "array=<job id> merge=<job id>"; the result is OUTDIR/results.csv, and each job's
# log is in OUTDIR. Extra sbatch options (partition, account, time) go in $SBATCH_OPTS.
# The binary the jobs run is $CHUTESIM (exported to them), else `chutesim` on their PATH.
set -euo pipefail
if [ $# -lt 4 ]; then
  echo "usage: submit.sh TASKS INPUT.toml OUTDIR SWEEP-OPTIONS..." >&2
  exit 2
fi
here=$(cd "$(dirname "$0")" && pwd)
tasks=$1
input=$(realpath "$2")
outdir=$(realpath -m "$3")
shift 3
case "$tasks" in
  '' | *[!0-9]* | 0) echo "submit.sh: TASKS must be a positive whole number, got '$tasks'" >&2; exit 2 ;;
esac
mkdir -p "$outdir"
# shellcheck disable=SC2086 # SBATCH_OPTS is a list of options
array=$(sbatch --parsable ${SBATCH_OPTS:-} --array=1-"$tasks" --chdir="$outdir" \
  "$here/sweep.sbatch" "$input" "$outdir" "$@")
array=${array%%;*}
# shellcheck disable=SC2086
merge=$(sbatch --parsable ${SBATCH_OPTS:-} --dependency=afterok:"$array" \
  --kill-on-invalid-dep=yes --chdir="$outdir" "$here/merge.sbatch" "$outdir")
merge=${merge%%;*}
echo "array=$array merge=$merge"
