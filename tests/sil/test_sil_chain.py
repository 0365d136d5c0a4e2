"""The whole chain, for real: FMU (fmpy) -> Zenoh -> NMPC service -> Zenoh -> gateway -> CAN
(python-can virtual bus, DBC, E2E) -> virtual ECU -> FMU, through the first headland turn."""

from __future__ import annotations

import json
from pathlib import Path

import can
import numpy as np
import pytest
from mcap.reader import make_reader

from controller.config import NmpcConfig
from controller.model import STATE_NAMES
from controller.reference import scenario_reference
from sil.closed_loop import run_closed_loop, start_state
from sil.fmu_plant import FmuPlant
from sil.runner import RunConfig, RunError, run_sil

FIRST_TURN_STEPS = 340  # row 1 (40 m at 1.92 m/s) plus the first R = 5 m semicircle
CHAIN_GAP_M = 0.25e-3  # measured: 0.199 mm at most, from the first step on


@pytest.fixture(scope="module")
def first_turn(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    out = tmp_path_factory.mktemp("sil") / "run"
    config = RunConfig(  # the paper's formulation: its bands are time-indexed
        out=out, solver="fast", steps=FIRST_TURN_STEPS, progress=False, reference="time"
    )
    result = run_sil(config)
    return result.metrics, out


def test_first_turn_within_the_paper_bands(first_turn: tuple[dict, Path]) -> None:
    metrics, _ = first_turn
    world = metrics["tracking"]["world"]
    assert world["ey_straight_mid_max"] < 0.01
    assert world["ey_turn_max"] < 0.12
    assert world["ex_max_settled"] < 0.16
    assert metrics["exit"] == {
        "reason": "completed",
        "ecu_state": "engaged",
        "ecu_exit_code": "none",
    }


def test_every_command_crossed_the_can_link(first_turn: tuple[dict, Path]) -> None:
    metrics, _ = first_turn
    link = metrics["link"]
    assert metrics["steps"] == FIRST_TURN_STEPS
    assert link["commands_missing"] == 0 and link["deadline_misses"] == 0
    assert link["frames_rejected"] == 0
    # One ArticulatedCmd per step reaches the ECU (plus the engage handshake's).
    assert FIRST_TURN_STEPS <= link["frames_received"] <= FIRST_TURN_STEPS + 5
    assert link["frames_sent"] >= 4 * FIRST_TURN_STEPS  # Cmd, GSC, MSSC, heartbeat each step
    engagement = metrics["engagement"]  # lockstep: engaged before step 0 applies, never left
    assert engagement["first_engaged_s"] == 0.0
    assert engagement["engaged_fraction"] == 1.0 and engagement["disengagements"] == []


def test_outputs_of_a_run(first_turn: tuple[dict, Path]) -> None:
    metrics, out = first_turn
    assert json.loads((out / "metrics.json").read_text()) == metrics
    with can.LogReader(out / "can.log") as frames:
        ids = {m.arbitration_id for m in frames}
    assert {0x0CFF101C, 0x0CFF11F0, 0x0CAD131C, 0x0CFD431C, 0x0CF0E41C} <= ids
    blf = list(can.BLFReader(out / "can.blf"))
    assert len(blf) == metrics["link"]["frames_on_bus"]
    with (out / "run.mcap").open("rb") as fh:
        topics = {channel.topic for _, channel, _ in make_reader(fh).iter_messages()}
    assert {"plant/state", "nmpc/cmd", "nmpc/plan", "ecu/status", "can/ArticulatedCmd"} <= topics


def test_matches_the_in_process_closed_loop(first_turn: tuple[dict, Path]) -> None:
    """Same NMPC, same FMU, no middleware: the chain differs only by the CAN quantisation of the
    inputs (1e-3 m/s, 1e-4 rad/s). Measured: trailer paths 0.199 mm apart at most, start included."""
    _, out = first_turn
    config = NmpcConfig(solver="fast", reference="time")
    reference = scenario_reference("paper-field", config.Ts)
    x0 = start_state(config, reference)
    with FmuPlant(initial=dict(zip(STATE_NAMES, x0, strict=True))) as plant:
        direct = run_closed_loop(config, reference, plant, steps=FIRST_TURN_STEPS).arrays()
    chain = np.load(out / "trajectory.npz")
    gap = np.hypot(*(chain["state"][:, :2] - direct["state"][:, :2]).T)
    assert len(gap) == FIRST_TURN_STEPS
    assert gap.max() < CHAIN_GAP_M, f"chain vs in-process trailer paths differ by {gap.max():.2e} m"


def test_unwritable_output_is_refused_before_the_run(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(RunError, match="not writable"):
        run_sil(RunConfig(out=blocker / "run", steps=5, progress=False))
