"""Latency of the tcphub CAN bus against python-can's in-process ``virtual`` bus, same run.

Prints median and p99 in microseconds of:
  * one hop, send on bus A -> recv on bus B (both in this process): ``virtual`` (baseline),
    tcphub with the hub in its own process (``python -m can_tcp.hub``, the SIL set-up),
    tcphub with the hub in a thread of this process;
  * a cross-process round trip: A -> hub -> echo process -> hub -> A;
and the burst throughput (frames/s, 8-byte frames) of virtual vs tcphub, with ratios.
Run: tools/netns-run .venv/bin/python benchmarks/can_tcp_latency.py [--quick]
"""

from __future__ import annotations

import argparse
import socket
import statistics
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager

import can

from can_tcp import CanHub

ECHO = """
import sys, can
bus = can.Bus(interface="tcphub", channel=sys.argv[1])
print("ready", flush=True)
while (msg := bus.recv(10)) is not None and msg.arbitration_id != 0:
    bus.send(can.Message(arbitration_id=msg.arbitration_id, data=msg.data))
bus.shutdown()
"""
FRAME = can.Message(arbitration_id=0x0CFF101C, data=bytes(range(8)))


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def one_hop(sender: can.BusABC, receiver: can.BusABC, samples: int) -> list[float]:
    """Microseconds from send() on one bus to recv() returning on the other."""
    times = []
    for _ in range(samples):
        start = time.perf_counter_ns()
        sender.send(FRAME)
        if receiver.recv(1.0) is None:
            raise RuntimeError("frame lost")
        times.append((time.perf_counter_ns() - start) / 1000)
    return times


def burst_rate(sender: can.BusABC, receiver: can.BusABC, frames: int) -> float:
    """Frames per second for ``frames`` back-to-back sends, all received."""
    start = time.perf_counter()
    for _ in range(frames):
        sender.send(FRAME)
    for _ in range(frames):
        if receiver.recv(2.0) is None:
            raise RuntimeError("frame lost in burst")
    return frames / (time.perf_counter() - start)


@contextmanager
def virtual_pair() -> Iterator[tuple[can.BusABC, can.BusABC]]:
    channel = f"bench-{time.monotonic_ns()}"
    with (
        can.Bus(interface="virtual", channel=channel) as a,
        can.Bus(interface="virtual", channel=channel) as b,
    ):
        yield a, b


@contextmanager
def tcphub_pair(channel: str) -> Iterator[tuple[can.BusABC, can.BusABC]]:
    with (
        can.Bus(interface="tcphub", channel=channel) as a,
        can.Bus(interface="tcphub", channel=channel) as b,
    ):
        yield a, b


@contextmanager
def hub_process() -> Iterator[str]:
    port = _free_port()
    hub = subprocess.Popen(
        [sys.executable, "-m", "can_tcp.hub", "--port", str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        assert hub.stdout is not None and "ready" in hub.stdout.readline()
        yield f"127.0.0.1:{port}"
    finally:
        hub.terminate()
        hub.wait(5)


def round_trip_via_echo(channel: str, samples: int) -> list[float]:
    echo = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(ECHO), channel], stdout=subprocess.PIPE, text=True
    )
    try:
        assert echo.stdout is not None and echo.stdout.readline().strip() == "ready"
        with can.Bus(interface="tcphub", channel=channel) as bus:
            one_hop(bus, bus, samples // 10)  # warm-up
            times = one_hop(bus, bus, samples)
            bus.send(can.Message(arbitration_id=0))
        echo.wait(5)
        return times
    finally:
        echo.kill()


def summary(times: list[float]) -> tuple[float, float]:
    ordered = sorted(times)
    return statistics.median(ordered), ordered[min(len(ordered) - 1, int(0.99 * len(ordered)))]


Pair = Callable[[], AbstractContextManager[tuple[can.BusABC, can.BusABC]]]


def measure(pair: Pair, samples: int) -> list[float]:
    with pair() as (a, b):
        one_hop(a, b, samples // 10)  # warm-up
        return one_hop(a, b, samples)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="300 samples instead of 3000")
    samples = 300 if parser.parse_args().quick else 3000
    burst = samples * 3

    results: dict[str, list[float]] = {
        "virtual (in-process baseline)": measure(virtual_pair, samples)
    }
    with virtual_pair() as (a, b):
        rates = {"virtual": burst_rate(a, b, burst)}
    with hub_process() as channel:
        results["tcphub, hub in own process"] = measure(lambda: tcphub_pair(channel), samples)
        with tcphub_pair(channel) as (a, b):
            rates["tcphub (hub process)"] = burst_rate(a, b, burst)
        round_trip = round_trip_via_echo(channel, samples)
    with CanHub() as hub:
        results["tcphub, hub in a thread"] = measure(lambda: tcphub_pair(hub.channel), samples)

    base_median, base_p99 = summary(results["virtual (in-process baseline)"])
    print(f"one hop send -> recv, {samples} samples (us)")
    print(f"{'':32s} {'median':>9s} {'p99':>9s} {'x median':>9s} {'x p99':>9s}")
    for name, times in results.items():
        median, p99 = summary(times)
        print(
            f"{name:32s} {median:9.1f} {p99:9.1f} {median / base_median:9.1f} {p99 / base_p99:9.1f}"
        )
    median, p99 = summary(round_trip)
    print(
        f"\ncross-process round trip A -> hub -> echo process -> hub -> A: "
        f"median {median:.1f} us, p99 {p99:.1f} us "
        f"(x{median / base_median:.1f} / x{p99 / base_p99:.1f} of virtual one hop)"
    )
    print(f"\nburst of {burst} frames:")
    for name, rate in rates.items():
        print(f"  {name:22s} {rate:10.0f} frames/s  (x{rate / rates['virtual']:.2f} of virtual)")


if __name__ == "__main__":
    main()
