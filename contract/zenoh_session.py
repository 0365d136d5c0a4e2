"""Open a Zenoh session from injected configuration, refusing configs that could leak.

Kept out of `contract/__init__` so that decoding payloads never needs zenoh installed."""

from __future__ import annotations

import json
import re
from pathlib import Path

import zenoh

from contract.errors import ContractError
from contract.zenoh_config import MODES


def config_from(text_or_path: str | Path, *, allow_remote: bool = False) -> zenoh.Config:
    """A zenoh.Config from JSON5 text, or from a file when given a path."""
    if isinstance(text_or_path, Path) or not text_or_path.lstrip().startswith("{"):
        path = Path(text_or_path)
        if not path.is_file():
            raise ContractError(f"zenoh config file {path} does not exist")
        text = path.read_text(encoding="utf-8")
    else:
        text = text_or_path
    try:
        config = zenoh.Config.from_json5(text)
    except Exception as exc:  # zenoh raises its own ZError for every parse problem
        raise ContractError(f"invalid zenoh config: {exc}") from exc
    check_safe(config, allow_remote=allow_remote)
    return config


def check_safe(config: zenoh.Config, *, allow_remote: bool = False) -> None:
    """Mode set, multicast scouting off, explicit listen endpoints; loopback only unless allowed."""
    mode = _get(config, "mode")
    if mode not in MODES:
        raise ContractError(f"zenoh config must set mode to one of {MODES}, got {mode!r}")
    if _get(config, "scouting/multicast/enabled") is not False:
        raise ContractError("zenoh config must set scouting/multicast/enabled to false")
    listen, connect = _get(config, "listen/endpoints"), _get(config, "connect/endpoints")
    if mode != "client" and not isinstance(listen, list):
        # Unset, zenoh falls back to per-mode defaults that listen on every interface.
        raise ContractError(
            "zenoh config must list explicit listen/endpoints (e.g. tcp/127.0.0.1:7447)"
        )
    if allow_remote:
        return
    for endpoint in _endpoints(listen) + _endpoints(connect):
        if not _is_loopback(endpoint):
            raise ContractError(
                f"zenoh endpoint {endpoint!r} is not on loopback; pass allow_remote for field links"
            )


def _get(config: zenoh.Config, key: str) -> object:
    return json.loads(config.get_json(key))


def _endpoints(value: object) -> list[str]:
    if isinstance(value, list):
        return [str(v) for v in value]
    if isinstance(value, dict):  # per-mode defaults of zenoh: {"peer": [...], ...}
        return [str(v) for values in value.values() for v in values]
    return []


_LOOPBACK = re.compile(r"^[a-z]+/(127\.\d+\.\d+\.\d+|\[::1\]|localhost):\d+")


def _is_loopback(endpoint: str) -> bool:
    return bool(_LOOPBACK.match(endpoint))


def open_session(text_or_path: str | Path, *, allow_remote: bool = False) -> zenoh.Session:
    return zenoh.open(config_from(text_or_path, allow_remote=allow_remote))
