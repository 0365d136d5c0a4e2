"""When the ECU drove the vehicle during a run: its first engage, every time it left engaged
(with the ECU's exit code) and how long it took to re-engage; for metrics.json and the report.

A run's tracking bands say how well the controller followed the path; a link fault or a
disengage mid-run changes what those numbers mean (the re-engage ramp costs along-track error),
so the run says it beside them instead of leaving a reader to guess from a large e_x."""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol


class _Applied(Protocol):
    @property
    def engaged(self) -> bool: ...

    exit_code: str


class _Step(Protocol):
    t: float
    applied: _Applied


@dataclass(frozen=True)
class Disengagement:
    t: float  # the first step the ECU was not engaged
    exit_code: str  # the ECU's exit code at that step (why it left engaged)
    reengaged_t: float | None  # the next step it was engaged again (None: not before the end)


def disengagements(records: Sequence[_Step]) -> list[Disengagement]:
    """Every engaged -> not engaged transition, with when the ECU engaged again."""
    out = []
    for i, (before, after) in enumerate(itertools.pairwise(records)):
        if before.applied.engaged and not after.applied.engaged:
            later = (r.t for r in records[i + 2 :] if r.applied.engaged)
            out.append(Disengagement(after.t, after.applied.exit_code, next(later, None)))
    return out


def engagement_metrics(records: Sequence[_Step]) -> dict:
    """metrics.json `engagement`: first engage, the share of steps engaged since then, and each
    disengagement (time, exit code, seconds until re-engaged or null)."""
    first = next((i for i, r in enumerate(records) if r.applied.engaged), None)
    if first is None:
        return {"first_engaged_s": None, "engaged_fraction": 0.0, "disengagements": []}
    since = records[first:]
    engaged = sum(1 for r in since if r.applied.engaged)
    return {
        "first_engaged_s": round(records[first].t, 6),
        "engaged_fraction": round(engaged / len(since), 6),
        "disengagements": [
            {
                "t": round(d.t, 6),
                "exit_code": d.exit_code,
                "reengaged_after_s": None
                if d.reengaged_t is None
                else round(d.reengaged_t - d.t, 6),
            }
            for d in disengagements(records)
        ],
    }


def engagement_line(engagement: dict | None) -> str:
    """One report sentence: engaged throughout, or each disengagement and its recovery."""
    if not engagement or engagement["first_engaged_s"] is None:
        return "ECU: never engaged."
    head = f"ECU: engaged from {engagement['first_engaged_s']:.2f} s"
    offs = engagement["disengagements"]
    if not offs:
        return head + ", never left engaged."
    parts = []
    for d in offs:
        back = d["reengaged_after_s"]
        again = "not re-engaged" if back is None else f"re-engaged {back:.2f} s later"
        parts.append(f"{d['exit_code']} at {d['t']:.2f} s, {again}")
    return (
        f"{head}; **left engaged {len(offs)}×** ({'; '.join(parts)}): the errors above include "
        "each stop and re-engage."
    )
