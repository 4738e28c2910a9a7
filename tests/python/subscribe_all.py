"""Decode every message kind of a live lida run with the Python eclipse-zenoh client.

usage: subscribe_all.py ENDPOINT RUN_ID [PER_KIND]

Subscribes to lida/<run>/**, decodes each payload as JSON and checks the fields that the
documented encoding promises for its port. Prints a JSON summary; exits 1 on any failure.
"""

import json
import sys
import threading
import time

import zenoh

# Every data port carries {"stamp": .., "body": ..}. port -> fields its body must carry (the
# serde field names of lida_core::messages); None: the body may be null (nothing to say).
BODY = {
    "environment/frame": ["bits", "ranges", "robot"],
    "sensory_memory/data": ["bits"],
    "pam/percept": ["nodes"],
    "csm/situation": ["nodes", "structures"],
    "attention/coalition": ["codelet", "content", "activation"],
    "global_workspace/broadcast": ["codelet", "content", "activation"],
    "procedural_memory/behaviours": [],
    "action_selection/behaviour": ["name", "activation"],
    "sms/output": ["broadcast", "command", "reward"],
}
# The trial end is no data port: its own fields.
EXPECTED = {port: ["stamp", "body"] for port in BODY}
EXPECTED["environment/trial"] = ["stamp", "metrics"]
STAMP = ["run_id", "trial", "step", "virtual_ns", "closing"]


def main() -> int:
    endpoint, run = sys.argv[1], sys.argv[2]
    per_kind = int(sys.argv[3]) if len(sys.argv) > 3 else 5
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    session = None
    for _ in range(100):  # the launcher's router may still be starting
        try:
            session = zenoh.open(conf)
            break
        except Exception:  # noqa: BLE001
            time.sleep(0.1)
    if session is None:
        print(json.dumps({"error": f"cannot connect to {endpoint}"}))
        return 1
    counts = {port: 0 for port in EXPECTED}
    errors = []
    lock = threading.Lock()

    def on_sample(sample):
        key = str(sample.key_expr)
        port = key.split("/", 2)[2] if key.count("/") >= 3 else key
        if port not in EXPECTED:
            return
        try:
            message = json.loads(sample.payload.to_bytes())
            missing = [f for f in EXPECTED[port] if f not in message]
            stamp = message["stamp"]
            missing += ["stamp." + f for f in STAMP if f not in stamp]
            if missing:
                raise ValueError(f"missing {missing}")
            if stamp["run_id"] != run:
                raise ValueError(f"run_id {stamp['run_id']}")
            body = message.get("body")
            if isinstance(body, dict):
                missing = [f"body.{f}" for f in BODY.get(port, []) if f not in body]
                if missing:
                    raise ValueError(f"missing {missing}")
            if port == "sms/output" and body["command"] is not None:
                assert isinstance(body["command"]["command"], int)
            if port == "global_workspace/broadcast" and body is not None:
                assert isinstance(body["content"]["nodes"], int)
            if port == "procedural_memory/behaviours":
                assert isinstance(body, list)
        except Exception as e:  # noqa: BLE001 - every failure is reported
            with lock:
                errors.append(f"{key}: {e}")
            return
        with lock:
            counts[port] += 1

    subscriber = session.declare_subscriber(f"lida/{run}/**", on_sample)
    deadline = time.time() + 60
    while time.time() < deadline:
        with lock:
            if errors or all(c >= per_kind for p, c in counts.items() if p != "environment/trial") and counts["environment/trial"] >= 1:
                break
        time.sleep(0.05)
    subscriber.undeclare()
    session.close()
    print(json.dumps({"counts": counts, "errors": errors[:5]}))
    ok = not errors and all(c >= 1 for c in counts.values())
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
