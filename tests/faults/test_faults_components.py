"""Killing and restarting the controller and the gateway child processes in a running loop."""

from __future__ import annotations

from pathlib import Path

import pytest

from sil.faults import rows_components


def test_controller_killed_gateway_sends_off_and_the_vehicle_stops(tmp_path: Path) -> None:
    row = rows_components.controller_killed(tmp_path, kill_step=30)
    assert row.observed["off_frame_after_ms"] <= 250, row.observed
    assert row.passed, row.observed


def test_gateway_restarted_ecu_times_out_and_reengages_on_a_fresh_sequence(tmp_path: Path) -> None:
    row = rows_components.gateway_restarted(tmp_path, kill_step=30)
    assert row.observed["ecu_exit_code"] == "can_timeout"
    assert row.passed, row.observed


@pytest.mark.slow
def test_controller_restarted_mid_turn(tmp_path: Path) -> None:
    row = rows_components.controller_killed(tmp_path, restart=True)
    assert row.passed, row.observed
