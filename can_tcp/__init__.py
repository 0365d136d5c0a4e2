"""A cross-process CAN bus on loopback TCP: a hub plus a python-can interface ("tcphub").

Use it where the kernel has no AF_CAN (no vcan) but the SIL components run in separate
processes; python-can's ``virtual`` interface only connects buses inside one process.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

# Imported lazily so that ``python -m can_tcp.hub`` does not find its module already loaded.
_EXPORTS = {
    "CanHub": "can_tcp.hub",
    "TcpHubBus": "can_tcp.bus",
    "InvalidFrameError": "can_tcp.errors",
    "MalformedRecordError": "can_tcp.errors",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'can_tcp' has no attribute {name!r}")
    return getattr(import_module(_EXPORTS[name]), name)
