"""A TCP relay that can delay a worker host's traffic, in the spirit of Shopify's Toxiproxy
(github.com/Shopify/toxiproxy: a "latency" toxic on a proxy between a service and its clients).

This kernel has no ``sch_netem``, so a link's delay cannot be made by ``tc``. The lab
(harness/hosts.py) instead puts this relay on the server's end of every host's link: it listens
where Redis and Postgres would (``<head>:6379``, ``<head>:5432``) and forwards each connection
to the service on the server's loopback. While a host's control file exists, every piece of
data the host sends is held for a delay drawn uniformly from the file's two numbers (seconds),
in order (a TCP stream cannot reorder): ``release = max(previous release, now + delay)``. One
direction only, as netem on the host's egress would do it: a round trip gains one delay.
Without the file, data passes at once. Packet loss is the kernel's (nftables, in
hosts.py); so are link cuts and partitions, which act on the packets to and from this relay
exactly as on those to and from the services themselves.

A connection ends as the service's would: when either side closes or fails, the other side is
closed (a restarted Redis resets its clients through here too).

Usage (in the server's namespace): ``python -m harness.relay CONTROL_DIR SEED
NAME=LISTEN_HOST:PORT>UPSTREAM_PORT ...``, where ``CONTROL_DIR/NAME`` is that listener's
control file ("0.1 0.3": delays of 100-300 ms).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import random
import sys
import time
from pathlib import Path

CHECK_S = 0.2  # how often a control file is looked for
READ_BYTES = 65536
log = logging.getLogger("hne.relay")


class Delay:
    """A listener's current delay range, read from its control file at most every CHECK_S."""

    def __init__(self, path: Path, rng: random.Random) -> None:
        self.path, self.rng = path, rng
        self.checked, self.span = 0.0, None

    def draw(self) -> float:
        now = time.monotonic()
        if now - self.checked > CHECK_S:
            self.checked = now
            try:
                low, high = (float(x) for x in self.path.read_text().split())
                self.span = (low, high)
            except (OSError, ValueError):
                self.span = None
        return self.rng.uniform(*self.span) if self.span else 0.0


async def _pump(reader: asyncio.StreamReader, writer: asyncio.StreamWriter,
                delay: Delay | None) -> None:
    """Copy ``reader`` to ``writer``, each piece released at its drawn time, in order."""
    pieces: asyncio.Queue[tuple[float, bytes]] = asyncio.Queue()

    async def read() -> None:
        release = 0.0
        try:
            while data := await reader.read(READ_BYTES):
                release = max(release, time.monotonic() + (delay.draw() if delay else 0.0))
                pieces.put_nowait((release, data))
        except OSError:  # reset by the other end: the connection ends, as below
            pass
        finally:
            pieces.put_nowait((release, b""))  # the end, after what came before it

    async def write() -> None:
        while True:
            release, data = await pieces.get()
            if (wait := release - time.monotonic()) > 0:
                await asyncio.sleep(wait)
            if not data:
                return
            writer.write(data)
            await writer.drain()

    reading = asyncio.ensure_future(read())
    try:
        await write()
    finally:
        reading.cancel()
        with contextlib.suppress(Exception):
            writer.close()


async def _connection(down_reader, down_writer, upstream_port: int, delay: Delay) -> None:
    try:
        up_reader, up_writer = await asyncio.open_connection("127.0.0.1", upstream_port)
    except OSError:
        down_writer.close()  # the service is down: so is the connection through here
        return
    pumps = [asyncio.ensure_future(_pump(down_reader, up_writer, delay)),
             asyncio.ensure_future(_pump(up_reader, down_writer, None))]
    try:
        await asyncio.wait(pumps, return_when=asyncio.FIRST_COMPLETED)
    except Exception as exc:  # pragma: no cover - logged, the connection ends
        log.warning("relay connection failed: %s", exc)
    finally:
        for pump in pumps:
            pump.cancel()
        for writer in (up_writer, down_writer):
            with contextlib.suppress(Exception):
                writer.close()


def _parse(spec: str) -> tuple[str, str, int, int]:
    """NAME=HOST:PORT>UPSTREAM_PORT."""
    name, rest = spec.split("=", 1)
    listen, upstream = rest.split(">", 1)
    host, port = listen.rsplit(":", 1)
    return name, host, int(port), int(upstream)


async def serve(control: Path, seed: int, specs: list[str]) -> None:
    servers = []
    for index, spec in enumerate(specs):
        name, host, port, upstream = _parse(spec)
        delay = Delay(control / name, random.Random(f"{seed}-{index}"))
        servers.append(await asyncio.start_server(
            lambda r, w, u=upstream, d=delay: _connection(r, w, u, d), host, port,
            reuse_address=True))
    print("relay: listening", flush=True)  # what the lab waits for
    await asyncio.gather(*(server.serve_forever() for server in servers))


if __name__ == "__main__":
    logging.basicConfig(level=logging.WARNING)
    asyncio.run(serve(Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3:]))
