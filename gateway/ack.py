"""`gateway/ack`: the gateway's word that the frames for a command are on the bus (lockstep sync).

Published right after the bus accepted the ArticulatedCmd frame(s) carrying command `seq`. The
runner waits for the ack of seq k, then lets the ECU read the bus until the ArticulatedCmd with
alive counter `counter` arrived: so it knows the frames of step k are in before stepping the plant.
Follows the contract's conventions (versioned JSON through contract.encode/decode)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from contract import KeySpace
from contract import fields as f


def ack_key(keys: KeySpace) -> str:
    return f"{keys.root}/gateway/ack"


@dataclass(frozen=True)
class GatewayAck:
    TYPE: ClassVar[str] = "gateway_ack"
    seq: int  # the command's seq (= the plant state it answers)
    t: float  # the command's sim time
    counter: int  # alive counter of the last ArticulatedCmd sent for it
    clamped: tuple[str, ...] = ()  # signals limited to their physical range
    counts: Mapping[str, int] = field(default_factory=dict)  # the gateway's LinkCounts so far

    def to_payload(self) -> dict[str, Any]:
        return {
            "seq": self.seq,
            "t": self.t,
            "counter": self.counter,
            "clamped": list(self.clamped),
            "counts": dict(self.counts),
        }

    @classmethod
    def from_payload(cls, obj: Mapping[str, Any]) -> GatewayAck:
        clamped = f.require(obj, "clamped")
        counts = f.require(obj, "counts")
        if not isinstance(clamped, list) or not isinstance(counts, dict):
            raise f.ContractError("gateway_ack: clamped must be a list, counts an object")
        return cls(
            seq=f.integer(f.require(obj, "seq"), "seq"),
            t=f.finite(f.require(obj, "t"), "t", low=0.0),
            counter=f.integer(f.require(obj, "counter"), "counter", high=15),
            clamped=tuple(f.text(c, "clamped", max_len=64) for c in clamped),
            counts={str(k): f.integer(v, f"counts.{k}") for k, v in counts.items()},
        )
