"""A cross-process CAN bus on loopback TCP: a hub plus a python-can interface ("tcphub").

Use it where the kernel has no AF_CAN (no vcan) but the SIL components run in separate
processes; python-can's ``virtual`` interface only connects buses inside one process.
"""

from can_tcp.bus import TcpHubBus
from can_tcp.errors import InvalidFrameError, MalformedRecordError
from can_tcp.hub import CanHub

__all__ = ["CanHub", "InvalidFrameError", "MalformedRecordError", "TcpHubBus"]
