"""The gateway core's ISO 11783 frames where mutation testing found them unguarded: the heartbeat
sequence over many cycles, and one GSC, MSSC and heartbeat per ISO cycle carrying the command."""

from __future__ import annotations

import pytest
from link_frames import CODEC, session_core

from contract import Command
from gateway.frames import GuidanceCommand, Heartbeat, SpeedCommand

TS = 0.1  # lockstep commands, one per ISO cycle (iso_cycle_s = 0.1)


def _iso_frames(steps: int, u: tuple[float, float, float]) -> list[list[object]]:
    core = session_core()
    core.set_alive(0.0, True)
    out = []
    for k in range(steps):
        emission = core.on_command(k * TS, Command(seq=k, t=k * TS, u=u), lockstep=True)
        frames = [CODEC.decode(m) for m in emission.messages]
        out.append([f for f in frames if isinstance(f, GuidanceCommand | SpeedCommand | Heartbeat)])
    return out


def test_heartbeat_runs_251_then_0_to_250_and_wraps_to_0() -> None:
    cycles = _iso_frames(260, (1.0, 0.0, 0.0))
    sequences = [f.sequence for frames in cycles for f in frames if isinstance(f, Heartbeat)]
    assert sequences == [251, *range(251), *range(8)]


@pytest.mark.parametrize(("v_f", "direction"), [(1.2, "forward"), (-0.4, "reverse")])
def test_every_iso_cycle_has_one_gsc_mssc_and_heartbeat(v_f: float, direction: str) -> None:
    for frames in _iso_frames(5, (v_f, 0.05, -0.02)):
        assert sorted(type(f).__name__ for f in frames) == [
            "GuidanceCommand",
            "Heartbeat",
            "SpeedCommand",
        ]
        [speed] = [f for f in frames if isinstance(f, SpeedCommand)]
        assert speed.speed == pytest.approx(abs(v_f), abs=1e-3)
        assert speed.direction == direction
