"""The paper's dynamic learning rate, served to lida's SMS by another process.

A learning-rate policy server for `learning_rate = { policy = "remote" }`: it answers the SMS's
Zenoh queries on lida/<run>/policy/<fsm>. Each query carries one reward update's context as
JSON (fsm, state, command, entry, reward, q_before, max_next_q, gamma, delta, n, s, entry_n,
entry_s, visits, trial, step, params); the reply is {"beta": x, "n": n, "s": s}, where n and s
are the memory beta came from (the trace records them).

The rule is the paper's (section 3, eq. (2)-(3)): beta = 1 / (1 + e^(-theta t)), t = n - 2s,
with n the FSM's errors and s the switches of their sign; an error of exactly 0 is no error.
Each FSM has its own memory here, kept across trials, as the built-in `dynamic` keeps it.

Started and supervised by `lida run` / `lida launch` as an external component of a graph that
declares it (agent_configs/graphs/python_policy.toml), with LIDA_RUN_ID, LIDA_ENDPOINT and
LIDA_COMPONENT in its environment. Needs the `eclipse-zenoh` package.
"""

import json
import math
import os
import sys
import threading

import zenoh


class Memory:
    """One FSM's memory of errors: n errors, s sign switches, the last error's sign."""

    def __init__(self) -> None:
        self.n = 0.0
        self.s = 0.0
        self.last_positive = None

    def rate(self, delta: float, theta: float) -> dict:
        """beta for this error from the memory before it, then the error recorded."""
        t = self.n - 2.0 * self.s
        reply = {"beta": 1.0 / (1.0 + math.exp(-t * theta)), "n": self.n, "s": self.s}
        if delta != 0.0 and not math.isnan(delta):
            positive = delta > 0.0
            if self.last_positive is not None and self.last_positive != positive:
                self.s += 1.0
            self.n += 1.0
            self.last_positive = positive
        return reply


def open_session(endpoint: str) -> zenoh.Session:
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def main() -> int:
    run, name = os.environ["LIDA_RUN_ID"], os.environ["LIDA_COMPONENT"]
    session = open_session(os.environ["LIDA_ENDPOINT"])
    memories: dict[str, Memory] = {}
    answered = 0
    done = threading.Event()
    lock = threading.Lock()

    def on_query(query: zenoh.Query) -> None:
        nonlocal answered
        try:
            ctx = json.loads(query.payload.to_bytes())
            theta = float(ctx.get("params", {}).get("theta", 1.0))
            with lock:
                memory = memories.setdefault(ctx["fsm"], Memory())
                reply = memory.rate(float(ctx["delta"]), theta)
                answered += 1
        except (ValueError, KeyError, TypeError, AttributeError) as e:  # not a context
            query.reply(query.key_expr, json.dumps({"error": f"bad query: {e}"}))
            return
        query.reply(query.key_expr, json.dumps(reply))

    def on_launcher(sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.DELETE:  # the launcher is gone: do not linger
            done.set()

    # Answer first, then announce: the token says "I serve".
    queryable = session.declare_queryable(f"lida/{run}/policy/*", on_query)
    stop = session.declare_subscriber(f"lida/{run}/control/stop", lambda _: done.set())
    launcher = session.liveliness().declare_subscriber(f"lida/{run}/alive/launcher", on_launcher)
    token = session.liveliness().declare_token(f"lida/{run}/alive/{name}")
    done.wait()
    stats = {"component": name, "processed": answered, "missed": 0}
    session.put(f"lida/{run}/{name}/stats", json.dumps(stats))
    for entity in (token, launcher, stop, queryable):
        entity.undeclare()
    session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
