#!/usr/bin/env bash
# Why β saturates in the box task (issue 22, part 4): the sign measures of the errors, per FSM,
# pooled and within an entry, and t's drift per update (definitions: docs/findings.md, "Sign
# measures of the errors"), from traces of seeds 0–29 in the paper arena and the calibrated
# world, under the paper's rule (dynamic) and under constant β = 0.5.
#
# Prediction, written before any trace was read:
# - pooled P(same) of the pusher is well above 0.5 (0.7–0.9): the robot dwells in a state and
#   repeats a command, and Q approaches its targets from one side, so consecutive errors share
#   their sign; t then drifts up by 2·P(same) − 1 ≈ 0.4–0.8 per update and β = 1/(1 + e^(−t))
#   is 1 within tens of updates, as the trace showed (findings.md, "β saturates");
# - within an entry P(same) is above 0.5 too, but lower than pooled: an entry's errors are
#   what is left after its own updates, and part of the pooled agreement is dwelling;
# - under constant 0.5 the same holds (the signs come from the task and from Q's convergence,
#   not from the rule); under dynamic (β ≈ 1) an entry's error is the change of its target,
#   so its within-entry P(same) is nearer 0.5 than under constant 0.5;
# - the calibrated world (heavier boxes, nearer start) changes these little (within 0.1).
#
#
# Stage 6's world (2026-12-18): paper_calibrated.toml is now stage 6's (stuck sensor over 4
# cycles, robot radius 0.047 m, boxes turned 10°); the calibrated-world traces reported before
# were of stage 4's world, seeds 0–9. Prediction for seeds 0–29 in stage 6's world, written
# before any of its traces was read, from the measured paper arena and stage 4's world:
# - every FSM's pooled and within-entry P(same) within 0.1 of the paper arena's, under both
#   rules; the pusher's within-entry P(same) above its pooled one, as in both worlds before;
# - t's drift per update positive in every FSM, 0.3–0.9, so β saturates under dynamic;
# - the paper arena's traces (same seeds, same code) give its earlier table to the last digit.
#
# LIDA=path/to/lida REPORT=path/to/lida bash experiments/signs.sh  (REPORT: a lida with the
# sign report, this branch or later; the traces are the same from any lida since a58068f)
set -euo pipefail
LIDA=${LIDA:-lida}
REPORT=${REPORT:-$LIDA}
OUT=${OUT:-out/exp/signs}
for world in paper_arena paper_calibrated; do
  for agent in dynamic constant_0.5; do
    dir="$OUT/traces/${agent}@${world}"
    mkdir -p "$dir"
    for seed in $(seq 0 29); do
      [ -s "$dir/seed_$seed.jsonl" ] && continue
      nice -n 15 "$LIDA" run --agent "agent_configs/$agent.toml" \
        --world "world_configs/$world.toml" --seed "$seed" \
        --trace "$dir/seed_$seed.jsonl" > /dev/null
    done
  done
done
"$REPORT" report "$OUT"
