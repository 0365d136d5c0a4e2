"""Plant + virtual ECU + gateway process over vcan0, commands from a recorded sequence on Zenoh
loopback; and the same loop under foreign traffic (other IDs, error, remote and CAN FD frames,
a flood at full 250 kbit/s bus load), which must not reach the gateway's Python."""

from __future__ import annotations

import itertools
import subprocess

import can
import pytest
from socketcan_support import (
    CHANNEL,
    VM_ECU_RULES,
    VM_TIMEOUT_S,
    Controller,
    EcuRun,
    filter_matches,
    recorded_commands,
    wait_for,
)

from gateway.bus import BusConfig, open_bus
from gateway.codec import CanCodec
from gateway.frames import ArticulatedState
from sil.fmu_plant import FmuPlant
from sil.virtual_ecu import VirtualEcu

pytestmark = pytest.mark.socketcan
CODEC = CanCodec()
COMMANDS = recorded_commands(40)


@pytest.fixture
def ecu():
    bus = open_bus(BusConfig("socketcan", CHANNEL), (CODEC.cmd.frame_id,))
    yield VirtualEcu(bus, VM_ECU_RULES)
    bus.shutdown()


def test_plant_ecu_gateway_loop_over_vcan(gateway_process, ecu):
    gateway, controller = gateway_process()
    with FmuPlant() as plant:
        loop = EcuRun(ecu, plant)
        loop.run(0.3)
        controller.start(COMMANDS)
        loop.run(30.0, until=lambda: "engaged" in loop.states())
        loop.run(2.0)  # engaged: the commands drive the plant
        controller.stop_commands()
        loop.run(VM_TIMEOUT_S + 1.0)  # the gateway sends off (command_timeout): the ECU disengages
        x = plant.state()
    gateway.check_running()

    states = loop.states()
    engaged = [out for _, out in loop.outputs if out.engaged]
    assert states[0] == "off" and len(engaged) >= 20, loop.transitions()
    assert states[-1] == "off" and loop.outputs[-1][1].exit_code == "remote_command_timeout"
    assert ecu.counts.frames_rejected == 0 and ecu.counts.frames_applied > 0
    applied = {(round(o.v_f, 3), round(o.omega1, 4), round(o.omega2, 4)) for o in engaged}
    assert applied <= set(COMMANDS), applied - set(COMMANDS)  # exactly the recorded values
    assert x[0] > 1.0 and x[3] != 0.0 and x[5] != 0.0  # it drove and steered
    # The gateway decoded our ArticulatedState frames and published them on Zenoh (one ecu/status
    # per frame; in the VM the gateway may still be working through the last ones).
    sent = ecu.counts.state_frames_sent
    wait_for(lambda: _status_count(controller) >= sent - 2, 10.0, "ecu/status of the last frames")
    status = controller.last_status()
    assert status.state == "off" and status.exit_code == "remote_command_timeout"
    assert status.gamma == pytest.approx(x[3], abs=1e-4) and status.phi == pytest.approx(
        x[5], abs=1e-4
    )
    assert status.frames_rejected == 0 and status.frames_ok >= ecu.counts.state_frames_sent - 2


def _status_count(controller: Controller) -> int:
    """ArticulatedState frames the gateway has accepted (one ecu/status each, numbered) and
    frames it rejected, as its last ecu/status says."""
    status = controller.last_status()
    return -1 if status is None else status.seq + status.frames_rejected


def _foreign_frames() -> list[can.Message]:
    """Everything a shared tractor bus may carry that is not for the gateway."""
    state_id = CODEC.state.frame_id
    return [
        can.Message(arbitration_id=0x123, data=b"\x01\x02", is_extended_id=False),
        can.Message(arbitration_id=state_id & 0x7FF, data=bytes(8), is_extended_id=False),
        can.Message(arbitration_id=state_id ^ 1, data=bytes(8)),  # 1 bit off our ID
        can.Message(arbitration_id=0x18FEF100, data=bytes(8)),  # J1939 CCVS
        can.Message(arbitration_id=0x004, is_error_frame=True, data=bytes(8), is_extended_id=False),
        can.Message(arbitration_id=state_id, data=bytes(64), is_fd=True, bitrate_switch=True),
    ]


def test_foreign_traffic_and_a_flood_do_not_reach_or_disturb_the_gateway(
    gateway_process, ecu, raw_bus
):
    gateway, controller = gateway_process()
    loop = EcuRun(ecu)
    loop.run(0.3)
    controller.start(COMMANDS)
    loop.run(30.0, until=lambda: "engaged" in loop.states())
    foreign = raw_bus(fd=True)
    frames = _foreign_frames()
    engaged_from = len(loop.outputs)
    loop.run(2.0, each_cycle=lambda: [foreign.send(m) for m in frames])
    foreign_phase = loop.outputs[engaged_from:]
    # Then 250 frames/s of random 29-bit IDs for 1.6 s (cangen): an eighth of a 250 kbit/s bus
    # at full load. The VM emulates the CPU, so the flood also starves this test's ECU loop;
    # here only what reaches Python and the E2E stream's continuity are asserted.
    flood = subprocess.Popen(["cangen", CHANNEL, "-e", "-g", "4", "-n", "400", "-L", "8"])
    loop.run(2.0, each_cycle=lambda: [foreign.send(m) for m in frames])
    assert flood.wait(timeout=30) == 0
    controller.stop_commands()
    sent = ecu.counts.state_frames_sent
    wait_for(lambda: _status_count(controller) >= sent, 10.0, "ecu/status of the last frames")
    gateway.check_running()

    steps = [b - a for (a, _), (b, _) in itertools.pairwise(foreign_phase)]
    assert {out.state for _, out in foreign_phase} == {"engaged"}, (
        loop.transitions(),
        max(steps),
        gateway.log()[-4000:],
    )
    assert ecu.counts.frames_rejected == 0  # no bad CRC, repeated or jumping counter, all along
    status = controller.last_status()
    # The gateway's Python received exactly our frames: no error, FD or foreign frame got
    # through the kernel filter (each would be counted, as rejected). The last ecu/status went
    # out on the last ArticulatedState, before the EcuSession the ECU sends after each one.
    ours = ecu.counts.state_frames_sent + ecu.counts.session_frames_sent - 1
    assert status.seq == ecu.counts.state_frames_sent, status
    assert (status.frames_ok, status.frames_rejected) == (ours, 0), (status, ecu.counts)
    assert filter_matches(CODEC.state.frame_id)  # the filter sits in the kernel (CAN_RAW_FILTER)


def test_open_bus_on_socketcan_returns_only_data_frames_with_the_ids_asked_for(raw_bus):
    """Kernel filters (CAN_RAW_FILTER) of gateway.bus.open_bus: error frames, remote frames with
    our ID, CAN FD frames with our ID and other IDs never reach recv()."""
    state_id = CODEC.state.frame_id
    rx = open_bus(BusConfig("socketcan", CHANNEL), (state_id,))
    try:
        sender = raw_bus(fd=True)
        for msg in [
            *_foreign_frames(),
            can.Message(arbitration_id=state_id, is_remote_frame=True, dlc=8),
        ]:
            sender.send(msg)
        ours = CODEC.encode(ArticulatedState("off", "none", 0.0, 0.0, 0.0)).message
        sender.send(ours)
        got = []
        while (msg := rx.recv(timeout=1.0)) is not None:
            got.append(msg)
        assert [(m.arbitration_id, bytes(m.data), m.is_remote_frame) for m in got] == [
            (state_id, bytes(ours.data), False)
        ], got
    finally:
        rx.shutdown()
