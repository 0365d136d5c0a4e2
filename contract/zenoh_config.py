"""Zenoh session configuration as JSON5 text (the caller makes `zenoh.Config.from_json5(text)`).

Never the default config: that listens on every interface and multicasts scouting. Here the mode
is always set, multicast scouting is off and endpoints are explicit (loopback for SIL)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field

from contract.errors import ContractError

MODES = ("peer", "client", "router")


@dataclass(frozen=True)
class ZenohEndpoints:
    mode: str = "peer"
    listen: Sequence[str] = ()
    connect: Sequence[str] = ()
    extra: dict[str, object] = field(
        default_factory=dict
    )  # merged at top level (e.g. access_control)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ContractError(f"zenoh mode must be one of {MODES}, got {self.mode!r}")
        for endpoint in (*self.listen, *self.connect):
            if not isinstance(endpoint, str) or "/" not in endpoint:
                raise ContractError(
                    f"zenoh endpoint {endpoint!r} must look like tcp/127.0.0.1:7447"
                )

    def to_json5(self) -> str:
        config: dict[str, object] = {
            "mode": self.mode,
            "listen": {"endpoints": list(self.listen)},
            "connect": {"endpoints": list(self.connect)},
            "scouting": {"multicast": {"enabled": False}},
        }
        config.update(self.extra)
        return json.dumps(config)


def loopback(listen_port: int | None, connect_ports: Sequence[int] = (), mode: str = "peer") -> str:
    """A loopback-only config: listen on 127.0.0.1:listen_port (if any), connect to the others."""
    listen = [] if listen_port is None else [f"tcp/127.0.0.1:{_port(listen_port)}"]
    connect = [f"tcp/127.0.0.1:{_port(p)}" for p in connect_ports]
    return ZenohEndpoints(mode=mode, listen=listen, connect=connect).to_json5()


def _port(port: int) -> int:
    if isinstance(port, bool) or not isinstance(port, int) or not 1 <= port <= 65535:
        raise ContractError(f"port must be an integer in 1..65535, got {port!r}")
    return port


def with_auth(
    config_json: str, user: str, password: str, dictionary_file: str | None = None
) -> str:
    """The JSON config with Zenoh user/password authentication: the session presents
    user/password on links it opens and, with a dictionary file, checks the links it accepts
    (a peer without a valid pair is refused at the transport, before any message)."""
    for name, value in (("user", user), ("password", password)):
        if not isinstance(value, str) or not value or ":" in value or "\n" in value:
            raise ContractError(f"zenoh {name} must be a non-empty string without ':'")
    config = json.loads(config_json)
    usrpwd: dict[str, str] = {"user": user, "password": password}
    if dictionary_file is not None:
        usrpwd["dictionary_file"] = dictionary_file
    config.setdefault("transport", {}).setdefault("auth", {})["usrpwd"] = usrpwd
    return json.dumps(config)
