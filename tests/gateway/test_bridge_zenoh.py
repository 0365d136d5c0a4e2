"""The gateway with real Zenoh sessions (loopback TCP, multicast off) and the python-can virtual
bus: commands on nmpc/cmd arrive as frames, the VirtualEcu applies them, and liveliness loss or
silence gives "off" frames."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import can
import pytest
import zenoh
from polling import token_alive, wait_for

from contract import Command, EcuStatus, GatewayAck, KeySpace, PlantState, decode, encode, loopback
from contract import encoding as contract_encoding
from gateway.bridge import ClockMode, Gateway, GatewayConfig
from gateway.bus import BusConfig
from gateway.codec import CanCodec
from gateway.core import CoreConfig
from gateway.frames import ArticulatedCmd
from sil.virtual_ecu import VirtualEcu

CODEC = CanCodec()
KEYS = KeySpace(vehicle_id="gwtest")
TS = 0.1


@dataclass
class Loop:
    gateway: Gateway
    controller: zenoh.Session
    plant: zenoh.Session
    ecu: VirtualEcu
    ecu_bus: can.BusABC


@contextmanager
def _loop(clock: ClockMode, port: int) -> Iterator[Loop]:
    channel = f"gw-{clock}-{port}"
    config = GatewayConfig(
        keys=KEYS,
        zenoh_config=loopback(port),
        bus=BusConfig("virtual", channel),
        clock=clock,
        core=CoreConfig(),
    )
    ecu_bus = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
    gateway = Gateway(config)
    gateway.start()
    controller = zenoh.open(zenoh.Config.from_json5(loopback(None, [port])))
    plant = zenoh.open(zenoh.Config.from_json5(loopback(None, [port])))
    try:
        assert wait_for(
            lambda: (
                token_alive(controller, KEYS.alive("gateway"))
                and token_alive(plant, KEYS.alive("gateway"))
            )
        )
        ecu = VirtualEcu(ecu_bus)
        ecu.announce()  # the ECU's session token: without it the gateway sends only "off"
        assert wait_for(lambda: gateway.core.session == ecu.rules.session_token)
        yield Loop(gateway, controller, plant, ecu, ecu_bus)
    finally:
        gateway.stop()
        controller.close()
        plant.close()
        ecu_bus.shutdown()


@pytest.fixture
def lockstep(free_port: Callable[[], int]) -> Iterator[Loop]:
    with _loop("lockstep", free_port()) as loop:
        yield loop


@pytest.fixture
def realtime(free_port: Callable[[], int]) -> Iterator[Loop]:
    with _loop("realtime", free_port()) as loop:
        yield loop


def _publisher(session: zenoh.Session, key: str, cls: type) -> zenoh.Publisher:
    return session.declare_publisher(
        key,
        encoding=zenoh.Encoding(contract_encoding(cls)),
        congestion_control=zenoh.CongestionControl.DROP,
        priority=zenoh.Priority.REAL_TIME,
        express=True,
    )


def _next_ack(sub: zenoh.Subscriber, seq: int, timeout: float = 3.0) -> GatewayAck:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        sample = sub.try_recv()
        if sample is None:
            time.sleep(0.0005)
            continue
        ack = decode(sample.payload.to_bytes(), GatewayAck)
        if ack.seq == seq:
            return ack
    raise AssertionError(f"no gateway ack for seq {seq}")


def _read_until_off(ecu: VirtualEcu, now: Callable[[], float], timeout: float = 3.0) -> float:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ecu.receive(now(), timeout=0.01, until_counter=-1)  # -1: never matches, reads 10 ms
        last = ecu.last_command
        if last is not None and last.mode == "off":
            return time.monotonic()
    raise AssertionError("no off frame arrived")


def test_lockstep_commands_become_frames_the_ecu_applies_then_liveliness_loss_stops(
    lockstep: Loop,
) -> None:
    loop = lockstep
    token = loop.controller.liveliness().declare_token(KEYS.alive("controller"))
    cmd_pub = _publisher(loop.controller, KEYS.nmpc_cmd, Command)
    state_pub = _publisher(loop.plant, KEYS.plant_state, PlantState)
    acks = loop.plant.declare_subscriber(KEYS.gateway_ack)
    statuses = loop.plant.declare_subscriber(KEYS.ecu_status)
    time.sleep(0.2)  # the two subscriptions propagate to the gateway's session
    applied = []
    for k in range(10):
        t = k * TS
        u = (1.0 + 0.05 * k, 0.01 * k, -0.02 * k)
        state_pub.put(encode(PlantState(seq=k, t=t, x=(0.0,) * 6)))
        cmd_pub.put(encode(Command(seq=k, t=t, u=u)))
        ack = _next_ack(acks, k)
        loop.ecu.receive(t, until_counter=ack.counter, timeout=1.0)
        out = loop.ecu.inputs(t)
        assert out.engaged, (k, out)
        assert (out.v_f, out.omega1, out.omega2) == pytest.approx(u, abs=1e-3)
        applied.append(out)
        loop.ecu.send_state(t, gamma=0.01 * k, phi=-0.01 * k, v_f=out.v_f)
    assert loop.ecu.counts.frames_rejected == 0
    assert loop.ecu.rules.counts.applied == 10
    received: list[EcuStatus] = []

    def drain() -> bool:
        while (sample := statuses.try_recv()) is not None:
            received.append(decode(sample.payload.to_bytes(), EcuStatus))
        return len(received) == 10

    assert wait_for(drain)
    assert [s.state for s in received] == ["engaged"] * 10
    assert received[-1].gamma == pytest.approx(0.09) and received[-1].phi == pytest.approx(-0.09)

    token.undeclare()  # the controller dies
    _read_until_off(loop.ecu, lambda: 1.0)
    last = loop.ecu.last_command
    assert isinstance(last, ArticulatedCmd)
    assert last.stop_reason == "controller_lost" and (last.v_f, last.omega1, last.omega2) == (
        0,
        0,
        0,
    )
    assert loop.ecu.inputs(1.0).exit_code == "remote_command_timeout"
    stats = loop.gateway.stats()
    assert stats["commands_received"] == 10 and stats["commands_rejected"] == 0
    assert stats["frames_received"] == 21  # the ECU's announcement, 10 x ArticulatedState + session
    assert stats["state_rejected"] == 0


def test_realtime_silence_gives_off_frames_after_the_timeout(realtime: Loop) -> None:
    loop = realtime
    token = loop.controller.liveliness().declare_token(KEYS.alive("controller"))  # noqa: F841
    cmd_pub = _publisher(loop.controller, KEYS.nmpc_cmd, Command)
    time.sleep(0.2)
    t0 = time.monotonic()

    def now() -> float:
        return time.monotonic() - t0

    last_publish = 0.0
    for k in range(8):
        cmd_pub.put(encode(Command(seq=k, t=k * TS, u=(1.2, 0.05, 0.0))))
        last_publish = time.monotonic()
        loop.ecu.receive(now(), timeout=TS, until_counter=-1)
        loop.ecu.send_state(now(), 0.0, 0.0, 0.0)  # the gateway times out a silent ECU
    assert loop.ecu.rules.counts.applied > 0, (loop.gateway.stats(), loop.gateway.core.last_error)
    assert loop.ecu.inputs(now()).engaged
    first_off = _read_until_off(loop.ecu, now)
    assert first_off - last_publish >= 0.2  # the gateway repeats until its timeout, never early
    assert first_off - last_publish < 1.0
    last = loop.ecu.last_command
    assert last is not None and last.stop_reason == "command_timeout"
    assert loop.ecu.inputs(now()).exit_code == "remote_command_timeout"
    # then the gateway keeps sending off frames: never silence
    before = loop.ecu.counts.frames_received
    loop.ecu.receive(now(), timeout=0.3, until_counter=-1)
    assert loop.ecu.counts.frames_received - before >= 3
    assert loop.ecu.last_command is not None and loop.ecu.last_command.mode == "off"


def test_commands_from_a_session_without_the_token_never_reach_the_bus(lockstep: Loop) -> None:
    loop = lockstep
    cmd_pub = _publisher(loop.controller, KEYS.nmpc_cmd, Command)
    state_pub = _publisher(loop.plant, KEYS.plant_state, PlantState)
    time.sleep(0.2)
    for k in range(5):
        state_pub.put(encode(PlantState(seq=k, t=k * TS, x=(0.0,) * 6)))
        cmd_pub.put(encode(Command(seq=k, t=k * TS, u=(1.0, 0.0, 0.0))))
        time.sleep(0.02)
    cmd_pub.put(b'{"type":"command","version":1,"seq":9,"t":NaN}')  # malformed: rejected
    assert wait_for(lambda: loop.gateway.stats()["commands_rejected"] >= 5, timeout=3.0)
    loop.ecu.receive(0.5, timeout=0.1, until_counter=-1)
    assert loop.ecu.rules.counts.applied == 0
    assert loop.ecu.last_command is not None and loop.ecu.last_command.mode == "off"
