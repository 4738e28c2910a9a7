"""A stranger on the bus: waits until COMPONENT of run RUN is alive, then publishes one message
on KEY that has the envelope but not the body of its type (a situation without `structures`).

usage: publish_garbage.py ENDPOINT RUN COMPONENT KEY
"""

import json
import sys
import time

import zenoh


def main(endpoint, run, component, key):
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    deadline = time.time() + 60
    while True:
        try:
            session = zenoh.open(conf)
            break
        except zenoh.ZError:
            if time.time() > deadline:
                raise
            time.sleep(0.1)
    alive = f"lida/{run}/alive/{component}"
    while not list(session.liveliness().get(alive, timeout=1.0)):
        if time.time() > deadline:
            sys.exit(f"{component} never came up")
        time.sleep(0.1)
    stamp = {"run_id": run, "trial": 0, "step": 1, "virtual_ns": 0, "closing": False}
    session.put(key, json.dumps({"stamp": stamp, "body": {"nodes": 3}}))
    time.sleep(0.5)
    session.close()


if __name__ == "__main__":
    main(*sys.argv[1:5])
