"""The loop runs with the start-up heap frozen (no long collector pause mid-run: sil/gc_freeze.py),
and the heap is collectable again once the run is over."""

from __future__ import annotations

import gc
from pathlib import Path

from sil.gc_freeze import start_up_heap_frozen
from sil.plant_node import StepRecord
from sil.runner import RunConfig, RunContext, RunHooks, run_sil


def test_the_start_up_heap_is_frozen_inside_and_released_after() -> None:
    assert gc.get_freeze_count() == 0
    with start_up_heap_frozen():
        assert gc.get_freeze_count() > 1000  # this test process's modules, at least
    assert gc.get_freeze_count() == 0


def test_released_when_the_loop_raises() -> None:
    try:
        with start_up_heap_frozen():
            raise KeyboardInterrupt
    except KeyboardInterrupt:
        pass
    assert gc.get_freeze_count() == 0


class FreezeSeen(RunHooks):
    def __init__(self) -> None:
        self.counts: list[int] = []

    def on_step(self, k: int, context: RunContext, record: StepRecord) -> bool:
        self.counts.append(gc.get_freeze_count())
        return True


def test_a_run_steps_with_the_heap_frozen(tmp_path: Path) -> None:
    hooks = FreezeSeen()
    run_sil(RunConfig(out=tmp_path / "r", steps=3, progress=False), hooks)
    assert len(hooks.counts) == 3 and min(hooks.counts) > 1000
    assert gc.get_freeze_count() == 0
