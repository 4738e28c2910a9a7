#!/usr/bin/env bash
# Asynchrony and delay (issue 22, part 5): the paper's LIDA is asynchronous ("each LIDA module
# acts independently and asynchronously"); every other result here is lockstep. constant 0.5
# and dynamic, paper arena, 10 trials × 500 steps, `lida launch` (nine processes):
# - lockstep, and free-run at 10×, 4× and 1× real time (a step is 5, 12.5 and 50 ms);
# - free-run over two network namespaces (environment | the eight agent modules) with a delay
#   of 0, 5 and 20 ms each way between them (round trip twice that). This machine's kernel has
#   no `netem` qdisc, so the agent host's Zenoh session goes through experiments/delay_proxy.py,
#   which holds every byte for the delay (the 0 ms cell measures the proxy itself).
# Measures: steps missed per component, box distance, β per trial (experiments/freerun.py
# writes OUT/results.sqlite; `lida report OUT` makes the tables and figures).
#
# Prediction, written before any free-run was measured:
# - steps missed: few (< 1% of 5000) at 1× and 4×, where a 9-process cycle (~0.1–0.2 ms
#   lockstep) fits a step many times over; more at 10× (5 ms a step) on this 2-core machine
#   shared with other builds, and most for the modules downstream of the environment;
# - box distance: within the lockstep's interval at 1× and 4× for both agents; at 10× lower
#   by as much as the share of missed steps, or more (a late command is applied a step late
#   and its reward is credited to the state it was not chosen in);
# - β per trial: dynamic's stays at ≈ 1 from the second trial in every mode (asynchrony does
#   not change the signs of the errors much); constant's is 0.5 by construction;
# - delay: 0 and 5 ms (round trip 10 ms, a fifth of a 50 ms step at 1×) change nothing beyond
#   the lockstep's interval; 20 ms (round trip 40 ms, most of a step) makes commands late,
#   steps missed rise, and box distance falls for both agents alike, so the ordering of
#   constant 0.5 over dynamic is kept.
#
# The runs take wall time, not CPU: 250 s per run at 1×, 62.5 s at 4×, 25 s at 10×.
# What was run within the session is stated in docs/findings.md ("Asynchrony and delay"): not
# the 30 seeds below but 2–5 per cell, 2 launches at a time under SCHED_IDLE (`chrt --idle 0`),
# on a loaded machine; the commands below finish the plan (the script resumes).
#
# The second session's run (written before it): fresh databases, out/exp/freerun30 and
# out/exp/freerun30_delay, so that every run of a cell shares one regime (the first session's
# 2–5 seeds a cell stay in out/exp/freerun and out/exp/freerun_delay). Launches at normal
# priority (steps missed depend on the load; builds around them run at nice 19), started
# only after the lead's timing benches ended; lockstep, 10×, 4× and 1× first (PARALLEL=8),
# the delay cells beside them (PARALLEL=4), seed after seed, until the session's time ends.
# The 1-minute load average is kept with every run (metrics.load_average_1min) and sampled
# every 30 s into OUT/load.log. The predictions above stand unchanged.
set -euo pipefail
LIDA=${LIDA:?path to a lida binary}
PARALLEL=${PARALLEL:-3}
nice -n 15 python3 experiments/freerun.py --lida "$LIDA" --out out/exp/freerun \
  --agents constant_0.5,dynamic --modes lockstep,10x,4x,1x --seeds "${SEEDS:-0-29}" \
  --parallel "$PARALLEL"
nice -n 15 python3 experiments/freerun.py --lida "$LIDA" --out out/exp/freerun_delay \
  --agents constant_0.5,dynamic --modes "1x@0ms,1x@5ms,1x@20ms" --seeds "${DELAY_SEEDS:-0-29}" \
  --parallel "$PARALLEL"
"${REPORT:-$LIDA}" report out/exp/freerun
"${REPORT:-$LIDA}" report out/exp/freerun_delay
