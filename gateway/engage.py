"""The gateway's side of the engage handshake: which mode the next ArticulatedCmd frame carries.

A fresh command stream goes off -> armed -> engaged, one step per frame; whenever the stream is not
fresh the mode is off, and the next fresh stream starts again from off (an "off" frame is always
sent before "armed"). `restart()` forces a new sequence, e.g. after the ECU reported it is not
engaged; `hold()` sends "off" until `restart()` (waiting for the operator at the ECU)."""

from __future__ import annotations


class EngageSequencer:
    def __init__(self) -> None:
        self.mode = "off"
        self._off_sent = False
        self.engaged_since: float | None = None
        self.held = False

    def next_mode(self, now: float, want_engaged: bool) -> str:
        if not want_engaged or self.held:
            self.mode, self.engaged_since = "off", None
        elif self.mode == "off" and self._off_sent:
            self.mode = "armed"
        elif self.mode == "armed":
            self.mode, self.engaged_since = "engaged", now
        self._off_sent = self.mode == "off"
        return self.mode

    def restart(self) -> None:
        self.mode, self._off_sent, self.engaged_since, self.held = "off", False, None, False

    def hold(self) -> None:
        self.restart()
        self.held = True
