#!/bin/sh
# Checks that this build gives another build's results (issue 19: the graph executor against
# revision a58068f): the six conditions of the paper, seeds 0-2, the paper protocol (10 trials ×
# 500 steps), `lida run` of OTHER against `lida run` and `lida launch` of THIS. Every reward update
# (the trace) and the per-trial results (the JSON report) must be byte-identical.
#   tools/bench/results_against.sh /tmp/baseline/lida-a58068f [THIS_BINARY] [OUT_DIR]
set -eu
other=$1
this=${2:-${CARGO_TARGET_DIR:-target}/release/lida}
out=${3:-$(mktemp -d)}
cd "$(dirname "$0")/../.."   # the agents are the checkout's
same=0; total=0
for agent in constant_0.1 constant_0.5 constant_0.9 dynamic handcoded random; do
  for seed in 0 1 2; do
    base=$out/other-$agent-$seed
    "$other" run --agent agent_configs/$agent.toml --seed $seed --trace $base.jsonl --json > $base.json
    for mode in run launch; do
      got=$out/this-$mode-$agent-$seed
      extra=""; [ $mode = launch ] && extra="--run-id cmp-$agent-$seed-$$"
      "$this" $mode --agent agent_configs/$agent.toml --seed $seed --trace $got.jsonl --json $extra > $got.json 2> $got.err
      total=$((total + 1))
      if cmp -s $got.jsonl $base.jsonl && cmp -s $got.json $base.json; then
        same=$((same + 1))
      else
        echo "differs: $mode $agent seed $seed (see $got.*)"
      fi
    done
  done
done
echo "$same of $total identical (18 lida run, 18 lida launch), in $out"
[ $same -eq $total ]
