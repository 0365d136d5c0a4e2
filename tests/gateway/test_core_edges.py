"""Gateway core edges the full mutation run of gateway/core.py found untested: the ECU link's
frame counts in EcuStatus, which command an emission carries, the stale-stream log line, one
handshake step per real-time cycle, a clamped command counted once, the config's limits."""

from __future__ import annotations

import logging

import can
import pytest
from link_frames import CODEC, EcuFrames, commands_in, session_core

from contract import Command
from gateway.core import CoreConfig, GatewayCore
from gateway.e2e import profile2_crc
from gateway.frames import NO_SESSION, ArticulatedState, GuidanceCommand, SpeedCommand

STATE_RAW = {
    "AliveCounter": 3,
    "EngagementState": 0,
    "ExitCode": 0,
    "FrontSpeed": 0,
    "Articulation": 15709,  # one raw unit beyond the DBC's 1.5708 rad, under a valid CRC
    "SteerAngle": 0,
    "CRC": 0,
}


def _out_of_range_state() -> can.Message:
    raw = dict(STATE_RAW)
    draft = CODEC.state.encode(raw, scaling=False, strict=False)
    raw["CRC"] = profile2_crc(draft, CODEC.data_id(CODEC.state))
    data = CODEC.state.encode(raw, scaling=False, strict=False)
    return can.Message(arbitration_id=CODEC.state.frame_id, data=data)


def _bad_crc_state() -> can.Message:
    good = CODEC.encode(ArticulatedState("off", "none", 0.0, 0.0, 0.0, counter=9)).message
    data = bytearray(good.data)
    data[3] ^= 0x01
    return can.Message(arbitration_id=good.arbitration_id, data=bytes(data))


def test_ecu_status_counts_rejected_ecu_frames_and_not_foreign_ones() -> None:
    """5 frames: the session, a foreign one, a bad CRC, an out-of-range value, a valid state."""
    ecu = EcuFrames()
    core = session_core(ecu=ecu)
    core.on_frame(0.01, can.Message(arbitration_id=0x123, data=bytes(8)))  # not ours: ignored
    assert core.counts.frames_rejected == 0
    core.on_frame(0.02, _bad_crc_state())
    assert core.counts.frames_rejected == 1
    core.on_frame(0.03, _out_of_range_state())
    status = core.on_frame(0.04, ecu.state("off"))
    assert (core.counts.frames_received, core.counts.frames_rejected) == (5, 2)
    assert (status.frames_ok, status.frames_rejected) == (3, 2)
    assert core.counts.state_rejected == 2


def test_off_frames_sent_with_a_fresh_command_carry_no_command() -> None:
    """No ECU session yet: the command is accepted but the frames are "off", not its values."""
    core = GatewayCore()
    core.set_alive(0.0, True)
    emission = core.on_command(0.0, Command(seq=1, t=0.0, u=(1.0, 0.0, 0.0)), lockstep=True)
    assert [f.mode for f in commands_in(emission, 0)] == ["off"]
    assert emission.command_seq is None and core.counts.commands_rejected == 0


def test_a_stream_gone_stale_by_age_logs_its_last_command_and_age(caplog) -> None:
    core = session_core()
    core.set_alive(0.0, True)
    with caplog.at_level(logging.WARNING, logger="gateway.core"):
        core.on_tick(0.0)  # before any command: not a stream going stale
        assert "stale" not in caplog.text
        core.on_command(0.0, Command(seq=7, t=0.0, u=(1.0, 0.0, 0.0)), lockstep=True)
        core.on_tick(0.5)
    [line] = [r.getMessage() for r in caplog.records if "stale" in r.getMessage()]
    assert "last seq 7 0.500 s old, limit 0.2 s" in line and "command_timeout" in line


def test_a_new_core_logs_no_stale_stream_before_it_ever_had_one(caplog) -> None:
    with caplog.at_level(logging.WARNING, logger="gateway.core"):
        core = session_core()
        core.cycle(0.0)
        core.on_tick(0.1)
    assert "stale" not in caplog.text


def test_a_real_time_cycle_sends_one_articulated_cmd_one_handshake_step() -> None:
    core = session_core()
    core.set_alive(0.0, True)
    core.on_command(0.0, Command(seq=1, t=0.0, u=(1.0, 0.0, 0.0)), lockstep=False)
    modes = [[f.mode for f in commands_in(core.cycle(0.05 * i))] for i in range(4)]
    assert modes == [["off"], ["armed"], ["engaged"], ["engaged"]]


def test_a_clamped_command_is_counted_once_however_many_cycles_carry_it() -> None:
    core = session_core(CoreConfig(command_timeout_s=1.0))
    core.set_alive(0.0, True)
    core.on_command(0.0, Command(seq=1, t=0.0, u=(99.0, 0.0, 0.0)), lockstep=False)
    carried = [core.cycle(0.05 * i).command_seq for i in range(8)]
    assert carried.count(1) >= 5  # engaged from the third cycle on, every cycle carries it
    assert core.counts.clamped == 1


def test_a_command_exactly_the_timeout_ahead_of_the_clock_is_accepted() -> None:
    core = session_core()
    core.set_alive(0.0, True)
    core.on_command(1.0, Command(seq=1, t=1.0 + 0.2, u=(1.0, 0.0, 0.0)), lockstep=True)
    assert core.counts.commands_rejected == 0
    core.on_command(1.0, Command(seq=2, t=1.0 + 0.2 + 1e-6, u=(1.0, 0.0, 0.0)), lockstep=True)
    assert core.counts.commands_rejected == 1 and "future-dated" in core.last_error


LIMITS = {  # option: (accepted at its limits, refused just beyond)
    "command_timeout_s": ((1e-6, 2.0), (0.0, 2.0 + 1e-9)),
    "cmd_cycle_s": ((0.02, 0.075), (0.02 - 1e-9, 0.075 + 1e-9)),
    "iso_cycle_s": ((1e-6, 1.0), (0.0, 1.0 + 1e-9)),
    "speed_limit": ((1e-6, 30.0), (0.0, 30.0 + 1e-9)),
    "reengage_holdoff_s": ((0.0, 5.0), (-1e-9, 5.0 + 1e-9)),
    "ecu_timeout_s": ((1e-6, 5.0), (0.0, 5.0 + 1e-9)),
}


@pytest.mark.parametrize("name", sorted(LIMITS))
def test_every_core_option_is_accepted_at_its_limits_and_refused_beyond(name: str) -> None:
    accepted, refused = LIMITS[name]
    for value in accepted:
        assert getattr(CoreConfig(**{name: value}), name) == value
    for value in refused:
        with pytest.raises(ValueError, match=name):
            CoreConfig(**{name: value})


def _iso(emission: object) -> dict[str, object]:
    frames = [CODEC.decode(m) for m in emission.messages]  # type: ignore[attr-defined]
    return {type(f).__name__: f for f in frames if isinstance(f, SpeedCommand | GuidanceCommand)}


def test_only_engaged_cycles_carry_the_command_in_frames_and_iso_speed() -> None:
    """ISO frames every cycle: off and armed carry no command and 0 m/s, engaged both."""
    core = session_core(CoreConfig(iso_cycle_s=0.05))
    core.set_alive(0.0, True)
    core.on_command(0.0, Command(seq=1, t=0.0, u=(0.5, 0.0, 0.0)), lockstep=False)
    emissions = [core.cycle(0.05 * i) for i in range(3)]
    assert [e.command_seq for e in emissions] == [None, None, 1]
    speeds = [_iso(e)["SpeedCommand"] for e in emissions]
    assert [s.speed for s in speeds] == pytest.approx([0.0, 0.0, 0.5], abs=1e-3)
    assert speeds[2].direction == "forward"  # 0.5 m/s: forward (not "below 1 m/s")


def test_the_first_gsc_before_any_command_asks_for_no_curvature() -> None:
    assert _iso(session_core().cycle(0.0))["GuidanceCommand"].curvature == 0.0


def test_stale_off_frames_in_lockstep_keep_the_iso_frames_going() -> None:
    core = session_core()
    core.set_alive(0.0, True)
    core.on_command(0.0, Command(seq=1, t=0.0, u=(1.0, 0.0, 0.0)), lockstep=True)
    stale = core.on_tick(0.5)
    assert [f.mode for f in commands_in(stale)] == ["off"]
    assert _iso(stale)["SpeedCommand"].speed == 0.0


def test_a_command_not_clamped_is_never_counted_as_clamped() -> None:
    core = session_core()
    core.set_alive(0.0, True)
    core.on_command(0.0, Command(seq=1, t=0.0, u=(1.0, 0.0, 0.0)), lockstep=False)
    assert [core.cycle(0.05 * i).command_seq for i in range(4)][-1] == 1
    assert core.counts.clamped == 0


def test_a_command_exactly_the_timeout_old_is_accepted_and_one_value_more_is_refused() -> None:
    core = session_core()
    core.set_alive(0.0, True)
    core.on_command(1.0, Command(seq=1, t=1.0 - 0.2, u=(1.0, 0.0, 0.0)), lockstep=True)
    assert core.counts.commands_rejected == 0 and core.counts.commands_received == 1
    core.on_command(1.0, Command(seq=2, t=1.0, u=(1.0, 0.0, 0.0, 0.0)), lockstep=True)
    assert core.counts.commands_rejected == 1 and "non-finite inputs" in core.last_error


def test_ecu_status_numbers_each_report_once() -> None:
    ecu = EcuFrames()
    core = session_core(ecu=ecu)
    assert [core.on_frame(0.01 * i, ecu.state("off")).seq for i in range(1, 4)] == [1, 2, 3]


def _state(counter: int) -> can.Message:
    return CODEC.encode(ArticulatedState("off", "none", 0.0, 0.0, 0.0, counter=counter)).message


def test_the_first_session_does_not_resync_the_state_counter() -> None:
    """An ECU's state frame heard before its session: the session's arrival is not a restart,
    so the state counter repeated after it is still a repeat."""
    core = GatewayCore(CoreConfig(ecu_timeout_s=5.0))
    core.on_frame(0.0, _state(0))
    core.on_frame(0.01, EcuFrames().session())
    core.on_frame(0.02, _state(0))
    assert core.counts.state_rejected == 1 and "repeated" in core.last_error


def test_a_restarted_ecu_with_a_smaller_token_starts_its_counters_afresh() -> None:
    old = EcuFrames(token=0x5EED1234)
    core = session_core(ecu=old)
    for i in range(1, 6):
        old.report(core, 0.01 * i, "off")
    new = EcuFrames(token=0x1000)  # counters from 0 again
    core.on_frame(0.1, new.session())
    assert core.session == 0x1000 and core.counts.state_rejected == 0
    assert core.on_frame(0.11, new.state("off")) is not None


def test_state_counters_run_on_across_a_gap_of_exactly_the_ecu_timeout() -> None:
    core = session_core(CoreConfig(ecu_timeout_s=0.5))
    core.on_frame(0.0, _state(0))
    core.on_frame(0.5, _state(0))  # the ECU still counts as heard: its counter must move on
    assert core.counts.state_rejected == 1 and "repeated" in core.last_error


def test_after_a_new_run_the_ecu_timeout_counts_from_the_new_clock() -> None:
    core = session_core(CoreConfig(ecu_timeout_s=0.5))
    core.new_run(10.0)  # the new run's clock: the ECU was heard "now"
    core.cycle(10.3)
    assert core.session != NO_SESSION
    core.cycle(10.6)
    assert core.session == NO_SESSION and core.counts.ecu_timeouts == 1


@pytest.mark.parametrize("auto", [False, True])
def test_an_ecu_off_while_engaged_logs_what_the_gateway_does(auto: bool, caplog) -> None:
    ecu = EcuFrames()
    core = session_core(CoreConfig(ecu_timeout_s=0.3, auto_reengage=auto), ecu=ecu)
    core.set_alive(0.0, True)
    core.on_command(0.0, Command(seq=1, t=0.0, u=(1.0, 0.0, 0.0)), lockstep=True)
    ecu.report(core, 0.2)
    with caplog.at_level(logging.WARNING, logger="gateway.core"):
        ecu.report(core, 0.4, "off")
    expected = "engage sequence restarted" if auto else "off held"
    assert f"ECU reports off (none) while engaged: {expected}" in caplog.text


def test_a_new_run_sends_one_off_frame_and_forgets_the_ecus_counters() -> None:
    core = session_core()
    core.on_frame(0.0, _state(0))
    emission = core.new_run(0.1)
    assert [f.mode for f in commands_in(emission)] == ["off"] and len(emission.messages) == 1
    core.on_frame(0.1, _state(0))  # the counter starts afresh: not a repeat
    assert core.counts.state_rejected == 0
