"""Issue 11: the ten defects of the CAN link safety review, each reproduced with the project's
GatewayCore, VirtualEcu, EcuRules and CanCodec on a python-can `virtual` bus (lockstep sim time)."""

from __future__ import annotations

import itertools
import random
import uuid
from dataclasses import replace

import can
import pytest
from cantools.autosar.end_to_end import compute_profile2_crc
from link_frames import CODEC, SESSION, EcuFrames, commands_in, session_core

from contract import Command, EcuStatus
from gateway.core import CoreConfig, GatewayCore
from gateway.curvature import Geometry, front_axle_curvature
from gateway.ecu_rules import EcuRules, EcuRulesConfig
from gateway.frames import (
    NO_SESSION,
    ArticulatedCmd,
    ArticulatedState,
    GuidanceCommand,
    Rejected,
    SpeedCommand,
)
from sil.virtual_ecu import VirtualEcu

TS = 0.1
U = (2.0, 0.05, -0.02)


def _bus(channel: str) -> can.BusABC:
    return can.Bus(interface="virtual", channel=channel, receive_own_messages=False)


class Link:
    """Gateway core and virtual ECU on one virtual bus, stepped like the lockstep runner."""

    def __init__(
        self,
        core: CoreConfig | None = None,
        rules: EcuRulesConfig | None = None,
        drop: object = None,
    ) -> None:
        self.channel = f"link-{uuid.uuid4().hex[:8]}"
        self.gw_bus, self.ecu_bus = _bus(self.channel), _bus(self.channel)
        self.core = GatewayCore(core or CoreConfig())
        self.ecu = VirtualEcu(self.ecu_bus, rules)
        self.sent: list[tuple[float, can.Message]] = []  # everything the gateway put on the bus
        self.statuses: list[EcuStatus] = []
        self.drop = drop  # callable(msg) -> bool: the frame is lost on the way to the ECU
        self.core.set_alive(0.0, True)
        self.ecu.announce()

    def close(self) -> None:
        self.gw_bus.shutdown()
        self.ecu_bus.shutdown()

    def send(self, now: float, messages: tuple[can.Message, ...]) -> None:
        for msg in messages:
            self.sent.append((now, msg))
            if self.drop is None or not self.drop(msg):  # type: ignore[operator]
                self.gw_bus.send(msg)

    def gateway_reads(self, now: float) -> None:
        while (msg := self.gw_bus.recv(timeout=0.0)) is not None:
            status = self.core.on_frame(now, msg)
            if status is not None:
                self.statuses.append(status)

    def step(self, k: int, u: tuple[float, float, float] = U, command: bool = True):
        now = k * TS
        self.gateway_reads(now)
        self.send(now, self.core.on_tick(now).messages)
        if command:
            self.send(now, self.core.on_command(now, Command(k, now, u), lockstep=True).messages)
        self.ecu.receive(now)
        out = self.ecu.inputs(now)
        self.ecu.send_state(now, 0.0, 0.0, out.v_f)
        return out


@pytest.fixture
def link():
    links: list[Link] = []

    def make(**kw: object) -> Link:
        links.append(Link(**kw))  # type: ignore[arg-type]
        return links[-1]

    yield make
    for item in links:
        item.close()


def _flip(msg: can.Message, bit: int = 20) -> can.Message:
    data = bytearray(msg.data)
    data[bit // 8] ^= 1 << (bit % 8)
    return can.Message(arbitration_id=msg.arbitration_id, data=bytes(data), is_extended_id=True)


def _replay(messages: list[tuple[float, can.Message]], ecu: VirtualEcu, offset: float) -> list:
    """Feed recorded frames to an ECU at their recorded times (+ offset), as canplayer would."""
    outputs = []
    for t, msg in messages:
        ecu._on_message(t + offset, msg)
        outputs.append(ecu.inputs(t + offset))
    return outputs


# ---- 1: a replayed log never engages a fresh ECU --------------------------------------------
def test_1_a_replayed_log_never_engages_a_freshly_started_ecu(link) -> None:
    original = link()
    assert [original.step(k).engaged for k in range(30)][1:] == [True] * 29
    log = [(t, m) for t, m in original.sent if m.arbitration_id == CODEC.cmd.frame_id]
    assert len(log) >= 32
    fresh_bus = _bus(f"fresh-{uuid.uuid4().hex[:8]}")
    try:
        fresh = VirtualEcu(fresh_bus)  # powered up an hour later: another session token
        assert fresh.rules.session_token != original.ecu.rules.session_token
        outputs = _replay(log, fresh, offset=3600.0)
        assert not any(o.engaged for o in outputs)
        assert max(abs(o.v_f) for o in outputs) == 0.0
        assert fresh.rules.counts.applied == 0 and fresh.rules.counts.engagements == 0
        # Replay stays a regression tool against the recorded ECU: with its session token the
        # same log engages and applies the commands again.
        recorded = VirtualEcu(fresh_bus, EcuRulesConfig(session_token=fresh_session(original)))
        again = _replay(log, recorded, offset=3600.0)
        assert any(o.engaged for o in again) and recorded.rules.counts.applied >= 29
    finally:
        fresh_bus.shutdown()


def _raw_token_twin(token: int, frame: can.Message) -> int:
    """Another token whose raw bytes folded into the frame's CRC give the same CRC (computed with
    cantools, not the codec): the 1 pair in 256 for which a linear seal passes a whole log."""
    data_id = CODEC.data_id(CODEC.cmd)
    data = bytes(frame.data)
    target = compute_profile2_crc(data + token.to_bytes(4, "little"), data_id)
    return next(
        other
        for other in range(token + 1, token + 100_000)
        if compute_profile2_crc(data + other.to_bytes(4, "little"), data_id) == target
    )


def test_1_a_log_of_a_token_twin_under_a_linear_seal_never_engages_the_ecu(link) -> None:
    """The defect: with the raw token in a linear CRC, a token pair whose CRCs agree on one frame
    agrees on every frame (their difference depends on the tokens only): the whole replayed log
    engaged the fresh ECU, for about 1 power-up in 256. The seal is hashed per alive counter."""
    original = link()
    assert [original.step(k).engaged for k in range(30)][1:] == [True] * 29
    log = [(t, m) for t, m in original.sent if m.arbitration_id == CODEC.cmd.frame_id]
    armed = next(m for _, m in log if CODEC.cmd.decode(m.data, decode_choices=False)["Mode"])
    twin = _raw_token_twin(original.ecu.rules.session_token, armed)
    bus = _bus(f"twin-{uuid.uuid4().hex[:8]}")
    try:
        fresh = VirtualEcu(bus, EcuRulesConfig(session_token=twin))
        outputs = _replay(log, fresh, offset=3600.0)
        assert not any(o.engaged for o in outputs)
        assert fresh.rules.counts.applied == 0 and fresh.rules.counts.engagements == 0
    finally:
        bus.shutdown()


def test_1_another_sessions_frame_passes_for_about_1_counter_in_256_never_for_a_log() -> None:
    """Seeded: 2000 token pairs x 16 counters. Each (pair, counter) passes with p = 1/256 on its
    own; no pair passes two consecutive counters (what engaging from a replay needs)."""
    rng = random.Random(12)
    passed = pairs_with_two_in_a_row = 0
    for _ in range(2000):
        mine, other = rng.randrange(1, 1 << 32), rng.randrange(1, 1 << 32)
        ok = []
        for counter in range(16):
            frame = ArticulatedCmd("engaged", 1.0, 0.1, -0.1, counter=counter, session=other)
            ok.append(isinstance(CODEC.decode(CODEC.encode(frame).message, mine), ArticulatedCmd))
        passed += sum(ok)
        pairs_with_two_in_a_row += any(a and b for a, b in zip(ok, ok[1:] + ok[:1], strict=True))
    assert 2000 * 16 / 256 / 2 < passed < 2000 * 16 / 256 * 2, passed  # 125 expected
    assert pairs_with_two_in_a_row == 0


def fresh_session(link_: Link) -> int:
    return link_.ecu.rules.session_token


def test_1_without_a_session_the_gateway_sends_only_off_and_the_ecu_accepts_only_off() -> None:
    core = GatewayCore(CoreConfig(ecu_timeout_s=5.0))  # has never heard the ECU
    core.set_alive(0.0, True)
    frames = commands_in(core.on_command(0.0, Command(0, 0.0, U), lockstep=True), NO_SESSION)
    assert [f.mode for f in frames] == ["off"]
    rules = EcuRules(EcuRulesConfig(session_token=SESSION))
    # An off frame without the session is harmless and accepted; armed/engaged ones are not.
    for counter, mode in enumerate(("off", "armed")):
        msg = CODEC.encode(ArticulatedCmd(mode, 0.0, 0.0, 0.0, counter=counter)).message
        rules.on_frame(0.05 * counter, CODEC.decode(msg, SESSION))  # type: ignore[arg-type]
    assert rules.state == "fault" and rules.exit_code == "bad_crc"
    # a hand-built frame of another session is refused by the rules too
    rules = EcuRules(EcuRulesConfig(session_token=SESSION))
    rules.on_frame(0.0, ArticulatedCmd("off", 0, 0, 0, counter=0, session=SESSION))
    rules.on_frame(0.05, ArticulatedCmd("armed", 0, 0, 0, counter=1, session=SESSION + 1))
    assert rules.state == "fault" and rules.exit_code == "bad_crc"


def test_1_the_session_token_enters_the_crc_of_every_command_bit_for_bit() -> None:
    frame = ArticulatedCmd("engaged", 1.0, 0.1, -0.1, counter=3, session=SESSION)
    msg = CODEC.encode(frame).message
    assert CODEC.decode(msg, SESSION) == frame
    plain = CODEC.encode(replace(frame, session=NO_SESSION)).message  # no token in the CRC
    assert isinstance(CODEC.decode(plain, SESSION), Rejected)  # engaged: refused
    off = CODEC.encode(ArticulatedCmd("off", 0.0, 0.0, 0.0, counter=4)).message
    assert CODEC.decode(off, SESSION) == ArticulatedCmd("off", 0, 0, 0, counter=4)  # off: fine
    for bit in range(32):  # any other token (here: one bit different) fails the CRC
        got = CODEC.decode(msg, SESSION ^ (1 << bit))
        assert isinstance(got, Rejected) and got.kind == "bad_crc", bit


# ---- 2: no re-engage without the operator; ramp; latched exit code --------------------------
def test_2_a_fault_needs_the_operator_the_code_stays_and_speed_ramps_after(link) -> None:
    lk = link(core=CoreConfig(auto_reengage=True))  # even the SIL gateway's retries cannot
    for k in range(10):
        assert lk.step(k).engaged or k == 0
    lk.drop = None
    flip = {"done": False}

    def corrupt_once(msg: can.Message) -> bool:
        if msg.arbitration_id == CODEC.cmd.frame_id and not flip["done"]:
            flip["done"] = True
            lk.gw_bus.send(_flip(msg))
            return True
        return False

    lk.drop = corrupt_once
    outs = [lk.step(k) for k in range(10, 40)]
    assert flip["done"] and outs[0].state == "fault" and outs[0].exit_code == "bad_crc"
    assert not any(o.engaged for o in outs)  # 3 s later: still not moving by itself
    assert [s.exit_code for s in lk.statuses[-25:]] == ["bad_crc"] * 25  # visible, latched
    assert abs(outs[-1].v_f) == 0.0
    assert lk.ecu.acknowledge(4.0)  # the operator at the tractor
    speeds = [abs(lk.step(k).v_f) for k in range(40, 80)]
    assert max(speeds) == pytest.approx(U[0], abs=1e-3)
    rises = [b - a for a, b in itertools.pairwise(speeds)]
    assert max(rises) <= EcuRulesConfig().v_f_accel * TS + 1e-9  # 0.1 m/s per 0.1 s, no jump


def test_2_the_field_gateway_holds_off_until_the_ecu_reports_the_fault_acknowledged(link) -> None:
    assert CoreConfig().auto_reengage is False  # the default of `tractor-sil gateway`
    lk = link()
    for k in range(10):
        lk.step(k)
    lk.ecu.rules.bus_lost(1.0)  # any fault
    outs = [lk.step(k) for k in range(10, 30)]
    assert not any(o.engaged for o in outs) and lk.core.sequencer.held
    later = [CODEC.decode(m, fresh_session(lk)) for t, m in lk.sent if t >= 1.5]
    assert {f.mode for f in later if isinstance(f, ArticulatedCmd)} == {
        "off"
    }  # no handshake at all while the operator has not acknowledged
    lk.ecu.acknowledge(3.0)
    outs = [lk.step(k) for k in range(30, 35)]
    assert outs[-1].engaged and lk.core.counts.reengages == 1


def test_2_the_gateway_command_has_an_explicit_auto_reengage_switch_off_by_default() -> None:
    import argparse

    from sil.commands import gateway as command

    parser = argparse.ArgumentParser()
    command.register(parser.add_subparsers())
    assert parser.parse_args(["gateway"]).auto_reengage is False
    assert parser.parse_args(["gateway", "--auto-reengage"]).auto_reengage is True


# ---- 3: every frame from the same clamped command -------------------------------------------
def test_3_iso_frames_carry_the_clamped_command() -> None:
    core = session_core()
    core.set_alive(0.0, True)
    emission = core.on_command(0.0, Command(0, 0.0, (30.0, 0.0, 1.0)), lockstep=True)
    frames = [CODEC.decode(m, SESSION) for m in emission.messages]
    cmd = [f for f in frames if isinstance(f, ArticulatedCmd)][-1]
    mssc = next(f for f in frames if isinstance(f, SpeedCommand))
    gsc = next(f for f in frames if isinstance(f, GuidanceCommand))
    assert (cmd.v_f, cmd.omega2) == pytest.approx((2.5, 0.35), abs=1e-4)
    assert mssc.speed == pytest.approx(2.5) and mssc.speed <= mssc.limit
    kappa = front_axle_curvature(2.5, 0.0, 0.35, 0.0, 0.0, Geometry())
    assert kappa == pytest.approx(0.14) and gsc.curvature == pytest.approx(kappa, abs=2.5e-4)
    assert set(emission.clamped) == {"FrontSpeed", "SteerRate"}


# ---- 4: a lost armed frame or an ECU power cycle does not stall the link --------------------
def test_4_a_lost_armed_frame_restarts_the_sequence_and_gsc_follows_the_ecu(link) -> None:
    armed_lost = {"n": 0}

    def lose_first_armed(msg: can.Message) -> bool:
        frame = CODEC.decode(msg, fresh_session(lk))
        if isinstance(frame, ArticulatedCmd) and frame.mode == "armed" and armed_lost["n"] == 0:
            armed_lost["n"] += 1
            return True
        return False

    lk = link(core=CoreConfig(auto_reengage=True))
    lk.drop = lose_first_armed
    outs = [lk.step(k) for k in range(20)]
    assert armed_lost["n"] == 1 and not outs[0].engaged  # sequence_error at step 0
    assert outs[-1].engaged  # the gateway saw "off" and ran the sequence again
    first = next(k for k, o in enumerate(outs) if o.engaged)
    assert first <= 5
    gsc = [
        (t, CODEC.decode(m))
        for t, m in lk.sent
        if m.arbitration_id == CODEC.gsc.frame_id and t < first * TS
    ]
    assert gsc and not any(f.intended_to_steer for _, f in gsc)  # never while the ECU is off


def test_4_an_ecu_power_cycle_is_a_new_session_and_the_gateway_engages_it_again(link) -> None:
    lk = link()  # the field default: no auto re-engage
    for k in range(10):
        lk.step(k)
    old = fresh_session(lk)
    for k in range(10, 15):  # the ECU is off for 0.5 s: the gateway times it out, sends off
        now = k * TS
        lk.gateway_reads(now)
        lk.send(now, lk.core.on_command(now, Command(k, now, U), lockstep=True).messages)
        lk.send(now, lk.core.on_tick(now).messages)
    assert lk.core.session == NO_SESSION and lk.core.counts.ecu_timeouts == 1
    while lk.ecu_bus.recv(timeout=0.0) is not None:
        pass  # what was sent while it was off is gone with it
    lk.ecu = VirtualEcu(lk.ecu_bus)  # power cycle: new token, state off, exit none
    lk.ecu.announce()
    outs = [lk.step(k) for k in range(15, 21)]
    assert fresh_session(lk) != old and lk.core.session == fresh_session(lk)
    assert outs[-1].engaged and lk.core.counts.ecu_sessions == 2


# ---- 5: only the command frame's rejections fault the ECU -----------------------------------
def test_5_other_frames_never_fault_an_engaged_ecu(link) -> None:
    lk = link()
    for k in range(5):
        lk.step(k)
    gsc = CODEC.gsc.encode({"Curvature": 0, "CurvatureCommandStatus": 1, "Reserved": 0})
    raw_gsc = bytearray(gsc)
    raw_gsc[0:2] = b"\xff\xff"  # curvature "not available": legal in ISO 11783
    mssc = CODEC.mssc.encode({"SpeedSetpoint": 1, "SpeedLimit": 2, "Direction": 3, "Reserved": 0})
    state = CODEC.encode(ArticulatedState("engaged", "none", 0.0, 0.0, 1.0)).message
    hostile = [
        can.Message(arbitration_id=CODEC.gsc.frame_id, data=bytes(raw_gsc)),
        can.Message(arbitration_id=CODEC.mssc.frame_id, data=mssc),
        can.Message(arbitration_id=CODEC.heartbeat.frame_id, data=b"\x01\x02\x03"),
        _flip(state),
        can.Message(arbitration_id=CODEC.session.frame_id, data=b"\x00" * 8),
    ]
    for msg in hostile:
        lk.gw_bus.send(msg)
    out = lk.step(5)
    assert out.engaged and lk.ecu.counts.frames_rejected == 0 and lk.ecu.rules.counts.faults == 0


# ---- 6: the gateway checks ArticulatedState ------------------------------------------------
def test_6_repeated_jumping_and_silent_state_frames_are_caught() -> None:
    ecu = EcuFrames()
    core = session_core(CoreConfig(ecu_timeout_s=0.3), ecu)  # the DBC's TimeoutMs
    core.set_alive(0.0, True)
    core.on_command(0.0, Command(0, 0.0, U), lockstep=True)
    same = ecu.state("engaged")
    statuses = [core.on_frame(0.05 * i, same) for i in range(5)]
    assert sum(s is not None for s in statuses) == 1 and core.counts.state_rejected == 4
    jump = CODEC.encode(ArticulatedState("engaged", "none", 0.0, 0.0, 1.0, counter=12)).message
    assert core.on_frame(0.25, jump) is None and core.counts.state_rejected == 5
    # the ECU goes silent: after its timeout the gateway forgets the session and sends off
    emission = core.on_command(0.1, Command(1, 0.1, U), lockstep=True)
    assert [f.mode for f in commands_in(emission)] == ["engaged"]
    stale = core.on_tick(0.3 + 0.01)  # the last valid ECU frames came at t = 0
    assert core.session == NO_SESSION and core.counts.ecu_timeouts == 1
    assert [f.mode for f in commands_in(stale, NO_SESSION)] == ["off"]
    gsc = [CODEC.decode(m) for m in stale.messages if m.arbitration_id == CODEC.gsc.frame_id]
    assert all(not f.intended_to_steer for f in gsc)  # type: ignore[union-attr]


# ---- 7: a restarted gateway does not fault the ECU -----------------------------------------
@pytest.mark.parametrize("last_counter", range(16))
def test_7_a_restarted_gateway_resynchronises_the_counter(last_counter: int) -> None:
    rules = EcuRules(EcuRulesConfig(session_token=SESSION))
    for i, mode in enumerate(("off", "armed", "engaged")):
        counter = (last_counter - 3 + i) % 16
        rules.on_frame(0.05 * i, ArticulatedCmd(mode, 1, 0, 0, counter=counter, session=SESSION))
    rules.on_frame(0.15, ArticulatedCmd("off", 0, 0, 0, counter=last_counter, session=SESSION))
    assert rules.state == "off"
    t = 0.15 + 0.2 + 0.05  # silence longer than the timeout: a new gateway starts at 0
    for i, mode in enumerate(("off", "armed", "engaged")):
        rules.on_frame(t + 0.05 * i, ArticulatedCmd(mode, 1, 0, 0, counter=i, session=SESSION))
    assert rules.state == "engaged" and rules.counts.faults == 0


def test_7_within_the_timeout_a_counter_jump_still_faults() -> None:
    rules = EcuRules(EcuRulesConfig(session_token=SESSION))
    rules.on_frame(0.0, ArticulatedCmd("off", 0, 0, 0, counter=9, session=SESSION))
    rules.on_frame(0.1, ArticulatedCmd("off", 0, 0, 0, counter=0, session=SESSION))
    assert rules.exit_code == "counter_jump"


# ---- 8: re-arming from engaged --------------------------------------------------------------
def test_8_engaged_armed_engaged_disengages_and_needs_off_first() -> None:
    rules = EcuRules(EcuRulesConfig(session_token=SESSION, min_armed_s=0.5))
    frames = ["off"] + ["armed"] * 11 + ["engaged"]  # armed for 0.5 s, as required
    for counter, mode in enumerate(frames):
        frame = ArticulatedCmd(mode, 1.0, 0, 0, counter=counter % 16, session=SESSION)
        rules.on_frame(0.05 * counter, frame)
    assert rules.state == "engaged"
    t, counter = 0.05 * len(frames), len(frames) % 16
    rules.on_frame(t, ArticulatedCmd("armed", 0, 0, 0, counter=counter, session=SESSION))
    assert rules.state == "off" and rules.exit_code == "commanded_off"
    after = ArticulatedCmd("engaged", 2.5, 0.35, 0, counter=(counter + 1) % 16, session=SESSION)
    rules.on_frame(t + 0.05, after)  # 50 ms later, at a new command
    out = rules.update(t + 0.05)
    assert not out.engaged and out.exit_code == "sequence_error" and out.v_f < 2.5


# ---- 9: a future-dated command cannot silence the gateway -----------------------------------
def test_9_future_dated_commands_are_refused_and_frames_keep_flowing() -> None:
    core = session_core()
    core.set_alive(0.0, True)
    for k in range(4):
        core.on_tick(k * TS)
        assert core.on_command(k * TS, Command(k, k * TS, U), lockstep=True).messages
    for bad_t in (30.0, 20.0):
        now = 0.4
        core.on_tick(now)
        assert core.on_command(now, Command(4, bad_t, U), lockstep=True).messages == ()
        assert "future-dated" in core.last_error
    for k in range(4, 10):  # the genuine commands after it are all accepted and sent
        emission = core.on_command(k * TS, Command(k, k * TS, U), lockstep=True)
        assert emission.command_seq == k, core.last_error
    gap = [core.on_tick(1.0 + 0.1 * j) for j in range(1, 5)]  # the controller stops
    assert all(commands_in(e) for e in gap[1:])  # off frames, never silence


# ---- 10: a bus receive error ends in can_timeout --------------------------------------------
def test_10_a_bus_receive_error_faults_the_ecu_with_can_timeout(link) -> None:
    lk = link()
    for k in range(5):
        lk.step(k)
    assert lk.ecu.inputs(0.4).engaged
    lk.ecu_bus.shutdown()  # recv now raises CanOperationError, as on a lost tcphub connection
    lk.ecu.receive(0.5)
    out = lk.ecu.inputs(0.5)
    assert out.state == "fault" and out.exit_code == "can_timeout"
    assert lk.ecu.counts.receive_errors == 1
    assert lk.ecu.inputs(0.6).v_f == pytest.approx(out.v_f - 0.5)  # ramps down as any fault


# ---- the also-check list ---------------------------------------------------------------------
def test_dbc_cycle_times_match_what_is_sent_and_timeouts_allow_one_lost_frame() -> None:
    for message in (CODEC.state, CODEC.session):
        assert CODEC.cycle_s(message) == pytest.approx(TS)  # once per step / 100 ms
        assert CODEC.timeout_s(message) > 2 * CODEC.cycle_s(message)
    assert 2 * CoreConfig().cmd_cycle_s < EcuRulesConfig().timeout_s
    with pytest.raises(ValueError, match="cmd_cycle_s"):
        CoreConfig(cmd_cycle_s=0.1)


def test_a_session_frame_with_a_bad_crc_or_token_zero_is_never_learned() -> None:
    core = GatewayCore()
    bad = _flip(EcuFrames().session())
    assert core.on_frame(0.0, bad) is None and core.session == NO_SESSION
    zero = bytearray(EcuFrames().session().data)
    zero[2:6] = b"\0\0\0\0"
    assert core.on_frame(0.0, can.Message(arbitration_id=CODEC.session.frame_id, data=zero)) is None
    assert core.session == NO_SESSION and core.counts.state_rejected == 2


@pytest.mark.parametrize(
    "option",
    [
        {"session_token": 0},
        {"session_token": 1 << 32},
        {"session_token": True},
        {"auto_acknowledge_s": -0.1},
        {"auto_acknowledge_s": float("nan")},
        {"v_f_accel": 0.0},
        {"v_f_accel": float("inf")},
    ],
)
def test_ecu_rules_config_refuses_out_of_range_options(option: dict) -> None:
    with pytest.raises(ValueError, match=next(iter(option))):
        EcuRulesConfig(**option)


def test_an_acknowledge_without_a_fault_or_while_in_fault_changes_nothing() -> None:
    rules = EcuRules(EcuRulesConfig(session_token=SESSION))
    assert not rules.acknowledge(0.0) and rules.exit_code == "none"
    rules.bus_lost(0.0)
    assert not rules.acknowledge(0.1) and rules.exit_code == "can_timeout"  # still in fault


def test_an_ecu_restarted_within_its_timeout_is_heard_at_its_first_frames() -> None:
    """The restarted ECU's counters start at 0 wherever the old ones were: its new token resets
    both checks, so neither its first EcuSession nor its first ArticulatedState is refused."""
    core = GatewayCore()
    old = EcuFrames()
    for k in range(7):  # counters at 7, far from 0
        old.report(core, 0.1 * k, "engaged")
    assert core.session == SESSION and core.counts.state_rejected == 0
    new = EcuFrames(token=SESSION + 1)
    core.on_frame(0.75, new.session())
    assert core.session == SESSION + 1 and core.counts.ecu_sessions == 2
    status = core.on_frame(0.8, new.state("off"))
    assert status is not None and status.state == "off"
    assert core.counts.state_rejected == 0
    # the same token again with a jumping counter is still refused
    new._counters["session"] = 9
    core.on_frame(0.85, new.session())
    assert core.counts.state_rejected == 1
