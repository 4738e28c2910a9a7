#!/usr/bin/env python3
"""A TCP proxy that delays every byte by a fixed time in each direction, order kept.

This machine's kernel has no `netem` qdisc ("Specified qdisc kind is unknown"), so the delay
between two network namespaces is made here instead: the agent host's Zenoh session connects
to this proxy (in its own namespace), which forwards to the router on the environment's host.
A chunk read at time t is written at t + delay, so each direction has a one-way latency of
`delay` (plus the proxy's own, which the 0 ms condition measures), and a round trip twice it.

  python3 experiments/delay_proxy.py --listen 10.198.5.2:7448 --to 10.198.5.1:7447 --delay-ms 20
"""

import argparse
import asyncio
import time


async def pump(reader, writer, delay):
    queue = asyncio.Queue()

    async def send():
        while True:
            due, data = await queue.get()
            if data is None:
                break
            wait = due - time.monotonic()
            if wait > 0:
                await asyncio.sleep(wait)
            writer.write(data)
            await writer.drain()
        writer.close()

    sender = asyncio.create_task(send())
    try:
        while data := await reader.read(65536):
            await queue.put((time.monotonic() + delay, data))
    except (ConnectionError, OSError):
        pass
    await queue.put((0.0, None))
    try:
        await sender
    except (ConnectionError, OSError):
        pass


async def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--listen", required=True)
    p.add_argument("--to", required=True)
    p.add_argument("--delay-ms", type=float, required=True)
    args = p.parse_args()
    delay = args.delay_ms / 1000.0
    to_host, to_port = args.to.rsplit(":", 1)

    async def handle(client_reader, client_writer):
        try:
            server_reader, server_writer = await asyncio.open_connection(to_host, int(to_port))
        except OSError:
            client_writer.close()
            return
        for sock in (client_writer, server_writer):
            s = sock.get_extra_info("socket")
            if s is not None:
                import socket

                s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        await asyncio.gather(
            pump(client_reader, server_writer, delay), pump(server_reader, client_writer, delay)
        )

    host, port = args.listen.rsplit(":", 1)
    server = await asyncio.start_server(handle, host, int(port))
    print("listening", flush=True)
    async with server:
        await server.serve_forever()


if __name__ == "__main__":
    asyncio.run(main())
