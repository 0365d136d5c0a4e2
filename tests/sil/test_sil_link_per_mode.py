"""The SIL's link per run mode: the ECU's counter tolerance follows the cycle the gateway sends
at, and the profile's frame loss is drawn per frame stream in real time."""

from __future__ import annotations

import uuid

import can
import pytest

from sil.realism import realistic
from sil.runner import SIL_ECU, RunHooks, _gateway_bus_wrapper, sil_ecu


def test_the_sil_ecu_tolerates_what_its_timeout_does_in_each_mode() -> None:
    assert sil_ecu("lockstep", 0.1).max_delta_counter == 2
    assert sil_ecu("realtime", 0.1).max_delta_counter == 4  # the gateway's 50 ms cycle
    assert sil_ecu("realtime", 0.1).timeout_s == SIL_ECU.timeout_s == 0.2
    assert sil_ecu("lockstep", 0.1).auto_acknowledge_s == SIL_ECU.auto_acknowledge_s == 0.5


@pytest.mark.parametrize(("mode", "per_frame"), [("realtime", True), ("lockstep", False)])
def test_the_profile_loss_is_per_frame_stream_in_real_time_only(mode: str, per_frame: bool) -> None:
    wrap = _gateway_bus_wrapper(RunHooks(), realistic(), mode)
    assert wrap is not None
    with can.Bus(interface="virtual", channel=f"mode-{uuid.uuid4().hex[:8]}") as inner:
        bus = wrap(inner)
        assert (bus.drop_p, bus.drop_rx_p, bus.seed, bus.per_frame) == (0.01, 0.01, 7, per_frame)
        bus.shutdown()
