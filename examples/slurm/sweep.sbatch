#!/bin/bash
# A sweep as a Slurm job array. Each array task runs one shard of the study's cases
# (`cosim run --shard auto` takes I and N from SLURM_ARRAY_TASK_ID, _MIN and _COUNT) into a
# folder of its own, OUT/shard-<task id>; a merge job (merge.sbatch beside this file), started
# only when every task has succeeded, joins the shards into the sweep.csv, statistics.csv and
# sensitivity.csv that one unsharded `cosim run STUDY` writes, byte for byte.
#
# Settings (environment variables, read where sbatch runs; sbatch passes them on to the jobs):
#   COSIM  the cosim binary                  (default: `cosim` on the PATH of the compute node)
#   STUDY  the study file                    (default: examples/slurm/ensemble.toml)
#   OUT    the folder of the shard folders   (default: results/<study file stem>)
# Relative paths are relative to the folder you submit from (Slurm's default working folder).
# OUT must be on a filesystem that every compute node and the merge job see (home, scratch).
#
# Submit both jobs in one go (outside a job this script submits itself, then the merge; its
# arguments go to the array's sbatch, e.g. --array=1-32 or --partition=...):
#   COSIM=$PWD/target/release/cosim STUDY=examples/slurm/ensemble.toml bash examples/slurm/sweep.sbatch
# or by hand, the same thing:
#   export COSIM=$PWD/target/release/cosim STUDY=examples/slurm/ensemble.toml OUT=results/ensemble
#   ARRAY_JOB_ID=$(sbatch --parsable examples/slurm/sweep.sbatch)
#   sbatch --dependency=afterok:$ARRAY_JOB_ID --kill-on-invalid-dep=yes examples/slurm/merge.sbatch
# The merged tables land in the first shard folder: OUT/shard-1/sweep.csv, statistics.csv, ...
#
# More shards: change --array below or override it (`sbatch --array=1-32 ...`): the shard count
# is the number of array tasks, and shard I runs the cases k with k mod N = I - 1. A throttle
# (`--array=1-32%8`) or a step (`--array=1-63:2`) is fine too.
#
# Preemption, a node failure, the time limit: Slurm sends SIGTERM, cosim stops its cases at their
# next step, keeps every finished case and marks the rest `interrupted`. The task runs with
# --resume, so when it is requeued (--requeue below, or `scontrol requeue JOBID_TASK`, or a new
# submission of the same array with the same OUT) it runs only the cases not yet final.
# A task that ends non-zero (a case failed: exit 1) cancels the merge (afterok): read its log,
# then run the merge by hand (`sbatch examples/slurm/merge.sbatch`, or `cosim merge OUT/shard-*`).
#
#SBATCH --job-name=cosim-sweep
#SBATCH --array=1-4
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --mem-per-cpu=512M
#SBATCH --time=00:30:00
#SBATCH --requeue
#SBATCH --output=cosim-sweep-%A_%a.out
# Site-specific, as your cluster wants them:
##SBATCH --partition=compute
##SBATCH --account=myproject

set -euo pipefail
COSIM=${COSIM:-cosim}
STUDY=${STUDY:-examples/slurm/ensemble.toml}
OUT=${OUT:-results/$(basename "$STUDY" .toml)}
export COSIM STUDY OUT

if [ -z "${SLURM_JOB_ID:-}" ]; then
    # Not inside a job: submit the array, then the merge that waits for all of its tasks.
    here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
    array=$(sbatch --parsable "$@" "$here/sweep.sbatch")
    array=${array%%;*}  # `id;cluster` on a multi-cluster setup
    merge=$(sbatch --parsable --dependency="afterok:$array" --kill-on-invalid-dep=yes "$here/merge.sbatch")
    merge=${merge%%;*}
    echo "ARRAY_JOB_ID=$array"
    echo "MERGE_JOB_ID=$merge"
    echo "shards into $OUT/shard-*, merged into the first of them; squeue -j $array,$merge to follow"
    exit 0
fi

if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
    echo "sweep.sbatch: job $SLURM_JOB_ID is not a job array (submit it with --array=1-N)" >&2
    exit 2
fi
dir="$OUT/shard-$SLURM_ARRAY_TASK_ID"
echo "task $SLURM_ARRAY_TASK_ID of array $SLURM_ARRAY_JOB_ID (${SLURM_ARRAY_TASK_COUNT:-?} tasks) on $(hostname): $STUDY -> $dir"
exec "$COSIM" run "$STUDY" --shard auto --jobs "${SLURM_CPUS_PER_TASK:-1}" --resume --out "$dir"
