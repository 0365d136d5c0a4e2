"""The controller service under a flood of one-shot solve queries, against itself unflooded.

A plant-like publisher sends a state every 100 ms and times each command (the cyclic path);
first alone (baseline), then while a second session keeps FLOOD solve queries in flight. Prints
the cyclic latency (median, max) in both phases with their ratio, and of the flood: queries
answered with a solve, answered "busy", and left without any reply (should be 0).
Run: tools/netns-run .venv/bin/python benchmarks/query_flood.py [--flood 200] [--states 40]
"""

from __future__ import annotations

import argparse
import socket
import statistics
import threading
import time

from contract import Command, PlantState, SolveReply, SolveRequest, decode, encode, loopback
from contract.keys import KeySpace
from contract.mailbox import Mailbox
from contract.zenoh_session import open_session
from controller.config import NmpcConfig
from controller.service import NmpcService

KEYS = KeySpace(vehicle_id="flood-bench")
AT_START = (0.0,) * 6


def _port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def cyclic_latencies(plant, commands: Mailbox[bytes], states: int, start_seq: int) -> list[float]:
    publisher = plant.declare_publisher(KEYS.plant_state)
    out = []
    for seq in range(start_seq, start_seq + states):
        sent = time.perf_counter()
        publisher.put(encode(PlantState(seq=seq, t=seq * 0.1, x=AT_START)))
        while True:
            data = commands.get(10.0)
            if data is None:
                out.append(float("inf"))
                break
            if decode(data, Command).seq == seq:
                out.append((time.perf_counter() - sent) * 1e3)
                break
        time.sleep(max(0.0, 0.1 - (time.perf_counter() - sent)))
    return out


def flood(session, n: int, stop: threading.Event, tally: dict[str, int]) -> None:
    request = encode(SolveRequest(x=AT_START))
    while not stop.is_set():
        handlers = [session.get(KEYS.nmpc_solve, payload=request, timeout=30.0) for _ in range(n)]
        for handler in handlers:
            replies = [r for r in handler if r.ok is not None]
            if not replies:
                tally["no_reply"] += 1
                continue
            reply = decode(replies[0].ok.payload.to_bytes(), SolveReply)
            tally[
                "solved" if reply.ok else ("busy" if reply.error.startswith("busy") else "error")
            ] += 1


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--flood", type=int, default=200, help="solve queries in flight")
    parser.add_argument("--states", type=int, default=40)
    args = parser.parse_args()
    ports = [_port() for _ in range(3)]
    server = open_session(loopback(ports[0]))
    plant = open_session(loopback(ports[1], [ports[0]]))
    attacker = open_session(loopback(ports[2], [ports[0]]))
    with NmpcService(server, NmpcConfig(N=30, solver="fast"), keys=KEYS) as service:
        commands: Mailbox[bytes] = Mailbox(256)
        plant.declare_subscriber(KEYS.nmpc_cmd, lambda s: commands.put(s.payload.to_bytes()))
        time.sleep(1.0)
        cyclic_latencies(plant, commands, 5, 0)  # warm-up
        base = cyclic_latencies(plant, commands, args.states, 100)
        tally = {"solved": 0, "busy": 0, "error": 0, "no_reply": 0}
        stop = threading.Event()
        thread = threading.Thread(target=flood, args=(attacker, args.flood, stop, tally))
        thread.start()
        time.sleep(0.5)
        flooded = cyclic_latencies(plant, commands, args.states, 0)  # seq back: a new run
        stop.set()
        thread.join()
        status = service.status()
    for name, values in (("baseline", base), ("flooded", flooded)):
        print(
            f"cyclic {name:8s}: median {statistics.median(values):7.1f} ms  "
            f"max {max(values):7.1f} ms  ({len(values)} states)"
        )
    ratio = statistics.median(flooded) / statistics.median(base)
    print(f"cyclic median ratio flooded/baseline: {ratio:.2f}")
    print(f"flood ({args.flood} in flight): {tally}; service status busy={status['busy']}")
    for session in (attacker, plant, server):
        session.close()


if __name__ == "__main__":
    main()
