"""Try to forge a lida run's SMS outputs as a read-only user, and check the router refused.

usage: forge_as_viewer.py ENDPOINT RUN_ID VIEWER_CONFIG LIDA_CONFIG

Opens two client sessions from zenoh JSON5 config files (credentials inside, never on the
command line): a `viewer` and a `lida` one. The lida session subscribes to
lida/<run>/sms/output. Prints `ready` once subscribed; then, for every genuine output it sees,
the viewer puts a forgery on the same key: the next cycle's stamp, a command and a huge
reward, the most damaging message there is (only the ACL stands in its way). It stops 2 s after
the last genuine output (the run is over) and prints a JSON summary: forgeries sent, genuine
outputs the lida session saw, forgeries it saw (0 when the router denies the viewer's puts).
"""

import json
import sys
import threading
import time

import zenoh

MARK = 123456.0  # the forged reward: no genuine one comes near it


def open_session(endpoint: str, path: str):
    conf = zenoh.Config.from_file(path)
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    for _ in range(100):  # the router may still be starting
        try:
            return zenoh.open(conf)
        except Exception:  # noqa: BLE001 - zenoh raises a plain ZError
            time.sleep(0.1)
    raise SystemExit(f"cannot connect to {endpoint} with {path}")


def forgery(genuine: dict) -> bytes:
    stamp = dict(genuine["stamp"])
    stamp["step"] += 1
    stamp["virtual_ns"] += 1
    cycle = {
        "stamp": stamp,
        "body": {
            "broadcast": True,
            "command": genuine["body"].get("command"),
            "reward": {"fsm": 0, "reward": MARK, "update": None},
        },
    }
    return json.dumps(cycle).encode()


def main() -> int:
    endpoint, run, viewer_conf, lida_conf = sys.argv[1:5]
    key = f"lida/{run}/sms/output"
    viewer = open_session(endpoint, viewer_conf)
    lida = open_session(endpoint, lida_conf)
    lock = threading.Lock()
    state = {"sent": 0, "genuine": 0, "forged_seen": 0, "last": time.monotonic()}
    pending = []

    def on_sample(sample):
        message = json.loads(sample.payload.to_bytes())
        reward = message.get("reward") or {}
        with lock:
            if reward.get("reward") == MARK:
                state["forged_seen"] += 1
            else:
                state["genuine"] += 1
                state["last"] = time.monotonic()
                pending.append(message)

    _subscriber = lida.declare_subscriber(key, on_sample)
    print("ready", flush=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        with lock:
            todo, pending[:] = list(pending), []
            over = state["genuine"] > 0 and time.monotonic() - state["last"] > 2.0
        for message in todo:
            viewer.put(key, forgery(message))
            state["sent"] += 1
        if over:
            break
        time.sleep(0.001)
    with lock:
        print(json.dumps({k: state[k] for k in ("sent", "genuine", "forged_seen")}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
