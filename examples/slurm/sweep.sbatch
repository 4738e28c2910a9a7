#!/bin/bash
# A sweep as a Slurm job array: array task i of N runs shard i/N of the sweep file into
# OUT/shard-i (a sweep's own results.sqlite, resumable). Submit from the folder the sweep
# file's paths are relative to, with a 0-based array of as many tasks as shards:
#
#   array=$(sbatch --parsable --array=0-9 examples/slurm/sweep.sbatch experiments/paper.toml out/paper)
#   sbatch --dependency=afterok:$array examples/slurm/merge.sbatch out/paper
#
# OUT must be on a filesystem every node writes to (or copy each OUT/shard-i back before the
# merge: docs/distributed.md). LIDA names the binary (default: `lida` on the PATH); the job
# inherits the environment of `sbatch`. A requeued or resubmitted task resumes its shard.
#SBATCH --job-name=lida-sweep
#SBATCH --cpus-per-task=1
#SBATCH --output=lida-sweep-%A_%a.out
set -euo pipefail
usage="usage: sbatch --array=0-N sweep.sbatch SWEEP.toml OUT"
sweep=${1:?$usage}
out=${2:?$usage}
: "${SLURM_ARRAY_TASK_ID:?not an array task: $usage}"
# Shard i of N needs the array 0..N-1 (no offset, no step).
if [ "${SLURM_ARRAY_TASK_MIN}" != 0 ] ||
    [ "${SLURM_ARRAY_TASK_MAX}" != $((SLURM_ARRAY_TASK_COUNT - 1)) ]; then
    echo "sweep.sbatch: the array must be 0-$((SLURM_ARRAY_TASK_COUNT - 1)), not" \
        "${SLURM_ARRAY_TASK_MIN}-${SLURM_ARRAY_TASK_MAX}" >&2
    exit 2
fi
exec "${LIDA:-lida}" sweep "$sweep" \
    --shard "${SLURM_ARRAY_TASK_ID}/${SLURM_ARRAY_TASK_COUNT}" \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" \
    --out "$out/shard-${SLURM_ARRAY_TASK_ID}"
