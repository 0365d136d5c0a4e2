"""Errors of the tcphub interface, all ``can.CanError`` subclasses."""

from __future__ import annotations

import can


class InvalidFrameError(can.CanOperationError, ValueError):
    """A frame that no CAN controller could put on the wire (id range, DLC, FD rules)."""


class MalformedRecordError(can.CanOperationError):
    """Bytes on the socket that are not a well-formed record of the tcphub wire format."""
