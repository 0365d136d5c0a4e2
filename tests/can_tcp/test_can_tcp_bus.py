"""Buses in one process through a real hub: delivery, own frames, filters, FD, lifecycle."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator

import can
import pytest

from can_tcp import CanHub, InvalidFrameError, TcpHubBus

RECV_TIMEOUT = 2.0


@pytest.fixture
def hub() -> Iterator[CanHub]:
    with CanHub() as running:
        yield running


@pytest.fixture
def open_bus(hub: CanHub) -> Iterator[Callable[..., can.BusABC]]:
    buses: list[can.BusABC] = []

    def _open(**kwargs: object) -> can.BusABC:
        bus = can.Bus(interface="tcphub", channel=hub.channel, **kwargs)
        buses.append(bus)
        return bus

    yield _open
    for bus in buses:
        bus.shutdown()


def _cmd(counter: int = 0) -> can.Message:
    return can.Message(arbitration_id=0x0CFF101C, data=bytes([0xAA, counter, 1, 2, 3, 4, 5, 6]))


def test_entry_point_makes_the_interface_known(open_bus: Callable[..., can.BusABC]) -> None:
    assert "tcphub" in can.interfaces.VALID_INTERFACES
    bus = open_bus()
    assert isinstance(bus, TcpHubBus)
    assert bus.protocol is can.CanProtocol.CAN_FD


def test_frame_reaches_every_other_bus_but_not_the_sender(
    open_bus: Callable[..., can.BusABC],
) -> None:
    sender, first, second = open_bus(), open_bus(), open_bus()
    sender.send(_cmd(7))
    for receiver in (first, second):
        got = receiver.recv(RECV_TIMEOUT)
        assert got is not None and got.equals(_cmd(7), timestamp_delta=None, check_channel=False)
        assert got.is_rx and got.channel == receiver.channel_info
    assert sender.recv(0.2) is None


def test_timestamp_is_the_senders_wall_clock(open_bus: Callable[..., can.BusABC]) -> None:
    sender, receiver = open_bus(), open_bus()
    before = time.time()
    sender.send(can.Message(arbitration_id=1, timestamp=12.0))
    got = receiver.recv(RECV_TIMEOUT)
    assert got is not None and before <= got.timestamp <= time.time()


def test_own_frames_come_back_when_asked(open_bus: Callable[..., can.BusABC]) -> None:
    sender, receiver = open_bus(receive_own_messages=True), open_bus()
    sender.send(_cmd(1))
    own = sender.recv(RECV_TIMEOUT)
    other = receiver.recv(RECV_TIMEOUT)
    assert own is not None and not own.is_rx
    assert other is not None and other.is_rx and other.timestamp == own.timestamp
    assert receiver.recv(0.1) is None  # exactly one copy each


def test_order_is_preserved(open_bus: Callable[..., can.BusABC]) -> None:
    sender, receiver = open_bus(), open_bus()
    for counter in range(200):
        sender.send(_cmd(counter))
    got = [receiver.recv(RECV_TIMEOUT) for _ in range(200)]
    assert [msg.data[1] for msg in got if msg is not None] == list(range(200))


def test_can_filters_are_applied(open_bus: Callable[..., can.BusABC]) -> None:
    sender = open_bus()
    receiver = open_bus(can_filters=[{"can_id": 0x0CFF1100, "can_mask": 0x1FFFFF00}])
    sender.send(can.Message(arbitration_id=0x0CFF101C))
    sender.send(can.Message(arbitration_id=0x0CFF11F0, data=b"\x01"))
    got = receiver.recv(RECV_TIMEOUT)
    assert got is not None and got.arbitration_id == 0x0CFF11F0
    assert receiver.recv(0.2) is None


def test_fd_remote_and_error_frames_pass_unchanged(open_bus: Callable[..., can.BusABC]) -> None:
    sender, receiver = open_bus(), open_bus()
    frames = [
        can.Message(arbitration_id=0x7FF, is_extended_id=False, is_fd=True, data=bytes(range(64))),
        can.Message(
            arbitration_id=0x1FFFFFFF,
            is_fd=True,
            bitrate_switch=True,
            error_state_indicator=True,
            data=bytes(12),
        ),
        can.Message(arbitration_id=0x100, is_extended_id=False, is_remote_frame=True, dlc=4),
        can.Message(arbitration_id=0x4, is_error_frame=True, data=bytes(8)),
    ]
    for msg in frames:
        sender.send(msg)
    for msg in frames:
        got = receiver.recv(RECV_TIMEOUT)
        assert got is not None
        assert got.equals(msg, timestamp_delta=None, check_channel=False), (got, msg)
        assert got.dlc == msg.dlc


def test_invalid_frame_is_refused_and_nothing_is_sent(open_bus: Callable[..., can.BusABC]) -> None:
    sender, receiver = open_bus(), open_bus()
    with pytest.raises(InvalidFrameError, match="standard"):
        sender.send(can.Message(arbitration_id=0x800, is_extended_id=False))
    with pytest.raises(can.CanError, match="dlc 3"):
        sender.send(can.Message(arbitration_id=1, data=b"\x01", dlc=3, check=False))
    assert receiver.recv(0.2) is None
    sender.send(_cmd())  # the bus is still usable
    assert receiver.recv(RECV_TIMEOUT) is not None


def test_shutdown_is_idempotent_and_closes_the_bus(open_bus: Callable[..., can.BusABC]) -> None:
    bus = open_bus()
    bus.shutdown()
    bus.shutdown()
    with pytest.raises(can.CanOperationError, match="shut down"):
        bus.send(_cmd())
    with pytest.raises(can.CanOperationError, match="shut down"):
        bus.recv(0.1)


def test_stopping_the_hub_is_reported_not_hidden(hub: CanHub) -> None:
    with can.Bus(interface="tcphub", channel=hub.channel) as bus:
        hub.stop()
        hub.stop()
        with pytest.raises(can.CanOperationError, match="closed the connection"):
            bus.recv(RECV_TIMEOUT)
        with pytest.raises(can.CanOperationError):
            bus.send(_cmd())


def test_no_hub_means_a_clear_init_error(free_port: Callable[[], int]) -> None:
    with pytest.raises(can.CanInitializationError, match="no CAN hub listens"):
        can.Bus(interface="tcphub", channel=f"127.0.0.1:{free_port()}")


@pytest.mark.parametrize(
    ("channel", "match"),
    [
        ("10.0.0.1:29536", "not loopback"),
        ("127.0.0.1:0", "port must be"),
        ("127.0.0.1:http", "not a number"),
        ("", "HOST:PORT"),
    ],
)
def test_bad_channels_are_refused(channel: str, match: str) -> None:
    with pytest.raises(can.CanInitializationError, match=match):
        can.Bus(interface="tcphub", channel=channel)


def test_hub_refuses_non_loopback_bind() -> None:
    with pytest.raises(ValueError, match="not loopback"):
        CanHub(29536, host="0.0.0.0")


def test_auto_hub_starts_once_and_serves_others(free_port: Callable[[], int]) -> None:
    channel = f"127.0.0.1:{free_port()}"
    with (
        can.Bus(interface="tcphub", channel=channel, hub="auto") as owner,
        can.Bus(interface="tcphub", channel=channel, hub="auto") as other,
    ):
        assert isinstance(owner, TcpHubBus) and owner.owns_hub
        assert isinstance(other, TcpHubBus) and not other.owns_hub
        other.send(_cmd(3))
        got = owner.recv(RECV_TIMEOUT)
        assert got is not None and got.data[1] == 3
    with pytest.raises(can.CanInitializationError):  # the hub went with its owner
        can.Bus(interface="tcphub", channel=channel)


def test_notifier_works_on_the_bus(open_bus: Callable[..., can.BusABC]) -> None:
    sender, receiver = open_bus(), open_bus()
    reader = can.BufferedReader()
    notifier = can.Notifier(receiver, [reader], timeout=0.05)
    try:
        sender.send(_cmd(9))
        got = reader.get_message(RECV_TIMEOUT)
        assert got is not None and got.data[1] == 9
    finally:
        notifier.stop()
