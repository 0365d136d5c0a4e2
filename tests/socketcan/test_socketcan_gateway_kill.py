"""SIGKILL of the gateway process: the bus goes silent within one cycle (no kernel broadcast
manager task survives it) and the ECU's receiver timeout fires."""

from __future__ import annotations

import os
import time

import pytest
from socketcan_support import CHANNEL, VM_ECU_RULES, VM_TIMEOUT_S, EcuRun, recorded_commands

from gateway.bus import BusConfig, open_bus
from gateway.codec import CanCodec
from sil.virtual_ecu import VirtualEcu

pytestmark = pytest.mark.socketcan
CODEC = CanCodec()
CYCLE_S = 0.05  # ArticulatedCmd in real time (gateway.core.CoreConfig.cmd_cycle_s)


def _bcm_sockets() -> list[str]:
    """One file per open CAN_BCM socket in the whole system (kernel periodic senders)."""
    folder = "/proc/net/can-bcm"
    return sorted(os.listdir(folder)) if os.path.isdir(folder) else []


def test_sigkill_leaves_the_bus_silent_and_the_ecu_times_out(gateway_process, raw_bus):
    monitor = raw_bus(
        can_filters=[
            {"can_id": i, "can_mask": 0x1FFFFFFF, "extended": True} for i in CODEC.gateway_ids
        ]
    )
    ecu_bus = open_bus(BusConfig("socketcan", CHANNEL), (CODEC.cmd.frame_id,))
    try:
        gateway, controller = gateway_process()
        assert _bcm_sockets() == []  # the gateway sends cyclically from its own thread
        ecu = VirtualEcu(ecu_bus, VM_ECU_RULES)
        loop = EcuRun(ecu)
        controller.start(recorded_commands(20))
        loop.run(30.0, until=lambda: "engaged" in loop.states())
        loop.run(0.5)
        assert loop.states()[-1] == "engaged", loop.transitions()
        while monitor.recv(timeout=0) is not None:
            pass  # only what comes after the kill matters
        t_kill = gateway.kill()
        killed_from = len(loop.outputs)
        loop.run(VM_TIMEOUT_S + 1.0)
        after = []
        while (msg := monitor.recv(timeout=0.1)) is not None:
            after.append(msg)
    finally:
        ecu_bus.shutdown()

    late = [m for m in after if m.timestamp > t_kill + CYCLE_S]
    assert late == [], late  # silent within one cycle, and for the whole time after
    assert _bcm_sockets() == []
    outputs = [(now, out) for now, out in loop.outputs[killed_from:]]
    fault = next(((now, out) for now, out in outputs if out.state == "fault"), None)
    assert fault is not None and fault[1].exit_code == "can_timeout", loop.transitions()
    assert (fault[1].omega1, fault[1].omega2) == (0.0, 0.0)
    assert abs(outputs[-1][1].v_f) < abs(fault[1].v_f) or outputs[-1][1].v_f == 0.0  # ramping down
    fault_after = fault[0] - (t_kill - time.time() + time.monotonic() - loop.t0)
    # The receiver timeout after the last frame, one ECU loop cycle late, plus an emulator stall
    # (up to ~0.35 s seen in the VM).
    assert 0.0 < fault_after <= VM_ECU_RULES.timeout_s + CYCLE_S + 0.45, fault_after
