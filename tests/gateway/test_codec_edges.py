"""The codec's edges where mutants of gateway/codec.py survived test_dbc_codec: the session
token's ranges, the command CRC's "off without a session" rule, the ISO frames' not-available
codes, J1939 reserved bits, the decode tolerance at every range limit, the DBC's times, and
inputs that are not frames at all."""

from __future__ import annotations

import hashlib
from pathlib import Path

import can
import cantools
import pytest

from gateway.codec import DEFAULT_DBC, CanCodec, CodecError
from gateway.e2e import profile2_crc
from gateway.frames import (
    NO_SESSION,
    ArticulatedCmd,
    ArticulatedState,
    EcuSession,
    GuidanceCommand,
    Heartbeat,
    Rejected,
    SpeedCommand,
)

CODEC = CanCodec()
TOKEN_MAX = (1 << 32) - 1


def _raw_frame(message: object, raw: dict[str, int]) -> can.Message:
    """A frame of raw signal values (ISO frames: reserved bits 1), as a foreign sender sends it."""
    values = dict(raw)
    for signal in message.signals:
        if signal.name == "Reserved":
            values["Reserved"] = (1 << signal.length) - 1
    data = message.encode(values, scaling=False, strict=False)
    return can.Message(arbitration_id=message.frame_id, data=data)


@pytest.mark.parametrize("token", [1, 2, 33, 1 << 31, TOKEN_MAX])
def test_every_session_token_from_1_to_2_32_minus_1_encodes_and_protects_commands(
    token: int,
) -> None:
    decoded = CODEC.decode(CODEC.encode(EcuSession(token, counter=3)).message)
    assert decoded == EcuSession(token=token, counter=3)
    cmd = ArticulatedCmd("engaged", 1.0, 0.1, -0.1, counter=5, session=token)
    got = CODEC.decode(CODEC.encode(cmd).message, session=token)
    assert isinstance(got, ArticulatedCmd) and got.session == token and got.mode == "engaged"


@pytest.mark.parametrize("token", [0, -1, 1 << 32, True, 1.0, "5", None])
def test_a_session_frame_token_outside_1_to_2_32_minus_1_is_refused(token: object) -> None:
    with pytest.raises(CodecError, match=r"session token must be an integer in 1\.\.2\^32-1"):
        CODEC.encode(EcuSession(token, counter=0))


@pytest.mark.parametrize("token", [-1, 1 << 32, (1 << 32) + 1, 1 << 40, True, "5"])
def test_a_command_session_outside_0_to_2_32_minus_1_is_refused(token: object) -> None:
    with pytest.raises(CodecError, match=r"session token must be an integer in 0\.\.2\^32-1"):
        CODEC.encode(ArticulatedCmd("off", 0.0, 0.0, 0.0, session=token))


def test_only_an_off_command_passes_without_the_receivers_session() -> None:
    off = CODEC.encode(ArticulatedCmd("off", 0.0, 0.0, 0.0, counter=1)).message
    got = CODEC.decode(off, session=1234)
    assert isinstance(got, ArticulatedCmd) and got.mode == "off" and got.session == NO_SESSION
    for mode in ("armed", "engaged"):
        unbound = CODEC.encode(ArticulatedCmd(mode, 0.5, 0.0, 0.0, counter=1)).message
        got = CODEC.decode(unbound, session=1234)
        assert isinstance(got, Rejected) and got.kind == "bad_crc", mode
        other = CODEC.encode(ArticulatedCmd(mode, 0.5, 0.0, 0.0, counter=1, session=99)).message
        assert CODEC.decode(other, session=1234).kind == "bad_crc"
    # an off frame of another session is not an off of this one either
    foreign_off = CODEC.encode(ArticulatedCmd("off", 0.0, 0.0, 0.0, session=99)).message
    assert CODEC.decode(foreign_off, session=1234).kind == "bad_crc"


@pytest.mark.parametrize("status", [2, 3])
def test_a_gsc_status_other_than_0_or_1_is_not_available(status: int) -> None:
    ok = CODEC.decode(_raw_frame(CODEC.gsc, {"Curvature": 32128, "CurvatureCommandStatus": 1}))
    assert ok == GuidanceCommand(curvature=0.0, intended_to_steer=True)
    got = CODEC.decode(
        _raw_frame(CODEC.gsc, {"Curvature": 32128, "CurvatureCommandStatus": status})
    )
    assert isinstance(got, Rejected) and got.kind == "out_of_range"
    assert got.reason == "GSC: curvature not available"


@pytest.mark.parametrize("direction", [2, 3])
def test_an_mssc_direction_other_than_0_or_1_is_not_available(direction: int) -> None:
    raw = {"SpeedSetpoint": 1500, "SpeedLimit": 2500}
    ok = CODEC.decode(_raw_frame(CODEC.mssc, {**raw, "Direction": 0}))
    assert ok == SpeedCommand(speed=1.5, limit=2.5, direction="reverse")
    got = CODEC.decode(_raw_frame(CODEC.mssc, {**raw, "Direction": direction}))
    assert isinstance(got, Rejected) and got.kind == "out_of_range"
    assert got.reason == "MSSC: speed not available"


@pytest.mark.parametrize("curvature", [0.0125, -0.2, 8.0, -8.0])
def test_gsc_curvature_decodes_to_exactly_the_sent_value_per_metre(curvature: float) -> None:
    got = CODEC.decode(CODEC.encode(GuidanceCommand(curvature, True)).message)
    assert got.curvature == pytest.approx(curvature, abs=0.25e-3 / 2)


def test_iso_frames_set_every_reserved_bit_to_1() -> None:
    heartbeat = CODEC.encode(Heartbeat(7)).message.data
    assert bytes(heartbeat) == bytes([7]) + b"\xff" * 7
    gsc = bytes(CODEC.encode(GuidanceCommand(0.0, False)).message.data)
    assert gsc[3:] == b"\xff" * 5 and gsc[2] == 0b11111100
    mssc = bytes(CODEC.encode(SpeedCommand(1.0, 2.0, "forward")).message.data)
    assert mssc[5:] == b"\xff" * 3 and mssc[4] == 0b11111101


def test_values_exactly_at_every_range_limit_decode_and_are_not_flagged() -> None:
    """At the limit, not clamped and not rejected: 0.35 rad/s is not a whole number of raw units,
    so the decoded value is up to half a unit beyond it (the decoder's tolerance)."""
    frames = [
        ArticulatedCmd("engaged", 2.5, 0.35, -0.35, counter=1, session=7),
        ArticulatedCmd("engaged", -2.5, -0.35, 0.35, counter=1, session=7),
        ArticulatedState("engaged", "none", 1.5708, -1.5708, 8.191, counter=2),
        ArticulatedState("engaged", "none", -1.5708, 1.5708, -8.192, counter=2),
        SpeedCommand(0.0, 64.255, "forward"),
    ]
    for frame in frames:
        encoded = CODEC.encode(frame)
        assert encoded.clamped == (), frame
        got = CODEC.decode(encoded.message, session=7)
        assert not isinstance(got, Rejected), (frame, got)


def test_a_raw_value_one_unit_beyond_a_limit_is_rejected_below_and_above() -> None:
    def state(front_speed_raw: int, articulation_raw: int) -> can.Message:
        raw = {
            "AliveCounter": 1,
            "EngagementState": 0,
            "ExitCode": 0,
            "FrontSpeed": front_speed_raw,
            "Articulation": articulation_raw,
            "SteerAngle": 0,
            "CRC": 0,
        }
        draft = CODEC.state.encode(raw, scaling=False, strict=False)
        raw["CRC"] = profile2_crc(draft, CODEC.data_id(CODEC.state))
        data = CODEC.state.encode(raw, scaling=False, strict=False)
        return can.Message(arbitration_id=CODEC.state.frame_id, data=data)

    assert isinstance(CODEC.decode(state(0, -15708)), ArticulatedState)
    assert isinstance(CODEC.decode(state(0, 15708)), ArticulatedState)
    below = CODEC.decode(state(0, -15709))
    assert below.kind == "out_of_range" and "Articulation = -1.5709" in below.reason
    assert below.reason.endswith("below -1.5708")
    above = CODEC.decode(state(0, 15709))
    assert above.kind == "out_of_range" and "Articulation = 1.5709" in above.reason
    assert above.reason.endswith("above 1.5708")


def test_the_dbc_cycle_times_and_timeouts_in_seconds() -> None:
    assert CODEC.cycle_s(CODEC.cmd) == 0.05 and CODEC.timeout_s(CODEC.cmd) == 0.2
    assert CODEC.cycle_s(CODEC.state) == 0.1 and CODEC.timeout_s(CODEC.state) == 0.3
    assert CODEC.timeout_s(CODEC.gsc) == 0.2 and CODEC.timeout_s(CODEC.mssc) == 0.3


def test_a_frame_shorter_than_its_dlc_is_not_a_classic_8_byte_frame() -> None:
    good = CODEC.encode(ArticulatedCmd("off", 0.0, 0.0, 0.0)).message
    short = can.Message(arbitration_id=good.arbitration_id, data=bytes(good.data[:7]), dlc=8)
    got = CODEC.decode(short)
    assert (
        got.kind == "bad_frame"
        and got.reason == "ArticulatedCmd: needs a classic 8-byte data frame"
    )


@pytest.mark.parametrize("thing", [None, object(), b"\x00" * 8])
def test_decoding_something_that_is_not_a_can_message_is_a_rejection(thing: object) -> None:
    got = CODEC.decode(thing)
    assert got == Rejected(-1, "bad_frame", got.reason) and got.reason.startswith("undecodable: ")


def test_an_in_range_command_is_not_flagged_as_clamped() -> None:
    values, clamped = CODEC.clamp_command((1.0, 0.1, -0.2))
    assert values == (1.0, 0.1, -0.2) and clamped == ()
    assert CODEC.encode(GuidanceCommand(0.1, True)).clamped == ()


def test_a_command_carries_the_profile_2_crc_over_its_bytes_the_4_seal_bytes_and_the_id() -> None:
    for token, counter in ((1, 0), (0x00ABCDEF, 2), (TOKEN_MAX, 15)):
        cmd = ArticulatedCmd("engaged", 1.0, 0.0, 0.0, counter=counter, session=token)
        data = bytes(CODEC.encode(cmd).message.data)
        seal = hashlib.sha256(token.to_bytes(4, "little") + bytes([counter])).digest()[:4]
        expected = profile2_crc(data + seal, CODEC.data_id(CODEC.cmd))
        assert data[0] == expected, token
    off = bytes(CODEC.encode(ArticulatedCmd("off", 0.0, 0.0, 0.0)).message.data)
    assert off[0] == profile2_crc(off, CODEC.data_id(CODEC.cmd))  # no session: no token bytes


def test_the_gateway_and_ecu_frame_ids() -> None:
    ids = (CODEC.cmd, CODEC.gsc, CODEC.mssc, CODEC.heartbeat)
    assert CODEC.gateway_ids == tuple(m.frame_id for m in ids)
    assert CODEC.ecu_ids == (CODEC.state.frame_id, CODEC.session.frame_id)


@pytest.mark.parametrize("u", [(1.0, 0.0), (1.0, 0.0, 0.0, 9.0)])
def test_a_command_of_other_than_3_values_is_refused(u: tuple) -> None:
    with pytest.raises(ValueError):
        CODEC.clamp_command(u)


@pytest.mark.parametrize("counter", [True, "3", 1.0])
def test_an_alive_counter_that_is_not_an_integer_is_refused(counter: object) -> None:
    with pytest.raises(CodecError, match="alive counter must be an integer"):
        CODEC.encode(ArticulatedCmd("off", 0.0, 0.0, 0.0, counter=counter))


def test_an_fd_frame_or_a_dlc_above_8_is_not_a_classic_frame_even_with_8_bytes() -> None:
    good = CODEC.encode(ArticulatedCmd("off", 0.0, 0.0, 0.0)).message
    data = bytes(good.data)
    fd = can.Message(arbitration_id=good.arbitration_id, data=data, is_fd=True)
    long_dlc = can.Message(arbitration_id=good.arbitration_id, data=data, dlc=9)
    short_dlc = can.Message(arbitration_id=good.arbitration_id, data=data, dlc=7)
    for msg in (fd, long_dlc, short_dlc):
        got = CODEC.decode(msg)
        assert got.kind == "bad_frame" and "classic 8-byte" in got.reason, msg


def test_the_largest_valid_iso_raw_values_decode() -> None:
    gsc = CODEC.decode(_raw_frame(CODEC.gsc, {"Curvature": 0xFAFF, "CurvatureCommandStatus": 0}))
    assert gsc == GuidanceCommand(curvature=-8.03175, intended_to_steer=False)
    raw = {"SpeedSetpoint": 0xFAFF, "SpeedLimit": 0xFAFF, "Direction": 1}
    assert CODEC.decode(_raw_frame(CODEC.mssc, raw)) == SpeedCommand(64.255, 64.255, "forward")


class _NotAFrame:
    arbitration_id = "0x0CFF101C"  # a string where python-can has an int


def test_a_message_like_object_without_an_integer_id_is_rejected_with_id_minus_1() -> None:
    got = CODEC.decode(_NotAFrame())
    assert got.arbitration_id == -1 and got.kind == "bad_frame"


def test_a_dbc_with_overlapping_signals_is_refused(tmp_path: Path) -> None:
    text = DEFAULT_DBC.read_text()
    assert " SG_ Mode : 12|2@1+" in text
    broken = tmp_path / "overlap.dbc"
    broken.write_text(text.replace(" SG_ Mode : 12|2@1+", " SG_ Mode : 10|2@1+"))  # on the counter
    with pytest.raises(cantools.database.errors.Error):
        CanCodec(broken)


@pytest.mark.parametrize("token", [(1 << 32) + 1, 1 << 40])
def test_a_session_frame_token_above_2_32_is_refused_by_the_codec(token: int) -> None:
    with pytest.raises(CodecError, match=r"session token must be an integer in 1\.\.2\^32-1"):
        CODEC.encode(EcuSession(token, counter=0))


@pytest.mark.parametrize("sequence", [True, "5", 5.0])
def test_a_heartbeat_sequence_that_is_not_an_integer_is_refused(sequence: object) -> None:
    with pytest.raises(CodecError, match="heartbeat sequence must be an integer"):
        CODEC.encode(Heartbeat(sequence))


@pytest.mark.parametrize("value", [True, "1.0", None])
def test_a_physical_value_that_is_not_a_number_is_refused(value: object) -> None:
    with pytest.raises(CodecError, match=r"FrontSpeed must be a number"):
        CODEC.encode(ArticulatedCmd("engaged", value, 0.0, 0.0, session=5))


def test_nine_data_bytes_under_a_dlc_of_8_are_not_a_classic_frame() -> None:
    good = CODEC.encode(ArticulatedCmd("off", 0.0, 0.0, 0.0)).message
    long = can.Message(arbitration_id=good.arbitration_id, data=bytes(good.data) + b"\0", dlc=8)
    got = CODEC.decode(long)
    assert got.kind == "bad_frame" and "classic 8-byte" in got.reason


class _IdOnly:
    arbitration_id = 0x0CFF101C  # an integer id, but nothing else a frame has


def test_an_undecodable_object_with_an_integer_id_is_rejected_under_that_id() -> None:
    got = CODEC.decode(_IdOnly())
    assert (got.arbitration_id, got.kind) == (0x0CFF101C, "bad_frame")
