"""The SIL's ECU per run mode: its counter tolerance follows the cycle the gateway sends at."""

from __future__ import annotations

from sil.runner import SIL_ECU, sil_ecu


def test_the_sil_ecu_tolerates_what_its_timeout_does_in_each_mode() -> None:
    assert sil_ecu("lockstep", 0.1).max_delta_counter == 2
    assert sil_ecu("realtime", 0.1).max_delta_counter == 4  # the gateway's 50 ms cycle
    assert sil_ecu("realtime", 0.1).timeout_s == SIL_ECU.timeout_s == 0.2
    assert sil_ecu("lockstep", 0.1).auto_acknowledge_s == SIL_ECU.auto_acknowledge_s == 0.5
