"""The floor of one lockstep hop: a Zenoh round trip between two Python sessions of one process
(explicit loopback endpoints, multicast off), the echo done by a worker thread as the components
do it — through contract.Mailbox (callback only enqueues) and, as the baseline, through zenoh's
own FIFO channel handler.

    .venv/bin/python benchmarks/zenoh_roundtrip.py [--n 2000]
"""

from __future__ import annotations

import argparse
import threading
import time
from collections.abc import Callable

import numpy as np
import zenoh

from contract import loopback
from contract.mailbox import Mailbox
from contract.zenoh_session import open_session
from sil.ports import free_loopback_ports

CYCLIC = {
    "congestion_control": zenoh.CongestionControl.DROP,
    "priority": zenoh.Priority.REAL_TIME,
    "express": True,
}


def round_trips(kind: str, n: int) -> np.ndarray:
    a_port, b_port = free_loopback_ports(2)
    echo_side, probe_side = open_session(loopback(a_port)), open_session(loopback(b_port, [a_port]))
    try:
        pong = echo_side.declare_publisher("bench/pong", **CYCLIC)
        receive = _echo(kind, echo_side, pong)
        wait = _receiver(kind, probe_side)
        ping = probe_side.declare_publisher("bench/ping", **CYCLIC)
        time.sleep(1.0)  # routes settle
        times = []
        for _ in range(n):
            t0 = time.perf_counter()
            ping.put(b"x" * 200)
            wait()
            times.append((time.perf_counter() - t0) * 1e6)
        receive.set()
        return np.array(times[50:])
    finally:
        probe_side.close()
        echo_side.close()


def _echo(kind: str, session: zenoh.Session, pong: zenoh.Publisher) -> threading.Event:
    stop = threading.Event()
    if kind == "mailbox":
        inbox: Mailbox[bytes] = Mailbox(16)
        session.declare_subscriber("bench/ping", lambda s: inbox.put(s.payload.to_bytes()))

        def loop() -> None:
            while not stop.is_set():
                for payload in inbox.get_all(0.05):
                    pong.put(payload)
    else:
        sub = session.declare_subscriber("bench/ping", zenoh.handlers.FifoChannel(16))

        def loop() -> None:
            while not stop.is_set():
                sample = sub.try_recv()
                if sample is None:
                    time.sleep(0)  # yield; try_recv keeps it stoppable
                    continue
                pong.put(sample.payload.to_bytes())

    threading.Thread(target=loop, daemon=True).start()
    return stop


def _receiver(kind: str, session: zenoh.Session) -> Callable[[], object]:
    if kind == "mailbox":
        box: Mailbox[bytes] = Mailbox(16)
        session.declare_subscriber("bench/pong", lambda s: box.put(s.payload.to_bytes()))
        return lambda: box.get(5.0)
    sub = session.declare_subscriber("bench/pong", zenoh.handlers.FifoChannel(16))
    return sub.recv


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2000)
    args = parser.parse_args()
    results = {kind: round_trips(kind, args.n) for kind in ("fifo", "mailbox")}
    base = np.median(results["fifo"])
    for kind, us in results.items():
        print(
            f"round trip via {kind:7s}: median {np.median(us):6.0f} us, p95 "
            f"{np.percentile(us, 95):6.0f} us (x{np.median(us) / base:.2f} the FIFO channel)"
        )


if __name__ == "__main__":
    main()
