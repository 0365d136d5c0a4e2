"""Separate processes on one hub, hostile peers, and a sender killed by SIGKILL."""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time
from collections.abc import Callable, Iterator

import can
import pytest

from can_tcp import CanHub
from can_tcp.framing import GREETING, HEADER, PREFIX, encode

RECV_TIMEOUT = 5.0

# A separate process that answers every frame with id + 1 and the same data, until it gets id 0.
ECHO = """
import sys, can
bus = can.Bus(interface="tcphub", channel=sys.argv[1])
print("ready", flush=True)
while (msg := bus.recv(10)) is not None and msg.arbitration_id != 0:
    bus.send(can.Message(arbitration_id=msg.arbitration_id + 1, data=msg.data, is_fd=msg.is_fd))
bus.shutdown()
"""

# A separate process that sends a counter every 2 ms forever (until killed).
SENDER = """
import sys, time, can
bus = can.Bus(interface="tcphub", channel=sys.argv[1])
print("ready", flush=True)
counter = 0
while True:
    bus.send(can.Message(arbitration_id=0x0CFF101C, data=counter.to_bytes(4, "little")))
    counter += 1
    time.sleep(0.002)
"""


def _spawn(script: str, channel: str) -> subprocess.Popen[str]:
    child = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(script), channel],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert child.stdout is not None and child.stdout.readline().strip() == "ready"
    return child


@pytest.fixture
def hub() -> Iterator[CanHub]:
    with CanHub() as running:
        yield running


def _wait_for(condition: Callable[[], bool], timeout: float = RECV_TIMEOUT) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "condition not reached in time"
        time.sleep(0.01)


def test_two_processes_exchange_frames_through_a_hub_process(
    free_port: Callable[[], int],
) -> None:
    port = free_port()
    hub = subprocess.Popen(
        [sys.executable, "-m", "can_tcp.hub", "--port", str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        assert hub.stdout is not None and "ready" in hub.stdout.readline()
        channel = f"127.0.0.1:{port}"
        echo = _spawn(ECHO, channel)
        with can.Bus(interface="tcphub", channel=channel) as bus:
            for i in range(1, 50):
                fd = i % 2 == 0
                data = bytes([i]) * (64 if fd else 8)
                bus.send(can.Message(arbitration_id=0x100 + 2 * i, data=data, is_fd=fd))
                reply = bus.recv(RECV_TIMEOUT)
                assert reply is not None
                assert (reply.arbitration_id, reply.data, reply.is_fd) == (0x101 + 2 * i, data, fd)
            bus.send(can.Message(arbitration_id=0))
        assert echo.wait(RECV_TIMEOUT) == 0
    finally:
        hub.send_signal(signal.SIGTERM)
        assert hub.wait(RECV_TIMEOUT) == 0


def test_sigkilled_sender_falls_silent_and_nothing_is_resent(hub: CanHub) -> None:
    with can.Bus(interface="tcphub", channel=hub.channel) as receiver:
        sender = _spawn(SENDER, hub.channel)
        counters = [_counter(receiver.recv(RECV_TIMEOUT)) for _ in range(20)]
        os.kill(sender.pid, signal.SIGKILL)
        sender.wait(RECV_TIMEOUT)
        _wait_for(lambda: hub.peer_count == 1)
        forwarded = hub.frames_forwarded
        while (msg := receiver.recv(0.3)) is not None:  # frames sent before the kill
            counters.append(_counter(msg))
        assert receiver.recv(0.5) is None
        assert hub.frames_forwarded == forwarded
        assert counters == list(range(counters[0], counters[0] + len(counters)))


def _counter(msg: can.Message | None) -> int:
    assert msg is not None
    return int.from_bytes(msg.data, "little")


def _raw_client(hub: CanHub) -> socket.socket:
    sock = socket.create_connection(("127.0.0.1", hub.port), timeout=RECV_TIMEOUT)
    greeting = b""
    while len(greeting) < len(GREETING):
        greeting += sock.recv(len(GREETING) - len(greeting))
    assert greeting == GREETING
    return sock


def _assert_closed_by_hub(sock: socket.socket) -> None:
    with contextlib.suppress(ConnectionResetError):  # either way the hub hung up
        assert sock.recv(1024) == b""
    sock.close()


VALID = encode(can.Message(arbitration_id=0x0CFF11F0, data=b"\x01\x02"), 1.0)


@pytest.mark.parametrize(
    "garbage",
    [
        b"\xff\xff" + os.urandom(100),  # impossible length
        PREFIX.pack(HEADER.size) + HEADER.pack(9, 1, 1, 0, 1.0),  # unknown version
        PREFIX.pack(HEADER.size) + HEADER.pack(1, 0, 0x800, 0, 1.0),  # std id out of range
        PREFIX.pack(HEADER.size + 9) + HEADER.pack(1, 1, 1, 9, 1.0) + bytes(9),  # 9 classic bytes
        VALID + b"GET / HTTP/1.1\r\n\r\n",  # valid frame, then garbage
    ],
)
def test_garbage_peer_is_dropped_and_others_are_unaffected(
    hub: CanHub, garbage: bytes, caplog: pytest.LogCaptureFixture
) -> None:
    with (
        can.Bus(interface="tcphub", channel=hub.channel) as alice,
        can.Bus(interface="tcphub", channel=hub.channel) as bob,
        caplog.at_level(logging.ERROR, logger="can_tcp.hub"),
    ):
        rogue = _raw_client(hub)
        rogue.sendall(garbage)
        _assert_closed_by_hub(rogue)
        assert "malformed record" in caplog.text
        if garbage.startswith(VALID):  # what came before the garbage was a real frame
            for bus in (alice, bob):
                got = bus.recv(RECV_TIMEOUT)
                assert got is not None and got.arbitration_id == 0x0CFF11F0
        assert alice.recv(0.2) is None and bob.recv(0.01) is None  # no garbage delivered
        alice.send(can.Message(arbitration_id=0x0CFF101C, data=b"ok"))
        got = bob.recv(RECV_TIMEOUT)
        assert got is not None and got.data == b"ok"
        assert hub.peer_count == 2 and hub.peers_rejected == 1


def test_peer_dying_mid_record_delivers_nothing(hub: CanHub) -> None:
    with can.Bus(interface="tcphub", channel=hub.channel) as bus:
        rogue = _raw_client(hub)
        rogue.sendall(VALID[:-1])
        rogue.close()
        _wait_for(lambda: hub.peer_count == 1)
        assert bus.recv(0.3) is None


def test_a_server_that_is_not_a_hub_is_refused(free_port: Callable[[], int]) -> None:
    with socket.create_server(("127.0.0.1", free_port())) as server:

        def answer_like_http() -> None:
            conn, _ = server.accept()
            with conn:
                conn.sendall(b"HTTP/")
                conn.recv(1)  # until the bus gives up and closes

        thread = threading.Thread(target=answer_like_http)
        thread.start()
        try:
            with pytest.raises(can.CanInitializationError, match="not a tcphub hub"):
                can.Bus(interface="tcphub", channel=f"127.0.0.1:{server.getsockname()[1]}")
        finally:
            thread.join(RECV_TIMEOUT)
