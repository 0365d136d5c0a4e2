"""The gateway core where mutation testing found it unguarded: the ISO 11783 heartbeat sequence
over many cycles, one GSC, MSSC and heartbeat per ISO cycle carrying the command, an immutable
config, and the ECU timeout of an ECU heard only by its session frame."""

from __future__ import annotations

import dataclasses

import pytest
from link_frames import CODEC, EcuFrames, commands_in, session_core

from contract import Command
from gateway.core import CoreConfig
from gateway.frames import NO_SESSION, GuidanceCommand, Heartbeat, SpeedCommand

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


def test_core_config_is_immutable() -> None:
    config = CoreConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.command_timeout_s = 10.0  # type: ignore[misc]


def test_an_ecu_heard_only_by_its_session_times_out_once() -> None:
    """No ArticulatedState yet, only EcuSession: its silence is an ECU timeout all the same."""
    core = session_core(CoreConfig(ecu_timeout_s=0.5))
    assert core.ecu is None and core.session != NO_SESSION
    core.cycle(0.4)
    assert core.counts.ecu_timeouts == 0
    core.cycle(0.6)
    core.cycle(0.7)
    assert core.session == NO_SESSION and core.counts.ecu_timeouts == 1
    assert "no valid frame from the ECU for 0.5 s" in core.last_error


def test_only_a_new_session_token_is_an_ecu_restart() -> None:
    ecu = EcuFrames()
    core = session_core(ecu=ecu)
    core.on_frame(0.05, ecu.session())  # the same token again: nothing happened
    assert core.last_error in (None, "") and core.counts.ecu_sessions == 1
    ecu.token = 0x0BADF00D  # the ECU restarted (its counters go on)
    core.on_frame(0.1, ecu.session())
    assert core.session == 0x0BADF00D and core.counts.ecu_sessions == 2
    assert "ECU announced a new session" in core.last_error


def test_a_lockstep_command_on_time_is_no_deadline_miss_a_late_one_is() -> None:
    core = session_core()
    core.set_alive(0.0, True)
    core.on_command(0.0, Command(seq=0, t=0.0, u=(1.0, 0.0, 0.0)), lockstep=True)
    core.on_command(0.1, Command(seq=1, t=0.1, u=(1.0, 0.0, 0.0)), lockstep=True)
    assert core.counts.deadline_misses == 0
    core.on_command(0.25, Command(seq=2, t=0.2, u=(1.0, 0.0, 0.0)), lockstep=True)  # 50 ms late
    assert core.counts.deadline_misses == 1


def test_off_frames_are_counted_and_only_they() -> None:
    core = session_core()
    core.set_alive(0.0, True)
    emissions = [core.on_command(0.0, Command(seq=0, t=0.0, u=(1.0, 0.0, 0.0)), lockstep=True)]
    assert [f.mode for f in commands_in(emissions[0])] == ["off", "armed", "engaged"]
    assert core.counts.off_frames == 1
    emissions.append(core.set_alive(0.1, False))  # the controller is gone: off at once
    emissions += [core.cycle(0.05 * k) for k in range(3, 7)]
    modes = [f.mode for e in emissions for f in commands_in(e)]
    assert modes.count("off") == core.counts.off_frames >= 3, modes


def test_after_an_ecu_silence_its_counters_start_afresh() -> None:
    """A rebooted ECU counts from 0 again: after its timeout the gateway resyncs, not refuses."""
    ecu = EcuFrames()
    core = session_core(CoreConfig(ecu_timeout_s=0.5), ecu=ecu)
    for k in range(1, 6):
        core.on_frame(0.05 * k, ecu.state("off"))
    rebooted = EcuFrames()  # counters from 0: a jump backwards from the old ECU's 5
    core.on_frame(1.5, rebooted.state("off"))
    assert core.ecu is not None and core.counts.state_rejected == 0, core.last_error
