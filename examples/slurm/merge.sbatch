#!/bin/bash
# Joins the shards of sweep.sbatch's array (OUT/shard-*) into OUT/results.sqlite, once every
# task ended well:
#
#   sbatch --dependency=afterok:$array examples/slurm/merge.sbatch out/paper
#
# Then `lida report out/paper`. Merging again adds nothing; a shard of another sweep is refused.
#SBATCH --job-name=lida-sweep-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=lida-sweep-merge-%j.out
set -euo pipefail
out=${1:?usage: sbatch --dependency=afterok:ARRAY merge.sbatch OUT}
shopt -s nullglob
shards=("$out"/shard-*)
if [ ${#shards[@]} -eq 0 ]; then
    echo "merge.sbatch: no $out/shard-* to merge" >&2
    exit 2
fi
exec "${LIDA:-lida}" sweep merge "$out" "${shards[@]}"
