"""A server/client pair of loopback Zenoh sessions for both service test modules."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import pytest
import zenoh

from contract import loopback
from contract.zenoh_session import open_session


@pytest.fixture
def sessions(free_port: Callable[[], int]) -> Iterator[tuple[zenoh.Session, zenoh.Session]]:
    server_port = free_port()
    server = open_session(loopback(server_port))
    client = open_session(loopback(free_port(), [server_port]))
    yield server, client
    client.close()
    server.close()
