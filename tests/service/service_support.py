"""Helpers of both service test modules: a subscriber into a mailbox, and a query that waits for
the queryable to be discovered."""

from __future__ import annotations

import time

import zenoh

from contract.mailbox import Mailbox


def subscribe(session: zenoh.Session, key: str, depth: int) -> Mailbox[bytes]:
    box: Mailbox[bytes] = Mailbox(depth)
    session.declare_subscriber(key, lambda sample: box.put(sample.payload.to_bytes()))
    return box


def query(
    session: zenoh.Session, key: str, payload: bytes | None, tries: int, timeout: float
) -> bytes:
    for _ in range(tries):  # the queryable is discovered shortly after the sessions connect
        replies = [
            r for r in session.get(key, payload=payload, timeout=timeout) if r.ok is not None
        ]
        if replies:
            return bytes(replies[0].ok.payload.to_bytes())
        time.sleep(0.1)
    raise AssertionError(f"no reply on {key}")
