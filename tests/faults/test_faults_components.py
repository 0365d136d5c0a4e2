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


def test_giant_numbers_mid_run_kill_no_worker(tmp_path: Path) -> None:
    row = rows_components.giant_numbers(tmp_path, steps=45, at=12)
    assert row.observed["exit_reason"] == "completed", row.observed
    assert row.observed["commands_missing"] == 0, row.observed
    assert "too large" in row.observed["config_errors"][0], row.observed
    assert row.passed, row.observed


def test_strangers_have_no_peer_no_reply_no_effect(tmp_path: Path) -> None:
    row = rows_components.strangers(tmp_path, steps=40)
    assert row.observed["stranger_peers"] == 0 and row.observed["stranger_replies"] == 0
    assert row.passed, row.observed
