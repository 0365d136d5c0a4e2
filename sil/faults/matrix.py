"""The fault matrix: every row run into its own folder under `out`, collected in faults.json."""

from __future__ import annotations

import json
import logging
import time
import traceback
from collections.abc import Callable
from pathlib import Path

from sil.faults import rows_components, rows_disk, rows_inputs, rows_link
from sil.faults.acl import access_control_row
from sil.faults.common import Row

log = logging.getLogger("tractor_sil.faults")
RowMaker = Callable[[Path], Row | list[Row]]

ROWS: dict[str, RowMaker] = {
    "controller-killed": rows_components.controller_killed,
    "controller-restarted": lambda out: rows_components.controller_killed(out, restart=True),
    "can-drop-1": lambda out: rows_link.can_drop(out, 0.01),
    "can-drop-5": lambda out: rows_link.can_drop(out, 0.05),
    "can-drop-20": lambda out: rows_link.can_drop(out, 0.20),
    "can-corrupt": rows_link.corrupted_frames,
    "can-delay": rows_link.can_delay,
    "can-bus-lost": rows_link.ecu_bus_lost,
    "nmpc-failure": rows_inputs.nmpc_failure,
    "zenoh-garbage": rows_inputs.zenoh_garbage,
    "gateway-restarted": rows_components.gateway_restarted,
    "fmu-bad-parameter": rows_inputs.fmu_bad_parameter,
    "fmu-bad-input": rows_inputs.fmu_bad_input,
    "output-read-only": rows_disk.output_read_only,
    "output-disk-too-small": rows_disk.output_disk_too_small,
    "output-disk-full": rows_disk.output_disk_full,
    "access-control": access_control_row,
    "zenoh-giant-numbers": rows_components.giant_numbers,
    "zenoh-strangers": rows_components.strangers,
}


def run_matrix(out: Path, only: list[str] | None = None) -> list[Row]:
    rows: list[Row] = []
    for name, make in ROWS.items():
        if only and name not in only:
            continue
        start = time.perf_counter()
        log.info("fault row %s", name)
        try:
            made = make(out / name)
        except Exception as exc:  # a row that crashes is a failed row, with the reason
            made = Row(name, "the row runs", {"error": f"{type(exc).__name__}: {exc}"})
            made.observed["traceback"] = traceback.format_exc(limit=5)
        for row in made if isinstance(made, list) else [made]:
            row.observed["row_wall_s"] = round(time.perf_counter() - start, 1)
            rows.append(row)
            log.info("%s: %s", "PASS" if row.passed else "FAIL", row.fault)
        write(out, rows)
    return rows


def write(out: Path, rows: list[Row]) -> Path:
    path = out / "faults.json"
    path.write_text(json.dumps([r.as_dict() for r in rows], indent=2) + "\n")
    return path
