"""The gateway logic with an injected clock: engage sequence, timeouts, off frames, liveliness."""

from __future__ import annotations

import math

import pytest
from link_frames import CODEC, EcuFrames, commands_in, session_core

from contract import Command
from gateway.core import CoreConfig

CYCLE = 0.05


def cmd(seq: int, t: float, u: tuple[float, float, float] = (1.0, 0.1, -0.1)) -> Command:
    return Command(seq=seq, t=t, u=u)


def test_lockstep_first_command_goes_out_at_once_with_the_whole_handshake() -> None:
    core = session_core()
    core.set_alive(0.0, True)
    emission = core.on_command(0.0, cmd(0, 0.0), lockstep=True)
    frames = commands_in(emission)
    assert [f.mode for f in frames] == ["off", "armed", "engaged"]
    assert [f.counter for f in frames] == [0, 1, 2] and emission.cmd_counter == 2
    assert (frames[-1].v_f, frames[-1].omega1, frames[-1].omega2) == pytest.approx((1, 0.1, -0.1))
    assert emission.command_seq == 0
    ids = {m.arbitration_id for m in emission.messages}
    assert ids == set(CODEC.gateway_ids)  # GSC, MSSC, heartbeat ride along when due
    nxt = commands_in(core.on_command(0.1, cmd(1, 0.1), lockstep=True))
    assert [f.mode for f in nxt] == ["engaged"] and nxt[0].counter == 3


def test_realtime_cycles_walk_the_sequence_and_repeat_the_latest_command() -> None:
    core = session_core()
    assert [f.mode for f in commands_in(core.cycle(0.0))] == ["off"]  # no controller yet
    core.set_alive(0.01, True)
    core.on_command(0.02, cmd(0, 0.0), lockstep=False)
    modes = [commands_in(core.cycle(0.05 * k))[0].mode for k in range(1, 5)]
    assert modes == ["armed", "engaged", "engaged", "engaged"]


@pytest.mark.parametrize("lockstep", [False, True])
def test_no_command_for_200_ms_gives_off_frames_within_200_ms_plus_one_cycle(
    lockstep: bool,
) -> None:
    core = session_core()
    core.set_alive(0.0, True)
    step = 0.1 if lockstep else CYCLE
    t, last_command = 0.0, 0.0
    for k in range(5):
        t = k * step
        core.on_command(t, cmd(k, t), lockstep=lockstep)
        core.cycle(t) if not lockstep else None
        last_command = t
    first_off = None
    for k in range(5, 20):
        t = k * step
        emission = core.on_tick(t) if lockstep else core.cycle(t)
        modes = [f.mode for f in commands_in(emission)]
        if "off" in modes and first_off is None:
            first_off = t
            frame = commands_in(emission)[0]
            assert (frame.v_f, frame.omega1, frame.omega2) == (0.0, 0.0, 0.0)
            assert frame.stop_reason == "command_timeout"
        if first_off is not None:
            assert modes == ["off"], "never silence, never resume"
    assert first_off is not None
    assert 0.2 < first_off - last_command <= 0.2 + step + 1e-9


def test_liveliness_loss_sends_off_at_once_and_reengages_only_through_a_fresh_sequence() -> None:
    core = session_core()
    core.set_alive(0.0, True)
    for k in range(3):
        core.on_command(0.1 * k, cmd(k, 0.1 * k), lockstep=True)
    lost = commands_in(core.set_alive(0.25, False))
    assert [(f.mode, f.stop_reason) for f in lost] == [("off", "controller_lost")]
    # a stale command of the dead controller is not resumed, even inside the timeout window
    assert core.on_command(0.25, cmd(3, 0.25), lockstep=True).messages == ()
    assert core.counts.commands_rejected == 1
    core.set_alive(0.3, True)
    frames = commands_in(core.on_command(0.3, cmd(4, 0.3), lockstep=True))
    assert [f.mode for f in frames] == ["armed", "engaged"]  # the off frame just went out


def test_commands_without_the_liveliness_token_never_reach_can() -> None:
    core = session_core()
    for k in range(5):
        assert core.on_command(0.1 * k, cmd(k, 0.1 * k), lockstep=True).messages == ()
        assert all(f.mode == "off" for f in commands_in(core.on_tick(0.1 * k)))
    assert core.counts.commands_rejected == 5


def test_stale_repeated_and_non_finite_commands_are_refused() -> None:
    core = session_core()
    core.set_alive(0.0, True)
    core.on_command(0.0, cmd(0, 0.0), lockstep=True)
    assert core.on_command(0.0, cmd(0, 0.0), lockstep=True).messages == ()  # replayed seq
    assert core.on_command(0.5, cmd(1, 0.1), lockstep=True).messages == ()  # t far behind clock
    nan = core.on_command(0.1, cmd(2, 0.1, (math.nan, 0.0, 0.0)), lockstep=True)
    assert nan.messages == ()
    assert core.counts.commands_rejected == 3 and "non-finite" in core.last_error


def test_clamped_commands_are_counted_once_and_flagged() -> None:
    core = session_core()
    core.set_alive(0.0, True)
    emission = core.on_command(0.0, cmd(0, 0.0, (9.0, 0.0, 0.0)), lockstep=True)
    assert emission.clamped == ("FrontSpeed",) and core.counts.clamped == 1
    assert commands_in(emission)[-1].v_f == 2.5


def test_an_ecu_fault_report_restarts_the_handshake_after_the_holdoff() -> None:
    ecu = EcuFrames()
    core = session_core(CoreConfig(reengage_holdoff_s=0.25, auto_reengage=True), ecu)
    core.set_alive(0.0, True)
    core.on_command(0.0, cmd(0, 0.0), lockstep=True)
    ecu.report(core, 0.1, "fault", "bad_crc")  # in flight from before the engage: ignored
    assert core.counts.reengages == 0
    status = ecu.report(core, 0.3, "fault", "bad_crc")
    assert status is not None and status.state == "fault" and status.exit_code == "bad_crc"
    frames = commands_in(core.on_command(0.4, cmd(4, 0.4), lockstep=True))
    assert [f.mode for f in frames] == ["off"]  # the fault is not acknowledged yet
    ecu.report(core, 0.5, "off", "bad_crc")
    assert [f.mode for f in commands_in(core.on_command(0.5, cmd(5, 0.5), lockstep=True))] == [
        "off"
    ]
    ecu.report(core, 0.6, "off", "none")  # acknowledged at the ECU; "off" went out before
    frames = commands_in(core.on_command(0.6, cmd(6, 0.6), lockstep=True))
    assert [f.mode for f in frames] == ["armed", "engaged"]


def test_no_engage_sequence_starts_while_the_ecu_shows_an_unacknowledged_fault() -> None:
    """An armed frame ignored by the faulted ECU and an engaged one after its acknowledgement
    would be out of order (sequence_error, and a held gateway waiting for "none" forever)."""
    ecu = EcuFrames()
    core = session_core(CoreConfig(), ecu)
    core.set_alive(0.0, True)
    ecu.report(core, 0.0, "off", "counter_jump")
    for k in range(1, 4):
        frames = commands_in(core.on_command(0.1 * k, cmd(k, 0.1 * k), lockstep=True))
        assert [(f.mode, f.stop_reason) for f in frames] == [("off", "none")]
    ecu.report(core, 0.4, "off", "none")
    frames = commands_in(core.on_command(0.4, cmd(4, 0.4), lockstep=True))
    assert [f.mode for f in frames] == ["armed", "engaged"]


def test_a_held_gateway_restarts_after_the_ecu_refused_a_sequence() -> None:
    ecu = EcuFrames()
    core = session_core(CoreConfig(reengage_holdoff_s=0.25, ecu_timeout_s=0.3), ecu)
    core.set_alive(0.0, True)
    core.on_command(0.0, cmd(0, 0.0), lockstep=True)
    ecu.report(core, 0.3, "off", "sequence_error")  # engaged by us, refused there: held
    assert core.sequencer.held
    ecu.report(core, 0.4, "off", "sequence_error")
    assert not core.sequencer.held and core.counts.reengages == 1
    ecu.report(core, 0.5, "off", "commanded_off")
    core.on_command(0.5, cmd(5, 0.5), lockstep=True)
    ecu.report(core, 0.75, "off", "commanded_off")  # in flight (< the 0.3 s ECU timeout)
    assert not core.sequencer.held
    ecu.report(core, 0.8, "off", "commanded_off")  # switched off at the cab: stays held
    assert core.sequencer.held
    ecu.report(core, 0.9, "off", "commanded_off")
    assert core.sequencer.held


def test_gsc_curvature_follows_the_command_and_the_measured_angles() -> None:
    core = session_core()
    core.set_alive(0.0, True)
    emission = core.on_command(0.0, cmd(0, 0.0, (1.0, 0.0, 0.1)), lockstep=True)
    gsc = [CODEC.decode(m) for m in emission.messages if m.arbitration_id == CODEC.gsc.frame_id]
    # gamma = phi = 0: theta_r_dot = 0, so kappa = (omega1 + omega2) / v_f = 0.1 1/m
    assert gsc[0].curvature == pytest.approx(0.1, abs=2.5e-4)
    assert not gsc[0].intended_to_steer  # until the ECU confirms it is engaged


@pytest.mark.parametrize(
    "option",
    [
        {"command_timeout_s": 0.0},
        {"command_timeout_s": -0.2},
        {"command_timeout_s": math.nan},
        {"command_timeout_s": 2.5},  # beyond MAX_COMMAND_TIMEOUT_S
        {"cmd_cycle_s": 0.01},  # the DBC allows 20-100 ms
        {"cmd_cycle_s": 0.2},
        {"cmd_cycle_s": 0.1},  # one lost frame would make a gap of exactly the ECU's 200 ms
        {"ecu_timeout_s": 0.0},
        {"iso_cycle_s": math.inf},
        {"speed_limit": 0.0},
        {"reengage_holdoff_s": -1.0},
        {"command_timeout_s": "0.2"},
    ],
)
def test_core_config_rejects_values_out_of_range(option: dict) -> None:
    name = next(iter(option))
    with pytest.raises(ValueError, match=name):
        CoreConfig(**option)


def test_a_longer_command_timeout_keeps_the_stream_fresh_that_long() -> None:
    core = session_core(CoreConfig(command_timeout_s=1.0))
    core.set_alive(0.0, True)
    core.on_command(0.0, cmd(0, 0.0), lockstep=True)
    assert commands_in(core.on_tick(0.9)) == []  # fresh at 0.9 s: nothing due in lockstep
    stale = commands_in(core.on_tick(1.05))
    assert [(f.mode, f.stop_reason) for f in stale] == [("off", "command_timeout")]


def test_the_gateway_command_refuses_a_command_timeout_out_of_range(capsys, free_port) -> None:
    from sil.cli import main

    port = str(free_port())
    assert main(["gateway", "--command-timeout", "nan", "--listen", port]) == 2
    assert "command_timeout_s must be a number in (0, 2]" in capsys.readouterr().err
