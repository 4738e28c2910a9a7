#!/usr/bin/env python3
"""The errors' own sizes and signs in signs.sh's traces (docs/findings.md, "Why β saturates").

Per trace group and FSM, over every update of every seed: the share of rewards above 0, the
share of nonzero errors that are positive, the share of errors exactly 0, the mean error δ and
the mean |δ|. Reads OUT/traces/<group>/seed_*.jsonl as `lida run --trace` writes them.

    python3 experiments/signs_deltas.py out/exp/signs
"""
import glob
import json
import os
import sys


def measure(paths, fsm):
    """Counts and sums of one FSM's updates over the trace files `paths`."""
    n = pos = neg = rewarded = 0
    signed = absolute = 0.0
    for path in paths:
        with open(path) as f:
            for line in f:
                row = json.loads(line)
                if row["fsm"] != fsm:
                    continue
                n += 1
                delta = row["delta"]
                rewarded += row["reward"] > 0
                pos += delta > 0
                neg += delta < 0
                signed += delta
                absolute += abs(delta)
    return n, pos, neg, rewarded, signed, absolute


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "out/exp/signs"
    print("| group | FSM | updates | reward > 0 | δ > 0 of δ ≠ 0 | δ = 0 | mean δ | mean abs δ |")
    print("|---|---|---|---|---|---|---|---|")
    for group in sorted(os.listdir(os.path.join(out, "traces"))):
        paths = sorted(glob.glob(os.path.join(out, "traces", group, "seed_*.jsonl")))
        for fsm in ("finder", "pusher", "unwedger"):
            n, pos, neg, rewarded, signed, absolute = measure(paths, fsm)
            if n == 0:
                continue
            print(f"| {group} | {fsm} | {n} | {rewarded / n:.3f} | {pos / max(1, pos + neg):.3f} "
                  f"| {(n - pos - neg) / n:.3f} | {signed / n:+.3f} | {absolute / n:.3f} |")


if __name__ == "__main__":
    main()
