"""Real-time mode: the plant is paced by the wall clock and never waits for the controller."""

from __future__ import annotations

from pathlib import Path

from sil.runner import RunConfig, run_sil

STEPS = 40  # 4 s of wall time


def test_realtime_run_is_paced_by_the_wall_clock(tmp_path: Path) -> None:
    metrics = run_sil(
        RunConfig(out=tmp_path / "rt", mode="realtime", steps=STEPS, progress=False)
    ).metrics
    assert metrics["exit"]["reason"] == "completed"
    assert 0.9 <= metrics["timing"]["realtime_factor"] <= 1.05
    link = metrics["link"]
    # The gateway sends ArticulatedCmd every 50 ms on its own clock: about two per plant step.
    assert link["frames_received"] >= 1.5 * STEPS and link["frames_rejected"] == 0
    assert metrics["tracking"]["world"]["ey_straight_mid_max"] < 0.01
