"""Fault rows on the CAN link (inline layout, the gateway's bus wrapped by FaultyBus): dropped,
corrupted / replayed / repeated / counter-jumping, and delayed frames."""

from __future__ import annotations

import random
from pathlib import Path

import can

from gateway.codec import CanCodec
from sil.faults.bus import FaultyBus, flip_bits, with_counter
from sil.faults.common import Hooks, Row, disengages, rounded, run
from sil.faults.taps import EcuTap
from sil.runner import RunContext

FIRST_TURN_STEPS = 340


class LinkHooks(Hooks):
    """Wraps the gateway's bus with a FaultyBus and taps the ECU (and tells a Corrupter the
    ECU's session token, as a faulty sender in the same session would know it)."""

    def __init__(self, **faults: object) -> None:
        super().__init__()
        self.faults = faults
        self.faulty: FaultyBus | None = None
        self.tap: EcuTap | None = None

    def wrap_gateway_bus(self, bus: can.BusABC) -> can.BusABC:  # type: ignore[override]
        self.faulty = FaultyBus(bus, **self.faults)  # type: ignore[arg-type]
        return self.faulty

    def on_start(self, context: RunContext) -> None:
        super().on_start(context)
        self.tap = EcuTap(context.plant.ecu, self.faulty)
        mutate = self.faults.get("mutate")
        if isinstance(mutate, Corrupter):
            mutate.session = context.plant.ecu.rules.session_token


# -- dropped frames ---------------------------------------------------------------------------
def can_drop(out: Path, p: float, steps: int = FIRST_TURN_STEPS) -> Row:
    row = Row(
        f"CAN frames dropped p={p:.0%}",
        "loop keeps tracking; metrics show the degradation; no false disengage at 1 %",
    )
    hooks = LinkHooks(drop_p=p, drop_rx_p=p, seed=1)
    result = run(out, hooks, steps=steps, deadline_s=0.3)
    assert hooks.faulty is not None and hooks.tap is not None
    world = result.metrics["tracking"]["world"]
    offs = disengages(hooks.records)
    engaged = sum(r.applied.engaged for r in hooks.records) / len(hooks.records)
    row.observed = {
        "steps": len(hooks.records),
        "frames_sent": hooks.faulty.counts.sent,
        "dropped_tx": hooks.faulty.counts.dropped_tx,
        "dropped_rx": hooks.faulty.counts.dropped_rx,
        "ecu_rejected": hooks.tap.ecu.counts.frames_rejected,
        "disengages": len(offs),
        "disengage_exit_codes": sorted({code for _, code in offs}),
        "engaged_fraction": round(engaged, 3),
        "ey_straight_mid_max_m": rounded(world["ey_straight_mid_max"], 4),
        "ey_turn_max_m": rounded(world["ey_turn_max"], 4),
        "ex_max_settled_m": rounded(world["ex_max_settled"], 4),
        "exit": result.exit_reason,
    }
    rule_codes = {"counter_jump", "can_timeout"}
    row.passed = result.exit_reason == "completed" and (
        (p <= 0.01 and not offs) or (p > 0.01 and {c for _, c in offs} <= rule_codes)
    )
    return row


# -- corrupted, replayed, repeated, counter-jumping frames ------------------------------------
CORRUPTIONS = ("bit_flip", "replay", "repeat", "counter_jump")
EXPECTED_EXIT = {
    "bit_flip": {"bad_crc"},
    "replay": {"counter_jump", "counter_repeated"},
    "repeat": {"counter_repeated"},
    "counter_jump": {"counter_jump"},
}


class Corrupter:
    """Every `spacing`-th ArticulatedCmd from `first` on is damaged, the kinds in turn."""

    def __init__(self, first: int = 20, spacing: int = 12, seed: int = 3) -> None:
        self.first, self.spacing = first, spacing
        self.codec = CanCodec()
        self.rng = random.Random(seed)
        self.history: list[can.Message] = []
        self.kinds: dict[bytes, str] = {}  # injected frame data -> kind
        self.session = 0  # the ECU's session token: a faulty sender that knows it

    def __call__(self, index: int, msg: can.Message) -> list[tuple[can.Message, bool]]:
        self.history.append(msg)
        if index < self.first or (index - self.first) % self.spacing:
            return [(msg, False)]
        kind = CORRUPTIONS[((index - self.first) // self.spacing) % len(CORRUPTIONS)]
        if kind == "bit_flip":
            bad = flip_bits(msg, self.rng.sample(range(64), self.rng.randint(1, 3)))
            out = [(bad, True)]
        elif kind == "replay":
            bad = self.history[-6]  # a genuine frame from 5 frames ago, sent again first
            out = [(bad, True), (msg, False)]
        elif kind == "repeat":
            bad = msg
            out = [(msg, False), (bad, True)]
        else:
            frame = self.codec.decode(msg, self.session)
            counter = (frame.counter + 5) % 16  # type: ignore[union-attr]
            bad = with_counter(msg, counter, self.codec, self.session)
            out = [(bad, True)]
        self.kinds[bytes(bad.data)] = kind
        return out


def corrupted_frames(out: Path, steps: int = 160) -> list[Row]:
    corrupter = Corrupter()
    hooks = LinkHooks(mutate=corrupter)
    result = run(out, hooks, steps=steps, deadline_s=0.3)
    assert hooks.tap is not None
    injected = hooks.tap.injected()
    rows = []
    for kind in CORRUPTIONS:
        events = [e for e in injected if corrupter.kinds.get(e.sent.data) == kind]  # type: ignore[union-attr]
        exits = _exit_codes_after(hooks, events)
        row = Row(
            f"CAN frames {kind.replace('_', ' ')}",
            "rejected by CRC/counter checks, counted; none applied",
        )
        row.observed = {
            "injected": len(events),
            "rejected": sum(e.rejected for e in events),
            "applied": sum(e.applied for e in events),
            "accepted": sum(e.accepted for e in events),
            "ecu_exit_codes": sorted(exits),
            "reengaged_after_each": _reengaged(hooks, events),
            "run_exit": result.exit_reason,
        }
        row.passed = (
            len(events) > 0
            and row.observed["rejected"] == len(events)
            and row.observed["applied"] == 0
            and row.observed["accepted"] == 0
            and exits <= EXPECTED_EXIT[kind]
            and result.exit_reason == "completed"
        )
        rows.append(row)
    return rows


def _exit_codes_after(hooks: LinkHooks, events: list) -> set[str]:
    codes = set()
    for event in events:
        step = next((r for r in hooks.records if r.t >= event.now - 1e-9), None)
        if step is not None:
            codes.add(step.applied.exit_code)
    return codes


REENGAGE_WITHIN_S = 1.5  # the SIL operator acknowledges after 0.5 s, then the handshake runs


def _reengaged(hooks: LinkHooks, events: list) -> bool:
    """After every injected frame the loop was engaged again within REENGAGE_WITHIN_S."""
    for event in events:
        later = [r for r in hooks.records if event.now < r.t <= event.now + REENGAGE_WITHIN_S]
        if not any(r.applied.engaged for r in later):
            return False
    return True


# -- the ECU's bus fails under it --------------------------------------------------------------
class BusLossHooks(Hooks):
    """Closes the virtual ECU's bus at step `at`: every later receive raises CanOperationError,
    as a lost tcphub connection does."""

    def __init__(self, at: int) -> None:
        super().__init__()
        self.at = at

    def step(self, k: int, context: RunContext, record: object) -> bool:
        if k == self.at:
            context.plant.ecu_bus.shutdown()
        return True


def ecu_bus_lost(out: Path, at: int = 20, steps: int = 80) -> Row:
    row = Row(
        "the ECU's CAN bus fails (receive raises)",
        "ECU faults can_timeout at once; the run ends in can_timeout with its outputs written",
    )
    hooks = BusLossHooks(at)
    result = run(out, hooks, steps=steps, deadline_s=0.3)
    after = [r for r in hooks.records if r.seq > at]
    ecu = hooks.context.plant.ecu if hooks.context else None
    row.observed = {
        "engaged_before": bool(hooks.records[at].applied.engaged),
        "first_state_after": after[0].applied.state if after else None,
        "first_exit_after": after[0].applied.exit_code if after else None,
        "receive_errors": ecu.counts.receive_errors if ecu else 0,
        "steps": len(hooks.records),
        "exit": result.exit_reason,
        "metrics_written": (result.out / "metrics.json").is_file(),
    }
    row.passed = (
        row.observed["engaged_before"]
        and row.observed["first_exit_after"] == "can_timeout"
        and result.exit_reason == "can_timeout"
        and row.observed["metrics_written"]
    )
    return row


# -- delay and jitter -------------------------------------------------------------------------
DELAY_S = (0.02, 0.08)
ECU_READ_S = 0.1  # the ECU reads the bus once per plant step


class DelayHooks(LinkHooks):
    def __init__(self) -> None:
        super().__init__(delay_s=DELAY_S, tagger=self._tag, seed=5)

    def _tag(self) -> tuple[int, float] | None:
        """(seq, seconds since the gateway took it) of the command a frame carries, at sending."""
        gateway = self.context.components.gateway if self.context else None
        if gateway is None or (latest := gateway.core.watch.latest) is None:
            return None
        age = gateway.core.watch.age(gateway._now())
        return None if age is None else (latest.seq, age)


def can_delay(out: Path, steps: int = 150) -> Row:
    row = Row(
        f"CAN delay/jitter {DELAY_S[0] * 1e3:.0f}-{DELAY_S[1] * 1e3:.0f} ms (real time)",
        "tracks within the documented bands or disengages by rule; never applies a stale command",
    )
    hooks = DelayHooks()
    result = run(out, hooks, steps=steps, mode="realtime")
    assert hooks.tap is not None
    applied = [e for e in hooks.tap.events if e.applied and e.sent and e.sent.tag is not None]
    link = [e.wall - e.sent.sent_wall for e in applied]  # type: ignore[union-attr]
    # What the link guarantees: the age of a command when the ECU applies it, counted from when
    # the gateway took it (on its clock at sending, plus the frame's time on the link and in the
    # ECU's queue). Since the plant state it answers also counts the controller's own latency,
    # which the link cannot bound (on a loaded machine it is seconds): reported, not judged.
    ages = [e.sent.tag[1] + dt for e, dt in zip(applied, link, strict=True)]  # type: ignore[union-attr,index]
    since_state = [e.now - e.sent.tag[0] * 0.1 for e in applied]  # type: ignore[union-attr,index]
    offs = disengages(hooks.records)
    world = result.metrics["tracking"]["world"]
    # A command is sent for at most 200 ms after the gateway took it, then takes <= 80 ms on
    # the link and waits <= one ECU read period in the queue.
    stale_bound = 0.2 + DELAY_S[1] + ECU_READ_S
    row.observed = {
        "frames_delayed": hooks.faulty.counts.delayed if hooks.faulty else 0,
        "applied_frames": len(applied),
        "command_age_max_s": rounded(max(ages, default=0.0)),
        "command_age_mean_s": rounded(sum(ages) / len(ages) if ages else 0.0),
        "age_since_state_max_s": rounded(max(since_state, default=0.0)),
        "stale_bound_s": round(stale_bound, 3),
        "frame_age_at_ecu_max_s": rounded(max(link, default=0.0)),
        "disengages": len(offs),
        "disengage_exit_codes": sorted({c for _, c in offs}),
        "ey_straight_mid_max_m": rounded(world["ey_straight_mid_max"], 4),
        "ex_max_settled_m": rounded(world["ex_max_settled"], 4),
        "cross_track_straight_max_m": rounded(
            result.metrics["tracking"]["path"]["cross_track_straight_max"], 4
        ),
        "exit": result.exit_reason,
    }
    rule_codes = {"can_timeout", "remote_command_timeout", "counter_jump"}
    row.passed = (
        len(applied) > 0 and max(ages) <= stale_bound + 1e-9 and {c for _, c in offs} <= rule_codes
    )
    return row
