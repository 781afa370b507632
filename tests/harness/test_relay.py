"""The lab's delaying relay (harness/relay.py), in front of a real echo server on loopback."""

from __future__ import annotations

import socket
import socketserver
import sys
import threading
import time

import pytest

from harness.processes import LoggedProcess, free_port, stop, wait_for


class _Echo(socketserver.BaseRequestHandler):
    """Echoes what it gets; hangs up after echoing a b"bye"."""

    def handle(self) -> None:
        while data := self.request.recv(4096):
            self.request.sendall(data)
            if data.endswith(b"bye"):
                return


@pytest.fixture
def relay(tmp_path):
    """An echo server, the relay in front of it, and the relay's control file."""
    server = socketserver.ThreadingTCPServer(("127.0.0.1", 0), _Echo)
    server.daemon_threads = True
    threading.Thread(target=server.serve_forever, daemon=True).start()
    port = free_port()
    process = LoggedProcess([sys.executable, "-m", "harness.relay", str(tmp_path), "1",
                             f"host1=127.0.0.1:{port}>{server.server_address[1]}"],
                            tmp_path / "relay.log")
    try:
        wait_for(lambda: "relay: listening" in process.output(), timeout=30,
                 what="the relay to listen")
        yield port, tmp_path / "host1", server
    finally:
        stop(process)
        server.shutdown()


def _round_trip(connection: socket.socket, payload: bytes = b"ping") -> float:
    start = time.perf_counter()
    connection.sendall(payload)
    got = b""
    while len(got) < len(payload):
        got += connection.recv(4096)
    assert got == payload
    return time.perf_counter() - start


def test_the_relay_adds_its_control_files_delay_to_each_round_trip_only_while_it_exists(
        relay):
    port, control, _ = relay
    # A delay of a second: no loaded machine's round trip on loopback comes near it.
    with socket.create_connection(("127.0.0.1", port), timeout=10) as connection:
        assert _round_trip(connection) < 1.0
        control.write_text("1.0 1.0")
        time.sleep(0.3)  # the relay looks for its control file every 0.2 s
        assert [_round_trip(connection) >= 1.0 for _ in range(2)] == [True, True]
        control.unlink()
        time.sleep(0.3)
        assert _round_trip(connection) < 1.0


def test_the_relay_keeps_a_streams_order_under_random_delays(relay):
    port, control, _ = relay
    control.write_text("0.0 0.05")
    time.sleep(0.3)
    with socket.create_connection(("127.0.0.1", port), timeout=10) as connection:
        payload = b"".join(b"%05d" % k for k in range(2000))
        for k in range(0, len(payload), 100):  # many pieces, each its own draw
            connection.sendall(payload[k:k + 100])
        got = b""
        while len(got) < len(payload):
            got += connection.recv(65536)
    assert got == payload


def test_a_connection_through_the_relay_ends_when_the_service_ends_it_or_is_gone(relay):
    """As a restarted Redis resets its clients: the relay closes the host's side too."""
    port, _, server = relay
    with socket.create_connection(("127.0.0.1", port), timeout=10) as connection:
        _round_trip(connection, b"bye")  # the echo server hangs up after a "bye"
        assert connection.recv(1) == b""
    server.shutdown()
    server.server_close()  # nothing listens behind the relay now
    with socket.create_connection(("127.0.0.1", port), timeout=10) as connection:
        assert connection.recv(1) == b""
