"""Is the command stream fresh? The controller's liveliness token exists and the last accepted
command is at most `timeout_s` old (on the gateway's clock: sim time in lockstep, wall otherwise)."""

from __future__ import annotations

from contract import Command

TIME_EPS = 1e-6  # sim times k*Ts are floats: 0.6 - 0.4 must count as 0.2


class CommandWatch:
    def __init__(self, timeout_s: float = 0.2) -> None:
        self.timeout_s = timeout_s
        self.alive = False
        self.latest: Command | None = None
        self._received_at = 0.0
        self._ever_alive = False

    def set_alive(self, alive: bool) -> None:
        self.alive = alive
        self._ever_alive |= alive
        if not alive:
            self.latest = None  # a dead controller's last command is never resumed

    def accept(self, now: float, command: Command, *, stamp: float | None = None) -> str:
        """Take a command at the gateway's time `now`; returns "" if accepted, else why not.
        `stamp` (lockstep: the command's own t, bounded by the caller) is when its freshness
        starts; the "not newer" check is always made at `now`."""
        if not self.alive:
            return "controller liveliness token absent"
        if self.latest is not None and command.seq <= self.latest.seq and self.fresh(now):
            return f"seq {command.seq} is not newer than {self.latest.seq}"
        self.latest, self._received_at = command, now if stamp is None else stamp
        return ""

    def fresh(self, now: float) -> bool:
        return (
            self.alive
            and self.latest is not None
            and now - self._received_at <= self.timeout_s + TIME_EPS
        )

    def age(self, now: float) -> float | None:
        """Seconds since the last accepted command's freshness started (None: none yet)."""
        return None if self.latest is None else now - self._received_at

    def stop_reason(self) -> str:
        """Why the stream is not fresh, in the DBC's StopReason terms."""
        if not self._ever_alive:
            return "none"  # no controller yet: plain "off"
        return "command_timeout" if self.alive else "controller_lost"
