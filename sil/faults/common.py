"""What every fault row shares: the row record, short runs, and figures read off the step records
(ECU engagement, disengages, deceleration)."""

from __future__ import annotations

import dataclasses
import itertools
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sil.engagement import disengagements
from sil.plant_node import StepRecord
from sil.runner import RunConfig, RunContext, RunHooks, RunResult, run_sil

if TYPE_CHECKING:
    from scenario import Scenario

V_F_DECEL = 5.0  # m/s^2: the ECU's (and the NMPC's) v_f rate limit, 0.5 m/s per 0.1 s step
TS = 0.1


@dataclass
class Row:
    fault: str
    expected: str
    observed: dict[str, Any] = field(default_factory=dict)
    passed: bool = False

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


class Hooks(RunHooks):
    """RunHooks that keep the context and every step record."""

    def __init__(self) -> None:
        self.context: RunContext | None = None
        self.records: list[StepRecord] = []

    def on_start(self, context: RunContext) -> None:
        self.context = context

    def on_step(self, k: int, context: RunContext, record: StepRecord) -> bool:
        self.records.append(record)
        return self.step(k, context, record)

    def step(self, k: int, context: RunContext, record: StepRecord) -> bool:
        return True


ACTIVE: dict[str, Scenario] = {}  # "scenario": the field every row runs on (default paper-field)


def run(out: Path, hooks: RunHooks, **config: Any) -> RunResult:
    config.setdefault("progress", False)
    config.setdefault("solver", "fast")
    if "scenario" in ACTIVE:
        config.setdefault("scenario", ACTIVE["scenario"].label)
        config.setdefault("resolved", ACTIVE["scenario"])
    return run_sil(RunConfig(out=out, **config), hooks)


def disengages(records: list[StepRecord]) -> list[tuple[float, str]]:
    """(time, exit code) of every engaged -> not engaged transition."""
    return [(d.t, d.exit_code) for d in disengagements(records)]


def max_decel_per_step(records: list[StepRecord], since: float) -> float:
    """Largest drop of |v_f| between consecutive steps at or after `since` (m/s per step)."""
    v = [abs(r.applied.v_f) for r in records if r.t >= since - 1e-9]
    return max((a - b for a, b in itertools.pairwise(v)), default=0.0)


def stopped_at(records: list[StepRecord], since: float) -> float | None:
    for r in records:
        if r.t >= since - 1e-9 and abs(r.applied.v_f) < 1e-9:
            return r.t
    return None


def wait_until(condition: Callable[[], bool], timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.02)
    return condition()


def alive(context: RunContext, component: str) -> bool:
    key = context.keys.alive(component)
    replies = context.plant.session.liveliness().get(key, timeout=0.5)
    return any(r.ok is not None for r in replies)


class LogCounter(logging.Handler):
    """Counts (and keeps) the log records of the named loggers at WARNING or above."""

    def __init__(self, *names: str) -> None:
        super().__init__(logging.WARNING)
        self.names = names
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(f"{record.name}: {record.getMessage()}")

    def __enter__(self) -> LogCounter:
        for name in self.names:
            logging.getLogger(name).addHandler(self)
        return self

    def __exit__(self, *exc: object) -> None:
        for name in self.names:
            logging.getLogger(name).removeHandler(self)


def rounded(value: float | None, digits: int = 3) -> float | None:
    return None if value is None else round(float(value), digits)
