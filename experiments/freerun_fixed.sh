#!/usr/bin/env bash
# Asynchrony and delay, again, after the free-run credit fix (issue 22, part 5; the first two
# sessions' procedure and prediction: experiments/freerun.sh).
#
# What was wrong. Free-running, the SMS cycles when the dorsal stream (one hop from Sensory
# Memory) brings step k; the broadcast of step k is then still on its way through PAM, the
# CSM, attention and the Global Workspace, so the newest broadcast the SMS held was of step
# k − 1, sensed before the command of step k − 1 was applied. The SMS rewarded that command
# from it: every update's next state was the state the command was chosen in (199 of 199 in a
# 200-step 1× trace, against 50 of 200 lockstep), the reward did not depend on what the command
# did, and constant 0.1 and 0.9 chose the same command in every step. That is why "at 1×,
# constant 0.5 and dynamic gave the same run in 24 of 30 seeds" (docs/findings.md). Now a
# broadcast carries its own stamp to the SMS, and a broadcast of step j rewards the command of
# step j − 1 (components/lida_sms/src/pending.rs); lockstep is unchanged (its broadcast is of
# the cycle's step, as before). Every free-run and delay number measured before the fix
# measured the defect, not asynchrony.
#
# The run (written before it): the same cells, seeds, placements and measures as the second
# session's (freerun.sh), into fresh databases out/exp/freerun_fixed and
# out/exp/freerun_fixed_delay, launches at normal priority, the single-host modes with 8 at a
# time and the delay cells with 10 beside them, seed after seed, until the session's time ends;
# the lead's calibration helper runs one sweep job at nice 19 beside them. The lockstep cells
# are run again: they must give the second session's numbers to the last digit
# (constant 0.5 5.186, dynamic 4.512 m, means over seeds 0–29), a check that the fix leaves
# lockstep alone.
#
# Disclosed: after the prediction below was written and before this file was committed, the
# fixed code ran seed 0 of constant 0.1 against constant 0.9 at 1× (1 × 200 and 2 × 500 steps):
# the two now part at trial 0 step 421 (lockstep: step 92), and 113 of 198 updates have the
# state they were chosen in as their next state (lockstep 150 of 200). Nothing of constant 0.5
# or dynamic, and no cell below, was run.
#
# Prediction, written before any run of the fixed code:
# - steps missed as before (the fix changes what the SMS learns from, not when anything runs):
#   about 1 of 5000 at 1×, 15 at 4×, 100 at 10×; 20 ms of delay about 140;
# - β matters again: constant 0.5 and dynamic give the same run in at most 2 of 30 seeds at 1×
#   (24 before the fix);
# - each update comes a step later than in lockstep (the broadcast of step k reaches the SMS
#   after it chose command k, so command k is chosen without the update of command k − 1),
#   and the last command of a trial is never rewarded;
#   this changes little: box distance of both agents within lockstep's interval at 1× and 4×,
#   lower at 10× by about the share of steps missed;
# - the lockstep ordering comes back at 1× and 4×: P(dynamic > constant 0.5) below 0.5 (0.29
#   in lockstep), not the 0.47–0.56 measured with the defect; dynamic's β ≈ 1 by trial 10 in
#   every mode;
# - delay: 0 and 5 ms within the 0 ms cell's interval; 20 ms lowers box distance for both
#   agents, constant 0.5 still ahead of dynamic.
set -euo pipefail
LIDA=${LIDA:?path to a lida binary}
nice -n 0 python3 experiments/freerun.py --lida "$LIDA" --out out/exp/freerun_fixed \
  --agents constant_0.5,dynamic --modes lockstep,10x,4x,1x --seeds "${SEEDS:-0-29}" \
  --parallel "${PARALLEL:-8}" --procedure experiments/freerun_fixed.sh &
nice -n 0 python3 experiments/freerun.py --lida "$LIDA" --out out/exp/freerun_fixed_delay \
  --agents constant_0.5,dynamic --modes "1x@0ms,1x@5ms,1x@20ms" --seeds "${DELAY_SEEDS:-0-29}" \
  --parallel "${DELAY_PARALLEL:-10}" --procedure experiments/freerun_fixed.sh &
wait
"${REPORT:-$LIDA}" report out/exp/freerun_fixed --pair "dynamic 1x,constant_0.5 1x"
"${REPORT:-$LIDA}" report out/exp/freerun_fixed_delay --pair "dynamic 1x@20ms,constant_0.5 1x@20ms"
