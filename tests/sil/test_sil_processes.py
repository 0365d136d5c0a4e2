"""The three components in three processes: controller and gateway are `tractor-sil` child
processes, the plant (FMU + virtual ECU) is this one; CAN crosses processes over the tcphub."""

from __future__ import annotations

from pathlib import Path

from sil.runner import RunConfig, run_sil

STEPS = 80


def test_three_processes_close_the_loop(tmp_path: Path) -> None:
    config = RunConfig(out=tmp_path / "run", layout="processes", steps=STEPS, progress=False)
    metrics = run_sil(config).metrics
    assert metrics["exit"]["reason"] == "completed"
    assert metrics["steps"] == STEPS
    link = metrics["link"]
    assert link["commands_missing"] == 0 and link["deadline_misses"] == 0
    assert link["frames_rejected"] == 0 and link["frames_received"] >= STEPS
    # counts reported by the gateway process itself, through its acks
    assert link["gateway"]["commands_received"] == STEPS
    world = metrics["tracking"]["world"]
    assert world["ey_straight_mid_max"] < 0.01 and world["ex_max_settled"] < 0.16
