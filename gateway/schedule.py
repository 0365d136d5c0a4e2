"""When each cyclic frame is next due, on any clock (sim or wall)."""

from __future__ import annotations


class Schedule:
    def __init__(self, cycles_s: dict[str, float]) -> None:
        self.cycles_s = dict(cycles_s)
        self._due: dict[str, float | None] = dict.fromkeys(cycles_s)

    def take_due(self, now: float) -> list[str]:
        """The names due at `now`, each rescheduled one cycle later (never piling up)."""
        due = []
        for name, cycle in self.cycles_s.items():
            when = self._due[name]
            # A small tolerance so that a 100 ms frame is due on each 0.1 s sim step.
            if when is None or now >= when - 1e-9:
                due.append(name)
                nxt = now + cycle if when is None else when + cycle
                self._due[name] = nxt if nxt > now else now + cycle
        return due

    def next_due(self) -> float | None:
        times = [t for t in self._due.values() if t is not None]
        return min(times) if times else None
