"""The paper's dynamic learning rate (section 3, eq. (2)-(3)), served to lida's SMS by a Python
process: beta = 1 / (1 + e^(-theta t)), t = n - 2s, from each FSM's own memory of errors (n
errors, s switches of their sign; an error of exactly 0 is no error), kept across trials as the
built-in `dynamic` keeps it; the reply names the rule and the n and s beta came from, so the trace
is the built-in's byte for byte. Used by agent_configs/graphs/python_policy.toml. Needs `pip install ./tools/python`."""

import math

from lida_component import PolicyServer

memories = {}  # fsm -> [n, s, whether the last error was positive]


def beta(ctx):
    """beta for this update from the FSM's memory before it, then the error recorded."""
    n, s, last = memory = memories.setdefault(ctx.fsm, [0.0, 0.0, None])
    reply = {"beta": 1.0 / (1.0 + math.exp(-(n - 2.0 * s) * ctx.param("theta", 1.0))), "n": n, "s": s}
    delta = float(ctx.delta)
    if delta != 0.0 and not math.isnan(delta):
        memory[:] = [n + 1.0, s + float(last is not None and last != (delta > 0.0)), delta > 0.0]
    return reply


if __name__ == "__main__":
    PolicyServer(rule="dynamic").serve(beta)
