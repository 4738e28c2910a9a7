"""A Foxglove client (the `websockets` package, subprotocol `foxglove.sdk.v1`) that drives
`lida replay F.mcap --view` through the PlaybackControl capability, as the Foxglove app's
playback bar does, and reports what it sent, heard and when.

Usage: playback_client.py PORT FILE.mcap [WINDOW_S]

FILE is the recording being replayed: the client reads it with the independent Python `mcap`
reader for trial 1's first cycle (the first environment frame stamped trial 1) and for the
drawn channels' first and last log times. Then, each step answered by a playbackState:
  play   at 1x from the data's start, for WINDOW_S seconds (default 2);
  pause  for WINDOW_S / 2 seconds;
  seek   to trial 1's first cycle, staying paused;
  play4  at 4x for WINDOW_S seconds.
It prints {"capabilities", "data_start", "data_end", "recorded": {"start", "end", "trial1"},
"states": {step: {status, time, speed, did_seek, request_id}}, "heard": {step: [[wall_s,
log_time, topic, trial], ...]}} as JSON; `trial` is the stamp's of a JSON message, else null.
A watchdog ends it with an error if the server stops answering.
"""

import asyncio
import json
import struct
import sys
import time

import websockets
from mcap.reader import make_reader

STATUS = {0: "playing", 1: "paused", 2: "buffering", 3: "ended"}
PLAY, PAUSE = 0, 1
WATCHDOG_S = 120


def recorded(path):
    """The drawn channels' log time range and trial 1's first cycle, from the file itself."""
    start, end, trial1 = None, None, None
    with open(path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages():
            if channel.topic.startswith("/lida/"):
                t = message.log_time
                start = t if start is None else min(start, t)
                end = t if end is None else max(end, t)
            elif channel.topic.endswith("/environment/frame"):
                stamp = json.loads(message.data)["stamp"]
                if stamp["trial"] == 1 and (trial1 is None or stamp["virtual_ns"] < trial1):
                    trial1 = stamp["virtual_ns"]
    return {"start": start, "end": end, "trial1": trial1}


def request(command, speed, seek, request_id):
    rid = request_id.encode()
    return (
        struct.pack("<BBfBQI", 3, command, speed, seek is not None, seek or 0, len(rid)) + rid
    )


def playback_state(frame):
    status, t, speed, did_seek, n = struct.unpack_from("<BQfBI", frame, 1)
    rid = frame[19 : 19 + n].decode() if n else None
    return {
        "status": STATUS[status],
        "time": t,
        "speed": speed,
        "did_seek": bool(did_seek),
        "request_id": rid,
    }


class Client:
    def __init__(self, ws):
        self.ws, self.by_sub, self.info = ws, {}, None
        self.step, self.heard, self.states = "start", {}, {}
        self.answers = asyncio.Queue()

    async def read(self):
        async for frame in self.ws:
            if isinstance(frame, str):
                await self.control(json.loads(frame))
            elif frame[0] == 0x01:
                sub, log_time = struct.unpack_from("<IQ", frame, 1)
                topic = self.by_sub[sub]["topic"]
                trial = None
                if self.by_sub[sub]["encoding"] == "json":
                    stamp = json.loads(frame[13:]).get("stamp")
                    trial = stamp["trial"] if isinstance(stamp, dict) else None
                entry = [time.monotonic(), log_time, topic, trial]
                self.heard.setdefault(self.step, []).append(entry)
            elif frame[0] == 0x05:
                await self.answers.put(playback_state(frame))

    async def control(self, msg):
        if msg["op"] == "serverInfo":
            self.info = msg
        elif msg["op"] == "advertise":
            subs = []
            for ch in msg["channels"]:
                sub = len(self.by_sub) + 1
                self.by_sub[sub] = ch
                subs.append({"id": sub, "channelId": ch["id"]})
            await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    async def ask(self, step, command, speed, seek=None):
        """Sends a request and waits for the state that answers it (states said on the
        server's own account, e.g. when a client joins, are skipped). What is heard from the
        moment it is sent counts as the step's: data and answers travel apart."""
        self.step = step
        await self.ws.send(request(command, speed, seek, step))
        while True:
            state = await asyncio.wait_for(self.answers.get(), 10)
            if state["request_id"] == step:
                break
        self.states[step] = state


def ns(stamp):
    return stamp["sec"] * 1_000_000_000 + stamp["nsec"]


async def drive(port, file, window):
    rec = recorded(file)
    uri = f"ws://127.0.0.1:{port}"
    async with websockets.connect(uri, subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:
        client = Client(ws)
        reader = asyncio.create_task(client.read())
        while client.info is None or not client.by_sub:
            await asyncio.sleep(0.01)
        await client.ask("play", PLAY, 1.0, rec["start"])
        await asyncio.sleep(window)
        await client.ask("pause", PAUSE, 1.0)
        await asyncio.sleep(window / 2)
        await client.ask("seek", PAUSE, 1.0, rec["trial1"])
        await client.ask("play4", PLAY, 4.0)
        await asyncio.sleep(window)
        reader.cancel()
    info = client.info
    return {
        "capabilities": info.get("capabilities", []),
        "data_start": ns(info["dataStartTime"]) if "dataStartTime" in info else None,
        "data_end": ns(info["dataEndTime"]) if "dataEndTime" in info else None,
        "recorded": rec,
        "states": client.states,
        "heard": client.heard,
    }


async def main(port, file, window):
    report = await asyncio.wait_for(drive(port, file, window), WATCHDOG_S)
    print(json.dumps(report))


if __name__ == "__main__":
    window = float(sys.argv[3]) if len(sys.argv) > 3 else 2.0
    asyncio.run(main(int(sys.argv[1]), sys.argv[2], window))
