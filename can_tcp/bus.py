"""``TcpHubBus``: the python-can interface ``tcphub`` (a client of a ``CanHub``).

    bus = can.Bus(interface="tcphub", channel="127.0.0.1:29536")

Frames are validated before they leave (``InvalidFrameError``), stamped with the sender's wall
clock and delivered to every other bus on the hub. A lost hub connection raises
``can.CanOperationError`` on the next ``send``/``recv``; nothing is retried or replayed.
"""

from __future__ import annotations

import contextlib
import logging
import select
import socket
import threading
import time
from collections import deque
from typing import Any

import can
from can.typechecking import CanFilters

from can_tcp.channel import check_loopback, parse_channel, resolve_ipv4
from can_tcp.errors import MalformedRecordError
from can_tcp.framing import GREETING, RecordReader, encode
from can_tcp.hub import CanHub

LOG = logging.getLogger(__name__)
READ_CHUNK = 65536
CONNECT_TIMEOUT = 2.0


class TcpHubBus(can.BusABC):
    """A CAN bus shared by all processes connected to one ``CanHub`` on loopback.

    :param channel: ``"127.0.0.1:PORT"`` (a bare port means 127.0.0.1).
    :param receive_own_messages: also receive the frames this bus sends (``is_rx=False``),
        echoed by the hub, so they arrive only if they reached the bus.
    :param can_filters: python-can filters, applied in software by ``BusABC.recv``.
    :param hub: ``None`` (default) connects to a running hub and fails if none listens;
        ``"auto"`` starts a hub in this process if none listens. That hub lives until this bus
        shuts down, and then every other bus on it loses its connection.
    :param allow_remote: permit a non-loopback host (off by default: loopback only).
    :param fd: accepted for python-can compatibility; FD frames are always allowed.
    """

    def __init__(
        self,
        channel: Any = None,
        can_filters: CanFilters | None = None,
        receive_own_messages: bool = False,
        hub: str | None = None,
        allow_remote: bool = False,
        **kwargs: Any,
    ) -> None:
        host, port = _checked_address(channel, allow_remote)
        if hub not in (None, "auto"):
            raise ValueError(f"tcphub: hub must be None or 'auto', got {hub!r}")
        self.channel_info = f"tcphub {host}:{port}"
        self.receive_own_messages = bool(receive_own_messages)
        self._own_hub: CanHub | None = None
        self._sock = self._connect(host, port, hub == "auto")
        self._reader = RecordReader()
        self._received: deque[can.Message] = deque()
        self._send_lock = threading.Lock()
        self._broken: str | None = None
        self._can_protocol = can.CanProtocol.CAN_FD
        try:
            super().__init__(channel=channel, can_filters=can_filters, **kwargs)
        except Exception:
            self._is_shutdown = False
            self.shutdown()
            raise

    # ---- connection ------------------------------------------------------------------------

    def _connect(self, host: str, port: int, auto_hub: bool) -> socket.socket:
        try:
            return _open_socket(host, port)
        except ConnectionRefusedError:
            if not auto_hub:
                raise can.CanInitializationError(
                    f"no CAN hub listens on {host}:{port}; start one "
                    f"(python -m can_tcp.hub --port {port}) or pass hub='auto'"
                ) from None
        except OSError as exc:
            raise can.CanInitializationError(
                f"cannot connect to CAN hub {host}:{port}: {exc}"
            ) from exc
        return self._connect_own_hub(host, port)

    def _connect_own_hub(self, host: str, port: int) -> socket.socket:
        try:
            self._own_hub = CanHub(port, host, allow_remote=True).start()
            LOG.info("tcphub: started a CAN hub on %s:%d in this process", host, port)
        except OSError:  # another process won the race and listens now
            self._own_hub = None
        try:
            return _open_socket(host, port)
        except OSError as exc:
            if self._own_hub is not None:
                self._own_hub.stop()
            raise can.CanInitializationError(
                f"cannot connect to CAN hub {host}:{port}: {exc}"
            ) from exc

    # ---- BusABC ----------------------------------------------------------------------------

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """Send one frame; raises InvalidFrameError, CanTimeoutError or CanOperationError."""
        record = encode(msg, time.time(), own=self.receive_own_messages)
        self._check_open()
        with self._send_lock:
            self._send_record(record, timeout)

    def _send_record(self, record: bytes, timeout: float | None) -> None:
        deadline = None if timeout is None else time.monotonic() + timeout
        view = memoryview(record)
        while view:
            remaining = None if deadline is None else max(0.0, deadline - time.monotonic())
            try:
                _, writable, _ = select.select([], [self._sock], [], remaining)
                if not writable:
                    if len(view) == len(record):  # nothing written yet: frame not sent
                        raise can.CanTimeoutError(f"tcphub: send timed out after {timeout} s")
                    deadline = None  # finish a started record, or the stream is corrupt
                    continue
                view = view[self._sock.send(view) :]
            except (BlockingIOError, InterruptedError):
                continue
            except OSError as exc:
                self._fail(f"send failed: {exc}")

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        if self._received:
            return self._received.popleft(), False
        self._check_open()
        deadline = None if timeout is None else time.monotonic() + timeout
        while not self._received:
            remaining = None if deadline is None else max(0.0, deadline - time.monotonic())
            self._read_available(remaining)  # polls once even with timeout 0
            if not self._received and remaining == 0.0:
                return None, False
        return self._received.popleft(), False

    def _read_available(self, timeout: float | None) -> None:
        try:
            readable, _, _ = select.select([self._sock], [], [], timeout)
            if not readable:
                return
            chunk = self._sock.recv(READ_CHUNK)
        except (BlockingIOError, InterruptedError):
            return
        except (OSError, ValueError) as exc:
            self._fail(f"receive failed: {exc}")
        if not chunk:
            self._fail("the CAN hub closed the connection")
        self._reader.feed(chunk)
        try:
            while (item := self._reader.pop()) is not None:
                self._received.append(self._as_received(item[1].message, item[1].own))
        except MalformedRecordError as exc:
            self._fail(f"malformed record from the hub: {exc}")

    def _as_received(self, msg: can.Message, own: bool) -> can.Message:
        msg.is_rx = not own
        msg.channel = self.channel_info
        return msg

    def shutdown(self) -> None:
        """Close the connection (and a hub this bus started). Safe to call more than once."""
        if self._is_shutdown:
            return
        super().shutdown()
        self._broken = self._broken or "the bus is shut down"
        with contextlib.suppress(OSError):  # wakes a recv() blocked in another thread
            self._sock.shutdown(socket.SHUT_RDWR)
        self._sock.close()
        if self._own_hub is not None:
            self._own_hub.stop()
            self._own_hub = None

    @property
    def owns_hub(self) -> bool:
        """True if this bus started the hub it uses (``hub="auto"`` and none was listening)."""
        return self._own_hub is not None

    # ---- failure ---------------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._broken is not None:
            raise can.CanOperationError(f"{self.channel_info}: {self._broken}")

    def _fail(self, reason: str) -> None:
        """Mark the connection unusable and raise; no reconnect, so no frame is ever replayed."""
        if self._is_shutdown:  # a recv() in another thread woken by shutdown()
            raise can.CanOperationError(f"{self.channel_info}: the bus is shut down")
        self._broken = reason
        LOG.error("%s: %s", self.channel_info, reason)
        raise can.CanOperationError(f"{self.channel_info}: {reason}")


def _checked_address(channel: Any, allow_remote: bool) -> tuple[str, int]:
    try:
        host, port = parse_channel(channel)
        check_loopback(host, allow_remote)
        return resolve_ipv4(host), port
    except ValueError as exc:
        raise can.CanInitializationError(str(exc)) from None


def _open_socket(host: str, port: int) -> socket.socket:
    """Connect and wait for the hub's greeting (from then on the hub forwards frames to us)."""
    sock = socket.create_connection((host, port), timeout=CONNECT_TIMEOUT)
    try:
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        greeting = _read_exactly(sock, len(GREETING))
    except OSError as exc:
        sock.close()
        raise can.CanInitializationError(f"no greeting from CAN hub {host}:{port}: {exc}") from exc
    if greeting != GREETING:
        sock.close()
        raise can.CanInitializationError(
            f"{host}:{port} is not a tcphub hub of version {GREETING[-1]} (greeting {greeting!r})"
        )
    sock.setblocking(False)
    return sock


def _read_exactly(sock: socket.socket, size: int) -> bytes:
    data = b""
    while len(data) < size:
        chunk = sock.recv(size - len(data))
        if not chunk:
            break
        data += chunk
    return data
