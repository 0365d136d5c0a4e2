"""CAN link faults injected into a running loop (inline, lockstep, real FMU/Zenoh/python-can)."""

from __future__ import annotations

from pathlib import Path

import pytest

from sil.faults import rows_link


def test_one_percent_drop_keeps_tracking_without_false_disengage(tmp_path: Path) -> None:
    row = rows_link.can_drop(tmp_path, 0.01, steps=120)
    assert row.observed["dropped_tx"] > 0, row.observed
    assert row.passed, row.observed


def test_twenty_percent_drop_degrades_but_only_disengages_by_rule(tmp_path: Path) -> None:
    row = rows_link.can_drop(tmp_path, 0.20, steps=80)
    assert row.observed["dropped_tx"] > 20
    assert row.passed, row.observed


def test_corrupted_replayed_repeated_and_jumping_frames_are_never_applied(tmp_path: Path) -> None:
    rows = rows_link.corrupted_frames(
        tmp_path, steps=110
    )  # the 4th kind is frame 56: margin for missed deadlines
    assert [r.observed["injected"] > 0 for r in rows] == [True] * 4
    for row in rows:
        assert row.observed["applied"] == 0 and row.passed, (row.fault, row.observed)


def test_a_failing_ecu_bus_ends_the_run_in_can_timeout_with_outputs(tmp_path: Path) -> None:
    row = rows_link.ecu_bus_lost(tmp_path, at=20, steps=80)
    assert row.observed["receive_errors"] > 0, row.observed
    assert row.passed, row.observed


@pytest.mark.slow
def test_delay_and_jitter_never_apply_a_stale_command(tmp_path: Path) -> None:
    row = rows_link.can_delay(tmp_path, steps=80)
    assert row.passed, row.observed
