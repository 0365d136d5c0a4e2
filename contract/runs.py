"""Which plant run a sample belongs to, so a component serving several runs in a row resets for
a new one and ignores the late samples of an old one.

The plant picks a fresh run id per run and puts it in every `plant_state` and
`plant_measurement`; the controller copies it into each `command`, the gateway into each
`gateway_ack`. A sample with an id never seen starts a new run; one with the id of a run already
replaced is late and ignored; "" (a writer without run ids) always counts as the current run."""

from __future__ import annotations

from collections import deque
from typing import Literal

RunVerdict = Literal["current", "new", "old"]
RETIRED_KEPT = 64  # ids of replaced runs remembered (each id is at most 64 characters)


class RunTracker:
    def __init__(self) -> None:
        self.current: str | None = None  # None until the first sample with an id
        self.new_runs = 0  # runs started after the first one
        self.old_samples = 0  # samples of replaced runs, ignored
        self._retired: deque[str] = deque(maxlen=RETIRED_KEPT)

    def classify(self, run: str) -> RunVerdict:
        """The sample's run relative to the current one; "new" makes it the current run."""
        if run == "" or run == self.current:
            return "current"
        if run in self._retired:
            self.old_samples += 1
            return "old"
        first = self.current is None
        if self.current is not None:
            self._retired.append(self.current)
        self.current = run
        if first:
            return "current"  # the first run seen needs no reset
        self.new_runs += 1
        return "new"
