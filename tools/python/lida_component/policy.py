"""A learning-rate policy server for `learning_rate = { policy = "remote" }`: answers the
SMS's queries on `lida/<run>/policy/<fsm>`, one reward update's context each."""

from __future__ import annotations

import json
import sys
from typing import Any, Callable, Union

import zenoh

from .bus import Participant, open_session
from .types import DecodeError


class Context(dict):
    """One update's context (fsm, state, command, entry, reward, delta, n, s, entry_n,
    entry_s, visits, trial, step, params, ...) with its fields as attributes."""

    def __getattr__(self, field: str) -> Any:
        try:
            return self[field]
        except KeyError:
            raise DecodeError(field, "missing") from None

    def param(self, name: str, default: float) -> float:
        """The policy parameter `name` from the agent's `params`, else `default`."""
        return float(self.get("params", {}).get(name, default))


class PolicyServer(Participant):
    """`serve(beta)`: `beta(ctx)` returns β, or a dict with "beta" and what the trace should
    record of the memory it came from (e.g. "n", "s"). `rule`, if given, is the name the trace
    records for every β (e.g. "dynamic"; without it the trace says "remote")."""

    def __init__(self, *args: Any, rule: str | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.rule = rule

    def serve(self, beta: Callable[[Context], Union[float, dict]]) -> None:
        session = open_session(self.endpoint, self.zenoh_config)

        def on_query(query: zenoh.Query) -> None:
            try:
                ctx = Context(json.loads(query.payload.to_bytes()))
                with self.lock:
                    answer = beta(ctx)
                    self.stats["processed"] += 1
                reply = answer if isinstance(answer, dict) else {"beta": float(answer)}
                if self.rule is not None:
                    reply = {**reply, "policy": self.rule}
            except (ValueError, TypeError, DecodeError) as e:
                self.warn(f"bad query on {query.key_expr}: {e}")
                reply = {"error": f"{self.name}: bad query: {e}"}
            query.reply(query.key_expr, json.dumps(reply))

        sys.exit(self.live(session, lambda: [session.declare_queryable(self.key("policy", "*"), on_query)]))
