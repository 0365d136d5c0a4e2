"""Frames <-> values for dbc/tractor.dbc, through cantools, with E2E protection.

Encoding clamps each value to its signal's physical range (and says which were clamped) and refuses
NaN/inf with CodecError, so nothing is sent. Decoding never raises: any frame (any ID, DLC, bytes,
CAN FD, error or remote frame) gives either a typed frame or a Rejected with the reason.
The stateful alive-counter check is the receiver's (gateway.e2e.CounterCheck)."""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import can
import cantools
from cantools.database.can import Message as DbcMessage

from gateway.e2e import COUNTER_MODULO, profile2_crc
from gateway.frames import (
    COMMAND_MODES,
    ENGAGEMENT_STATES,
    EXIT_CODES,
    NO_SESSION,
    SPEED_DIRECTIONS,
    STOP_REASONS,
    ArticulatedCmd,
    ArticulatedState,
    EcuSession,
    Encoded,
    Frame,
    GuidanceCommand,
    Heartbeat,
    Rejected,
    SpeedCommand,
)

DEFAULT_DBC = Path(__file__).resolve().parent.parent / "dbc" / "tractor.dbc"
FRAME_LENGTH = 8
ISO_NOT_VALID = 0xFAFF  # J1939: raw values above this mean "error" or "not available"
DIRECTION_RAW = {"reverse": 0, "forward": 1}


class CodecError(ValueError):
    """A value that cannot be put on the bus (NaN/inf, unknown mode, wrong type)."""


class CanCodec:
    def __init__(self, dbc_path: Path | str = DEFAULT_DBC) -> None:
        self.db = cantools.database.load_file(str(dbc_path), strict=True)
        self.cmd = self.db.get_message_by_name("ArticulatedCmd")
        self.state = self.db.get_message_by_name("ArticulatedState")
        self.gsc = self.db.get_message_by_name("GuidanceSystemCommand")
        self.mssc = self.db.get_message_by_name("MachineSelectedSpeedCommand")
        self.heartbeat = self.db.get_message_by_name("Heartbeat")
        self.session = self.db.get_message_by_name("EcuSession")
        self._by_id = {m.frame_id: m for m in self.db.messages}

    # ---- identities -------------------------------------------------------------------------
    @property
    def gateway_ids(self) -> tuple[int, ...]:
        """The frames the gateway sends."""
        return tuple(m.frame_id for m in (self.cmd, self.gsc, self.mssc, self.heartbeat))

    @property
    def ecu_ids(self) -> tuple[int, ...]:
        """The frames the tractor ECU sends (what the gateway receives)."""
        return (self.state.frame_id, self.session.frame_id)

    def cycle_s(self, message: DbcMessage) -> float:
        return float(message.cycle_time) / 1000.0

    def timeout_s(self, message: DbcMessage) -> float:
        return float(message.dbc.attributes["TimeoutMs"].value) / 1000.0

    @staticmethod
    def data_id(message: DbcMessage) -> int:
        return int(message.dbc.attributes["E2E_DataID"].value)

    # ---- encoding ---------------------------------------------------------------------------
    def encode(self, frame: Frame) -> Encoded:
        if isinstance(frame, ArticulatedCmd):
            return self._encode_cmd(frame)
        if isinstance(frame, ArticulatedState):
            return self._encode_state(frame)
        if isinstance(frame, EcuSession):
            return self._encode_session(frame)
        if isinstance(frame, GuidanceCommand):
            return self._encode_gsc(frame)
        if isinstance(frame, SpeedCommand):
            return self._encode_mssc(frame)
        if isinstance(frame, Heartbeat):
            return self._encode_heartbeat(frame)
        raise CodecError(f"not a frame of the DBC: {frame!r}")

    def _encode_cmd(self, f: ArticulatedCmd) -> Encoded:
        signals = {
            "AliveCounter": _counter(f.counter),
            "Mode": _choice(f.mode, COMMAND_MODES, "mode"),
            "StopReason": _choice(f.stop_reason, STOP_REASONS, "stop_reason"),
        }
        physical = {"SteerRate": f.omega2, "ArticulationRate": f.omega1, "FrontSpeed": f.v_f}
        seal = _session_bytes(f.session, signals["AliveCounter"])
        return self._protected(self.cmd, signals, physical, seal)

    def _encode_session(self, f: EcuSession) -> Encoded:
        token = f.token
        if isinstance(token, bool) or not isinstance(token, int) or not 0 < token < 1 << 32:
            raise CodecError(f"session token must be an integer in 1..2^32-1, got {token!r}")
        signals = {"AliveCounter": _counter(f.counter), "SessionToken": token}
        return self._protected(self.session, signals, {})

    def _encode_state(self, f: ArticulatedState) -> Encoded:
        signals = {
            "AliveCounter": _counter(f.counter),
            "EngagementState": _choice(f.state, ENGAGEMENT_STATES, "state"),
            "ExitCode": _choice(f.exit_code, EXIT_CODES, "exit_code"),
        }
        physical = {"FrontSpeed": f.v_f, "Articulation": f.gamma, "SteerAngle": f.phi}
        return self._protected(self.state, signals, physical)

    def _encode_gsc(self, f: GuidanceCommand) -> Encoded:
        # ISO 11783-7: km^-1, positive = right turn; the project's curvature is 1/m, positive left.
        values, clamped = _clamp(
            self.gsc, {"Curvature": -1000.0 * _finite(f.curvature, "curvature")}
        )
        values |= {"CurvatureCommandStatus": 1 if f.intended_to_steer else 0}
        return self._plain(self.gsc, values, clamped)

    def _encode_mssc(self, f: SpeedCommand) -> Encoded:
        speeds = {"SpeedSetpoint": f.speed, "SpeedLimit": f.limit}
        values, clamped = _clamp(self.mssc, {k: _finite(v, k) for k, v in speeds.items()})
        if f.direction not in DIRECTION_RAW:
            raise CodecError(f"direction must be one of {SPEED_DIRECTIONS}, got {f.direction!r}")
        values |= {"Direction": DIRECTION_RAW[f.direction]}
        return self._plain(self.mssc, values, clamped)

    def _encode_heartbeat(self, f: Heartbeat) -> Encoded:
        if isinstance(f.sequence, bool) or not isinstance(f.sequence, int):
            raise CodecError(f"heartbeat sequence must be an integer, got {f.sequence!r}")
        if not 0 <= f.sequence <= 251:
            raise CodecError(f"heartbeat sequence must be in 0..251, got {f.sequence}")
        return self._plain(self.heartbeat, {"Sequence": f.sequence}, ())

    def clamp_command(
        self, u: tuple[float, float, float]
    ) -> tuple[tuple[float, ...], tuple[str, ...]]:
        """(v_f, omega1, omega2) limited to ArticulatedCmd's ranges, and the signals limited: the
        one command every frame (ArticulatedCmd, GSC, MSSC) is computed from."""
        names = ("FrontSpeed", "ArticulationRate", "SteerRate")
        values, clamped = _clamp(
            self.cmd, {n: _finite(v, n) for n, v in zip(names, u, strict=True)}
        )
        return tuple(values[n] for n in names), clamped

    def _protected(
        self,
        message: DbcMessage,
        signals: dict[str, int],
        physical: dict[str, float],
        extra: bytes = b"",
    ) -> Encoded:
        values, clamped = _clamp(message, {k: _finite(v, k) for k, v in physical.items()})
        values |= signals
        # E2E P2: encode with CRC 0, compute the CRC over that data, encode again with it.
        draft = message.encode({**values, "CRC": 0}, strict=True)
        crc = profile2_crc(draft + extra, self.data_id(message))
        data = message.encode({**values, "CRC": crc}, strict=True)
        return Encoded(_can_message(message, data), clamped)

    def _plain(
        self, message: DbcMessage, values: dict[str, Any], clamped: tuple[str, ...]
    ) -> Encoded:
        reserved = {s.name: (1 << s.length) - 1 for s in message.signals if s.name == "Reserved"}
        data = message.encode({**values, **reserved}, strict=True)  # J1939: reserved bits are 1
        return Encoded(_can_message(message, data), clamped)

    # ---- decoding ---------------------------------------------------------------------------
    def decode(self, msg: can.Message, session: int = NO_SESSION) -> Frame | Rejected:
        """`session`: the receiving ECU's token, which an ArticulatedCmd's CRC must include (a
        frame protected without a session, token 0, passes only as "off")."""
        try:
            return self._decode(msg, session)
        except Exception as exc:
            return Rejected(_arbitration_id(msg), "bad_frame", f"undecodable: {exc}")

    def _decode(self, msg: can.Message, session: int) -> Frame | Rejected:
        arbitration_id = msg.arbitration_id
        if msg.is_error_frame:
            return Rejected(arbitration_id, "foreign", "error frame")
        if msg.is_remote_frame:
            return Rejected(arbitration_id, "foreign", "remote frame")
        message = self._by_id.get(arbitration_id) if msg.is_extended_id else None
        if message is None:
            return Rejected(arbitration_id, "foreign", f"unknown ID 0x{arbitration_id:X}")
        data = bytes(msg.data)
        if msg.is_fd or len(data) != FRAME_LENGTH or msg.dlc != FRAME_LENGTH:
            return Rejected(
                arbitration_id, "bad_frame", f"{message.name}: needs a classic 8-byte data frame"
            )
        raw = message.decode(data, decode_choices=False, scaling=False)
        if not self._crc_ok(message, data, raw, session):
            return Rejected(arbitration_id, "bad_crc", f"{message.name}: CRC mismatch")
        physical = message.decode(data, decode_choices=False, scaling=True)
        out_of_range = _out_of_range(message, physical)
        if out_of_range:
            return Rejected(arbitration_id, "out_of_range", f"{message.name}: {out_of_range}")
        if message is self.cmd:
            session = self._cmd_session(data, raw, session) or NO_SESSION
        return self._typed(message, raw, physical, session)

    def _crc_ok(
        self, message: DbcMessage, data: bytes, raw: Mapping[str, Any], session: int
    ) -> bool:
        if message is self.cmd:
            return self._cmd_session(data, raw, session) is not None
        if message in (self.state, self.session):
            return bool(raw["CRC"] == profile2_crc(data, self.data_id(message)))
        return True  # the ISO frames carry no E2E protection

    def _cmd_session(self, data: bytes, raw: Mapping[str, Any], session: int) -> int | None:
        """The token the command's CRC was computed with: the receiver's, or none for an "off"
        frame; None if neither matches (a corrupt frame or another session's)."""
        data_id = self.data_id(self.cmd)
        counter = int(raw["AliveCounter"])
        if raw["CRC"] == profile2_crc(data + _session_bytes(session, counter), data_id):
            return session
        off = raw["Mode"] == COMMAND_MODES.index("off")
        if off and raw["CRC"] == profile2_crc(data + _session_bytes(NO_SESSION, counter), data_id):
            return NO_SESSION
        return None

    def _typed(
        self, message: DbcMessage, raw: Mapping[str, Any], phys: Mapping[str, Any], session: int
    ) -> Frame | Rejected:
        if message is self.cmd:
            return ArticulatedCmd(
                mode=COMMAND_MODES[raw["Mode"]],
                v_f=float(phys["FrontSpeed"]),
                omega1=float(phys["ArticulationRate"]),
                omega2=float(phys["SteerRate"]),
                stop_reason=STOP_REASONS[raw["StopReason"]],
                counter=int(raw["AliveCounter"]),
                session=session,
            )
        if message is self.state:
            return ArticulatedState(
                state=ENGAGEMENT_STATES[raw["EngagementState"]],
                exit_code=EXIT_CODES[raw["ExitCode"]],
                gamma=float(phys["Articulation"]),
                phi=float(phys["SteerAngle"]),
                v_f=float(phys["FrontSpeed"]),
                counter=int(raw["AliveCounter"]),
            )
        if message is self.session:
            return EcuSession(token=int(raw["SessionToken"]), counter=int(raw["AliveCounter"]))
        if message is self.gsc:
            return self._typed_gsc(raw, phys)
        if message is self.mssc:
            return self._typed_mssc(raw, phys)
        return Heartbeat(sequence=int(raw["Sequence"]))

    def _typed_gsc(self, raw: Mapping[str, Any], phys: Mapping[str, Any]) -> Frame | Rejected:
        if raw["Curvature"] > ISO_NOT_VALID or raw["CurvatureCommandStatus"] > 1:
            return Rejected(self.gsc.frame_id, "out_of_range", "GSC: curvature not available")
        return GuidanceCommand(
            curvature=-float(phys["Curvature"]) / 1000.0,
            intended_to_steer=raw["CurvatureCommandStatus"] == 1,
        )

    def _typed_mssc(self, raw: Mapping[str, Any], phys: Mapping[str, Any]) -> Frame | Rejected:
        if max(raw["SpeedSetpoint"], raw["SpeedLimit"]) > ISO_NOT_VALID or raw["Direction"] > 1:
            return Rejected(self.mssc.frame_id, "out_of_range", "MSSC: speed not available")
        return SpeedCommand(
            speed=float(phys["SpeedSetpoint"]),
            limit=float(phys["SpeedLimit"]),
            direction=SPEED_DIRECTIONS[raw["Direction"]],
        )


def _finite(value: float, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise CodecError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise CodecError(f"{name} must be finite, got {value!r}; nothing is sent")
    return float(value)


def _session_bytes(token: int, counter: int) -> bytes:
    """The session seal as it enters the CRC (after bytes 1-7, before the data ID): the first 4
    bytes of SHA-256(token, 4 bytes little-endian + the alive counter, 1 byte); no session adds
    nothing, so such a frame carries the plain profile 2 CRC.

    Why hashed, and per counter: a CRC is linear, so with the raw token folded in, the CRCs of one
    frame under two tokens differ by a constant that depends on the tokens alone. For 1 token pair
    in 256 it is 0, and then every frame of one session passes in the other: a replayed log
    engaged a freshly started ECU. Hashed per counter, a frame of another session passes for 1
    counter value in 256, independently for each, so a replay faults the ECU at its first or
    second armed/engaged frame (engaging takes two: about 1 replay in 65,536, then faulting)."""
    if isinstance(token, bool) or not isinstance(token, int) or not 0 <= token < 1 << 32:
        raise CodecError(f"session token must be an integer in 0..2^32-1, got {token!r}")
    if token == NO_SESSION:
        return b""
    return hashlib.sha256(token.to_bytes(4, "little") + bytes([counter])).digest()[:4]


def _counter(counter: int) -> int:
    if isinstance(counter, bool) or not isinstance(counter, int):
        raise CodecError(f"alive counter must be an integer, got {counter!r}")
    return counter % COUNTER_MODULO


def _choice(value: str, choices: tuple[str, ...], name: str) -> int:
    if value not in choices:
        raise CodecError(f"{name} must be one of {choices}, got {value!r}")
    return choices.index(value)


def _clamp(
    message: DbcMessage, values: dict[str, float]
) -> tuple[dict[str, float], tuple[str, ...]]:
    """Limit each value to its signal's [minimum, maximum]; return the names that were limited."""
    out: dict[str, float] = {}
    clamped: list[str] = []
    for name, value in values.items():
        signal = message.get_signal_by_name(name)
        limited = min(max(value, float(signal.minimum)), float(signal.maximum))
        if limited != value:
            clamped.append(name)
        out[name] = limited
    return out, tuple(clamped)


def _out_of_range(message: DbcMessage, physical: Mapping[str, Any]) -> str:
    # Small tolerance: a limit such as 0.35 rad/s is not exactly representable in raw units.
    for signal in message.signals:
        value = physical[signal.name]
        tolerance = 0.5 * float(signal.scale)
        low, high = signal.minimum, signal.maximum
        if low is not None and value < float(low) - tolerance:
            return f"{signal.name} = {value} below {low}"
        if high is not None and value > float(high) + tolerance:
            return f"{signal.name} = {value} above {high}"
    return ""


def _can_message(message: DbcMessage, data: bytes) -> can.Message:
    return can.Message(
        arbitration_id=message.frame_id, is_extended_id=True, data=data, dlc=len(data)
    )


def _arbitration_id(msg: object) -> int:
    value = getattr(msg, "arbitration_id", -1)
    return value if isinstance(value, int) else -1
