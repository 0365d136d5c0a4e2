"""`plant/measurement`: what the tractor's sensors report, each reading with its own time stamp.

A controller with sensing on uses only this message, never the true `plant/state`. One message per
plant step k carries the readings that *arrived* during that step (a reading's `t` is when it was
measured, so latency shows as t < the message's t). A value the sensor marks invalid (no fix, a
failed self-test) travels as JSON null and is decoded to NaN: the receiver must reject it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from contract import fields as f

MEASUREMENT_VERSION = 1  # of the readings' layout, inside the codec's envelope version
SENSOR_KINDS = ("gnss", "heading", "gamma", "phi", "beta")
GNSS_QUALITIES = ("fixed", "float", "single", "none")
MAX_READINGS = 64
MAX_VALUE = 1e7  # contract sanity bound (m, rad); physical ranges are the receiver's job
MAX_TIME = 1e9
STATE_NAMES = ("x_t", "y_t", "theta_r", "gamma", "beta", "phi")


def _value(value: Any, name: str) -> float:
    """A number, or null for "invalid" (NaN)."""
    if value is None:
        return math.nan
    return f.finite(value, name, low=-MAX_VALUE, high=MAX_VALUE)


def _values(obj: Any, name: str) -> dict[str, float]:
    if not isinstance(obj, Mapping) or not obj or len(obj) > 8:
        raise f.ContractError(f"field {name!r} must be an object of 1 to 8 named numbers")
    return {f.text(k, f"{name} key", max_len=32): _value(v, f"{name}.{k}") for k, v in obj.items()}


def _std(obj: Any, name: str) -> dict[str, float]:
    if not isinstance(obj, Mapping) or len(obj) > 8:
        raise f.ContractError(f"field {name!r} must be an object of at most 8 named numbers")
    return {
        f.text(k, f"{name} key", max_len=32): f.finite(v, f"{name}.{k}", low=0.0, high=MAX_VALUE)
        for k, v in obj.items()
    }


@dataclass(frozen=True)
class Reading:
    """One sensor sample: `values` measured at time `t`, with the sensor's own 1-sigma `std`."""

    sensor: str  # one of SENSOR_KINDS
    t: float
    values: Mapping[str, float]
    std: Mapping[str, float] = field(default_factory=dict)
    quality: str = "fixed"  # GNSS fix quality; "fixed" for the other sensors

    def to_payload(self) -> dict[str, Any]:
        return {
            "sensor": self.sensor,
            "t": self.t,
            "values": {k: (float(v) if math.isfinite(v) else None) for k, v in self.values.items()},
            "std": {k: float(v) for k, v in self.std.items()},
            "quality": self.quality,
        }

    @classmethod
    def from_payload(cls, obj: Any, name: str) -> Reading:
        if not isinstance(obj, Mapping):
            raise f.ContractError(f"field {name!r} must be an object")
        unknown = set(obj) - {"sensor", "t", "values", "std", "quality"}
        if unknown:
            raise f.ContractError(
                f"field {name!r} has unknown keys {sorted(map(str, unknown))[:5]}"
            )
        return cls(
            sensor=f.text(f.require(obj, "sensor"), f"{name}.sensor", choices=SENSOR_KINDS),
            t=f.finite(f.require(obj, "t"), f"{name}.t", low=0.0, high=MAX_TIME),
            values=_values(f.require(obj, "values"), f"{name}.values"),
            std=_std(obj.get("std", {}), f"{name}.std"),
            quality=f.text(obj.get("quality", "fixed"), f"{name}.quality", choices=GNSS_QUALITIES),
        )


@dataclass(frozen=True)
class Measurement:
    """The readings delivered at plant step `seq` (sim time t), and the input the plant applied."""

    TYPE: ClassVar[str] = "plant_measurement"
    FIELDS: ClassVar[frozenset[str]] = frozenset(
        ("layout", "seq", "t", "readings", "u_applied", "run", "clock")
    )
    seq: int
    t: float
    readings: tuple[Reading, ...]
    u_applied: tuple[float, ...] = (0.0, 0.0, 0.0)  # [v_f, omega1, omega2] as the ECU reports it
    run: str = ""  # the plant run's id, as in plant_state
    clock: int | None = None  # the reference step (contract.messages.reference_clock); None: seq

    def to_payload(self) -> dict[str, Any]:
        return {
            "layout": MEASUREMENT_VERSION,
            "seq": self.seq,
            "t": self.t,
            "readings": [r.to_payload() for r in self.readings],
            "u_applied": dict(
                zip(("v_f", "omega1", "omega2"), map(float, self.u_applied), strict=True)
            ),
            "run": self.run,
        } | ({} if self.clock is None else {"clock": self.clock})

    @classmethod
    def from_payload(cls, obj: Mapping[str, Any]) -> Measurement:
        layout = obj.get("layout")
        if layout != MEASUREMENT_VERSION or isinstance(layout, bool):
            raise f.ContractError(
                f"unsupported measurement layout {layout!r}; this side speaks {MEASUREMENT_VERSION}"
            )
        readings = f.require(obj, "readings")
        if not isinstance(readings, list) or len(readings) > MAX_READINGS:
            raise f.ContractError(f"field 'readings' must be a list of at most {MAX_READINGS}")
        u = f.named_vector(
            obj.get("u_applied", dict.fromkeys(("v_f", "omega1", "omega2"), 0.0)),
            "u_applied",
            ("v_f", "omega1", "omega2"),
        )
        seq = f.integer(f.require(obj, "seq"), "seq")
        return cls(
            seq=seq,
            t=f.finite(f.require(obj, "t"), "t", low=0.0, high=MAX_TIME),
            readings=tuple(
                Reading.from_payload(r, f"readings[{i}]") for i, r in enumerate(readings)
            ),
            u_applied=u,
            run=f.run_id(obj.get("run", "")),
            clock=reference_clock(obj, seq),
        )


def reference_clock(obj: Mapping[str, Any], seq: int) -> int | None:
    """The optional `clock` field: the step of the time-indexed reference the plant is at, i.e.
    steps since the engaged ECU first applied a speed (before it, 0: the reference waits for the
    vehicle). Equal to seq when the ECU drives from step 0 (lockstep); never above seq."""
    if "clock" not in obj:
        return None
    return f.integer(obj["clock"], "clock", high=seq)


@dataclass(frozen=True)
class StateEstimate:
    """The sensed controller's estimate for plant step seq: the state it handed the NMPC (for time
    t_state, after delay compensation), from readings up to t_est; 1-sigma at t_est; how many
    readings it fused and rejected (by reason)."""

    TYPE: ClassVar[str] = "state_estimate"
    FIELDS: ClassVar[frozenset[str]] = frozenset(
        ("seq", "t", "t_est", "t_state", "state", "std", "accepted", "rejected")
    )
    seq: int
    t: float
    t_est: float
    t_state: float
    x: tuple[float, ...]
    std: tuple[float, ...]
    accepted: int = 0
    rejected: Mapping[str, int] = field(default_factory=dict)

    def to_payload(self) -> dict[str, Any]:
        return {
            "seq": self.seq,
            "t": self.t,
            "t_est": self.t_est,
            "t_state": self.t_state,
            "state": dict(zip(STATE_NAMES, self.x, strict=True)),
            "std": dict(zip(STATE_NAMES, self.std, strict=True)),
            "accepted": self.accepted,
            "rejected": dict(self.rejected),
        }

    @classmethod
    def from_payload(cls, obj: Mapping[str, Any]) -> StateEstimate:
        rejected = obj.get("rejected", {})
        if not isinstance(rejected, Mapping) or len(rejected) > 32:
            raise f.ContractError("field 'rejected' must be an object of counts")
        return cls(
            seq=f.integer(f.require(obj, "seq"), "seq"),
            t=f.finite(f.require(obj, "t"), "t", low=0.0, high=MAX_TIME),
            t_est=f.finite(f.require(obj, "t_est"), "t_est", low=0.0, high=MAX_TIME),
            t_state=f.finite(f.require(obj, "t_state"), "t_state", low=0.0, high=MAX_TIME),
            x=f.named_vector(f.require(obj, "state"), "state", STATE_NAMES),
            std=f.named_vector(f.require(obj, "std"), "std", STATE_NAMES),
            accepted=f.integer(obj.get("accepted", 0), "accepted"),
            rejected={
                f.text(k, "rejected key", max_len=32): f.integer(v, f"rejected.{k}")
                for k, v in rejected.items()
            },
        )
