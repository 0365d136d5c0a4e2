"""Waiting in tests without fixed sleeps: poll a condition until it holds or a deadline passes."""

from __future__ import annotations

import time
from collections.abc import Callable

import zenoh


def wait_for(predicate: Callable[[], bool], timeout: float = 10.0, poll_s: float = 0.01) -> bool:
    """True as soon as `predicate()` holds; False once `timeout` seconds passed without it."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(poll_s)
    return False


def token_alive(session: zenoh.Session, key: str) -> bool:
    """Is a liveliness token declared on `key` (as this session sees the network now)?"""
    replies = list(session.liveliness().get(key, timeout=0.5))
    return any(r.ok is not None for r in replies)
