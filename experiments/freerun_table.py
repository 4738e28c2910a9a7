#!/usr/bin/env python3
"""The columns of docs/findings.md's asynchrony tables that `lida report` does not print, from a
database written by experiments/freerun.py: per cell, the runs, the environment's steps missed
(mean and max), the other modules' worst missed count (mean over runs), the pusher's mean β in
the first and the last trial, and the 1-minute load average at the runs' ends (mean, range).

  python3 experiments/freerun_table.py out/exp/freerun_fixed
"""

import json
import sqlite3
import statistics as st
import sys


def main(out):
    db = sqlite3.connect(f"{out}/results.sqlite")
    for (label,) in db.execute("SELECT label FROM cells ORDER BY cell"):
        runs = db.execute("SELECT r.metrics FROM runs r JOIN cells c USING(cell) "
                          "WHERE c.label = ?", (label,)).fetchall()
        env, others, load = [], [], []
        for (text,) in runs:
            metrics = json.loads(text)
            load.append(metrics.get("load_average_1min", 0.0))
            free = metrics.get("free_run", {})
            if free:
                env.append(free["environment"]["missed"])
                others.append(max(v["missed"] for k, v in free.items() if k != "environment"))
        trials = db.execute("SELECT t.trial, t.fsm FROM trials t JOIN cells c USING(cell) "
                            "WHERE c.label = ?", (label,)).fetchall()
        last = max(t for t, _ in trials)
        beta = {}
        for t, fsm in trials:
            pusher = json.loads(fsm).get("pusher")
            if pusher and t in (0, last):
                beta.setdefault(t, []).append(pusher["mean_beta"])
        missed = f"{st.mean(env):.1f} (max {max(env)}) | {st.mean(others):.2f}" if env else "0 | 0"
        print(f"| {label} | {len(runs)} | {missed} | {st.mean(beta[0]):.3f} → "
              f"{st.mean(beta[last]):.3f} | {st.mean(load):.1f} ({min(load):.1f}–{max(load):.1f}) |")


if __name__ == "__main__":
    main(sys.argv[1])
