"""The attention codelet concerned with the whole situation, as an external lida component.

It reimplements lida's built-in `attention` module from the documented messages alone
(docs/components.md): for each situation the CSM publishes it brings the whole situation to
the Global Workspace as one coalition named after its instance, with activation
    base_activation + structure_bonus * (number of structures in the situation)
(paper section 2.4; the agent config's `[attention]` table). It is the paper's codelet: an
`[attention]` that `requires` structures is the built-in kind's, not this one's.

Started by `lida launch` / `lida run` for a graph that declares it (see
agent_configs/graphs/python_attention.toml), with LIDA_RUN_ID, LIDA_ENDPOINT, LIDA_COMPONENT and
LIDA_INPUTS, LIDA_OUTPUTS and LIDA_AGENT_JSON in its environment. Needs the `eclipse-zenoh` package.
"""

import json
import os
import sys
import threading

import zenoh

def coalition(situation: dict, codelet: str, base: float, bonus: float) -> dict:
    """The coalition for one situation message: `{"stamp", "body"}` in, the same stamp out
    over the coalition's body (whole content), named `codelet`."""
    content = situation["body"]
    structures = bin(content["structures"]).count("1")
    body = {
        "codelet": codelet,
        "content": content,
        "activation": base + bonus * float(structures),
    }
    return {"stamp": situation["stamp"], "body": body}


def open_session(endpoint: str) -> zenoh.Session:
    conf = zenoh.Config()
    # A client: the router routes every message, so nothing is published before the router
    # knows the subscribers (they declare before their liveliness tokens).
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def main() -> int:
    run, name = os.environ["LIDA_RUN_ID"], os.environ["LIDA_COMPONENT"]
    # Where its input comes from and where its output goes, as the graph wires them.
    situation_key = json.loads(os.environ["LIDA_INPUTS"])["situation"]
    coalition_key = json.loads(os.environ["LIDA_OUTPUTS"])["coalition"]
    attention = json.loads(os.environ["LIDA_AGENT_JSON"])["attention"]
    base, bonus = float(attention["base_activation"]), float(attention["structure_bonus"])
    session = open_session(os.environ["LIDA_ENDPOINT"])
    done = threading.Event()
    processed = 0
    publisher = session.declare_publisher(
        coalition_key, congestion_control=zenoh.CongestionControl.BLOCK
    )

    def on_situation(sample: zenoh.Sample) -> None:
        nonlocal processed
        try:
            message = json.loads(sample.payload.to_bytes())
            out = coalition(message, name, base, bonus)
        except (ValueError, KeyError, TypeError) as e:  # garbage on the bus: report, drop
            print(f"{name}: dropped a message on {sample.key_expr}: {e}", file=sys.stderr)
            return
        publisher.put(json.dumps(out, separators=(",", ":")))
        processed += 1

    def on_launcher(sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.DELETE:  # the launcher is gone: do not linger
            done.set()

    # Subscribe first, then announce: the token says "I listen".
    inputs = session.declare_subscriber(situation_key, on_situation)
    stop = session.declare_subscriber(f"lida/{run}/control/stop", lambda _: done.set())
    launcher = session.liveliness().declare_subscriber(f"lida/{run}/alive/launcher", on_launcher)
    token = session.liveliness().declare_token(f"lida/{run}/alive/{name}")
    done.wait()
    stats = {"component": name, "processed": processed, "missed": 0}
    session.put(f"lida/{run}/{name}/stats", json.dumps(stats))
    for entity in (token, launcher, stop, inputs, publisher):
        entity.undeclare()
    session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
