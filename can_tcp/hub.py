"""The hub: a loopback TCP server that behaves like one CAN bus for all connected clients.

Every valid record from one client is forwarded to every other client (and back to the sender
only if that record asks for it). A client sending malformed bytes is disconnected with a logged
error; the hub and the other clients carry on. The hub never stores frames for later and never
sends a frame on behalf of anyone: a client that dies (even by SIGKILL) simply falls silent.

Run it in a thread (``CanHub(port).start()``) or as a process:
``python -m can_tcp.hub --port 29536``.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import selectors
import signal
import socket
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from types import TracebackType
from typing import Any

from can_tcp.channel import DEFAULT_HOST, check_loopback, resolve_ipv4
from can_tcp.errors import MalformedRecordError
from can_tcp.framing import FLAGS_OFFSET, GREETING, OWN, RecordReader, with_own_flag

LOG = logging.getLogger(__name__)
READ_CHUNK = 65536
#: Bytes queued for one slow client before frames for it are dropped (a real CAN controller
#: overruns too); the hub must never stall the other clients.
MAX_BACKLOG = 1 << 20


@dataclass(eq=False)
class _Peer:
    sock: socket.socket
    name: str
    reader: RecordReader = field(default_factory=RecordReader)
    backlog: bytearray = field(default_factory=bytearray)
    dropped: int = 0


class CanHub:
    """A CAN bus over loopback TCP. ``port=0`` picks a free port (read ``hub.port``)."""

    def __init__(self, port: int = 0, host: str = DEFAULT_HOST, allow_remote: bool = False):
        check_loopback(host, allow_remote)
        self._address = (resolve_ipv4(host), port)
        self._listener: socket.socket | None = None
        self._selector: selectors.BaseSelector | None = None
        self._wakeup: tuple[socket.socket, socket.socket] | None = None
        self._thread: threading.Thread | None = None
        self._peers: dict[socket.socket, _Peer] = {}
        self._stopping = threading.Event()
        self._serving = False
        self.frames_forwarded = 0
        self.peers_rejected = 0

    # ---- lifecycle -------------------------------------------------------------------------

    def start(self) -> CanHub:
        """Bind, listen and serve in a daemon thread; raises OSError if the port is taken."""
        if self._thread is not None:
            raise RuntimeError("CanHub already started")
        self.bind()
        self._serving = True  # before the thread runs, so an early stop() waits for it
        self._thread = threading.Thread(target=self.serve, name=f"can-hub-{self.port}", daemon=True)
        self._thread.start()
        return self

    def bind(self) -> None:
        listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            listener.bind(self._address)
            listener.listen(64)
        except OSError:
            listener.close()
            raise
        listener.setblocking(False)
        self._listener = listener
        self._selector = selectors.DefaultSelector()
        self._selector.register(listener, selectors.EVENT_READ, self._accept)
        self._wakeup = socket.socketpair()
        self._wakeup[0].setblocking(False)
        self._selector.register(self._wakeup[0], selectors.EVENT_READ, None)
        LOG.info("CAN hub listening on %s:%d", *listener.getsockname())

    def stop(self, timeout: float = 2.0) -> None:
        """Stop serving and disconnect every client. Safe to call more than once."""
        if self._stopping.is_set():
            return
        self._stopping.set()
        wakeup = self._wakeup
        if wakeup is not None:
            # The serving thread may be closing the pair right now (it saw _stopping): no matter.
            with contextlib.suppress(OSError):
                wakeup[1].send(b"\0")
        if self._serving:
            if self._thread is not None and self._thread is not threading.current_thread():
                self._thread.join(timeout)
        else:  # bound but never served: nothing else will close the sockets
            self._close_all()

    def __enter__(self) -> CanHub:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()

    @property
    def port(self) -> int:
        if self._listener is None:
            raise RuntimeError("CanHub is not bound yet")
        return int(self._listener.getsockname()[1])

    @property
    def channel(self) -> str:
        """The channel string for ``can.Bus(interface="tcphub", channel=...)``."""
        return f"{self._address[0]}:{self.port}"

    @property
    def peer_count(self) -> int:
        return len(self._peers)

    # ---- event loop ------------------------------------------------------------------------

    def serve(self) -> None:
        """Serve until ``stop()``; runs in the calling thread (``start()`` runs it in one)."""
        if self._selector is None:
            self.bind()
        assert self._selector is not None
        self._serving = True
        try:
            while not self._stopping.is_set():
                for key, events in self._selector.select():
                    if key.data is not None:
                        self._dispatch(key.data, key.fileobj, events)
        finally:
            self._close_all()

    def _dispatch(self, handler: Callable[..., None], sock: Any, events: int) -> None:
        """Run one socket's handler; a bug triggered by one client costs only that client."""
        try:
            handler(sock, events)
        except Exception:
            LOG.exception("CAN hub: unexpected error while serving a client")
            peer = self._peers.get(sock)
            if peer is not None:
                self._drop(peer, "internal error", error=True)

    def _accept(self, listener: socket.socket, _events: int) -> None:
        try:
            sock, address = listener.accept()
        except (BlockingIOError, InterruptedError):
            return
        sock.setblocking(False)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        peer = _Peer(sock, f"{address[0]}:{address[1]}")
        self._peers[sock] = peer
        assert self._selector is not None
        self._selector.register(sock, selectors.EVENT_READ, self._service)
        self._enqueue(peer, GREETING)  # tells the client it is on the bus from now on
        LOG.info("CAN hub: client %s connected (%d clients)", peer.name, len(self._peers))

    def _service(self, sock: socket.socket, events: int) -> None:
        peer = self._peers.get(sock)
        if peer is None:
            return
        if events & selectors.EVENT_WRITE:
            self._flush(peer)
        if events & selectors.EVENT_READ and sock in self._peers:
            self._read(peer)

    def _read(self, peer: _Peer) -> None:
        try:
            chunk = peer.sock.recv(READ_CHUNK)
        except (BlockingIOError, InterruptedError):
            return
        except OSError as exc:  # e.g. ECONNRESET from a killed process
            self._drop(peer, f"connection error: {exc}")
            return
        if not chunk:
            reason = "closed mid-record" if peer.reader.pending else "closed"
            self._drop(peer, reason, error=bool(peer.reader.pending))
            return
        peer.reader.feed(chunk)
        try:
            while (item := peer.reader.pop()) is not None:
                raw, record = item
                self._forward(peer, raw, echo=record.own)
        except MalformedRecordError as exc:
            self._drop(peer, f"malformed record: {exc}", error=True)

    def _forward(self, sender: _Peer, raw: bytes, echo: bool) -> None:
        to_others = with_own_flag(raw, False) if raw[FLAGS_OFFSET] & OWN else raw
        for peer in list(self._peers.values()):
            if peer is sender:
                if echo:
                    self._enqueue(peer, raw)
            else:
                self._enqueue(peer, to_others)
        self.frames_forwarded += 1

    def _enqueue(self, peer: _Peer, record: bytes) -> None:
        if len(peer.backlog) + len(record) > MAX_BACKLOG:
            peer.dropped += 1
            if peer.dropped == 1 or peer.dropped % 1000 == 0:
                LOG.warning(
                    "CAN hub: client %s too slow, %d frames dropped", peer.name, peer.dropped
                )
            return
        was_empty = not peer.backlog
        peer.backlog += record
        if was_empty:
            self._flush(peer)

    def _flush(self, peer: _Peer) -> None:
        try:
            sent = peer.sock.send(peer.backlog)
        except (BlockingIOError, InterruptedError):
            sent = 0
        except OSError as exc:
            self._drop(peer, f"send failed: {exc}")
            return
        del peer.backlog[:sent]
        events = selectors.EVENT_READ | (selectors.EVENT_WRITE if peer.backlog else 0)
        assert self._selector is not None
        self._selector.modify(peer.sock, events, self._service)

    def _drop(self, peer: _Peer, reason: str, error: bool = False) -> None:
        if self._peers.pop(peer.sock, None) is None:
            return
        if error:
            self.peers_rejected += 1
        (LOG.error if error else LOG.info)(
            "CAN hub: dropping client %s: %s (%d clients)", peer.name, reason, len(self._peers)
        )
        self._close_socket(peer.sock)

    def _close_socket(self, sock: socket.socket) -> None:
        if self._selector is not None:
            with contextlib.suppress(KeyError, ValueError):
                self._selector.unregister(sock)
        sock.close()

    def _close_all(self) -> None:
        for peer in list(self._peers.values()):
            self._peers.pop(peer.sock, None)
            self._close_socket(peer.sock)
        for sock in (self._listener, *(self._wakeup or ())):
            if sock is not None:
                self._close_socket(sock)
        if self._selector is not None:
            self._selector.close()
        self._listener = None
        self._wakeup = None
        self._selector = None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m can_tcp.hub", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--port", type=int, required=True, help="TCP port (0: pick a free one)")
    parser.add_argument("--host", default=DEFAULT_HOST, help="bind address (loopback only)")
    parser.add_argument(
        "--allow-remote", action="store_true", help="allow a non-loopback bind address"
    )
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")
    try:
        hub = CanHub(args.port, args.host, args.allow_remote)
        hub.bind()
    except (ValueError, OSError) as exc:
        parser.exit(2, f"can_tcp.hub: {exc}\n")
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: hub.stop())
    print(f"CAN hub ready on {hub.channel}", flush=True)
    hub.serve()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
