#!/usr/bin/env python3
"""Free-run against lockstep (issue 22, part 5): `lida launch` of each (agent, mode, seed) into
OUT/results.sqlite with lida_sweep's schema, so `lida report OUT` makes the tables and figures.

A mode is `lockstep`, `1x`, `4x`, `10x` (`--free-run` factor), optionally with `@<D>ms`: the
run is then split over two network namespaces joined by a veth pair: the environment and the
launcher's embedded router on the first, the eight agent modules on the second
(examples/placements/two_hosts.toml), whose Zenoh session goes through delay_proxy.py (one-way
delay D, round trip 2D; this kernel has no `netem`). Needs root and iproute2; the namespaces
and every process are removed after each run, also on failure.

Every launch uses nodes that never poll (`spin_us = 0`, examples/placements/quiet.toml, and the
same in the two-host placement), so that launches side by side take little CPU: with the
default polling, ten launches at once held the 2-core machine at a load of 34, 67% system time.

Per run it keeps: each trial's box distance, displacement and the pusher's average reward
(the launcher's table), the launcher's per-component "processed / missed" counts (in the run's
`metrics` JSON under `free_run`), and each FSM's mean β per trial from the trace (which is then
deleted). A run already in the database is skipped, so the script resumes.

  nice -n 15 python3 experiments/freerun.py --lida BIN --out out/exp/freerun \\
      --agents constant_0.5,dynamic --modes lockstep,10x,4x,1x --seeds 0-29 --parallel 3
"""

import argparse
import json
import os
import random
import re
import sqlite3
import subprocess
import sys
import tempfile
import threading
from concurrent.futures import ThreadPoolExecutor

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCHEMA = """
CREATE TABLE IF NOT EXISTS sweep(key TEXT PRIMARY KEY, value TEXT);
CREATE TABLE IF NOT EXISTS cells(
    cell INTEGER PRIMARY KEY, label TEXT NOT NULL, agent TEXT NOT NULL, world TEXT NOT NULL,
    overrides TEXT NOT NULL, config_hash TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs(
    cell INTEGER NOT NULL, seed INTEGER NOT NULL, trials INTEGER, steps INTEGER,
    box_distance_m REAL, box_displacement_m REAL, pusher_avg_reward REAL, metrics TEXT,
    elapsed_s REAL, PRIMARY KEY(cell, seed));
CREATE TABLE IF NOT EXISTS trials(
    cell INTEGER NOT NULL, seed INTEGER NOT NULL, trial INTEGER NOT NULL,
    box_distance_m REAL, box_displacement_m REAL, per_box TEXT, pusher_reward REAL, fsm TEXT,
    PRIMARY KEY(cell, seed, trial));
"""
TWO_HOSTS = (
    'spin_us = 0\n\n[[process]]\ncomponents = ["environment"]\n\n[[process]]\ncomponents = ["sensory_memory", '
    '"pam", "csm", "attention", "global_workspace", "procedural_memory", "action_selection", '
    '"sms"]\nhost = "agent-host"\n'
)
LOCK = threading.Lock()


def parse_mode(mode):
    """`4x@20ms` -> (4.0, 20); `lockstep` -> (None, None)."""
    base, _, delay = mode.partition("@")
    factor = None if base == "lockstep" else float(base.rstrip("x"))
    return factor, (float(delay.rstrip("ms")) if delay else None)


def parse_output(text):
    """The launcher's table: trials [(dist, displ, reward)], stats {component: (proc, missed)}."""
    trials, stats = [], {}
    for line in text.splitlines():
        m = re.match(r"^\s*(\d+)\s+([-\d.]+)\s+([-\d.]+)\s+([-\d.]+)\s*$", line)
        if m:
            trials.append(tuple(float(m.group(i)) for i in (2, 3, 4)))
        m = re.match(r"^\s+(\w+)\s+(\d+) processed\s+(\d+) missed", line)
        if m:
            stats[m.group(1)] = (int(m.group(2)), int(m.group(3)))
    return trials, stats


def betas(trace, trials):
    """Per trial, per FSM: the mean β of its updates."""
    sums = [dict() for _ in range(trials)]
    with open(trace) as f:
        for line in f:
            u = json.loads(line)
            s = sums[u["trial"]].setdefault(u["fsm"], [0.0, 0])
            s[0] += u["beta"]
            s[1] += 1
    return [{k: {"mean_beta": v[0] / v[1]} for k, v in t.items()} for t in sums]


def ip(*args):
    subprocess.run(["ip", *args], check=True, capture_output=True)


def netns_launch(cmd, tag, delay_ms, workdir):
    """Runs the launch `cmd` over two namespaces, the agent host's traffic through
    delay_proxy.py (one-way `delay_ms`); its standard output."""
    n = tag % 200 + 20
    a, b, va, vb = f"lfr{tag}a", f"lfr{tag}b", f"lfr{tag}va", f"lfr{tag}vb"
    children = []
    try:
        ip("netns", "add", a)
        ip("netns", "add", b)
        ip("link", "add", va, "type", "veth", "peer", "name", vb)
        ip("link", "set", va, "netns", a)
        ip("link", "set", vb, "netns", b)
        for ns, dev, host in ((a, va, 1), (b, vb, 2)):
            ip("-n", ns, "addr", "add", f"10.198.{n}.{host}/24", "dev", dev)
            ip("-n", ns, "link", "set", dev, "up")
            ip("-n", ns, "link", "set", "lo", "up")
        router, proxy = f"10.198.{n}.1:7447", f"10.198.{n}.2:7448"
        children.append(subprocess.Popen(
            ["ip", "netns", "exec", b, sys.executable,
             os.path.join(ROOT, "experiments", "delay_proxy.py"), "--listen", proxy,
             "--to", router, "--delay-ms", str(delay_ms)],
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True))
        children[-1].stdout.readline()  # "listening"
        placement = os.path.join(workdir, "two_hosts.toml")
        with open(placement, "w") as f:
            f.write(TWO_HOSTS)
        full = ["ip", "netns", "exec", a, *cmd, "--placement", placement,
                "--listen", f"tcp/{router}"]
        launcher = subprocess.Popen(full, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                    text=True, cwd=ROOT)
        children.append(launcher)
        out = []
        for line in launcher.stdout:
            if line.startswith("on host agent-host: "):
                if f"tcp/{router}" not in line:
                    raise RuntimeError(f"no --connect tcp/{router} in: {line}")
                words = line[len("on host agent-host: "):].split()
                words = [w.replace(f"tcp/{router}", f"tcp/{proxy}") for w in words]
                children.append(subprocess.Popen(
                    ["ip", "netns", "exec", b, *words], cwd=ROOT,
                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            else:
                out.append(line)
        launcher.wait()
        if launcher.returncode != 0:
            raise RuntimeError(f"launch exited {launcher.returncode}")
        return "".join(out)
    finally:
        for child in children:
            try:
                child.wait(timeout=20)
            except subprocess.TimeoutExpired:
                child.kill()
                child.wait()
        subprocess.run(["ip", "netns", "del", a], capture_output=True)
        subprocess.run(["ip", "netns", "del", b], capture_output=True)


def one_run(args, cell, agent, mode, seed, tag):
    factor, delay = parse_mode(mode)
    with tempfile.TemporaryDirectory() as work:
        trace = os.path.join(work, "trace.jsonl")
        cmd = [args.lida, "launch", "--agent", agent, "--world", args.world, "--seed", str(seed),
               "--trials", str(args.trials), "--steps", str(args.steps), "--trace", trace]
        if factor is not None:
            cmd += ["--free-run", str(factor)]
        if delay is None:
            cmd += ["--placement", os.path.join(ROOT, "examples/placements/quiet.toml")]
            done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
            if done.returncode != 0:
                raise RuntimeError(f"{mode} seed {seed}: {done.stderr[-500:]}")
            text = done.stdout
        else:
            text = netns_launch(cmd, tag, delay, work)
        trials, stats = parse_output(text)
        if len(trials) != args.trials:
            raise RuntimeError(f"{mode} seed {seed}: {len(trials)} trials in {text[-500:]}")
        beta = betas(trace, args.trials)
    store(args, cell, seed, trials, stats, beta)


def store(args, cell, seed, trials, stats, beta):
    total = sum(t[0] for t in trials)
    metrics = {"free_run": {c: {"processed": p, "missed": m} for c, (p, m) in stats.items()},
               "load_average_1min": os.getloadavg()[0]}
    reward = sum(t[2] for t in trials) / len(trials)
    with LOCK, sqlite3.connect(args.db) as db:
        db.execute("INSERT INTO runs VALUES (?,?,?,?,?,?,?,?,?)",
                   (cell, seed, args.trials, args.steps, total, sum(t[1] for t in trials),
                    reward, json.dumps(metrics), None))
        for i, (t, b) in enumerate(zip(trials, beta)):
            db.execute("INSERT INTO trials VALUES (?,?,?,?,?,?,?,?)",
                       (cell, seed, i, t[0], t[1], None, t[2], json.dumps(b)))


def provenance(args):
    """What `lida report` prints under "What was run": the procedure file (its text and path)
    and the lida that ran (`lida --version`: `lida 0.1.0 (<revision>)`)."""
    keys = {"path": args.procedure}
    with open(os.path.join(ROOT, args.procedure)) as f:
        keys["file"] = f.read()
    version = subprocess.run([args.lida, "--version"], capture_output=True, text=True).stdout
    m = re.match(r"lida (\S+) \((\w+)\)", version.strip())
    if m:
        keys["lida_version"], keys["git_revision"] = m.group(1), m.group(2)
    return keys


def seeds_of(text):
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--lida", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--agents", default="constant_0.5,dynamic")
    p.add_argument("--world", default="world_configs/paper_arena.toml")
    p.add_argument("--modes", default="lockstep,10x,4x,1x")
    p.add_argument("--seeds", default="0-29")
    p.add_argument("--trials", type=int, default=10)
    p.add_argument("--steps", type=int, default=500)
    p.add_argument("--parallel", type=int, default=2)
    p.add_argument("--procedure", default="experiments/freerun.sh",
                   help="the file whose leading comment states the procedure and prediction "
                        "(kept in the database; `lida report` prints it)")
    args = p.parse_args()
    os.makedirs(args.out, exist_ok=True)
    args.db = os.path.join(args.out, "results.sqlite")
    with sqlite3.connect(args.db) as db:
        db.executescript(SCHEMA)
        db.execute("INSERT OR REPLACE INTO sweep VALUES ('command', ?)", (" ".join(sys.argv),))
        for key, value in provenance(args).items():
            db.execute("INSERT OR REPLACE INTO sweep VALUES (?, ?)", (key, value))
    tasks = []
    for mode in args.modes.split(","):
        for name in args.agents.split(","):
            agent = f"agent_configs/{name}.toml"
            label = f"{name} {mode}"
            with LOCK, sqlite3.connect(args.db) as db:
                row = db.execute("SELECT cell FROM cells WHERE label = ?", (label,)).fetchone()
                if row is None:
                    cell = db.execute("SELECT COALESCE(MAX(cell), -1) + 1 FROM cells").fetchone()[0]
                    db.execute("INSERT INTO cells VALUES (?,?,?,?,?,?)",
                               (cell, label, agent, args.world, json.dumps({"mode": mode}), mode))
                else:
                    cell = row[0]
                done = {r[0] for r in db.execute("SELECT seed FROM runs WHERE cell = ?", (cell,))}
            tasks += [(cell, agent, mode, s) for s in seeds_of(args.seeds) if s not in done]
    # Seed after seed, the modes of a seed in random (fixed) order: every mode meets the
    # machine's load alike, and a run stopped early leaves every mode with the same seeds.
    rng = random.Random(0)
    tasks.sort(key=lambda t: (t[3], rng.random()))
    print(f"{len(tasks)} runs to do", flush=True)
    with ThreadPoolExecutor(args.parallel) as pool:
        futures = [pool.submit(one_run, args, *t, (os.getpid() * 7 + i) % 10000)
                   for i, t in enumerate(tasks)]
        for t, f in zip(tasks, futures):
            try:
                f.result()
                print(f"done {t[2]} {t[1]} seed {t[3]}", flush=True)
            except Exception as e:  # report and go on: the run stays missing
                print(f"FAILED {t[2]} {t[1]} seed {t[3]}: {e}", flush=True)


if __name__ == "__main__":
    main()
