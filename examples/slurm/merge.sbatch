#!/bin/bash
# The merge job of sweep.sbatch: joins the shard folders OUT/shard-* of a finished array into
# the study's sweep.csv, statistics.csv and sensitivity.csv, written into the first shard folder
# (OUT/shard-1 for --array=1-N). Same COSIM, STUDY and OUT as the array (see sweep.sbatch):
#   sbatch --dependency=afterok:$ARRAY_JOB_ID --kill-on-invalid-dep=yes examples/slurm/merge.sbatch
# It fails, naming the missing cases and the shards to rerun with --resume, when a shard is
# missing or incomplete; it needs no more than one core and a few seconds.
#
#SBATCH --job-name=cosim-merge
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --mem-per-cpu=512M
#SBATCH --time=00:10:00
#SBATCH --output=cosim-merge-%j.out
##SBATCH --partition=compute
##SBATCH --account=myproject

set -euo pipefail
COSIM=${COSIM:-cosim}
STUDY=${STUDY:-examples/slurm/ensemble.toml}
OUT=${OUT:-results/$(basename "$STUDY" .toml)}

# shard-1, shard-2, ..., shard-10 in numeric order (the first one receives the merged tables).
mapfile -t dirs < <(find "$OUT" -mindepth 1 -maxdepth 1 -type d -name 'shard-*' | sort -V)
if [ "${#dirs[@]}" -eq 0 ]; then
    echo "merge.sbatch: no shard folders in $OUT" >&2
    exit 2
fi
echo "merging ${#dirs[@]} shard folders of $OUT into ${dirs[0]}"
exec "$COSIM" merge "${dirs[@]}"
