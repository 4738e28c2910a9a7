"""A component of the cognitive cycle: typed inputs paired by stamp, one message on every
output for every cycle, the inputs' stamp copied unchanged."""

from __future__ import annotations

import json
import sys
import traceback
from typing import Any, Callable, Optional

import zenoh

from .bus import Participant, open_session
from .types import DecodeError, decode, encode

StampKey = tuple


def _stamp_key(stamp: Any) -> StampKey:
    if not isinstance(stamp, dict):
        raise DecodeError("stamp", f"expected a stamp object, found {type(stamp).__name__}")
    for field in ("trial", "step"):
        if not isinstance(stamp.get(field), int):
            raise DecodeError(f"stamp.{field}", "missing" if field not in stamp else "expected an int")
    return (stamp["trial"], stamp["step"], bool(stamp.get("closing", False)))


class Component(Participant):
    """Register the handler with `on`, then `run()`.

    The handler gets one keyword argument per input port (its body, decoded to the port's
    type; `None` for a `null` body) and returns the body of its one output, or a dict of
    output port → body when it has several (`None`: a `null` body). In lockstep a message that
    does not decode ends the process with status 1, naming the port, its sender and the field;
    in free-run it is dropped and counted."""

    def __init__(self, environ=None) -> None:
        super().__init__(environ)
        self._types: dict[str, Any] = {}
        self._handler: Optional[Callable[..., Any]] = None
        self._pending: dict[StampKey, dict[str, Any]] = {}
        self._stamps: dict[StampKey, dict] = {}
        self._publishers: dict[str, zenoh.Publisher] = {}

    def on(self, **types: Any) -> Callable:
        """Decorator: the handler of the inputs named, each with its message class (or "any")."""
        unknown = sorted(set(types) - set(self.inputs))
        if unknown:
            raise SystemExit(f"{self.name}: no input {unknown}; the graph wires {sorted(self.inputs)}")

        def register(handler: Callable[..., Any]) -> Callable[..., Any]:
            self._types, self._handler = types, handler
            return handler

        return register

    def run(self) -> None:
        """Serves until `control/stop` or the launcher goes, then exits the process."""
        if self._handler is None:
            raise SystemExit(f"{self.name}: no handler: decorate one with @component.on(...)")
        session = open_session(self.endpoint, self.zenoh_config)

        def declare() -> list:
            for port, key in self.outputs.items():
                self._publishers[port] = session.declare_publisher(
                    key, congestion_control=zenoh.CongestionControl.BLOCK
                )
            subs = [session.declare_subscriber(self.inputs[p], self._receiver(p)) for p in self._types]
            return list(self._publishers.values()) + subs

        sys.exit(self.live(session, declare))

    def _receiver(self, port: str) -> Callable[[zenoh.Sample], None]:
        kind = self._types[port]

        def receive(sample: zenoh.Sample) -> None:
            key = str(sample.key_expr)
            try:
                message = json.loads(sample.payload.to_bytes())
                if not isinstance(message, dict):
                    raise DecodeError("", "expected a {stamp, body} object")
                stamp_key = _stamp_key(message.get("stamp"))
                if "body" not in message:
                    raise DecodeError("body", "missing")
                body = None if message["body"] is None else decode(kind, message["body"], "body")
            except (ValueError, DecodeError) as e:
                return self._undecodable(port, key, e)
            with self.lock:
                self._pair(port, stamp_key, message["stamp"], body)

        return receive

    def _undecodable(self, port: str, key: str, error: Exception) -> None:
        sender = key.split("/")[2] if key.count("/") >= 3 else key
        text = f"cannot decode input `{port}` from `{sender}` ({key}): {error}"
        if self.free_run:
            with self.lock:
                self.stats["dropped"] += 1
            self.warn(f"dropped a message: {text}")
        else:
            self.fail(f"{self.name}: {text}")

    def _pair(self, port: str, key: StampKey, stamp: dict, body: Any) -> None:
        slot = self._pending.setdefault(key, {})
        slot[port] = body
        self._stamps.setdefault(key, stamp)
        if len(slot) < len(self._types):
            return
        for older in [k for k in self._pending if k < key]:  # free-run: superseded
            del self._pending[older], self._stamps[older]
            self.stats["missed"] += 1
        del self._pending[key]
        stamp = self._stamps.pop(key)
        try:
            result = self._handler(**slot)
        except Exception:
            return self.fail(f"{self.name}: the handler failed at {stamp}:\n{traceback.format_exc()}")
        bodies = {next(iter(self._publishers)): result} if len(self._publishers) == 1 else result
        for port, publisher in self._publishers.items():
            out = {"stamp": stamp, "body": encode(bodies.get(port) if bodies else None)}
            publisher.put(json.dumps(out, separators=(",", ":")))
        self.stats["processed"] += 1
