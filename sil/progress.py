"""A one-line progress bar on stderr: sim time, real-time factor, current trailer error."""

from __future__ import annotations

import sys
import time


class Progress:
    def __init__(
        self, steps: int, Ts: float, *, enabled: bool = True, every_s: float = 0.5
    ) -> None:
        self.steps, self.Ts = steps, Ts
        self.enabled = (enabled and sys.stderr.isatty()) or enabled == "always"
        self._every, self._last = every_s, 0.0

    def update(self, k: int, wall_s: float, error_m: float) -> None:
        now = time.monotonic()
        if not self.enabled or (now - self._last < self._every and k + 1 < self.steps):
            return
        self._last = now
        sim = (k + 1) * self.Ts
        done = (k + 1) / self.steps
        bar = "#" * int(30 * done)
        rtf = sim / wall_s if wall_s > 0 else float("inf")
        sys.stderr.write(
            f"\r[{bar:<30}] {sim:6.1f}/{self.steps * self.Ts:.1f} s sim  "
            f"x{rtf:5.1f} real time  |e| {100 * error_m:6.2f} cm"
        )
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
