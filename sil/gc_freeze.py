"""No long garbage-collector pauses in a running loop.

Once set-up is done, the start-up heap (modules, solvers, the FMU, Zenoh sessions) is moved out
of the collector's reach, so a full collection scans only what the run allocates since. Measured
(2026-12-16): a full collection 53 s into a real-time paper-field-realistic run paused every
thread of the inline loop for 123 ms; with the command path's own latency on top, the gateway
found the command stream stale (> 200 ms), the ECU disengaged for a cycle and the re-engage ramp
cost 30 cm of along-track error (docs/realism.md, "Real time")."""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def start_up_heap_frozen() -> Iterator[None]:
    """Collect once, then freeze what exists; unfreeze on the way out (it is collectable again)."""
    gc.collect()
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()
