"""The gateway on a real tcphub CAN bus whose hub goes away: it reconnects with back-off to a
restarted hub and walks the handshake from "off" again; a hub that never returns makes it
withdraw alive/gateway and (as `tractor-sil gateway`) exit 1 with a one-line reason."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import can
import zenoh
from polling import token_alive, wait_for

from can_tcp import CanHub
from contract import Command, GatewayAck, KeySpace, PlantState, decode, encode, loopback
from gateway.bridge import Gateway, GatewayConfig
from gateway.bus import BusConfig
from gateway.codec import CanCodec
from gateway.core import CoreConfig
from gateway.frames import ArticulatedCmd
from sil.virtual_ecu import VirtualEcu

KEYS = KeySpace(vehicle_id="gwreconnect")
TS = 0.1
CODEC = CanCodec()


@contextmanager
def _gateway(hub: CanHub, port: int, bus_lost_s: float) -> Iterator[Gateway]:
    config = GatewayConfig(
        keys=KEYS,
        zenoh_config=loopback(port),
        bus=BusConfig("tcphub", hub.channel),
        clock="lockstep",
        core=CoreConfig(),
        bus_lost_s=bus_lost_s,
    )
    gateway = Gateway(config)
    gateway.start()
    try:
        yield gateway
    finally:
        gateway.stop()


class Driver:
    """The controller and the plant of a lockstep loop, as two real Zenoh sessions."""

    def __init__(self, port: int) -> None:
        self.controller = zenoh.open(zenoh.Config.from_json5(loopback(None, [port])))
        self.plant = zenoh.open(zenoh.Config.from_json5(loopback(None, [port])))
        self.token = self.controller.liveliness().declare_token(KEYS.alive("controller"))
        self.cmd = self.controller.declare_publisher(KEYS.nmpc_cmd)
        self.state = self.plant.declare_publisher(KEYS.plant_state)
        self.acks = self.plant.declare_subscriber(KEYS.gateway_ack)

    def step(self, k: int, ecu: VirtualEcu) -> bool:
        """State k, command k, the ECU reads the frames; True when it applied them engaged."""
        t = k * TS
        self.state.put(encode(PlantState(seq=k, t=t, x=(0.0,) * 6)))
        self.cmd.put(encode(Command(seq=k, t=t, u=(1.0, 0.0, 0.0))))
        ack = self._ack(k)
        ecu.receive(t, until_counter=ack.counter, timeout=2.0)
        engaged = ecu.inputs(t).engaged
        ecu.send_state(t, 0.0, 0.0, 1.0 if engaged else 0.0)
        return engaged

    def _ack(self, k: int, timeout: float = 5.0) -> GatewayAck:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            sample = self.acks.try_recv()
            if sample is None:
                time.sleep(0.001)
                continue
            ack = decode(sample.payload.to_bytes(), GatewayAck)
            if ack.seq == k:
                return ack
        raise AssertionError(f"no gateway ack for seq {k}")

    def close(self) -> None:
        self.controller.close()
        self.plant.close()


def _first_command(bus: can.BusABC, session: int) -> ArticulatedCmd:
    """The first ArticulatedCmd on `bus` (the gateway still signs with the old ECU's token)."""
    deadline = time.monotonic() + 5.0
    while (msg := bus.recv(max(0.0, deadline - time.monotonic()))) is not None:
        frame = CODEC.decode(msg, session)
        if isinstance(frame, ArticulatedCmd):
            return frame
    raise AssertionError("no ArticulatedCmd after the reconnect")


def _engage(driver: Driver, ecu: VirtualEcu, gateway: Gateway, first: int) -> int:
    ecu.announce()
    assert wait_for(lambda: gateway.core.session == ecu.rules.session_token)
    for k in range(first, first + 8):
        if driver.step(k, ecu):
            return k
    raise AssertionError(f"not engaged: {gateway.stats()} {gateway.core.last_error}")


def test_restarted_hub_is_reconnected_and_the_handshake_starts_from_off(
    free_port: Callable[[], int],
) -> None:
    hub = CanHub().start()
    hub_port, port = hub.port, free_port()
    with _gateway(hub, port, bus_lost_s=60.0) as gateway:
        driver = Driver(port)
        ecu_bus = can.Bus(interface="tcphub", channel=hub.channel)
        try:
            assert wait_for(lambda: token_alive(driver.plant, KEYS.alive("gateway")))
            time.sleep(0.2)  # the subscriptions reach the gateway's session
            k = _engage(driver, VirtualEcu(ecu_bus), gateway, 0)

            hub.stop()  # the hub goes: both ends lose the bus
            assert wait_for(lambda: gateway.bus_lost_at is not None)
            ecu_bus.shutdown()
            time.sleep(1.0)  # a few failed reopens: the back-off has grown
            assert gateway.reconnects == 0 and not gateway.failed.is_set()
            assert token_alive(
                driver.plant, KEYS.alive("gateway")
            )  # within bus_lost_s the token stays

            old_token = gateway.core.session
            hub = CanHub(hub_port).start()  # the same port again
            ecu_bus = can.Bus(interface="tcphub", channel=hub.channel)
            ecu = VirtualEcu(ecu_bus)  # the ECU restarted too: off, a new session token
            assert wait_for(lambda: gateway.reconnects == 1)
            first = _first_command(ecu_bus, old_token)
            assert first.mode == "off" and (first.v_f, first.omega1, first.omega2) == (0, 0, 0)
            k = _engage(driver, ecu, gateway, k + 1)
            assert ecu.counts.frames_rejected == 0, ecu.last_reject
            assert driver.step(k + 1, ecu)
            assert gateway.bus_lost_at is None and not gateway.failed.is_set()
        finally:
            driver.close()
            ecu_bus.shutdown()
            hub.stop()


def test_hub_that_never_returns_withdraws_the_token(free_port: Callable[[], int]) -> None:
    hub = CanHub().start()
    port = free_port()
    with _gateway(hub, port, bus_lost_s=0.5) as gateway:
        observer = zenoh.open(zenoh.Config.from_json5(loopback(None, [port])))
        try:
            assert wait_for(lambda: token_alive(observer, KEYS.alive("gateway")))
            hub.stop()
            assert gateway.failed.wait(10.0)
            assert "CAN bus lost for 0.5 s" in gateway.failure and "\n" not in gateway.failure
            assert wait_for(
                lambda: not token_alive(observer, KEYS.alive("gateway"))
            )  # the object still lives
        finally:
            observer.close()


def test_gateway_command_exits_1_with_one_line_when_the_hub_is_gone(
    free_port: Callable[[], int],
) -> None:
    hub = CanHub().start()
    argv = [sys.executable, "-m", "sil.cli", "gateway", "--interface", "tcphub"]
    argv += ["--channel", hub.channel, "--listen", str(free_port()), "--clock", "lockstep"]
    argv += ["--bus-lost-timeout", "0.5", "--vehicle-id", KEYS.vehicle_id]
    process = subprocess.Popen(argv, stderr=subprocess.PIPE, text=True)
    try:
        assert process.stderr is not None
        started = process.stderr.readline()  # "gateway: ... (Ctrl-C to stop)" once it runs
        assert "Ctrl-C to stop" in started, started
        hub.stop()
        _, err = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        hub.stop()
    assert process.returncode == 1, err
    last = [line for line in err.splitlines() if line.startswith("tractor-sil gateway:")]
    assert len(last) == 1 and "CAN bus lost for 0.5 s" in last[0], err
