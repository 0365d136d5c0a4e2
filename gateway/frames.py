"""Typed values of the CAN frames in dbc/tractor.dbc (physical units, the project's sign conventions).

Angles and rates are positive to the left, speeds positive forward, as in the NMPC model. The codec
converts to the wire conventions (e.g. ISO 11783 curvature is positive to the right)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import can

COMMAND_MODES = ("off", "armed", "engaged")
STOP_REASONS = ("none", "command_timeout", "controller_lost")
ENGAGEMENT_STATES = ("off", "armed", "engaged", "fault")
# ArticulatedState.ExitCode value table, in raw-value order.
EXIT_CODES = (
    "none",
    "sequence_error",
    "commanded_off",
    "remote_command_timeout",
    "can_timeout",
    "bad_crc",
    "counter_repeated",
    "counter_jump",
    "out_of_range",
    "bad_frame",
)
SPEED_DIRECTIONS = ("reverse", "forward")
NO_SESSION = 0  # the session token of a sender that knows none: its frames can only say "off"

RejectKind = Literal["foreign", "bad_frame", "bad_crc", "out_of_range"]


@dataclass(frozen=True)
class ArticulatedCmd:
    """The NMPC inputs for the tractor ECU (PGN 0xFF10)."""

    mode: str  # COMMAND_MODES
    v_f: float  # m/s
    omega1: float  # articulation rate, rad/s
    omega2: float  # steering rate, rad/s
    stop_reason: str = "none"  # STOP_REASONS; why the gateway sends "off"
    counter: int = 0  # E2E alive counter 0..15
    # The ECU's session token folded into the CRC (see EcuSession); 0 = no session: "off" only.
    session: int = 0


@dataclass(frozen=True)
class ArticulatedState:
    """The tractor ECU's status and measurements (PGN 0xFF11)."""

    state: str  # ENGAGEMENT_STATES
    exit_code: str  # EXIT_CODES
    gamma: float  # rad
    phi: float  # rad
    v_f: float  # m/s
    counter: int = 0


@dataclass(frozen=True)
class EcuSession:
    """The tractor ECU's session token (PGN 0xFF12), random per power-up, announced with every
    ArticulatedState; the gateway folds it into the E2E data of ArticulatedCmd, so frames recorded
    in another session never arm or engage the ECU."""

    token: int  # 1..2^32-1
    counter: int = 0


@dataclass(frozen=True)
class GuidanceCommand:
    """ISO 11783-7 Guidance System Command; curvature in 1/m, positive left (project convention)."""

    curvature: float
    intended_to_steer: bool


@dataclass(frozen=True)
class SpeedCommand:
    """ISO 11783-7 Machine Selected Speed Command."""

    speed: float  # m/s, >= 0
    limit: float  # m/s, >= 0
    direction: str  # SPEED_DIRECTIONS


@dataclass(frozen=True)
class Heartbeat:
    sequence: int  # 0..250, 251 right after start


Frame = ArticulatedCmd | ArticulatedState | EcuSession | GuidanceCommand | SpeedCommand | Heartbeat


@dataclass(frozen=True)
class Rejected:
    """A received frame that is not a valid frame of the DBC; `kind` says how much to worry."""

    arbitration_id: int
    kind: RejectKind  # foreign: not ours (other ID, error/remote frame); others: ours but corrupt
    reason: str


@dataclass(frozen=True)
class Encoded:
    """A frame ready for the bus; `clamped` names the signals limited to their physical range."""

    message: can.Message
    clamped: tuple[str, ...] = ()
