"""What every lida process on the bus does, whatever it computes: read its run from the
launcher's environment, open a client session, announce itself only once it listens, stop on
`control/stop` or when the launcher's token goes, and publish its stats at the end."""

from __future__ import annotations

import json
import os
import sys
import threading
from typing import Any, Callable, Mapping, Optional

import zenoh


def open_session(endpoint: str, config_file: Optional[str] = None) -> zenoh.Session:
    """A Zenoh client of `endpoint` (the launcher's router): the router routes every message,
    so nothing is published before it knows the subscribers. `config_file` (the run's
    `LIDA_ZENOH_CONFIG`: logins, TLS) is the config it starts from."""
    conf = zenoh.Config.from_file(config_file) if config_file else zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


class Participant:
    """One process of a run: its name, its keys, and its life from announce to stop."""

    def __init__(self, environ: Optional[Mapping[str, str]] = None) -> None:
        env = os.environ if environ is None else environ
        missing = [v for v in ("LIDA_RUN_ID", "LIDA_COMPONENT", "LIDA_ENDPOINT") if v not in env]
        if missing:
            raise SystemExit(f"not started by lida: {', '.join(missing)} not set (see docs/components.md)")
        self.run_id = env["LIDA_RUN_ID"]
        self.name = env["LIDA_COMPONENT"]
        self.endpoint = env["LIDA_ENDPOINT"]
        # The run's Zenoh config file, when its router wants logins or TLS.
        self.zenoh_config: Optional[str] = env.get("LIDA_ZENOH_CONFIG") or None
        self.inputs: dict[str, str] = json.loads(env.get("LIDA_INPUTS", "{}"))
        self.outputs: dict[str, str] = json.loads(env.get("LIDA_OUTPUTS", "{}"))
        self.config: dict[str, Any] = json.loads(env.get("LIDA_AGENT_JSON", "{}"))
        self.stats = {"processed": 0, "missed": 0, "dropped": 0}
        self.free_run = False
        self.failure: Optional[str] = None
        self.lock = threading.Lock()
        self._done = threading.Event()

    def key(self, *parts: str) -> str:
        """`lida/<run>/<parts...>`."""
        return "/".join(("lida", self.run_id) + parts)

    def fail(self, reason: str) -> None:
        """Ends the process with exit status 1 and `reason` on stderr (the launcher names it)."""
        if self.failure is None:
            self.failure = reason
        self._done.set()

    def warn(self, text: str) -> None:
        print(f"{self.name}: {text}", file=sys.stderr, flush=True)

    def live(self, session: zenoh.Session, declare: Callable[[], list]) -> int:
        """Declares what `declare` declares (the listening side), then the liveliness token;
        waits for the end, publishes the stats and closes. Returns the exit status."""
        entities = declare()

        def on_start(sample: zenoh.Sample) -> None:
            try:
                self.free_run = json.loads(sample.payload.to_bytes()).get("free_run") is not None
            except (ValueError, AttributeError):
                pass

        def on_launcher(sample: zenoh.Sample) -> None:
            if sample.kind == zenoh.SampleKind.DELETE:
                self._done.set()

        entities += [
            session.declare_subscriber(self.key("control", "start"), on_start),
            session.declare_subscriber(self.key("control", "stop"), lambda _: self._done.set()),
            session.liveliness().declare_subscriber(self.key("alive", "launcher"), on_launcher),
        ]
        token = session.liveliness().declare_token(self.key("alive", self.name))
        self._done.wait()
        stats = dict(component=self.name, **self.stats)
        session.put(self.key(self.name, "stats"), json.dumps(stats))
        for entity in [token] + entities[::-1]:
            entity.undeclare()
        session.close()
        if self.failure is not None:
            print(self.failure, file=sys.stderr, flush=True)
            return 1
        return 0
