"""A Foxglove WebSocket client (the `websockets` package, subprotocol `foxglove.sdk.v1`) for
`lida run|launch --view`: it takes the advertised channels, subscribes to all of them in one
message, decodes what comes (the scene and transform as protobuf with Google's `protobuf`
package from the advertised schemas, the JSON channels as JSON) and prints a summary.

Usage: view_client.py PORT [--leave-after N]
  -> prints {"channels": {topic: encoding}, "counts": {topic: n}, "beta": [[trial, step, fsm,
     beta], ...], "scene_entities": [...], "tf_last": [x, y]} as JSON once the server closes
     the connection (or, with --leave-after N, after the N-th data message: a viewer that
     vanishes mid-run).
"""

import asyncio
import base64
import json
import struct
import sys

import websockets
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory


def protobuf_class(name, schema_b64):
    files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(schema_b64))
    pool = descriptor_pool.DescriptorPool()
    for f in files.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


async def main(port, leave_after):
    channels, by_sub, counts, beta = {}, {}, {}, []
    summary = {"scene_entities": [], "tf_last": None}
    uri = f"ws://127.0.0.1:{port}"
    try:
        await listen(uri, leave_after, channels, by_sub, counts, beta, summary)
    except websockets.exceptions.ConnectionClosedError:
        pass
    print(json.dumps({"channels": channels, "counts": counts, "beta": beta, **summary}))


async def listen(uri, leave_after, channels, by_sub, counts, beta, summary):
    seen = 0
    async with websockets.connect(uri, subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:
        async for frame in ws:
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg["op"] == "advertise":
                    subs = []
                    for ch in msg["channels"]:
                        sub = len(by_sub) + 1
                        by_sub[sub] = ch
                        channels[ch["topic"]] = ch["encoding"]
                        if ch["encoding"] == "protobuf":
                            ch["decode"] = protobuf_class(ch["schemaName"], ch["schema"])
                        subs.append({"id": sub, "channelId": ch["id"]})
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                continue
            if frame[0] != 0x01:
                continue
            sub, _log_time = struct.unpack_from("<IQ", frame, 1)
            payload = frame[13:]
            ch = by_sub[sub]
            topic = ch["topic"]
            counts[topic] = counts.get(topic, 0) + 1
            if ch["encoding"] == "protobuf":
                m = ch["decode"].FromString(payload)
                if topic == "/lida/scene":
                    summary["scene_entities"] = [e.id for e in m.entities]
                elif topic == "/lida/tf":
                    summary["tf_last"] = [m.translation.x, m.translation.y]
            elif topic.startswith("/lida/fsm/"):
                event = json.loads(payload)["body"]  # {"stamp", "body": RewardEvent}
                u = event.get("update")
                if u is not None:
                    beta.append([u["trial"], u["step"], u["fsm"], u["beta"]])
            else:
                json.loads(payload)
            seen += 1
            if leave_after is not None and seen >= leave_after:
                return


if __name__ == "__main__":
    leave = int(sys.argv[3]) if len(sys.argv) > 3 and sys.argv[2] == "--leave-after" else None
    asyncio.run(main(int(sys.argv[1]), leave))
