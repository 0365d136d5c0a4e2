"""Helpers for the gateway tests: a GatewayCore that knows an ECU session, and the frames a
well-behaved tractor ECU sends (consecutive alive counters), through the project's CanCodec."""

from __future__ import annotations

import can

from gateway.codec import CanCodec
from gateway.core import CoreConfig, Emission, GatewayCore
from gateway.frames import ArticulatedCmd, ArticulatedState, EcuSession

CODEC = CanCodec()
SESSION = 0x5EED1234  # the test ECU's session token


class EcuFrames:
    """ArticulatedState and EcuSession frames with their own consecutive counters."""

    def __init__(self, token: int = SESSION) -> None:
        self.token = token
        self._counters = {"state": 0, "session": 0}

    def session(self) -> can.Message:
        frame = EcuSession(self.token, counter=self._next("session"))
        return CODEC.encode(frame).message

    def state(
        self, state: str = "engaged", exit_code: str = "none", gamma: float = 0.0, phi: float = 0.0
    ) -> can.Message:
        frame = ArticulatedState(state, exit_code, gamma, phi, 1.0, counter=self._next("state"))
        return CODEC.encode(frame).message

    def report(
        self, core: GatewayCore, now: float, state: str = "engaged", exit_code: str = "none"
    ):
        """One ECU cycle as the gateway sees it: ArticulatedState, then EcuSession."""
        status = core.on_frame(now, self.state(state, exit_code))
        core.on_frame(now, self.session())
        return status

    def _next(self, name: str) -> int:
        value = self._counters[name]
        self._counters[name] = (value + 1) % 16
        return value


def session_core(config: CoreConfig | None = None, ecu: EcuFrames | None = None) -> GatewayCore:
    """A core that heard the ECU's session at t = 0; the ECU timeout is long (5 s) unless the
    config sets one, so tests of the command path need not feed ECU frames."""
    config = config or CoreConfig()
    if config.ecu_timeout_s is None:
        config = CoreConfig(**{**vars(config), "ecu_timeout_s": 5.0})
    core = GatewayCore(config)
    core.on_frame(0.0, (ecu or EcuFrames()).session())
    assert core.session == (ecu.token if ecu else SESSION)
    return core


def commands_in(emission: Emission, session: int = SESSION) -> list[ArticulatedCmd]:
    """The ArticulatedCmd frames of an emission, decoded as the ECU of `session` does."""
    frames = [CODEC.decode(m, session) for m in emission.messages]
    return [f for f in frames if isinstance(f, ArticulatedCmd)]
