"""The real-time cycle keeps its grid: a late cycle does not push the later ones back (no drift),
and slots missed entirely are skipped, not sent in a burst."""

from __future__ import annotations

import pytest

from gateway.bridge import Gateway, GatewayConfig

CYCLE = 0.05


class _Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _gateway(clock: _Clock, sent: list[float]) -> Gateway:
    gateway = Gateway(GatewayConfig(clock="realtime"))
    gateway._wall = clock  # type: ignore[method-assign]
    gateway._send = lambda emission: sent.append(clock.now)  # type: ignore[method-assign]
    return gateway


def test_a_late_cycle_does_not_move_the_next_one() -> None:
    clock, sent = _Clock(), []
    gateway = _gateway(clock, sent)
    clock.now = 0.03  # woken 30 ms late for the slot at 0.0
    assert gateway._on_cycle(0.0, CYCLE) == pytest.approx(0.05)  # not 0.08
    assert gateway.core.counts.deadline_misses == 1  # later than half a cycle
    clock.now = 0.05
    assert gateway._on_cycle(0.05, CYCLE) == pytest.approx(0.10)
    assert sent == [0.03, 0.05]


def test_missed_slots_are_skipped_onto_the_grid() -> None:
    clock, sent = _Clock(), []
    gateway = _gateway(clock, sent)
    clock.now = 0.17  # slots 0.05, 0.10, 0.15 passed while the thread was stalled
    assert gateway._on_cycle(0.0, CYCLE) == pytest.approx(0.20)
    assert sent == [0.17]  # one frame, not a burst of the missed ones
    clock.now = 0.20
    assert gateway._on_cycle(0.20, CYCLE) == pytest.approx(0.25)
