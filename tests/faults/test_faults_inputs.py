"""Solver failures, Zenoh garbage, bad FMU input, and the output folder, in running loops."""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import pytest

from sil.faults import rows_disk, rows_inputs
from sil.faults.acl import access_control_row


def test_solver_failures_give_fallback_then_a_controlled_stop(tmp_path: Path) -> None:
    transient, persistent = rows_inputs.nmpc_failure(tmp_path, steps=90)
    assert transient.passed, transient.observed
    assert persistent.passed, persistent.observed
    # timing.failures counts this run's non-tracking commands (fallbacks, then the stop)
    with (tmp_path / "trajectory.csv").open() as file:
        modes = [row["mode"] for row in csv.DictReader(file)]
    non_track = sum(mode not in ("track", "missing") for mode in modes)
    assert non_track >= len(rows_inputs.TRANSIENT_CALLS) + 5, modes
    assert json.loads((tmp_path / "metrics.json").read_text())["timing"]["failures"] == non_track


def test_garbage_zenoh_payloads_are_rejected_and_the_loop_keeps_running(tmp_path: Path) -> None:
    row = rows_inputs.zenoh_garbage(tmp_path, steps=45, at_step=20)
    assert row.passed, row.observed


def test_fmu_errors_are_clear_and_keep_partial_outputs(tmp_path: Path) -> None:
    assert rows_inputs.fmu_bad_parameter(tmp_path / "p").passed
    row = rows_inputs.fmu_bad_input(tmp_path / "i", at=15)
    assert row.passed, row.observed


@pytest.mark.skipif(os.geteuid() != 0, reason="a private tmpfs needs root (unshare -m)")
def test_read_only_and_full_output_folders(tmp_path: Path) -> None:
    row = rows_disk.output_read_only(tmp_path)
    assert row.passed, row.observed
    row = rows_disk.output_disk_too_small(tmp_path, steps=120)
    assert row.passed, row.observed
    row = rows_disk.output_disk_full(tmp_path, steps=120)
    assert row.passed, row.observed


def test_access_control_keeps_another_sessions_commands_off_the_bus() -> None:
    row = access_control_row()
    assert row.observed["control_without_acl_rogue_frames"] > 0  # the check can fail
    assert row.passed, row.observed
