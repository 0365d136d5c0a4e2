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


@pytest.mark.parametrize("token", [0x1000, 0x7FFF0000])  # below and above the old one
def test_a_restarted_ecu_with_another_token_starts_its_counters_afresh(token: int) -> None:
    """The DBC's 300 ms ECU timeout: counter steps up to 3 pass, so the new ECU's session
    counter 0 after the old one's 5 (a step of 11) passes only because the new token resyncs
    the counters (with a 5 s timeout every step up to 15 would pass anyway)."""
    old = EcuFrames(token=0x5EED1234)
    core = session_core(CoreConfig(ecu_timeout_s=0.3), ecu=old)
    for i in range(1, 6):
        old.report(core, 0.01 * i, "off")
    new = EcuFrames(token=token)  # counters from 0 again
    core.on_frame(0.1, new.session())
    assert core.session == token and core.counts.state_rejected == 0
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


def test_a_fresh_core_counts_every_link_counter_at_0_and_its_emissions_are_frozen() -> None:
    core = GatewayCore()
    counts = core.counts.as_dict()
    assert len(counts) == 13 and set(counts.values()) == {0}
    emission = core.cycle(0.0)
    with pytest.raises(AttributeError):
        emission.command_seq = 3  # type: ignore[misc]


def test_the_mssc_speed_limit_is_2_5_m_s_by_default() -> None:
    assert _iso(session_core().cycle(0.0))["SpeedCommand"].limit == pytest.approx(2.5, abs=1e-3)


def test_only_a_lost_token_sends_off_and_only_the_articulated_cmd() -> None:
    core = session_core()
    assert core.set_alive(0.0, False).messages == ()  # never alive: nothing was lost
    assert core.set_alive(0.0, True).messages == ()
    assert core.set_alive(0.01, True).messages == ()  # still alive
    lost = core.set_alive(0.02, False)
    assert len(lost.messages) == 1
    assert [(f.mode, f.stop_reason) for f in commands_in(lost)] == [("off", "controller_lost")]


def test_a_command_of_two_values_is_refused() -> None:
    core = session_core()
    core.set_alive(0.0, True)
    core.on_command(0.0, Command(seq=1, t=0.0, u=(1.0, 0.0)), lockstep=True)
    assert core.counts.commands_rejected == 1


def test_a_late_lockstep_command_ages_from_its_own_time_not_its_arrival() -> None:
    core = session_core()
    core.set_alive(0.0, True)
    core.on_command(1.0, Command(seq=1, t=0.85, u=(1.0, 0.0, 0.0)), lockstep=True)
    assert commands_in(core.on_tick(1.0)) == []  # fresh
    assert [f.mode for f in commands_in(core.on_tick(1.1))] == ["off"]  # 0.25 s after t


def test_without_an_ecu_session_off_frames_flow_on_every_tick_of_a_fresh_stream() -> None:
    core = GatewayCore()
    core.set_alive(0.0, True)
    core.on_command(0.0, Command(seq=1, t=0.0, u=(1.0, 0.0, 0.0)), lockstep=True)
    assert [f.mode for f in commands_in(core.on_tick(0.1), 0)] == ["off"]


@pytest.mark.parametrize(("now", "t"), [(0.04, 0.04), (-0.5, 0.0)])
def test_ecu_status_time_is_the_reception_time_never_negative(now: float, t: float) -> None:
    ecu = EcuFrames()
    core = session_core(ecu=ecu)
    assert core.on_frame(now, ecu.state("off")).t == t


def test_alive_counters_run_0_to_15_and_the_emission_names_the_last_one() -> None:
    core = session_core()
    counters, named = [], []
    for i in range(20):
        emission = core.cycle(0.05 * i)
        counters += [f.counter for f in commands_in(emission)]
        named.append(emission.cmd_counter)
    assert counters == [*range(16), *range(4)] and named == counters


def test_off_cycles_tell_the_mssc_forward_at_standstill() -> None:
    speed = _iso(session_core().cycle(0.0))["SpeedCommand"]
    assert (speed.speed, speed.direction) == (0.0, "forward")


def _engaged_core(ecu: EcuFrames, **config: object) -> GatewayCore:
    core = session_core(CoreConfig(ecu_timeout_s=0.3, **config), ecu=ecu)  # type: ignore[arg-type]
    core.set_alive(0.0, True)
    core.on_command(0.0, Command(seq=1, t=0.0, u=(1.0, 0.0, 0.0)), lockstep=True)
    return core


def test_an_ecu_reporting_armed_while_engaged_has_disengaged() -> None:
    ecu = EcuFrames()
    core = _engaged_core(ecu)
    ecu.report(core, 0.2)
    ecu.report(core, 0.4, "armed")
    assert core.sequencer.held


def test_a_held_off_ends_only_when_the_ecu_reports_off() -> None:
    ecu = EcuFrames()
    core = _engaged_core(ecu)
    ecu.report(core, 0.2)
    ecu.report(core, 0.4, "fault", "bad_crc")
    assert core.sequencer.held
    for t, state in ((0.5, "armed"), (0.6, "engaged")):
        ecu.report(core, t, state)  # not off: the hold stays
        assert core.sequencer.held, state
    ecu.report(core, 0.7, "off")
    assert not core.sequencer.held and core.counts.reengages == 1


def test_auto_reengage_counts_each_restart_once() -> None:
    ecu = EcuFrames()
    core = _engaged_core(ecu, auto_reengage=True)
    ecu.report(core, 0.2)
    ecu.report(core, 0.4, "off")
    assert core.counts.reengages == 1 and not core.sequencer.held


def test_after_a_silence_longer_than_the_ecu_timeout_the_counters_start_afresh() -> None:
    core = session_core(CoreConfig(ecu_timeout_s=0.5))
    core.on_frame(0.0, _state(0))
    core.on_frame(0.7, _state(0))  # 0.7 s silent: the ECU (or its restart) counts afresh
    assert core.counts.state_rejected == 0


@pytest.mark.parametrize(("state", "steer"), [("engaged", True), ("armed", False)])
def test_the_gsc_asks_to_steer_only_while_the_ecu_reports_engaged(state: str, steer: bool) -> None:
    ecu = EcuFrames()
    core = session_core(CoreConfig(iso_cycle_s=0.05), ecu=ecu)
    core.set_alive(0.0, True)
    core.on_command(0.0, Command(seq=1, t=0.0, u=(1.0, 0.0, 0.0)), lockstep=False)
    ecu.report(core, 0.0, state)
    gsc = [_iso(core.cycle(0.05 * i))["GuidanceCommand"] for i in range(3)][-1]
    assert gsc.intended_to_steer is steer


def test_an_armed_ecu_showing_an_old_exit_code_is_no_pending_fault() -> None:
    """Only fault, or off with a fault's exit code, blocks an engage sequence."""
    ecu = EcuFrames()
    core = session_core(ecu=ecu)
    ecu.report(core, 0.0, "armed", "bad_crc")
    core.set_alive(0.0, True)
    emission = core.on_command(0.0, Command(seq=1, t=0.0, u=(1.0, 0.0, 0.0)), lockstep=True)
    assert [f.mode for f in commands_in(emission)] == ["off", "armed", "engaged"]
