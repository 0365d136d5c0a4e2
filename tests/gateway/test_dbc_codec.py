"""The DBC and the codec: IDs, round trips, E2E rejection, clamping, non-finite values."""

from __future__ import annotations

import math

import can
import cantools
import pytest

from gateway.codec import DEFAULT_DBC, CanCodec, CodecError
from gateway.e2e import CounterCheck, profile2_crc
from gateway.frames import (
    ArticulatedCmd,
    ArticulatedState,
    GuidanceCommand,
    Heartbeat,
    Rejected,
    SpeedCommand,
)

CODEC = CanCodec()
EXPECTED = {
    "ArticulatedCmd": (0x0CFF101C, 50),
    "ArticulatedState": (0x0CFF11F0, 100),
    "EcuSession": (0x0CFF12F0, 100),
    "GuidanceSystemCommand": (0x0CAD131C, 100),
    "MachineSelectedSpeedCommand": (0x0CFD431C, 100),
    "Heartbeat": (0x0CF0E41C, 100),
}
FRAMES = [
    ArticulatedCmd("engaged", 1.923, 0.1234, -0.2001, counter=7),
    ArticulatedCmd("off", 0.0, 0.0, 0.0, "controller_lost", counter=15),
    ArticulatedCmd("armed", -0.5, -0.35, 0.35, counter=0),
    ArticulatedState("fault", "bad_crc", 0.7854, -0.5236, 1.3, counter=4),
    ArticulatedState("engaged", "none", -1.5708, 1.5708, -8.0, counter=9),
    GuidanceCommand(0.2, True),
    GuidanceCommand(-0.0125, False),
    SpeedCommand(1.92, 2.5, "forward"),
    SpeedCommand(0.3, 2.5, "reverse"),
    Heartbeat(251),
    Heartbeat(0),
]


def test_dbc_loads_strictly_with_j1939_29_bit_ids_and_cycle_times() -> None:
    db = cantools.database.load_file(str(DEFAULT_DBC), strict=True)
    found = {m.name: (m.frame_id, m.cycle_time) for m in db.messages}
    assert found == EXPECTED
    for message in db.messages:
        assert message.is_extended_frame and message.length == 8
        assert message.protocol == "j1939"
        assert all(s.byte_order == "little_endian" for s in message.signals)
    ids = {CODEC.data_id(m) for m in (CODEC.cmd, CODEC.state, CODEC.session)}
    assert len(ids) == 3


@pytest.mark.parametrize("frame", FRAMES, ids=lambda f: type(f).__name__)
def test_every_frame_round_trips_within_its_resolution(frame: object) -> None:
    encoded = CODEC.encode(frame)  # type: ignore[arg-type]
    msg = encoded.message
    assert msg.is_extended_id and msg.dlc == 8 and not encoded.clamped
    decoded = CODEC.decode(msg)
    assert type(decoded) is type(frame)
    for name, value in vars(frame).items():
        got = getattr(decoded, name)
        if isinstance(value, float):
            assert got == pytest.approx(value, abs=2.6e-4), name  # GSC: 0.25 km^-1
        else:
            assert got == value, name


def test_gsc_uses_the_iso_sign_and_units() -> None:
    msg = CODEC.encode(GuidanceCommand(0.2, True)).message  # 0.2 1/m to the left
    raw = CODEC.gsc.decode(msg.data, decode_choices=False)
    assert raw["Curvature"] == pytest.approx(-200.0)  # ISO: km^-1, positive right
    assert raw["CurvatureCommandStatus"] == 1


def test_e2e_crc_is_autosar_profile2_over_the_cantools_encoded_bytes() -> None:
    msg = CODEC.encode(FRAMES[0]).message
    data = bytes(msg.data)
    assert data[0] == profile2_crc(data, CODEC.data_id(CODEC.cmd))
    assert data[1] & 0x0F == 7
    # The same values under the other frame's data ID give another CRC: no masquerading.
    assert data[0] != profile2_crc(data, CODEC.data_id(CODEC.state))


@pytest.mark.parametrize("frame", FRAMES[:5], ids=lambda f: f"{type(f).__name__}-{f.counter}")
def test_every_single_bit_flip_of_a_protected_frame_is_rejected(frame: object) -> None:
    data = bytes(CODEC.encode(frame).message.data)  # type: ignore[arg-type]
    arbitration_id = (
        CODEC.cmd.frame_id if isinstance(frame, ArticulatedCmd) else CODEC.state.frame_id
    )
    for bit in range(64):
        flipped = bytearray(data)
        flipped[bit // 8] ^= 1 << (bit % 8)
        got = CODEC.decode(can.Message(arbitration_id=arbitration_id, data=flipped))
        assert isinstance(got, Rejected) and got.kind == "bad_crc", bit


def test_frames_that_are_not_classic_29_bit_data_frames_are_rejected() -> None:
    good = CODEC.encode(FRAMES[0]).message
    cases = {
        "foreign": [
            can.Message(arbitration_id=good.arbitration_id, is_extended_id=False, data=good.data),
            can.Message(arbitration_id=0x18FEF100, data=good.data),
            can.Message(arbitration_id=good.arbitration_id, is_remote_frame=True, dlc=8),
            can.Message(is_error_frame=True, arbitration_id=good.arbitration_id),
        ],
        "bad_frame": [
            can.Message(arbitration_id=good.arbitration_id, data=good.data[:7]),
            can.Message(
                arbitration_id=good.arbitration_id, data=bytes(good.data) + b"\0" * 4, is_fd=True
            ),
        ],
    }
    for kind, messages in cases.items():
        for msg in messages:
            got = CODEC.decode(msg)
            assert isinstance(got, Rejected) and got.kind == kind, msg


def test_out_of_range_raw_values_with_a_valid_crc_are_rejected() -> None:
    # Build a frame whose raw v_f (3.0 m/s) exceeds the DBC range, with a correct CRC.
    values = {
        "AliveCounter": 1,
        "Mode": 2,
        "StopReason": 0,
        "SteerRate": 0.0,
        "ArticulationRate": 0.0,
        "FrontSpeed": 3.0,
        "CRC": 0,
    }
    draft = CODEC.cmd.encode(values, strict=False)
    data = CODEC.cmd.encode({**values, "CRC": profile2_crc(draft, 16)}, strict=False)
    got = CODEC.decode(can.Message(arbitration_id=CODEC.cmd.frame_id, data=data))
    assert isinstance(got, Rejected) and got.kind == "out_of_range"
    mode3 = {**values, "FrontSpeed": 0.0, "Mode": 3}
    draft = CODEC.cmd.encode(mode3, strict=False)
    data = CODEC.cmd.encode({**mode3, "CRC": profile2_crc(draft, 16)}, strict=False)
    got = CODEC.decode(can.Message(arbitration_id=CODEC.cmd.frame_id, data=data))
    assert isinstance(got, Rejected) and got.kind == "out_of_range"


def test_values_beyond_the_physical_range_are_clamped_and_flagged() -> None:
    encoded = CODEC.encode(ArticulatedCmd("engaged", 7.0, -1.0, 0.1, counter=3))
    assert set(encoded.clamped) == {"FrontSpeed", "ArticulationRate"}
    decoded = CODEC.decode(encoded.message)
    assert isinstance(decoded, ArticulatedCmd)
    assert (decoded.v_f, decoded.omega1, decoded.omega2) == pytest.approx((2.5, -0.35, 0.1))
    assert CODEC.encode(GuidanceCommand(100.0, True)).clamped == ("Curvature",)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_values_raise_and_produce_no_frame(bad: float) -> None:
    for frame in (
        ArticulatedCmd("engaged", bad, 0.0, 0.0),
        ArticulatedCmd("engaged", 0.0, 0.0, bad),
        ArticulatedState("engaged", "none", bad, 0.0, 0.0),
        GuidanceCommand(bad, True),
        SpeedCommand(bad, 2.5, "forward"),
    ):
        with pytest.raises(CodecError, match="finite"):
            CODEC.encode(frame)


def test_unknown_modes_are_refused_when_encoding() -> None:
    with pytest.raises(CodecError):
        CODEC.encode(ArticulatedCmd("track", 0.0, 0.0, 0.0))
    with pytest.raises(CodecError):
        CODEC.encode(Heartbeat(300))


def test_counter_check_accepts_steps_up_to_max_delta_and_flags_repeats_and_jumps() -> None:
    check = CounterCheck(max_delta=2)
    verdicts = [check.check(c) for c in (14, 15, 0, 2, 2, 6)]
    assert verdicts == ["first", "ok", "ok", "ok", "repeated", "jump"]
    check.resync()
    assert check.check(11) == "first"


def test_heartbeat_sequence_is_initial_then_0_to_250() -> None:
    from gateway.core import _next_heartbeat

    sequence = [251]
    for _ in range(253):
        sequence.append(_next_heartbeat(sequence[-1]))
    assert sequence[:3] == [251, 0, 1] and sequence[251:254] == [250, 0, 1]
    assert 251 not in sequence[1:]


def test_bus_filters_are_exact_29_bit_matches_and_a_missing_socketcan_fails_clearly() -> None:
    from gateway.bus import BusConfig, open_bus, receive_filters

    assert receive_filters([0x0CFF11F0]) == [
        {"can_id": 0x0CFF11F0, "can_mask": 0x1FFFFFFF | 0x40000000, "extended": True}
    ]
    # A channel that exists nowhere: refused clearly with or without a kernel CAN stack.
    with pytest.raises(can.CanInitializationError, match="socketcan:tsilnone0"):
        open_bus(BusConfig("socketcan", "tsilnone0"), [0x0CFF11F0])
