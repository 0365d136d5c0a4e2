"""Fixtures for the SocketCAN tests: they need AF_CAN and a bound-able vcan0, else they skip (or
fail, under tools/socketcan-test, which sets TRACTOR_SIL_REQUIRE_SOCKETCAN=1 where they must run)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import can
import pytest
from socketcan_support import CHANNEL, Controller, GatewayProcess, require_vcan


@pytest.fixture(autouse=True)
def _needs_vcan() -> None:
    require_vcan()


@pytest.fixture
def raw_bus() -> Iterator[Callable[..., can.BusABC]]:
    """Factory of plain python-can socketcan buses on vcan0 (test-side senders and monitors)."""
    buses: list[can.BusABC] = []

    def make(**kwargs: object) -> can.BusABC:
        bus = can.Bus(interface="socketcan", channel=CHANNEL, **kwargs)
        buses.append(bus)
        return bus

    yield make
    for bus in buses:
        bus.shutdown()


@pytest.fixture
def gateway_process(
    tmp_path: Path, free_port: Callable[[], int]
) -> Iterator[Callable[[], tuple[GatewayProcess, Controller]]]:
    """Factory: a real-time gateway process on vcan0 and a controller peer connected to it."""
    started: list[tuple[GatewayProcess, Controller]] = []

    def start() -> tuple[GatewayProcess, Controller]:
        port = free_port()
        gateway = GatewayProcess(port, tmp_path / f"gateway-{port}.log")
        controller = Controller(port)
        started.append((gateway, controller))
        controller.wait_for_gateway(gateway)
        return gateway, controller

    yield start
    for gateway, controller in started:
        controller.close()
        gateway.stop()
